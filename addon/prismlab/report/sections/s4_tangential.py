"""§4 of the paper: tangential distortion produced by prism — the double exposures (Figs. 5-7, 9, Tables 1-2),
the bench (Table 3, Fig. 8, Eq. (8)), Eqs. (14)-(15) and the azimuth of maximum D_r, and Tables 4-7 with
Sec. 4.3's tolerances, every claim checked on the photographs.

The subsections are modules of their own: ``s4_double_exposure`` (Figs. 5-7, Tables 1-2), ``s4_1_bench`` (Table 3,
Fig. 8, Eq. (8)), ``s4_2_azimuth`` (Fig. 9, Eqs. (14)-(15)), ``s4_3_tolerances`` (Tables 4-7); this one puts them
in the paper's order."""
from __future__ import annotations

from .. import model_tables as mt
from ..document import Section
from ..people import Col, view
from . import s4_1_bench, s4_2_azimuth, s4_3_tolerances, s4_double_exposure
from .common import Context


def section(ctx: Context) -> Section:
    exp_blocks, exp_png, exp_rows = s4_double_exposure.experiment(ctx)
    bench_blocks, bench_png, bench_rows = s4_1_bench.bench(ctx)
    f9_blocks, f9_png, f9_rows = s4_2_azimuth.fig9(ctx)
    t4_blocks, t4_rows = s4_3_tolerances.table4(ctx)
    ratio_text, ratio_rows, ratios = s4_3_tolerances.table4_ratios(ctx)
    tol_blocks, tol_rows = s4_3_tolerances.tolerances(ctx, ratios)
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
