"""§4.1 of the paper: Table 3, Fig. 8 and Eq. (8), the prism's deviations off its principal section measured on the
collimator bench (``bench``)."""
from __future__ import annotations

from .. import paper_values
from ...outputs.tables import Table
from ..document import accuracy, claim, figure, number
from ..people import Col, view
from .common import Context, by, records, worst_of
from .s2_tipping import RATIO_GOAL_PERCENT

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


def bench(ctx: Context) -> tuple[list[str], dict[str, bytes], list]:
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
        accuracy("Table 3: ε_t/ε₀, ε_r/ε₀, ε_r/ε_t measured, worst over β", "4.1",
                 w3["eps_r_over_eps_t_measured"], w3["eps_r_over_eps_t_exact"],
                 RATIO_GOAL_PERCENT, unit="", digits=4, scale=s_worst,
                 error_unit="%", error_digits=4, paper="10 rows",
                 versus="ε_t/ε₀ within 0.0031 of exact (his bench)", key="table3_worst",
                 u=w3["eps_r_over_eps_t_measured_u"]),
        accuracy("Table 3: ε_t/ε₀ at 45°", "4.1", by3[45.0]["eps_t_over_eps0_measured"],
                 by3[45.0]["eps_t_over_eps0_exact"], RATIO_GOAL_PERCENT, unit="", digits=4,
                 scale=s_t45, error_unit="%", error_digits=4,
                 paper=paper_values.TABLE3[45][1],
                 versus=f"{number(paper_values.TABLE3[45][1] - by3[45.0]['eps_t_over_eps0_exact'], 4, True)}: "
                 "measured on his bench", key="table3_eps_t_45", u=by3[45.0]["eps_t_over_eps0_measured_u"]),
        accuracy("Fig. 8: ε_r/ε₀ at 45°", "4.1", by3[45.0]["eps_r_over_eps0_measured"],
                 by3[45.0]["eps_r_over_eps0_exact"], RATIO_GOAL_PERCENT, unit="", digits=4,
                 scale=s_r45, error_unit="%", error_digits=4,
                 paper=paper_values.TABLE3[45][2], versus="Eq. (7) 1.7417; thin-prism model",
                 key="fig8_eps_r_45", u=by3[45.0]["eps_r_over_eps0_measured_u"]),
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

