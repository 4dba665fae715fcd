"""§4 of the paper, the double exposure: Figs. 5-7 and Tables 1-2 measured on the copying-camera photographs
(``fig6``) against the exact trace, with the thin-prism variants of Fig. 7."""
from __future__ import annotations

import math


from .. import paper_values
from ...scene import model, reader
from ...analysis import distortion
from ...optics import trace
from ...optics import washer as w
from ...outputs.tables import Table
from .. import photographs, figures
from ..analysis_report import _row_order
from ..document import accuracy, claim, figure, number
from ..people import Col, plain, view
from .common import UM, Context, worst_of

POSITION_GOAL_PX = 0.02
"""The analyzer's threshold: every image within 0.02 px RMS of its centroid truth (prismlab analyze)."""


def _exact_quantities(scene: model.Scene) -> dict[str, dict[str, float]]:
    """Washer's quantities of every target by the exact trace (point truth) of ``scene``."""
    targets = scene.targets()
    b, a = ({t.label: xy for t, xy in zip(targets, trace.image_points_px(scene, targets, e))} for e in ("before", "after"))
    return distortion.quantities(scene, targets, b, a)


def _prism_variant(scene: model.Scene, distance_mm: float, thickness_mm: float) -> model.Scene:
    data = scene.to_dict()
    data["prism"]["distance_mm"] = distance_mm
    data["prism"]["axial_thickness_mm"] = thickness_mm
    return reader.from_dict(data, "prism variant")


THIN = (0.01, 0.01)
"""A thin prism at the lens: 0.01 mm of glass 0.01 mm before the pinhole (the trace only; too thin to render)."""


def _eq6_gain(scene: model.Scene, beta_deg: float) -> float:
    """d D_r / d f tan eps_0 of Eq. (6) at beta: an error in D_r is one in f tan eps_0 divided by this."""
    b = math.radians(beta_deg)
    return w.eps_ratio(scene.prism.refractive_index, b) / math.cos(b) ** 2 - 1.0


def _accuracy_table(ctx: Context) -> str:
    rows = []
    for name in ("fig6", "fig9"):
        a = ctx.result(name).analysis
        b, af = a.error("before"), a.error("after")
        n = len(a.labels.targets)
        rows.append((f"`{name}`", ctx.run.settings[name].text(a.scene), str(n), str(len(a.labels.before)),
                     str(len(a.labels.after)), number(b.rms_px, 4), number(b.worst_px, 4), number(af.rms_px, 4),
                     number(af.worst_px, 4)))
    return plain(("photograph", "pixels, samples", "holes", "found before", "matched after", "RMS before (px)",
                  "worst before (px)", "RMS after (px)", "worst after (px)"), rows,
                 title="The copying-camera photographs measured against the exact truth (centroid truth)",
                 notes=[f"The analyzer's threshold: {POSITION_GOAL_PX} px RMS (`prismlab analyze`); pixel pitch "
                        f"{ctx.result('fig6').analysis.scene.camera.pixel_pitch_mm * UM:.0f} µm on the sensor."])


def _u(a, label: str, quantity: str) -> float | None:
    """The standard uncertainty (mm) of a measured quantity of one image (``Analysis.measured_u``)."""
    return ((a.measured_u or {}).get(label) or {}).get(quantity)


def _table1(ctx: Context) -> tuple[str, dict]:
    a = ctx.result("fig6").analysis
    pairs, exact_pairs = ({e.number: e for e in p} for p in (a.pairs, a.exact_pairs))
    rows, out = [], {}
    for t in _row_order(a, ("III", "IV")):
        m, e = a.measured.get(t.label), a.exact.get(t.label)
        num = distortion.target_number(t)
        sign = 1.0 if t.semidiagonal == "IV" else -1.0

        def half(p):
            h = p[num].half_difference_mm.get(("III", "IV")) if t.label != "0" and num in p else None
            return 0.0 if t.label == "0" else None if h is None else sign * h

        def ftan(p):
            return p[num].f_tan_eps0_mm if t.label != "0" and num in p and t.semidiagonal == "III" else None

        beta_p, rp_p, dr_p, ft_p = paper_values.TABLE1.get(t.label, (None,) * 4)
        dr_m, dr_e = half(pairs), half(exact_pairs)
        pu = (a.pairs_u or {}).get(num, {}) if t.label != "0" else {}
        row = (t.label.replace("-", " "), beta_p, t.beta_deg, rp_p, m and m["r_p"], e and e["r_p"], dr_p, dr_m, dr_e,
               None if dr_m is None or dr_e is None else (dr_m - dr_e) * UM, ft_p, ftan(pairs), ftan(exact_pairs),
               _u(a, t.label, "r_p"), pu.get("III-IV"), pu.get("f_tan_eps0") if ftan(pairs) is not None else None)
        rows.append(row)
        out[t.label] = row
    table = Table(("target", "beta_paper_deg", "beta_deg", "r_p_paper_mm", "r_p_measured_mm", "r_p_exact_mm",
                   "D_r_paper_mm", "D_r_measured_mm", "D_r_exact_mm", "D_r_error_um", "f_tan_eps0_paper_mm",
                   "f_tan_eps0_measured_mm", "f_tan_eps0_exact_mm", "r_p_measured_u_mm", "D_r_measured_u_mm",
                   "f_tan_eps0_measured_u_mm"), tuple(rows),
                  digits={"beta_paper_deg": 1, "beta_deg": 1, "r_p_paper_mm": 1, "D_r_paper_mm": 1,
                          "f_tan_eps0_paper_mm": 1, "D_r_error_um": 2}, places=3)
    sep = math.hypot(*a.central_displacement_mm)
    text = view(table, [Col("target"), Col("beta_paper_deg", "β paper (°)"), Col("beta_deg", "β (°)"),
                        Col("r_p_paper_mm"), Col("r_p_measured_mm", "r_p measured ± U (mm)", u="r_p_measured_u_mm"),
                        Col("r_p_exact_mm"), Col("D_r_paper_mm"),
                        Col("D_r_measured_mm", "D_r measured ± U (mm)", u="D_r_measured_u_mm"), Col("D_r_exact_mm"),
                        Col("D_r_error_um", "D_r error (µm)"),
                        Col("f_tan_eps0_paper_mm", "f tan ε₀ paper (mm)"),
                        Col("f_tan_eps0_measured_mm", "f tan ε₀ measured ± U (mm)", u="f_tan_eps0_measured_u_mm"),
                        Col("f_tan_eps0_exact_mm", "f tan ε₀ exact (mm)")],
                title="Table 1: distances r_p along radii III and IV from the deviated central image",
                notes=[f"r_p: from the deviated central image, which lies {sep:.2f} mm from the undeviated one "
                       "(the paper: 6.4 mm). D_r: the half-difference of r_p − r_m on IV and III at one hole "
                       "number, negative on III as the paper prints it. f tan ε₀: Eq. (6) with tan ε₀ for ε₀, once "
                       "per pair. Error: measured − exact. ± U: the expanded uncertainty (k = 2) from the pixels, "
                       "the central images' correlations included. Holes 1, 2, 4, 5, … of III–IV are blanked out, "
                       "as in the paper.",
                       "**The paper's slips:** f tan ε₀ from its own D_r by Eq. (6) gives 6.63, 6.60, 6.58, 6.70, "
                       "5.48 mm at holes 15, 12, 9, 6, 3; it prints 6.6, 6.6, **6.1**, 6.7, 6.6. The 6.1 does not "
                       "follow from D_r = 2.3 mm, and at hole 3 one significant digit of D_r (0.2) cannot carry "
                       "f tan ε₀ (0.25 would give 6.85). Its D_r is rounded to 0.1 mm with halves down.",
                       "**Why the paper's r_p and D_r differ from ours by 2–7 %:** the set-up. The paper gives f = "
                       "90.9 mm, a reduction of “approximately 1.97 to 1”, a 5.00 prism-dioptre prism and β per "
                       "hole; the plate's pitch (12.7 mm: hole 18 at 40.2°), the prism's distance before the lens "
                       "(14 mm) and its thickness (4 mm) are ours. Measured and exact agree to the error column, so "
                       "what remains is Washer's set-up and his “approximate manner” of measuring, not prismlab's."])
    return text, out


def _table2(ctx: Context, thin: dict[str, dict[str, float]]) -> tuple[str, dict]:
    a = ctx.result("fig6").analysis
    rows, out = [], {}
    for t in _row_order(a, ("I", "II")):
        m, e = a.measured.get(t.label), a.exact.get(t.label)
        wash = a.washer.get(t.label) if a.washer else None
        beta_p, t_p, dt_p = paper_values.TABLE2.get(t.label, (None,) * 3)
        row = (t.label.replace("-", " "), beta_p, t.beta_deg, t_p, m and m["t"], e and e["t"], dt_p, wash and wash["D_t"],
               thin.get(t.label, {}).get("D_t"), e and e["D_t"], m and m["D_t"],
               None if not (m and e) else (m["D_t"] - e["D_t"]) * UM, _u(a, t.label, "t"),
               _u(a, t.label, "D_t") if t.label != "0" else None)
        out[t.label] = row
        if t.label in paper_values.TABLE2:  # the paper's rows: every third hole (the CSVs have them all)
            rows.append(row)
    table = Table(("target", "beta_paper_deg", "beta_deg", "t_paper_mm", "t_measured_mm", "t_exact_mm", "D_t_paper_mm",
                   "D_t_washer_mm", "D_t_thin_mm", "D_t_exact_mm", "D_t_measured_mm", "D_t_error_um", "t_measured_u_mm",
                   "D_t_measured_u_mm"), tuple(rows),
                  digits={"beta_paper_deg": 1, "beta_deg": 1, "t_paper_mm": 2, "D_t_paper_mm": 2, "D_t_error_um": 2},
                  places=3)
    text = view(table, [Col("target"), Col("beta_paper_deg", "β paper (°)"), Col("beta_deg", "β (°)"),
                        Col("t_paper_mm"), Col("t_measured_mm", "t measured ± U (mm)", u="t_measured_u_mm"),
                        Col("t_exact_mm"), Col("D_t_paper_mm"),
                        Col("D_t_washer_mm", "D_t Washer, Eq. (13) (mm)"),
                        Col("D_t_thin_mm", "D_t exact, thin prism at the lens (mm)"), Col("D_t_exact_mm"),
                        Col("D_t_measured_mm", "D_t measured ± U (mm)", u="D_t_measured_u_mm"),
                        Col("D_t_error_um", "D_t error (µm)")],
                title="Table 2: the transverse displacement t along the diameter I–II",
                notes=["t: the displacement of each deviated image from its undeviated one, perpendicular to I–II "
                       "(toward IV); D_t = t(β) − t(0). Error: measured − exact; ± U (k = 2) from the pixels. The "
                       "paper's rows (every third "
                       "hole); every hole is in fig6/table2.csv and fig6/distortion.csv.",
                       "**Tuned:** the prism's distance before the lens (14 mm) was chosen so that t(0), the central "
                       "images' separation, is the paper's 6.40 mm; a 5.00 prism-dioptre prism at the lens would give "
                       f"{thin['0']['t']:.2f} mm.",
                       "**Why D_t differs from the paper by 5–7 %:** at hole 18 (40.1° in the paper, ours 40.3°) "
                       "Washer measured 3.34 and 3.40 mm; his own Eq. (13) gives "
                       f"{out['I-18'][7]:.2f} mm for this camera, a thin prism at the lens {out['I-18'][8]:.2f} mm "
                       f"and the real 4 mm prism 14 mm before the lens {out['I-18'][9]:.2f} mm (traced), which the "
                       "photograph measures. The paper's values lie below every model: its experiment was "
                       "“performed in an approximate manner” with a prism and plate it does not describe."])
    return text, out


def _fig7(ctx: Context, thin_scene: model.Scene) -> tuple[list[str], dict[str, bytes], dict]:
    a = ctx.result("fig6").analysis
    scene = a.scene
    variants = {"4 mm": (scene.prism.distance_mm, scene.prism.axial_thickness_mm), "2.2 mm": (scene.prism.distance_mm, 2.2),
                "thin, at the lens": THIN}
    at18 = {}
    for name, (d, th) in variants.items():
        q = _exact_quantities(_prism_variant(scene, d, th))
        at18[name] = (th, d, q["I-18"]["D_r"], q["I-18"]["D_t"], q["IV-15"]["D_r"] if "IV-15" in q else None)
    w18 = a.washer["I-18"] if a.washer else None
    rows = [("Washer's thin-prism model", "", "", number(w18["D_r"], 3) if w18 else "", number(w18["D_t"], 3) if w18 else "")]
    rows += [(f"exact trace, {name}", number(th, 2), number(d, 2), number(dr, 3), number(dt, 3))
             for name, (th, d, dr, dt, _) in at18.items()]
    m18 = a.measured.get("I-18")
    rows.append(("measured (fig6)", number(scene.prism.axial_thickness_mm, 2), number(scene.prism.distance_mm, 2),
                 number(m18 and m18["D_r"], 3), number(m18 and m18["D_t"], 3)))
    text = plain(("model", "glass on the axis (mm)", "before the lens (mm)", "D_r along I–II at hole 18 (mm)",
                  "D_t at hole 18 (mm)"), rows,
                 title="Fig. 7's right panel explained: D_r along I–II, which Washer's model puts at zero",
                 notes=["The radial displacement across the principal section grows with the glass the oblique rays "
                        "cross: 4 mm of it shift the images along I–II by about a millimetre at hole 18; a thin "
                        "prism at the lens leaves a remainder of second order in the 2.9° deviation. D_t changes "
                        "much less. Washer's model is first order in a thin prism, hence 0."])
    thin_curves = distortion.model_curves(thin_scene)["exact"]
    png = figures.distortion_png(a, ctx.mark, (("exact trace, thin prism at the lens", thin_curves),))
    worst_r = worst_of([(k, (a.measured[k]["D_r"] - a.exact[k]["D_r"]) * UM) for k in a.measured if k in a.exact])
    worst_t = worst_of([(k, (a.measured[k]["D_t"] - a.exact[k]["D_t"]) * UM) for k in a.measured if k in a.exact])
    cap = (f"Fig. 7: D_r (×) and D_t (○) measured on {ctx.describe('fig6')}; Washer's curves solid, the exact trace "
           "of the scene's 4 mm prism dashed, a thin prism at the lens dash-dotted. Left: the paper's Fig. 7 (D_r "
           "along III–IV, D_t along I–II); right: the two components Washer's model puts at zero or leaves out. "
           f"Measured − exact: D_r worst {number(worst_r[1], 1, True)} µm ({worst_r[0]}), D_t worst "
           f"{number(worst_t[1], 1, True)} µm ({worst_t[0]}).")
    return [figure("fig7.png", "Fig. 7: D_r and D_t measured", cap), text], {"fig7.png": png}, at18


def experiment(ctx: Context) -> tuple[list[str], dict[str, bytes], list]:
    r6 = ctx.result("fig6")
    a = r6.analysis
    thin_scene = _prism_variant(a.scene, *THIN)
    thin = _exact_quantities(thin_scene)
    t1_text, t1 = _table1(ctx)
    t2_text, t2 = _table2(ctx, thin)
    f7_blocks, f7_png, at18 = _fig7(ctx, thin_scene)
    pngs = {"fig5.png": photographs.fig5_png(r6, ctx.mark),
            "fig6.png": photographs.negative_png(r6, "Fig. 6: both exposures' pixels on one negative (5.00 "
                                                 "prism-dioptre prism, base toward III)", ctx.mark),
            "fig6_measured.png": figures.double_exposure_png(a, ctx.mark), **f7_png}
    n_found, n_all = len(a.labels.before), len(a.labels.targets)
    sep_m, sep_e = math.hypot(*a.central_displacement_mm), math.hypot(*a.exact_central_displacement_mm)
    px = a.scene.camera.pixel_pitch_mm
    e = a.error("after")
    blocks = [
        _accuracy_table(ctx),
        figure("fig5.png", "Fig. 5: the target plate before the prism",
               f"Fig. 5: the plate's holes photographed without the prism ({ctx.describe('fig6')}, the before "
               f"exposure's pixels as a negative): {n_found} of {n_all} holes found, RMS "
               f"{number(a.error('before').rms_px, 4)} px from their exact centroids. Holes 1, 2, 4, 5, … of III–IV "
               "are blanked out, as in the paper's final experiment."),
        figure("fig6.png", "Fig. 6: the double exposure, photographed",
               f"Fig. 6: both exposures of {ctx.describe('fig6')} on one negative, base toward III; an arrow from "
               "each undeviated to its deviated image (true length), the outermost pair of IV enlarged. The III–IV "
               "row shows the radial asymmetric distortion, the I–II row bows. The images found lie within "
               f"{number(e.rms_px, 4)} px RMS of the exact ones (after the prism)."),
        figure("fig6_measured.png", "Fig. 6 as measured: the centroids",
               f"Fig. 6 as measured on {ctx.describe('fig6')}: the centroids found in both exposures, the arrows "
               "and the circles through the "
               f"undeviated images at equal distances; deviated images within {number(e.rms_px, 4)} px RMS "
               f"({number(e.worst_px, 4)} px worst) of the exact ones."),
        t1_text, t2_text, *f7_blocks]
    goal_um = 2 * POSITION_GOAL_PX * px * UM  # a difference of two positions, each within the analyzer's threshold
    t2_18 = t2["I-18"]
    rows = [
        claim("Fig. 5: the plate's holes found in the photograph", "4", "holes along both diagonals",
              float(n_found), float(n_all), n_found == n_all, "every hole found and labelled", digits=0,
              error_digits=0, versus="the paper's pattern (III–IV: every third hole)", key="fig5_found"),
        accuracy("Fig. 6: deviated from undeviated central image", "4", sep_m, sep_e, goal_um, digits=3,
                 paper=paper_values.CENTRAL_SEPARATION_MM, error_digits=2,
                 versus="tuned: the prism's distance sets it to 6.40", key="fig6_separation"),
        accuracy("Table 1: f tan ε₀ by Eq. (6) at hole 15", "4", t1["III-15"][11], t1["III-15"][12],
                  goal_um / _eq6_gain(a.scene, t1["III-15"][2]), digits=3, paper="6.6 (6.8 computed)",
                  error_digits=1,
                  versus=f"{number((6.6 / t1['III-15'][12] - 1) * 100, 0, True)} %; his five pairs spread 6.1–6.7",
                  key="table1_f_tan_eps0", u=t1["III-15"][15]),
        accuracy("Table 1: D_r at hole 15 (35.1°)", "4", t1["IV-15"][7], t1["IV-15"][8], goal_um, digits=3,
                  paper=7.1, error_digits=2,
                  versus=f"{number((7.1 / t1['IV-15'][8] - 1) * 100, 0, True)} %: the set-up "
                  "(pitch, prism distance chosen)", key="table1_D_r_15", u=t1["IV-15"][14]),
        accuracy("Table 2: D_t at hole 18 on I (40.1°)", "4", t2_18[10], t2_18[9], goal_um, digits=3,
                  paper="3.34 (II: 3.40)", error_digits=2,
                  versus=f"{number((3.34 / t2_18[9] - 1) * 100, 0, True)} %; Washer's Eq. (13) {t2_18[7]:.2f}: "
                  "his set-up", key="table2_D_t_18", u=t2_18[13]),
        claim("Fig. 7: D_r larger than D_t (hole 15: D_r on IV over D_t on I)", "4", "“appreciably larger”",
              t1["IV-15"][7] / t2["I-15"][10], t1["IV-15"][8] / t2["I-15"][9],
              t1["IV-15"][7] / t2["I-15"][10] > 1.0, "ratio > 1", unit="×", digits=2, error_digits=3,
              versus=f"the paper's 7.1/2.37 = {7.1 / 2.37:.2f}", key="fig7_ratio"),
        claim("Fig. 7 right: D_r along I–II at hole 18 (Washer's model: 0)", "4", "0 (not discussed)",
              a.measured["I-18"]["D_r"], a.exact["I-18"]["D_r"],
              abs(a.measured["I-18"]["D_r"] - a.exact["I-18"]["D_r"]) * UM <= goal_um, f"within ±{goal_um:.0f} µm",
              unit="mm", digits=3, scale=UM, error_unit="µm", error_digits=1,
              versus=f"4 mm of glass; a thin prism at the lens: {at18['thin, at the lens'][2]:.2f}",
              key="fig7_D_r_across"),
    ]
    return blocks, pngs, rows

