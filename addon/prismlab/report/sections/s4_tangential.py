"""§4 of the paper: tangential distortion produced by prism — the double exposures (Figs. 5-7, 9, Tables 1-2),
the bench (Table 3, Fig. 8, Eq. (8)), Eqs. (14)-(15) and the azimuth of maximum D_r, and Tables 4-7 with
Sec. 4.3's tolerances, every claim checked on the photographs."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .. import paper_values
from ...scene import model, reader
from ...analysis import distortion
from ...optics import trace
from ...optics import washer as w
from ...outputs.tables import Table
from .. import conclusions, photographs, figures
from .. import model_tables as mt
from ...analysis import aerial_quantities as aq
from ..analysis_report import _row_order
from ..document import Row, Section, accuracy, claim, figure, not_recreated, number
from ..people import Col, plain, view
from .common import Context, by, records, with_u, worst_of
from .s2_tipping import D_GOAL_UM, RATIO_GOAL_PERCENT

UM = 1000.0
POSITION_GOAL_PX = 0.02
"""The analyzer's threshold: every image within 0.02 px RMS of its centroid truth (prismlab analyze)."""


# --------------------------------------------------------------------------- the double exposure: Figs. 5-7, Tables 1-2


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


def _experiment(ctx: Context) -> tuple[list[str], dict[str, bytes], list]:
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
        with_u(accuracy("Table 1: f tan ε₀ by Eq. (6) at hole 15", "4", t1["III-15"][11], t1["III-15"][12],
                         goal_um / _eq6_gain(a.scene, t1["III-15"][2]), digits=3, paper="6.6 (6.8 computed)",
                         error_digits=1,
                         versus=f"{number((6.6 / t1['III-15'][12] - 1) * 100, 0, True)} %; his five pairs spread 6.1–6.7",
                         key="table1_f_tan_eps0"), t1["III-15"][15]),
        with_u(accuracy("Table 1: D_r at hole 15 (35.1°)", "4", t1["IV-15"][7], t1["IV-15"][8], goal_um, digits=3,
                         paper=7.1, error_digits=2,
                         versus=f"{number((7.1 / t1['IV-15'][8] - 1) * 100, 0, True)} %: the set-up "
                         "(pitch, prism distance chosen)", key="table1_D_r_15"), t1["IV-15"][14]),
        with_u(accuracy("Table 2: D_t at hole 18 on I (40.1°)", "4", t2_18[10], t2_18[9], goal_um, digits=3,
                         paper="3.34 (II: 3.40)", error_digits=2,
                         versus=f"{number((3.34 / t2_18[9] - 1) * 100, 0, True)} %; Washer's Eq. (13) {t2_18[7]:.2f}: "
                         "his set-up", key="table2_D_t_18"), t2_18[13]),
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


# --------------------------------------------------------------------------- 4.1: Table 3, Fig. 8, Eq. (8)


def _table3_extended(rows: list[dict]) -> list[tuple]:
    """Table 3's rows with the errors against the exact trace and Eq. (8)'s departures Δ from sec β."""
    ext = []
    for r in rows:
        sec = r["sec_beta"]
        d = {s: r[f"eps_r_over_eps_t_{s}"] - sec for s in ("measured", "exact")}
        d["paper"] = None if r["eps_r_over_eps_t_paper"] is None else r["eps_r_over_eps_t_paper"] - sec
        ext.append((r["beta_deg"], r["eps_t_over_eps0_paper"], r["eps_t_over_eps0_exact"], r["eps_t_over_eps0_measured"],
                    (r["eps_t_over_eps0_measured"] / r["eps_t_over_eps0_exact"] - 1) * 100,
                    r["eps_r_over_eps0_paper"], r["eps_r_over_eps0_washer"], r["eps_r_over_eps0_exact"],
                    r["eps_r_over_eps0_measured"], (r["eps_r_over_eps0_measured"] / r["eps_r_over_eps0_exact"] - 1) * 100,
                    r["eps_r_over_eps_t_paper"], r["eps_r_over_eps_t_exact"], r["eps_r_over_eps_t_measured"], sec,
                    r["sec_beta_paper"], d["paper"], d["exact"], d["measured"],
                    None if d["paper"] is None else d["paper"] / sec * 100, d["exact"] / sec * 100,
                    d["measured"] / sec * 100))
    return ext


def _bench(ctx: Context) -> tuple[list[str], dict[str, bytes], list]:
    t3 = ctx.aerial.tables["table3"]
    rows = records(t3)
    ext = _table3_extended(rows)
    cols = ("beta_deg", "t0_paper", "t0_exact", "t0_measured", "t0_error", "r0_paper", "r0_washer", "r0_exact",
            "r0_measured", "r0_error", "rt_paper", "rt_exact", "rt_measured", "sec", "sec_paper", "Delta_paper",
            "Delta_exact", "Delta_measured", "dep_paper", "dep_exact", "dep_measured")
    table = Table(cols, tuple(ext), digits={"beta_deg": 0, "t0_error": 4, "r0_error": 4, "dep_paper": 3,
                                            "dep_exact": 3, "dep_measured": 3}, places=4)
    a = view(table, [Col("beta_deg"), Col("t0_paper", "ε_t/ε₀ paper (measured on his bench)"),
                     Col("t0_exact", "ε_t/ε₀ exact"), Col("t0_measured", "ε_t/ε₀ measured"),
                     Col("t0_error", "ε_t/ε₀ error (%)", signed=True), Col("r0_paper", "ε_r/ε₀ paper"),
                     Col("r0_washer", "ε_r/ε₀ Eq. (7)"), Col("r0_exact", "ε_r/ε₀ exact"),
                     Col("r0_measured", "ε_r/ε₀ measured"), Col("r0_error", "ε_r/ε₀ error (%)", signed=True)],
             title="Table 3: deviations of the 5.00 prism-dioptre prism relative to ε₀, photographed on the bench",
             notes=[f"Photographed: `bench` ({ctx.describe('bench')}), collimators every 5° on the four "
                    "semi-diagonals. ε_t: the deviation parallel to the principal section of the rays along I and "
                    "II (the plane normal to it); ε_r: within the principal section (mean of IV and III); ε₀ both at "
                    "β = 0. Error: measured / exact − 1.",
                    "The paper's ε_t column (18.60 “minutes” at 0°) cannot be minutes of arc of a 5.00 "
                    "prism-dioptre prism (171.7′); only its ratios are usable. Its ε_r/ε₀ is Eq. (7), not measured "
                    "(it differs from Eq. (7) in the 4th decimal at 10°, 20°, 35°, 45°)."])
    b = view(table, [Col("beta_deg"), Col("rt_paper", "ε_r/ε_t paper"), Col("rt_exact", "ε_r/ε_t exact"),
                     Col("rt_measured", "ε_r/ε_t measured"), Col("sec", "sec β"), Col("sec_paper", "sec β paper"),
                     Col("Delta_paper", "Δ paper", signed=True), Col("Delta_exact", "Δ exact", signed=True),
                     Col("Delta_measured", "Δ measured", signed=True),
                     Col("dep_paper", "Δ / sec β paper (%)", signed=True),
                     Col("dep_exact", "Δ / sec β exact (%)", signed=True),
                     Col("dep_measured", "Δ / sec β measured (%)", signed=True)],
             title="Table 3 (continued) and Eq. (8): ε_r/ε_t against sec β, Δ = ε_r/ε_t − sec β, signed",
             notes=["**Misprints:** sec 25° is printed 1.0134 (it is 1.1034; the printed Δ = 0.0002 was computed "
                    "with the right value), and Δ is printed without its sign: the paper's own columns give −0.0017, "
                    "−0.0018, −0.0011 at 5°, 10°, 15°. Δ paper here is its ε_r/ε_t − sec β, signed.",
                    "Eq. (8), ε_t = ε_r cos β, is “only an approximate relation”; the paper says its departure "
                    "“does not exceed ±0.2 %” for this prism. Its own Table 3 departs by "
                    f"{max(abs(x[18]) for x in ext if x[18] is not None):.2f} % at 45°."])
    dep = {s: worst_of([(x[0], x[k]) for x in ext if x[k] is not None]) for s, k in (("paper", 18), ("exact", 19),
                                                                                   ("measured", 20))}
    worst_ratio = worst_of([(r["beta_deg"], r["worst_ratio_error_percent"]) for r in rows])
    png = aerial_fig8(ctx)
    cap = (f"Fig. 8: ε_r/ε₀ (×) and ε_t/ε₀ (○) measured from {ctx.describe('bench')}, Washer's Eqs. (7)–(8) solid, "
           f"the exact trace dashed; measured / exact − 1: worst {number(worst_ratio[1], 4)} % (at {worst_ratio[0]:g}°).")
    return [a, b, figure("fig8.png", "Fig. 8: eps_r/eps_0 and eps_t/eps_0 measured", cap),
            "Eqs. (9)–(13) turn these deviations into distortion. **Misprint:** Eq. (11) is printed with ε_r where "
            "ε_t belongs, D_t = f tan ε_t / cos β − f tan ε₀: with ε_r it would give 0.096 mm at 45° in Table 4, "
            "which prints 0.048 mm, the value of Eq. (12). prismlab uses Eq. (11) with ε_t.\n"], {"fig8.png": png}, \
        _bench_rows(t3, worst_ratio, dep)


def _bench_rows(t3: Table, worst_ratio: tuple, dep: dict) -> list:
    """Section 4.1's rows of the report's summary table."""
    by3 = by(t3, "beta_deg")
    w3 = by3[worst_ratio[0]]
    s_worst, s_t45, s_r45 = (100.0 / w3["eps_r_over_eps_t_exact"], 100.0 / by3[45.0]["eps_t_over_eps0_exact"],
                             100.0 / by3[45.0]["eps_r_over_eps0_exact"])
    return [
        with_u(accuracy("Table 3: ε_t/ε₀, ε_r/ε₀, ε_r/ε_t measured, worst over β", "4.1",
                        w3["eps_r_over_eps_t_measured"], w3["eps_r_over_eps_t_exact"],
                        RATIO_GOAL_PERCENT, unit="", digits=4, scale=s_worst,
                        error_unit="%", error_digits=4, paper="10 rows",
                        versus="ε_t/ε₀ within 0.0031 of exact (his bench)", key="table3_worst"),
               w3["eps_r_over_eps_t_measured_u"], s_worst),
        with_u(accuracy("Table 3: ε_t/ε₀ at 45°", "4.1", by3[45.0]["eps_t_over_eps0_measured"],
                        by3[45.0]["eps_t_over_eps0_exact"], RATIO_GOAL_PERCENT, unit="", digits=4,
                        scale=s_t45, error_unit="%", error_digits=4,
                        paper=paper_values.TABLE3[45][1],
                        versus=f"{number(paper_values.TABLE3[45][1] - by3[45.0]['eps_t_over_eps0_exact'], 4, True)}: "
                        "measured on his bench", key="table3_eps_t_45"),
               by3[45.0]["eps_t_over_eps0_measured_u"], s_t45),
        with_u(accuracy("Fig. 8: ε_r/ε₀ at 45°", "4.1", by3[45.0]["eps_r_over_eps0_measured"],
                        by3[45.0]["eps_r_over_eps0_exact"], RATIO_GOAL_PERCENT, unit="", digits=4,
                        scale=s_r45, error_unit="%", error_digits=4,
                        paper=paper_values.TABLE3[45][2], versus="Eq. (7) 1.7417; thin-prism model",
                        key="fig8_eps_r_45"),
               by3[45.0]["eps_r_over_eps0_measured_u"], s_r45),
        claim("Eq. (8) claim: ε_r/ε_t departs from sec β by ≤ 0.2 %", "4.1",
              f"≤ 0.2 % (its Table 3: {number(dep['paper'][1], 2, True)} %)", dep["measured"][1], dep["exact"][1],
              abs(dep["measured"][1]) <= 0.2, "|Δ| / sec β ≤ 0.2 % at every β", unit="%", digits=3,
              error_unit="%", error_digits=4, versus="the paper's own data exceed it at 45°",
              key="claim_eq8"),
    ]


def aerial_fig8(ctx: Context) -> bytes:
    from .. import model_figures as mf

    t3 = ctx.aerial.tables["table3"]
    col = t3.column
    return mf.fig8_png(col("beta_deg"), {"eps_r": col("eps_r_over_eps0_washer"), "eps_t": col("eps_t_over_eps0_washer")},
                       {"eps_r": col("eps_r_over_eps0_exact"), "eps_t": col("eps_t_over_eps0_exact")},
                       {"eps_r": col("eps_r_over_eps0_measured"), "eps_t": col("eps_t_over_eps0_measured")},
                       "Fig. 8: ε_r/ε₀ and ε_t/ε₀ of the 5.00 prism-dioptre prism, photographed on the bench",
                       ctx.mark)


# --------------------------------------------------------------------------- 4.2: Fig. 9, Eqs. (14)-(15), the azimuth


# Machine name and heading of each column of Sec. 4.2's azimuths and of Table 4's ratios.
AZIMUTH_COLUMNS = (("target", None), ("beta_deg", None), ("D_r1_measured_mm", "D_r1 (I–II) measured (mm)"),
                   ("D_r1_exact_mm", "D_r1 exact (mm)"), ("D_r2_measured_mm", "D_r2 (III–IV) measured (mm)"),
                   ("D_r2_exact_mm", "D_r2 exact (mm)"), ("azimuth_measured_deg", "azimuth measured (°)"),
                   ("azimuth_exact_deg", "azimuth exact (°)"))
RATIO_COLUMNS = (("beta_deg", None), ("rt_paper", "D_r/D_t paper"), ("rt_exact", "D_r/D_t exact"),
                 ("rt_measured", "D_r/D_t measured"), ("rf_paper", "D_r/f tan ε₀ paper"),
                 ("rf_washer", "D_r/f tan ε₀ Washer"), ("rf_exact", "D_r/f tan ε₀ exact"),
                 ("rf_measured", "D_r/f tan ε₀ measured"), ("tf_paper", "D_t/f tan ε₀ paper"),
                 ("tf_washer", "D_t/f tan ε₀ Washer"), ("tf_exact", "D_t/f tan ε₀ exact"),
                 ("tf_measured", "D_t/f tan ε₀ measured"))


def _columns(spec) -> tuple[tuple[str, ...], list[Col]]:
    """A table's machine columns and its people's columns from (name, heading or None) pairs."""
    return tuple(name for name, _ in spec), [Col(name, head) for name, head in spec]


def _azimuths(result, source: str) -> dict[str, tuple[float, float, float, float]]:
    """hole number -> (beta, D_r1 along I-II, D_r2 along III-IV, azimuth of their resultant from +X, deg)."""
    pairs = result.analysis.pairs if source == "measured" else result.analysis.exact_pairs
    out = {}
    for e in pairs:
        h = e.half_difference_mm
        if ("I", "II") in h and ("III", "IV") in h:
            v = h[("I", "II")] * np.array(model.SEMIDIAGONAL_UNIT["II"]) + h[("III", "IV")] * np.array(
                model.SEMIDIAGONAL_UNIT["IV"])
            az = (math.degrees(math.atan2(v[1], v[0])) + 180.0) % 360.0 - 180.0
            out[e.number] = (e.beta_deg, h[("I", "II")], h[("III", "IV")], az)
    return out


def _eq_columns(d: str, eq: int) -> list:
    """Eq. (14) (d = "t") or (15) (d = "r"): D_d0 against √(D_d1² + D_d2²), measured ± U and exact."""
    h = f"hypot_D_{d}1_D_{d}2_measured"
    return [Col(f"D_{d}0_measured_mm", f"D_{d}0 measured ± U (mm)", 3, u=f"D_{d}0_measured_u_mm"),
            Col(f"D_{d}0_exact_mm", f"D_{d}0 exact (mm)", 3),
            Col(f"{h}_mm", f"√(D_{d}1² + D_{d}2²) measured ± U (mm)", 3, u=f"{h}_u_mm"),
            Col(f"eq{eq}_residual_measured_mm", f"Eq. ({eq}) residual measured ± U (µm)", 1, UM,
                u=f"eq{eq}_residual_measured_u_mm"),
            Col(f"eq{eq}_residual_exact_mm", f"Eq. ({eq}) residual exact (µm)", 1, UM)]


def _fig9(ctx: Context) -> tuple[list[str], dict[str, bytes], list]:
    r6, r9 = ctx.result("fig6"), ctx.result("fig9")
    a9 = r9.analysis
    eq = conclusions.eqs_14_15(r6, r9)
    eqr = by(eq, "target")
    eq_text = view(eq, [Col("target"), Col("beta_deg"), *_eq_columns("t", 14), *_eq_columns("r", 15)],
                   title="Eqs. (14) and (15) from the two photographs: D_0² = D_1² + D_2²",
                   notes=["0: fig6 (principal section along III–IV); 1, 2: fig9 (at 45° to both rows): D_t across "
                          "I–II and across III–IV, D_r the half-differences along each row. Residual: left − right "
                          "side; the vector resolution is first order, exact only for a thin prism.",
                          "**Misprint:** Eq. (15) is printed D_rc² = D_r² + D_ro²; by analogy with Eq. (14) and the "
                          "text (“subscripts 1 and 2 refer to … Figure 9”) it is D_r0² = D_r1² + D_r2².",
                          "The paper: “while the actual results of measurement are not here presented, it is found "
                          "that” Eqs. (14)–(15) hold."])
    az_m, az_e = _azimuths(r9, "measured"), _azimuths(r9, "exact")
    apex = (a9.scene.prism.base_azimuth_deg + 180.0 + 180.0) % 360.0 - 180.0
    rows = [(int(k), b, d1, az_e[k][1], d2, az_e[k][2], az, az_e[k][3])
            for k, (b, d1, d2, az) in sorted(az_m.items(), key=lambda kv: int(kv[0])) if k in az_e]
    az_cols, az_heads = _columns(AZIMUTH_COLUMNS)
    az_table = Table(az_cols, tuple(rows),
                     digits={"target": 0, "beta_deg": 1, "azimuth_measured_deg": 2, "azimuth_exact_deg": 2}, places=3)
    overall_m = distortion.asymmetry_azimuth_deg(a9.pairs)
    overall_e = distortion.asymmetry_azimuth_deg(a9.exact_pairs)

    def wrap(x):
        return None if x is None else (x + 180.0) % 360.0 - 180.0

    az_text = view(az_table, az_heads,
                   title="Sec. 4.2's claim checked: the azimuth of maximum D_r, “readily determined from D_r1 and D_r2”",
                   notes=[f"The resultant of D_r1 along II and D_r2 along IV, its azimuth from +X toward +Y; the "
                          f"prism's principal section (toward the apex) lies at {apex:.1f}°, 45° from both rows. "
                          f"Over every pair (Eq. (15)'s resultant): measured {number(wrap(overall_m), 2, True)}°, exact "
                          f"{number(wrap(overall_e), 2, True)}°."])
    pngs = {"fig9.png": photographs.negative_png(r9, "Fig. 9: the same prism, its principal section at 45° to both rows",
                                                 ctx.mark),
            "fig9_measured.png": figures.double_exposure_png(a9, ctx.mark)}
    e = a9.error("after")
    blocks = [figure("fig9.png", "Fig. 9: the double exposure, photographed",
                     f"Fig. 9: both exposures of {ctx.describe('fig9')} on one negative, the principal section at 45° "
                     "to I–II and III–IV, alternate holes covered: radial and tangential distortion along both rows; "
                     f"the images found within {number(e.rms_px, 4)} px RMS of the exact ones."),
              figure("fig9_measured.png", "Fig. 9 as measured: the centroids",
                     f"Fig. 9 as measured on {ctx.describe('fig9')}: deviated images within {number(e.rms_px, 4)} px RMS "
                     f"({number(e.worst_px, 4)} px worst) of the exact ones."),
              eq_text, az_text]
    k = max(eqr)
    out_rows = [
        with_u(claim(f"Eq. (14): D_t0² = D_t1² + D_t2² at hole {k}", "4.2", "“it is found”",
                     eqr[k]["eq14_residual_measured_mm"] * UM, eqr[k]["eq14_residual_exact_mm"] * UM,
                     abs(eqr[k]["eq14_residual_measured_mm"]) <= 0.05 * abs(eqr[k]["D_t0_measured_mm"]),
                     "residual ≤ 5 % of D_t0", unit="µm", digits=0, error_unit="µm", error_digits=0,
                     versus="first order: exact residual not 0", key="eq14"), eqr[k]["eq14_residual_measured_u_mm"]),
        with_u(claim(f"Eq. (15): D_r0² = D_r1² + D_r2² at hole {k}", "4.2", "“it is found” (misprinted D_rc)",
                     eqr[k]["eq15_residual_measured_mm"] * UM, eqr[k]["eq15_residual_exact_mm"] * UM,
                     abs(eqr[k]["eq15_residual_measured_mm"]) <= 0.05 * abs(eqr[k]["D_r0_measured_mm"]),
                     "residual ≤ 5 % of D_r0", unit="µm", digits=0, error_unit="µm", error_digits=0,
                     versus="first order: exact residual not 0", key="eq15"), eqr[k]["eq15_residual_measured_u_mm"]),
        claim("§4.2 claim: azimuth of maximum D_r from D_r1, D_r2 (fig9)", "4.2",
              f"the principal section, {apex:.0f}°", wrap(overall_m), wrap(overall_e),
              abs(wrap(overall_m) - apex) <= 1.0, "within 1° of the principal section", unit="°", digits=2,
              error_unit="°", error_digits=3, versus=f"exact {number(wrap(overall_e) - apex, 2, True)}° off", key="claim_azimuth"),
    ]
    return blocks, pngs, out_rows


# --------------------------------------------------------------------------- 4.3: Tables 4-7 and the tolerances


TABLE4_GOAL_UM = 0.05
"""Table 4 measured within 0.05 um of exact at every beta, each with U (k = 2) <= 0.05 um."""


def _table4(ctx: Context) -> tuple[list[str], list]:
    t = ctx.aerial.tables["table4"]
    text = view(t, [Col("beta_deg"), Col("D_r_paper_mm", "D_r paper (mm)", 3), Col("D_r_washer_mm", "D_r Washer (mm)", 5),
                    Col("D_r_exact_mm", "D_r exact (mm)", 5),
                    Col("D_r_measured_mm", "D_r measured ± U (mm)", 5, u="D_r_measured_u_mm"),
                    Col("D_r_error_um", "D_r error (µm)", 3), Col("D_r_U_um", "D_r U, k = 2 (µm)", 3),
                    Col("D_r_differs_from_paper", "D_r differs from paper"), Col("D_t_paper_mm", "D_t paper (mm)", 3),
                    Col("D_t_washer_mm", "D_t Washer (mm)", 5), Col("D_t_exact_mm", "D_t exact (mm)", 5),
                    Col("D_t_measured_mm", "D_t measured ± U (mm)", 5, u="D_t_measured_u_mm"),
                    Col("D_t_error_um", "D_t error (µm)", 3), Col("D_t_U_um", "D_t U, k = 2 (µm)", 3),
                    Col("D_t_differs_from_paper", "D_t differs from paper")],
                title="Table 4 measured: D_r and D_t of the 3′ prism (n = 1.5) before the 150 mm lens",
                notes=[f"Photographed: `aerial_150mm` ({ctx.describe('aerial_150mm')}), measured by the fit of each "
                       "image's exact pixel coverage. D_r: the half-difference of r_p − r_m on IV and III; D_t = t(β) "
                       "− t(0) along I and II (their mean). Washer: Eq. (9) and Eq. (11) with ε_t (= Eq. (12)). "
                       "Error: measured − exact. ± U: the expanded uncertainty (k = 2, about 95 %) from the pixels, "
                       "the central images' correlations included (docs/analysis.md); *differs from paper*: |measured "
                       "− printed| beyond the printed rounding (0.0005 mm) plus U.",
                       "**The paper's slip:** D_r at 22.5° is printed 0.021; Eq. (9) gives 0.0219 and the trace "
                       "0.021943, so 0.022: the paper's ratios 2.33 and 0.32 at 22.5° inherit the slip (0.021/0.009, "
                       "0.021/0.065). At 45° its 0.162 and 0.048 lie 0.03 and 0.04 µm below the rounding boundary "
                       "(0.16253, 0.04854): printed to 0.001 mm, both round down only with f ε₀ ≤ 0.0654."])
    rows_ = records(t)
    errs = [((r["beta_deg"], "D_r"), r["D_r_error_um"]) for r in rows_] + \
        [((r["beta_deg"], "D_t"), r["D_t_error_um"]) for r in rows_]
    (wb, wq), _ = worst_of(errs)
    w = by(t, "beta_deg")[wb]
    r22 = by(t, "beta_deg")[22.5]
    u_max = max(max(r["D_r_U_um"], r["D_t_U_um"]) for r in rows_ if r["beta_deg"])
    worst = accuracy(f"Table 4: D_r, D_t at every β, worst ({wq} at {wb:g}°)", "4.3", w[f"{wq}_measured_mm"],
                     w[f"{wq}_exact_mm"], TABLE4_GOAL_UM, digits=5, paper=w[f"{wq}_paper_mm"],
                     versus=f"printed to 0.001 mm; U (k = 2) {min(min(r['D_r_U_um'], r['D_t_U_um']) for r in rows_ if r['beta_deg']):.3f}"
                            f"–{u_max:.3f} µm (goal ≤ {TABLE4_GOAL_UM:g})",
                     key="table4_worst")
    # the goal is both: every error within 0.05 um and every row's U (k = 2) at most 0.05 um
    worst = replace(worst, u=w[f"{wq}_U_um"], goal=f"{worst.goal}, U ≤ {TABLE4_GOAL_UM:g} µm",
                    ok=None if worst.ok is None else worst.ok and u_max <= TABLE4_GOAL_UM)
    return [text], [
        worst,
        accuracy("Table 4: D_r at 22.5° (the paper's slip)", "4.3", r22["D_r_measured_mm"], r22["D_r_exact_mm"],
                 D_GOAL_UM, digits=5, paper=r22["D_r_paper_mm"], versus="slip: Eq. (9) gives 0.0219",
                 key="table4_D_r_22_5"),
    ]


def _ratios(ctx: Context) -> tuple[str, list, dict]:
    """Table 4's ratio columns from the photograph: D_r/D_t, D_r/f tan eps_0, D_t/f tan eps_0."""
    t = ctx.aerial.tables["table4"]
    c1 = ctx.result("aerial_150mm")
    fe = {s: aq.central_toward_apex_mm(c1.analysis, s) for s in ("measured", "exact")}
    model = by(mt.table4(), "beta_deg")
    rows = []
    for r in records(t):
        b = r["beta_deg"]
        p = paper_values.TABLE4[b]
        q = {s: (r[f"D_r_{s}_mm"] / r[f"D_t_{s}_mm"] if b else None, r[f"D_r_{s}_mm"] / fe[s], r[f"D_t_{s}_mm"] / fe[s])
             for s in ("measured", "exact")}
        rows.append((b, p[2], q["exact"][0], q["measured"][0], p[3], model[b]["D_r_over_f_tan_eps0_model"],
                     q["exact"][1], q["measured"][1], p[4], model[b]["D_t_over_f_tan_eps0_model"], q["exact"][2],
                     q["measured"][2]))
    cols, heads = _columns(RATIO_COLUMNS)
    table = Table(cols, tuple(rows), digits={"beta_deg": 1, "rt_paper": 2, "rf_paper": 2, "tf_paper": 2}, places=4)
    text = view(table, heads,
                title="Table 4's ratio columns from the photograph",
                notes=[f"f tan ε₀: the deviated central image from the undeviated one, {fe['measured']:.5f} mm "
                       f"measured, {fe['exact']:.5f} mm exact (the paper: 0.065 mm). The paper computed its ratios "
                       "from its rounded D values (7.5°: 0.002/0.001 = 2.00, unrounded 2.22) and from 0.065 mm; "
                       "at 7.5° the measured D_t is 1 µm, so D_r/D_t carries its error tenfold."])
    by_b = {r[0]: r for r in rows}
    holds = all(r[3] > 1.0 for r in rows if r[0])
    return text, [claim("Table 4's ratios from the photograph: D_r/D_t at 45° (D_r > D_t at every β)", "4.3",
                        paper_values.TABLE4[45.0][2], by_b[45.0][3], by_b[45.0][2], holds, "D_r/D_t > 1 at every β",
                        unit="", digits=3, error_digits=4,
                        versus=f"{number(paper_values.TABLE4[45.0][2] - by_b[45.0][2], 3, True)}: his rounded 0.162/0.048",
                        key="claim_table4_ratios")], {"fe": fe, "rows": by_b}


def _table6() -> tuple[str, list[tuple[float, float]], tuple[float, float]]:
    """Table 6 as printed beside f tan eps_0: its text, every (printed, model) cell and the worst of them."""
    t6 = mt.table6()
    rows6, cells6 = [], []
    for r in records(t6):
        p = paper_values.TABLE6[r["eps_0_arcmin"]]
        cells = [number(r["eps_0_arcmin"], 2)]
        for k, f in enumerate(mt.TABLE6_FOCAL_MM):
            model = r[f"f_tan_eps0_f{f:g}_model_mm"]
            cells6.append((p[k], model))
            cells += [number(p[k], 3), number(model, 5)]
        rows6.append(cells)
    worst6 = max(cells6, key=lambda pm: abs(pm[0] - pm[1]))
    t6_text = plain(("ε₀ (′)", "f = 130 mm: paper (mm)", "f = 130 mm: f tan ε₀ (mm)", "f = 150 mm: paper (mm)",
                     "f = 150 mm: f tan ε₀ (mm)", "f = 210 mm: paper (mm)", "f = 210 mm: f tan ε₀ (mm)"), rows6,
                    title="Table 6: f tan ε₀ as a function of f and ε₀",
                    notes=["Arithmetic: f tan ε₀, nothing to photograph. Nine printed cells differ by one unit in the "
                           "last place from f tan ε₀ rounded (neither rounding nor truncation reproduces the column; "
                           "its 0.066 at 1.5′, 150 mm disagrees with its own Table 4 caption, 0.065)."])
    return t6_text, cells6, worst6


def _table7(ctx: Context, ratios: dict) -> tuple[str, dict]:
    """Table 7 printed, by Washer and from the photograph's ratio: its text and each (D_t, beta)'s limit
    (measured, exact, Washer)."""
    fe_m = ratios["fe"]["measured"]
    t4 = by(ctx.aerial.tables["table4"], "beta_deg")
    rows7, lim = [], {}
    for d_t, printed in paper_values.TABLE7.items():
        cells = [number(d_t, 3)]
        for k, b in enumerate(mt.TABLE7_BETAS_DEG):
            model = conclusions.f_tan_eps0_limit(d_t, b)
            measured = d_t / (t4[b]["D_t_measured_mm"] / fe_m)
            exact = d_t / (t4[b]["D_t_exact_mm"] / ratios["fe"]["exact"])
            lim[(d_t, b)] = (measured, exact, model)
            cells += [number(printed[k], 3), number(model, 4), number(measured, 4)]
        rows7.append(cells)
    heads7 = ["D_t (mm)"] + sum(([f"{b:g}°: paper (mm)", f"{b:g}°: Washer (mm)", f"{b:g}°: from the photograph (mm)"]
                                  for b in mt.TABLE7_BETAS_DEG), [])
    t7_text = plain(heads7, rows7, title="Table 7: the f tan ε₀ that produces a given D_t",
                    notes=["Washer: Eq. (13) inverted; from the photograph: D_t divided by the measured ratio D_t/f tan "
                           "ε₀ of `aerial_150mm` at that β (the 3′ prism; D_t is proportional to f tan ε₀ to first "
                           "order). The paper divided by Table 4's rounded ratios (0.26 at 30°; at 37.5° the "
                           "unrounded 0.456; at 45° 0.75, not its own 0.74)."])
    return t7_text, lim


def _bound_0030(ctx: Context, ratios: dict, lim: dict) -> tuple[str, dict, dict]:
    """Sec. 4.3's 0.030 mm bound checked: its text, the largest asymmetric distortion from each centre
    ((curve, "measured" | "exact") -> (beta, value)), and the separations at D_t = 0.015 mm."""
    fe_m = ratios["fe"]["measured"]
    # The 0.030 mm bound: the asymmetric distortion (D(+beta) - D(-beta))/2 measured from a centre between the
    # principal point (curve 2) and the point of symmetry (curve 5), scaled from the 3' prism to the prism at the
    # D_t = 0.015 mm limit; it is linear in the centre, so its largest value over the interval is at an end.
    limit_m, limit_e, limit_w = lim[(0.015, 45.0)]
    scale = {"measured": limit_m / fe_m, "exact": limit_e / ratios["fe"]["exact"]}
    bound_rows, worst = [], {}
    for k, centre in ((2, "the principal point"), (5, "the point of symmetry")):
        res = ctx.result(f"curve{k}")
        for s, q in (("measured", res.analysis.measured), ("exact", res.analysis.exact)):
            vals = [(b, 0.5 * (aq.diameter_D(q, b) - aq.diameter_D(q, -b)) * scale[s])
                    for b in sorted({t.beta_deg for t in res.analysis.scene.targets() if t.beta_deg > 0})]
            worst[(k, s)] = worst_of(vals)
        bound_rows.append((centre, f"curve {k}", number(worst[(k, 'exact')][1], 5), number(worst[(k, 'measured')][1], 5),
                           f"{worst[(k, 'measured')][0]:g}"))
    seps = conclusions.tolerance_separations()
    sep = by(seps, "D_t_tolerance_mm")[0.015]
    bound_text = plain(("centre", "photograph", "largest asymmetric distortion, exact (mm)",
                        "largest asymmetric distortion, measured (mm)", "at β (°)"), bound_rows,
                       title="Sec. 4.3's 0.030 mm claim checked: D_t = 0.015 mm, f = 150 mm, half field 45°",
                       notes=[f"The prism at the limit: f tan ε₀ = {limit_m:.5f} mm from the photograph's ratio "
                              f"(Washer {limit_w:.5f}, the paper 0.020). Its asymmetric distortion (D(+β) − D(−β))/2 "
                              "along the principal section, taken from a centre at the principal point (curve 2) and "
                              "at the point of symmetry (curve 5), from those photographs scaled by "
                              f"{scale['measured']:.4f} (first order: every distortion is proportional to the prism); "
                              "for a centre between them it lies between the two, so the larger is the bound.",
                              f"The separation of the point of symmetry from the principal point: "
                              f"{sep['point_of_symmetry_from_principal_point_mm']:.4f} mm (the paper: ≤ 0.030); "
                              f"of the point of symmetry from the centre image {sep['point_of_symmetry_from_centre_mm']:.4f} "
                              "mm (≤ 0.050)."])
    return bound_text, worst, sep


def _tolerances(ctx: Context, ratios: dict) -> tuple[list[str], list]:
    """Tables 5-7 and Sec. 4.3: the census, f tan eps_0 per f and eps_0, the limit a tolerance on D_t sets (with the
    measured ratio D_t / f tan eps_0 from the photograph beside the model's), the counts and the 0.030 mm bound."""
    t5 = conclusions.table5()
    t5_text = view(t5, [Col("f_tan_eps0_range_mm", "f tan ε₀ range (mm)"), Col("cameras_f130mm", "cameras, f = 130 mm"),
                        Col("cameras_f150mm", "cameras, f = 150 mm"), Col("cameras_f210mm", "cameras, f = 210 mm")],
                   title="Table 5: f tan ε₀ measured on 113 cameras at NBS (the paper's data, as printed)",
                   notes=["Data of the Bureau's calibrations: nothing to re-create; used below for Sec. 4.3's counts."])
    t6_text, cells6, worst6 = _table6()
    t7_text, lim = _table7(ctx, ratios)
    counts = conclusions.tolerance_counts()
    counts_text = view(counts, [Col("focal_length_mm", "f (mm)", 0), Col("half_field_deg", "half field β (°)", 0),
                                Col("D_t_tolerance_mm", "D_t tolerance (mm)", 3),
                                Col("f_tan_eps0_limit_mm", "f tan ε₀ limit (mm)", 4),
                                Col("cameras_within", "cameras within"), Col("cameras_total", "of"),
                                Col("cameras_outside", "outside"), Col("in_straddling_bin", "in the bin the limit cuts"),
                                Col("paper", "the paper")],
                       title="Sec. 4.3's counts: the cameras of Table 5 within a tolerance on D_t",
                       notes=list(counts.notes))
    bound_text, worst, sep = _bound_0030(ctx, ratios, lim)
    bound_m = max(abs(worst[(k, "measured")][1]) for k in (2, 5))
    bound_e = max(abs(worst[(k, "exact")][1]) for k in (2, 5))
    c = by(counts, "paper")
    t7m = lim[(0.015, 45.0)]
    rows = [
        not_recreated("Table 5: f tan ε₀ of 113 calibrated cameras", "4.3", "8 + 87 + 18 cameras",
                      "data of NBS calibrations, shown as printed", key="table5"),
        arithmetic_row(f"Table 6: f tan ε₀, worst of its {len(cells6)} cells", *worst6,
                       "9 cells one unit off: its rounding", "table6"),
        accuracy("Table 7: f tan ε₀ for D_t = 0.015 mm at 45°", "4.3", t7m[0], t7m[1], D_GOAL_UM, digits=4,
                 paper=paper_values.TABLE7[0.015][2], versus=f"Washer {t7m[2]:.4f}: printed 0.020",
                 key="table7_015_45"),
        claim("§4.3: 150 mm cameras within D_t = 0.015 mm", "4.3", "68 of 87 (78 %)",
              float(c["68 of 87"]["cameras_within"]), float(c["68 of 87"]["cameras_within"]),
              c["68 of 87"]["cameras_within"] == 68, "the paper's count", unit="", digits=0, error_digits=0,
              versus="counts follow from Table 5", key="sec43_count_015"),
        claim("§4.3 claim: largest asymmetric distortion for a centre between PP and PS (D_t = 0.015 mm)", "4.3",
              "≤ 0.030 mm", bound_m, bound_e, round(bound_m, 3) <= 0.030, "≤ 0.030 mm to the paper's 0.001 mm",
              unit="mm", digits=5, scale=UM,
              error_unit="µm", error_digits=3, versus=f"exact {bound_e:.5f}: at the bound; PS − PP "
              f"{sep['point_of_symmetry_from_principal_point_mm']:.4f} mm", key="claim_0030"),
    ]
    return [t5_text, t6_text, t7_text, counts_text, bound_text], rows


def arithmetic_row(item: str, printed_mm: float, model_mm: float, versus: str, key: str) -> Row:
    """A table of arithmetic (nothing to photograph): the paper's printed cell against the model's, the
    paper within one unit of its last place."""
    return Row(item, "4.3", "mm", printed_mm, None, model_mm, 5, (printed_mm - model_mm) * UM,
               "µm (paper − exact)", 2, "paper within 1 µm (its last place)", abs(printed_mm - model_mm) <= 0.0010005,
               versus, key=key)


def section(ctx: Context) -> Section:
    exp_blocks, exp_png, exp_rows = _experiment(ctx)
    bench_blocks, bench_png, bench_rows = _bench(ctx)
    f9_blocks, f9_png, f9_rows = _fig9(ctx)
    t4_blocks, t4_rows = _table4(ctx)
    ratio_text, ratio_rows, ratios = _ratios(ctx)
    tol_blocks, tol_rows = _tolerances(ctx, ratios)
    model_t4 = mt.table4()
    model_text = view(model_t4, [Col("beta_deg"), Col("D_r_mm", "D_r rounded as the paper (mm)", 3),
                                 Col("D_t_mm", "D_t rounded (mm)", 3), Col("D_r_over_D_t", "D_r/D_t from the rounded"),
                                 Col("D_r_over_f_tan_eps0", "D_r/0.065"), Col("D_t_over_f_tan_eps0", "D_t/0.065"),
                                 Col("D_r_model_mm", "D_r Eq. (9) (mm)", 6), Col("D_r_exact_mm", "D_r exact (mm)", 6),
                                 Col("D_t_model_mm", "D_t Eq. (11) (mm)", 6), Col("D_t_exact_mm", "D_t exact (mm)", 6)],
                      title="Table 4 by Washer's equations, computed the paper's way",
                      notes=["As the paper did: D rounded to 0.001 mm, the ratios from those rounded values and from "
                             "f tan ε₀ = 0.065 mm. Fed the paper's printed D values this procedure reproduces every "
                             "printed ratio; ours differ at 22.5° (the slip) and at 45° (its rounding)."])
    f6 = ctx.describe("fig6")
    return Section(
        "4", "Tangential distortion produced by prism",
        "Washer photographed a backlit plate with holes along its two diagonals through a copying camera (f = "
        "90.9 mm, about 1.97:1) twice on one negative, without and with a 5.00 prism-dioptre prism, base toward III "
        "(Figs. 5–7, Tables 1–2); measured on an optical bench how the prism deviates rays off its principal section "
        "(Table 3, Fig. 8, Eq. (8)) and derived D_r and D_t from it (Eqs. (9)–(13)); turned the prism 45° (Fig. 9, "
        "Eqs. (14)–(15)); and computed Tables 4, 6 and 7 to set tolerances on D_t against the 113 cameras of Table 5.",
        f"The plate (37 holes, 12.7 mm pitch, every third hole of III–IV open), the camera and the prism are scene "
        f"files (`fig6`: {f6}; `fig9` the same prism at 45°), rendered by Cycles with exact adaptive region "
        "rendering and measured by the analyzer's centroid (`prismlab analyze`); the bench is a collimator bank every "
        f"5° photographed through the same prism (`bench`: {ctx.describe('bench')}, fit); Table 4 is measured on "
        "`aerial_150mm` (§2).",
        ("### The double exposure: Figs. 5–7, Tables 1–2\n", *exp_blocks,
         "### 4.1 Table 3 and Fig. 8: the deviations off the principal section, Eq. (8)\n", *bench_blocks,
         "### 4.2 Fig. 9 and Eqs. (14)–(15): the principal section at 45°\n", *f9_blocks,
         "### 4.3 Tables 4–7: tangential distortion and the choice of principal point\n", *t4_blocks, ratio_text,
         model_text, *tol_blocks),
        tuple(exp_rows + bench_rows + f9_rows + t4_rows + ratio_rows + tol_rows),
        {**exp_png, **bench_png, **f9_png})
