"""§4.3 of the paper: Table 4 measured on ``aerial_150mm`` and its ratios, Tables 5-7, Sec. 4.3's counts and its
0.030 mm bound."""
from __future__ import annotations

from dataclasses import replace


from .. import paper_values
from ...outputs.tables import Table
from .. import conclusions
from .. import model_tables as mt
from ...analysis import aerial_quantities as aq
from ..document import Row, accuracy, claim, not_recreated, number
from ..people import Col, plain, view
from .common import UM, Context, by, columns, records, worst_of
from .s2_tipping import D_GOAL_UM

TABLE4_GOAL_UM = 0.05
"""Table 4 measured within 0.05 um of exact at every beta, each with U (k = 2) <= 0.05 um."""

# Machine name and heading of each column of Table 4's ratios.
RATIO_COLUMNS = (("beta_deg", None), ("rt_paper", "D_r/D_t paper"), ("rt_exact", "D_r/D_t exact"),
                 ("rt_measured", "D_r/D_t measured"), ("rf_paper", "D_r/f tan ε₀ paper"),
                 ("rf_washer", "D_r/f tan ε₀ Washer"), ("rf_exact", "D_r/f tan ε₀ exact"),
                 ("rf_measured", "D_r/f tan ε₀ measured"), ("tf_paper", "D_t/f tan ε₀ paper"),
                 ("tf_washer", "D_t/f tan ε₀ Washer"), ("tf_exact", "D_t/f tan ε₀ exact"),
                 ("tf_measured", "D_t/f tan ε₀ measured"))


def table4(ctx: Context) -> tuple[list[str], list]:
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


def table4_ratios(ctx: Context) -> tuple[str, list, dict]:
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
    cols, heads = columns(RATIO_COLUMNS)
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


def tolerances(ctx: Context, ratios: dict) -> tuple[list[str], list]:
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

