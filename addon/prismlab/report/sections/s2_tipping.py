"""§2 of the paper: compensation of prism effect by camera tipping (Eqs. (1)-(7), Figs. 1-4), photographed."""
from __future__ import annotations

import math

from .. import paper_values
from ...optics import washer as w
from ...outputs.tables import Table
from .. import aerial
from .. import model_figures as mf
from .. import model_tables as mt
from ...analysis import aerial_quantities as aq
from ..document import Section, accuracy, claim, figure, number
from ..people import Col, view
from .common import UM, Context, by, records, worst_of

ARCSEC = w.ARCMIN / 60.0
RATIO_GOAL_PERCENT = 0.05
"""Ratios of deviations (Table 3, Fig. 1's eps_P/eps_0) held to 0.05 % of exact."""
D_GOAL_UM = 0.3
"""Table 4 and the curves of Figs. 3-4: measured within 0.3 um of exact."""
TIP_GOAL_UM = 0.5
"""f eps_T recovered from the tipped photograph within 0.5 um of the scene's tip."""


def _deviations(result):
    """beta -> (eps_r, eps_t) rad measured and exact (the definitions of Table 3) of a collimator photograph."""
    return aq.measured_deviations(result.analysis), mt.table3_deviations(result.analysis.scene)


def _fig1_u(result, betas: list[float]):
    """The standard uncertainties (rad) of eps_P measured at every beta (Table 3's eps_r of this photograph)
    and, last, of eps_P(45 deg) / eps_P(0), from the photograph's pixels (``uncertainty.Propagation``)."""
    def values(v):
        d = aerial.measured_deviations(result, v)
        return [d[b][0] for b in betas] + [d[45.0][0] / d[0.0][0]]

    return result.analysis.propagation.u(values)


def _fig1(ctx: Context) -> tuple[Table, list[str], dict[str, bytes]]:
    curve1 = ctx.result("aerial_150mm")
    f12 = by(ctx.aerial.tables["fig12"], "beta_deg")
    m, e = _deviations(curve1)
    f = curve1.analysis.scene.image_distance_mm
    betas = sorted(m)
    # u of every eps_P measured and of eps_P(45)/eps_P(0) (the summary's row), from the photograph's pixels
    u_all = _fig1_u(curve1, betas)
    rows = []
    for beta in betas:
        b = math.radians(beta)
        eps_w = w.eps_P(mt.ALPHA, mt.N, b)
        eps_T_w = w.eps_T_neutralizing(mt.ALPHA, mt.N, b) if beta else None
        r = f12.get(beta)
        eps_T_m = r["eps_T_measured_arcmin"] if r else None
        eps_T_u = r["eps_T_measured_u_arcmin"] if r else None
        eps_T_e = math.atan(r["f_eps_T_exact_mm"] / f) / w.ARCMIN if r else None
        rows.append((beta, eps_w / w.ARCMIN, e[beta][0] / w.ARCMIN, m[beta][0] / w.ARCMIN,
                     u_all[betas.index(beta)] / w.ARCMIN,
                     (m[beta][0] - e[beta][0]) / ARCSEC, None if eps_T_w is None else eps_T_w / w.ARCMIN,
                     eps_T_e, eps_T_m, eps_T_u, None if eps_T_m is None else (eps_T_m - eps_T_e) * 60.0))
    table = Table(("beta_deg", "eps_P_washer_arcmin", "eps_P_exact_arcmin", "eps_P_measured_arcmin",
                   "eps_P_measured_u_arcmin", "eps_P_error",
                   "eps_T_washer_arcmin", "eps_T_exact_arcmin", "eps_T_measured_arcmin", "eps_T_measured_u_arcmin",
                   "eps_T_error",
                   "eps_P_ratio_45_measured_u"),
                  tuple(r + ((float(u_all[-1]) if r[0] == 45.0 else None),) for r in rows),
                  digits={"beta_deg": 1, "eps_P_error": 3, "eps_T_error": 2, "eps_P_measured_u_arcmin": 6,
                          "eps_T_measured_u_arcmin": 6,
                          "eps_P_ratio_45_measured_u": 7}, places=4)
    worst_P = worst_of([(r[0], r[5]) for r in rows])
    cols = [Col("beta_deg"), Col("eps_P_washer_arcmin", "ε_P Washer, Eq. (7) (′)"),
            Col("eps_P_exact_arcmin", "ε_P exact (′)"),
            Col("eps_P_measured_arcmin", "ε_P measured ± U (′)", u="eps_P_measured_u_arcmin"),
            Col("eps_P_error", "ε_P error (″)"), Col("eps_T_washer_arcmin", "ε_T Washer (′)"),
            Col("eps_T_exact_arcmin", "ε_T exact (′)"), Col("eps_T_measured_arcmin", "ε_T measured ± U (′)", u="eps_T_measured_u_arcmin"),
            Col("eps_T_error", "ε_T error (″)")]
    notes = ["ε_P measured: the deviation of the images at ±β in the principal section (III–IV, their mean), "
             "from the deviated images and the undeviated central image, as Table 3 defines ε_r; exact: the same "
             "on the exact trace's images; Washer: Eq. (7).",
             "ε_T: the tip that neutralizes the prism at β, f ε_T = D_r / tan² β (Eq. (3) with the ½ it lacks as "
             "printed, set equal and opposite to the measured D_r); at small β it divides by small numbers "
             "(tan² 7.5° = 0.017), so a small error in D_r is a large one in ε_T there.",
             "Error: measured − exact in seconds of arc (″). ± U: the expanded uncertainty (k = 2) from the "
             "pixels, the central image's correlations included."]
    text = view(table, cols, title="Fig. 1 measured: ε_P and the neutralizing ε_T (aerial_150mm)", notes=notes)
    b = table.column("beta_deg")
    png = mf.fig1_png(mt.fig1(), (
        ("ε_P measured (deviation of the images)", b, table.column("eps_P_measured_arcmin"), "x", 0),
        ("ε_T measured (D_r / tan² β)", b[1:], table.column("eps_T_measured_arcmin")[1:], "o", 1)), mark=ctx.mark)
    cap = (f"Fig. 1: ε_P (×) measured from the deviated images of {ctx.describe('aerial_150mm')} and ε_T (○) "
           "from its D_r, on Washer's curves (solid: Eq. (7) and Eq. (3) halved) and the exact trace (dashed). "
           f"ε_P measured − exact: worst {number(worst_P[1], 3, True)}″ (at {worst_P[0]:g}°). ε_T at 7.5° divides "
           "D_r by tan² 7.5° = 0.017 and scatters most.")
    return table, [text, figure("fig1.png", "Fig. 1: eps_P and eps_T with measured points", cap)], {"fig1.png": png}


def _fig2(ctx: Context) -> tuple[list[str], dict[str, bytes], list]:
    t = ctx.aerial.tables["fig12"]
    cols = [Col("beta_deg"), Col("f_eps0_washer_mm", "f ε₀ Washer (mm)", 5),
            Col("f_tan_eps0_exact_mm", "f tan ε₀ exact (mm)", 5),
            Col("f_tan_eps0_measured_mm", "f tan ε₀ measured ± U (mm)", 5, u="f_tan_eps0_measured_u_mm"),
            Col("f_eps_T_washer_mm", "f ε_T Washer (mm)", 5), Col("f_eps_T_exact_mm", "f ε_T exact (mm)", 5),
            Col("f_eps_T_measured_mm", "f ε_T measured ± U (mm)", 5, u="f_eps_T_measured_u_mm")]
    rows = records(t)
    f_eps_T_err = [(r["beta_deg"], (r["f_eps_T_measured_mm"] - r["f_eps_T_exact_mm"]) * UM) for r in rows]
    f_eps0_err = [(r["f_tan_eps0_measured_mm"] - r["f_tan_eps0_exact_mm"]) * UM for r in rows]
    table = Table(t.columns + ("f_eps0_error_um", "f_eps_T_error_um"),
                  tuple(row + (e0, err) for row, e0, (_, err) in zip(t.rows, f_eps0_err, f_eps_T_err)),
                  digits=t.digits, places=t.places)
    cols.insert(4, Col("f_eps0_error_um", "f tan ε₀ error (µm)", 2))
    text = view(table, cols + [Col("f_eps_T_error_um", "f ε_T error (µm)", 2)],
                title="Fig. 2 measured: the principal point (f ε₀) and the point of symmetry (f ε_T)",
                notes=["f tan ε₀: Eq. (6) inverted at each β from the measured D_r; f ε_T = D_r / tan² β; both from "
                       "the principal point of autocollimation (the undeviated central image). ± U: the expanded "
                       "uncertainty (k = 2) from the pixels.",
                       "The paper prints f ε₀ = 0.065 mm (Fig. 3's caption) and f ε_T = 0.135, 0.146, 0.162 mm at "
                       "30°, 37.5°, 45° (Sec. 2.3); Washer's exact values are 0.06545 and 0.13507, 0.14598, "
                       "0.16253 mm, printed to 0.001 mm."])
    b = t.column("beta_deg")
    png = mf.fig2_png(mt.fig2(), (
        ("f ε₀ measured", b, t.column("f_tan_eps0_measured_mm"), "x", 0),
        ("f ε_T measured", b, t.column("f_eps_T_measured_mm"), "o", 1)), mark=ctx.mark)
    late = [(bb, e) for bb, e in f_eps_T_err if bb >= 22.5]
    wl = worst_of(late)
    cap = (f"Fig. 2: f ε₀ (×) and f ε_T (○) from the D_r of {ctx.describe('aerial_150mm')} (Eq. (6) and Eq. (3) "
           f"inverted) on Washer's lines; f ε_T measured − exact from 22.5° on: worst {number(wl[1], 2, True)} µm "
           f"(at {wl[0]:g}°); at 7.5° and 15° the inversion divides by tan² β and the points scatter.")
    return [text, figure("fig2.png", "Fig. 2: f eps_0 and f eps_T with measured points", cap)], {"fig2.png": png}, \
        f_eps_T_err


def _fig3(ctx: Context) -> tuple[list[str], dict[str, bytes], float, float, float]:
    t = ctx.aerial.tables["fig3"]
    rows = records(t)
    err_P = [(r["beta_deg"], (r["D_P_measured_mm"] - r["D_P_exact_mm"]) * UM) for r in rows]
    err_T = [(r["beta_deg"], (r["D_T_measured_mm"] - r["D_T_exact_mm"]) * UM) for r in rows]
    extra = tuple(row + (ep, et) for row, (_, ep), (_, et) in zip(t.rows, err_P, err_T))
    table = Table(t.columns + ("D_P_error_um", "D_T_error_um"), extra, digits=t.digits)
    cols = [Col("beta_deg"), Col("D_P_washer_mm", "D_P Washer (µm)", 2, UM), Col("D_P_exact_mm", "D_P exact (µm)", 2, UM),
            Col("D_P_error_um", "D_P error (µm)", 3), Col("D_T_washer_mm", "D_T Washer (µm)", 2, UM),
            Col("D_T_exact_mm", "D_T exact (µm)", 2, UM), Col("D_T_error_um", "D_T error (µm)", 3),
            Col("D_T_minus_D_P_washer_mm", "D_T − D_P Washer (µm)", 2, UM),
            Col("D_T_minus_D_P_exact_mm", "D_T − D_P exact (µm)", 2, UM),
            Col("D_T_minus_D_P_measured_mm", "D_T − D_P measured ± U (µm)", 2, UM, u="D_T_minus_D_P_measured_u_mm")]
    text = view(table, cols, title="Fig. 3 measured: D_P of the 3′ prism, D_T of the tipped camera, D_T − D_P",
                notes=[t.notes[0], "Washer: Eqs. (4)/(5) for D_P, Eqs. (1)/(2) for D_T with f ε_T = 0.162 mm "
                       "(Fig. 3's caption; Washer's unrounded 0.16253 puts D_T = D_P at 45°: the printed tip "
                       "leaves −0.5 µm there). Error: measured − exact."])
    b = t.column("beta_deg")
    png = mf.fig3_png(mt.fig3(), (
        ("D_P measured", b, t.column("D_P_measured_mm"), "x", 0),
        ("D_T measured", b, t.column("D_T_measured_mm"), "o", 1),
        ("D_T − D_P measured", b, t.column("D_T_minus_D_P_measured_mm"), "s", 2)), mark=ctx.mark)
    worst = worst_of(err_P + err_T)
    cap = (f"Fig. 3: D_P (×) from {ctx.describe('aerial_150mm')}, D_T (○) from {ctx.describe('tipping')} (read at "
           "−β: the tip toward III that imitates the prism) and D_T − D_P (□), on Washer's curves (solid) and the "
           f"exact trace (dashed); measured − exact worst {number(worst[1], 3, True)} µm (at {worst[0]:g}°).")
    gap = max(rows, key=lambda r: abs(r["D_T_minus_D_P_exact_mm"]))
    return ([text, figure("fig3.png", "Fig. 3: D_P, D_T and D_T - D_P with measured points", cap)], {"fig3.png": png},
            gap["D_T_minus_D_P_measured_mm"], gap["D_T_minus_D_P_exact_mm"], gap["beta_deg"])


def _fig4(ctx: Context) -> tuple[list[str], dict[str, bytes], list]:
    comp, central = ctx.aerial.tables["compensation"], ctx.aerial.tables["central_images"]
    betas = sorted({r["beta_deg"] for r in records(comp)})
    cells = {(r["curve"], r["beta_deg"]): r for r in records(comp)}
    columns, digits = ["beta_deg"], {"beta_deg": 1}
    for k in range(1, 6):
        columns += [f"curve{k}_measured_mm", f"curve{k}_error_um", f"curve{k}_measured_u_mm"]
    rows = [(b, *sum(((cells[(k, b)]["D_measured_mm"], cells[(k, b)]["error_um"], cells[(k, b)]["D_measured_u_mm"])
                      for k in range(1, 6)), ()))
            for b in betas]
    table = Table(tuple(columns), tuple(rows), digits=digits)
    cols = [Col("beta_deg")] + sum(([Col(f"curve{k}_measured_mm", f"curve {k} measured ± U (µm)", 2, UM,
                                         u=f"curve{k}_measured_u_mm"),
                                     Col(f"curve{k}_error_um", f"curve {k} error (µm)", 3)] for k in range(1, 6)), [])
    tips = ", ".join(f"{mt.F_MM * e:.4f}" for e in mt.fig4_eps_T())
    text = view(table, cols, title="Fig. 4 measured: curves 1–5, D along III–IV from each photograph's central image",
                notes=[f"Curves 1–5: the camera and prism tipped together toward IV by f ε_T = {tips} mm (Washer's "
                       "values: none, f ε₀, and the tips that neutralize the prism at 30°, 37.5°, 45°; the paper "
                       "prints 0.065, 0.135, 0.146, 0.162 mm). β > 0 on IV (apex side).",
                       "Error: measured − exact; the exact value is measured − error, Washer's (Eqs. (4)/(5) plus "
                       "(1)/(2), added as if independent) is in compensation.csv: within 0.9 µm of exact on the "
                       "tipped curves, where Eqs. (1)–(2) drop terms in ε_T².",
                       "± U: the expanded uncertainty (k = 2) from the pixels, each curve's central image and "
                       "curve 1's included (compensation.csv: D_measured_u_mm)."])
    crow = records(central)
    bars = Table(("curve", "f_eps_T_paper_mm", "f_eps_T_washer_mm", "bar_exact_mm", "bar_measured_mm", "bar_error_um",
                  "bar_measured_u_mm"),
                 tuple((r["curve"], r["f_eps_T_paper_mm"], r["f_eps_T_washer_mm"], r["bar_exact_mm"],
                        r["bar_measured_mm"], (r["bar_measured_mm"] - r["bar_exact_mm"]) * UM, r["bar_measured_u_mm"])
                       for r in crow))
    bar_text = view(bars, [Col("curve"), Col("f_eps_T_paper_mm", "f ε_T paper (mm)", 3),
                           Col("f_eps_T_washer_mm", "f ε_T Washer (mm)", 5),
                           Col("bar_exact_mm", "central image exact (mm)", 5),
                           Col("bar_measured_mm", "central image measured ± U (mm)", 5, u="bar_measured_u_mm"),
                           Col("bar_error_um", "error (µm)", 3)],
                    title="Fig. 4's bar graph measured: each curve's central image from the principal point of "
                          "autocollimation, toward the base",
                    notes=["The central image of curve k from curve 1's (the principal point of autocollimation), "
                           "measured on the two photographs; it equals the tip f tan ε_T to first order."])
    fig4_table, model_bars = mt.fig4_with_central_images()
    points = []
    for k in range(1, 6):
        rs = [r for r in records(comp) if r["curve"] == k]
        points.append(("measured (○), one colour per curve" if k == 1 else "_nolegend_", [r["beta_deg"] for r in rs],
                       [r["D_measured_mm"] for r in rs], "o", k - 1))
    png = mf.fig4_png(fig4_table, model_bars, points, central.column("bar_measured_mm"), mark=ctx.mark)
    errs = [((r["curve"], r["beta_deg"]), r["error_um"]) for r in records(comp)]
    wc = worst_of(errs)
    cap = (f"Fig. 4: curves 1–5 measured (○) from aerial_150mm and curve2 … curve5 "
           f"({ctx.run.settings['aerial_150mm'].text(ctx.result('aerial_150mm').analysis.scene)} each) on Washer's "
           "curves (solid) and the exact trace (dashed); right: each curve's central image (model, exact, and "
           f"measured open bars). Measured − exact: worst {number(wc[1], 3, True)} µm over {len(errs)} points "
           f"(curve {wc[0][0]}, {wc[0][1]:g}°).")
    return [text, bar_text, figure("fig4.png", "Fig. 4: compensation by tipping with measured points", cap)], \
        {"fig4.png": png}, errs


def _tangential_not_compensated(ctx: Context) -> tuple[str, list]:
    """§2.3's last claim: tipping compensates D_r in part, D_t hardly at all: D_r and D_t at 45 deg per curve."""
    rows = []
    for k in range(1, 6):
        res = ctx.result("aerial_150mm" if k == 1 else f"curve{k}")
        m, e = res.analysis.measured, res.analysis.exact
        half = [(0.5 * (aq.diameter_D(q, 45.0) - aq.diameter_D(q, -45.0))) for q in (m, e)]
        dt = [aq.D_t_across(q, 45.0) for q in (m, e)]
        prop = res.analysis.propagation
        u_half = prop.u(lambda v: 0.5 * (aq.diameter_D(v.measured, 45.0) - aq.diameter_D(v.measured, -45.0)))
        u_dt = prop.u(lambda v: aq.D_t_across(v.measured, 45.0))
        rows.append((k, mt.F_MM * mt.fig4_eps_T()[k - 1], half[1], half[0], dt[1], dt[0], (dt[0] - dt[1]) * UM,
                     u_half, u_dt))
    table = Table(("curve", "f_eps_T_mm", "asym_exact_mm", "asym_measured_mm", "D_t_exact_mm", "D_t_measured_mm",
                   "D_t_error_um", "asym_measured_u_mm", "D_t_measured_u_mm"), tuple(rows))
    text = view(table, [Col("curve"), Col("f_eps_T_mm", "camera tip f ε_T (mm)", 4),
                        Col("asym_exact_mm", "(D_1 − D_2)/2 at 45° exact (µm)", 3, UM),
                        Col("asym_measured_mm", "(D_1 − D_2)/2 at 45° measured ± U (µm)", 3, UM,
                            u="asym_measured_u_mm"),
                        Col("D_t_exact_mm", "D_t at 45° exact (µm)", 3, UM),
                        Col("D_t_measured_mm", "D_t at 45° measured ± U (µm)", 3, UM, u="D_t_measured_u_mm"),
                        Col("D_t_error_um", "D_t error (µm)", 3)],
                title="Sec. 2.3's claim checked: tipping compensates the radial asymmetric distortion, not the "
                      "tangential",
                notes=["(D_1 − D_2)/2: the asymmetric part of D along III–IV at ±45° (curve 5 neutralizes it); D_t: "
                       "t(45°) − t(0) across the principal section, along I and II. Both from each photograph."])
    return text, rows


def _tipping_alone(ctx: Context) -> tuple[str, dict]:
    """Eqs. (1)-(3) measured on the tipped camera alone: the table's text, and f eps_T fitted over every beta."""
    tip_table, recovered = aerial.tipping(ctx.result("tipping"))
    tip_rows = records(tip_table)
    tip = Table(tip_table.columns + ("D_T1_error_um", "D_T2_error_um"),
                tuple(row + ((r["D_T1_measured_mm"] - r["D_T1_exact_mm"]) * UM,
                             (r["D_T2_measured_mm"] - r["D_T2_exact_mm"]) * UM)
                      for row, r in zip(tip_table.rows, tip_rows)), digits=tip_table.digits)
    tip_text = view(tip, [Col("beta_deg"), Col("D_T1_washer_mm", "D_T1 Washer, Eq. (1) (µm)", 2, UM),
                          Col("D_T1_exact_mm", "D_T1 exact (µm)", 2, UM), Col("D_T1_error_um", "D_T1 error (µm)", 3),
                          Col("D_T2_washer_mm", "D_T2 Washer, Eq. (2) (µm)", 2, UM),
                          Col("D_T2_exact_mm", "D_T2 exact (µm)", 2, UM), Col("D_T2_error_um", "D_T2 error (µm)", 3),
                          Col("f_eps_T_exact_mm", "f ε_T exact, Eq. (3) with ½ (mm)", 5),
                          Col("f_eps_T_measured_mm", "f ε_T measured ± U (mm)", 5, u="f_eps_T_measured_u_mm")],
                    title=f"Eqs. (1)–(3) measured: the camera tipped alone ({ctx.describe('tipping')})",
                    notes=["D_T1 on IV, the side the camera tips toward (Eq. (1)); D_T2 on III (Eq. (2)); D = r_p − "
                           "r_m from the tipped photograph's central image. Error: measured − exact.",
                           "**Misprint:** Eq. (3) is printed D_T1 − D_T2 = −f ε_T tan² β; Eqs. (1)–(2) give twice "
                           "that. The paper's own numbers (f ε_T = 0.135, 0.146, 0.162 mm) follow only from the "
                           "half-difference, (D_T1 − D_T2)/2 = −f ε_T tan² β, which is used here.",
                           f"Fitted over every β (weights tan⁴ β): f ε_T = {recovered['measured_mm']:.5f} mm "
                           f"measured, {recovered['exact_mm']:.5f} mm exact, {recovered['scene_mm']:.5f} mm the "
                           "scene's tip (the paper's 0.162 mm)."])
    return tip_text, recovered


def _summary_rows(ctx: Context, recovered: dict, fig1_table: Table, gap: tuple[float, float, float],
                  comp_errs, tan_rows) -> tuple:
    """The section's rows of the report's summary table."""
    t = ctx.aerial.tables
    gap_m, gap_e, gap_beta = gap
    f1 = by(fig1_table, "beta_deg")
    eps0_m, eps0_e = f1[0.0]["eps_P_measured_arcmin"], f1[0.0]["eps_P_exact_arcmin"]
    c1 = ctx.result("aerial_150mm")
    fe0 = [aq.central_toward_apex_mm(c1.analysis, s) for s in ("measured", "exact")]
    f12 = by(t["fig12"], "beta_deg")
    central = by(t["central_images"], "curve")
    wc = worst_of(comp_errs)
    curve5, curve1 = tan_rows[4], tan_rows[0]
    # eps_P/eps_0 of the 3' prism: its images move f eps_0 = 65 um, so Table 4's 0.3 um is this relative goal
    ratio_goal = D_GOAL_UM / (fe0[1] * UM) * 100.0
    worst_cell = next(r for r in records(t["compensation"]) if (r["curve"], r["beta_deg"]) == wc[0])
    return (
        accuracy("Eqs. (1)–(3): f ε_T recovered from the tipped camera's photograph", "2",
                  recovered["measured_mm"], recovered["scene_mm"], TIP_GOAL_UM, digits=5,
                  paper=paper_values.FIG3_F_EPS_T_MM,
                  versus="the scene's tip is the printed 0.162 mm; needs Eq. (3)'s missing ½",
                  key="tipping_f_eps_T", u=recovered.get("measured_u_mm")),
        claim("Fig. 1: ε_P at 45° against ε₀ (“almost double”)", "2.1", "≈ 2 ε₀",
              f1[45.0]["eps_P_measured_arcmin"] / eps0_m, f1[45.0]["eps_P_exact_arcmin"] / eps0_e,
              abs(f1[45.0]["eps_P_measured_arcmin"] / eps0_m / (f1[45.0]["eps_P_exact_arcmin"] / eps0_e) - 1)
              * 100 <= ratio_goal, f"within ±{ratio_goal:.2f} % (0.3 µm of f ε₀)", unit="× ε₀", digits=4,
              scale=100.0 / (f1[45.0]["eps_P_exact_arcmin"] / eps0_e), error_unit="%",
              versus="1.74: “almost double” is generous (Eq. (7): 1.7417)", key="fig1_eps_P_45",
              u=f1[45.0]["eps_P_ratio_45_measured_u"]),
        accuracy("Fig. 2: f ε₀, the principal point from the principal point of autocollimation", "2.2", fe0[0],
                 fe0[1], D_GOAL_UM, digits=5, paper=paper_values.F_EPS0_MM,
                 versus="0.06545 printed to 0.001 mm", key="fig2_f_eps0"),
        accuracy("Fig. 2: f ε_T at 45°, the point of symmetry", "2.2", f12[45.0]["f_eps_T_measured_mm"],
                  f12[45.0]["f_eps_T_exact_mm"], D_GOAL_UM, digits=5, paper=paper_values.FIG3_F_EPS_T_MM,
                  versus="0.16253 printed 0.162", key="fig2_f_eps_T_45", u=f12[45.0]["f_eps_T_measured_u_mm"]),
        accuracy(f"Fig. 3: D_T − D_P, largest (at {gap_beta:g}°)", "2.3", gap_m, gap_e, D_GOAL_UM, digits=5,
                 paper="“not great”", versus="Washer's curve within 0.6 µm of exact", key="fig3_gap"),
        accuracy(f"Fig. 4: curves 1–5, worst of {len(comp_errs)} points (curve {wc[0][0]}, {wc[0][1]:g}°)",
                  "2.3", worst_cell["D_measured_mm"], worst_cell["D_exact_mm"], D_GOAL_UM, digits=5,
                  paper="curves", versus="Washer's curves within 0.9 µm of exact", key="fig4_curves",
                  u=worst_cell["D_measured_u_mm"]),
        accuracy("Fig. 4 bar graph: curve 5's central image (f ε_T)", "2.3", central[5]["bar_measured_mm"],
                  central[5]["bar_exact_mm"], D_GOAL_UM, digits=5, paper=paper_values.FIG4_F_EPS_T_MM[5],
                  versus="0.16253 printed 0.162", key="fig4_bar5", u=central[5]["bar_measured_u_mm"]),
        claim("§2.3: curve 5 neutralizes the asymmetric distortion at 45° ((D_1 − D_2)/2)", "2.3", "0 (complete)",
              curve5[3] * UM, curve5[2] * UM, abs(curve5[3]) * UM <= 1.0, "within ±1 µm of 0 (curve 1: 162 µm)",
              unit="µm", digits=3, error_unit="µm", error_digits=3,
              versus=f"exact {number(curve5[2] * UM, 3, True)} µm: Washer's first order",
              key="claim_neutralized_45"),
        claim("§2.3 claim: tipping does not compensate D_t (45°, curve 5 against curve 1)", "2.3",
              "“negligible” compensation", curve5[5] * UM, curve5[4] * UM,
              abs(curve5[5] - curve1[5]) <= 0.01 * abs(curve1[5]), f"D_t within 1 % of the untipped "
              f"{curve1[5] * UM:.3f} µm", unit="µm", digits=3, error_unit="µm", error_digits=3,
              versus=f"untipped exact {curve1[4] * UM:.3f} µm", key="claim_tangential_not_compensated"),
    )


def section(ctx: Context) -> Section:
    tip_text, recovered = _tipping_alone(ctx)
    fig1_table, fig1_blocks, fig1_png = _fig1(ctx)
    fig2_blocks, fig2_png, _ = _fig2(ctx)
    fig3_blocks, fig3_png, gap_m, gap_e, gap_beta = _fig3(ctx)
    fig4_blocks, fig4_png, comp_errs = _fig4(ctx)
    tan_text, tan_rows = _tangential_not_compensated(ctx)
    rows = _summary_rows(ctx, recovered, fig1_table, (gap_m, gap_e, gap_beta), comp_errs, tan_rows)
    curve5, curve1 = tan_rows[4], tan_rows[0]
    blocks = (
        "Eqs. (1)–(7) are used as printed except Eq. (3), which lacks a factor ½ (below). In every table of this "
        "section, *Washer* is his equation, *exact* the same definition applied to the exact vector-Snell trace's "
        "image centroids, *measured* the same definition applied to the images found in the rendered pixels; "
        "*error* is measured − exact, the measurement's own error. Washer − exact is his first-order algebra.\n",
        "### Eqs. (1)–(3): the camera tipped alone\n", tip_text,
        "### 2.1 Fig. 1: ε_P and the tip ε_T that neutralizes it\n", *fig1_blocks,
        "### 2.2 Fig. 2: the principal point and the point of symmetry\n", *fig2_blocks,
        "### 2.3 Figs. 3 and 4: the distortion compensated by tipping\n", *fig3_blocks, *fig4_blocks, tan_text,
        f"Tipping the camera by the 0.1625 mm of curve 5 takes the asymmetric part at 45° from "
        f"{number(curve1[3] * UM, 2)} µm to {number(curve5[3] * UM, 3, True)} µm, while D_t at 45° moves from "
        f"{number(curve1[5] * UM, 3)} to {number(curve5[5] * UM, 3)} µm (exact {number(curve1[4] * UM, 3)} and "
        f"{number(curve5[4] * UM, 3)}): as Washer says, the radial part is compensated, the tangential not at all.\n",
    )
    a = ctx.run.settings["aerial_150mm"].text(ctx.result("aerial_150mm").analysis.scene)
    return Section(
        "2", "Compensation of prism effect by camera tipping",
        "Washer compared the radial asymmetric distortion of a prism before the lens (Eqs. (4)–(7)) with that of a "
        "tipped camera (Eqs. (1)–(3)) for his example, a 3′ prism of index 1.5 before a 150 mm lens: the tip ε_T that "
        "neutralizes the prism at each β (Fig. 1), the principal point and point of symmetry it implies (Fig. 2), the "
        "compensation at 45° (Fig. 3) and the curves of a camera tipped by successive amounts (Fig. 4). The paper "
        "computes all of it; it made no photograph.",
        f"A bank of collimators at 0, 7.5, … 45° on the four semi-diagonals photographed through the 3′ prism "
        f"(base toward III) by a 150 mm pinhole camera (`aerial_150mm`: {a}, region rendering); the same camera and "
        "prism tipped toward IV by the tips of curves 2–5 (`curve2` … `curve5`), and the camera tipped by "
        "f tan ε_T = 0.162 mm without the prism (`tipping`). Every image is measured from the pixels alone by the "
        "least-squares fit of its exact pixel coverage (`prismlab analyze --method fit`).",
        blocks, rows, {**fig1_png, **fig2_png, **fig3_png, **fig4_png})
