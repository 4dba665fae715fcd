"""The paper's conclusions computed: Tables 5-7 and Sec. 4.3 (tolerances on D_t), Eqs. (14)-(15) from the fig6 and
fig9 photographs (Sec. 3, lens tipping, is photographed through a real element: ``report.lens``).

Sec. 4.3 reads Table 5 through Table 7: a tolerance on D_t at the camera's
half-field beta is a limit on f tan eps_0 (Eq. (13) inverted); the cameras
whose f tan eps_0 lies under it pass.  A census bin straddling the limit is
counted as passing when its lower bound is under the limit, as the paper does.
"""
from __future__ import annotations

import math

import numpy as np

from . import paper_values
from ..analysis import distortion, uncertainty
from ..optics import washer as w
from ..outputs.tables import Table
from .analysis_report import AnalysisResult

N = paper_values.EXAMPLE_N
# Table 5's bins (lower, upper) in mm, and the cameras of f = 130, 150, 210 mm in each (prismlab.report.paper_values).
CENSUS = tuple(((lower, upper), *counts) for _, lower, upper, *counts in paper_values.TABLE5)
FOCAL_MM = paper_values.TABLE5_FOCAL_MM
# (focal length, half-field beta deg, D_t tolerance mm) -> the paper's count of cameras within, as Sec. 4.3 states it
PAPER_COUNTS = paper_values.SEC43_COUNTS
HALF_FIELD_DEG = {130.0: 45.0, 150.0: 45.0, 210.0: 30.0}
"""The half-fields Sec. 4.3 uses: 90 deg total for the 6-inch cameras, 60 deg for the 8 1/4-inch ones (130 mm: as 150)."""


PAPER_TABLE5 = tuple((label, *counts) for label, _, _, *counts in paper_values.TABLE5)
"""Table 5 as printed: range of f tan eps_0 (mm) -> cameras of f = 130, 150, 210 mm."""


def table5() -> Table:
    """Table 5: the paper's distribution of f tan eps_0 over 113 calibrated cameras (data, not computed)."""
    totals = tuple(sum(row[k] for row in PAPER_TABLE5) for k in (1, 2, 3))
    return Table(
        ("f_tan_eps0_range_mm", "cameras_f130mm", "cameras_f150mm", "cameras_f210mm"),
        PAPER_TABLE5 + (("total", *totals),),
        title="Table 5 (the paper's data): distribution of f tan eps_0 for 113 cameras of three focal lengths",
        notes=("Washer (1957), Table 5, as printed: measured on cameras calibrated at NBS, not reproduced here.",),
    )


def f_tan_eps0_limit(D_t_mm: float, beta_deg: float) -> float:
    """The largest f tan eps_0 whose tangential distortion at beta stays within D_t (Eq. (13) inverted)."""
    return w.f_tan_eps0_from_D_t(D_t_mm, N, math.radians(beta_deg))


def tolerance_counts() -> Table:
    """Sec. 4.3's counts: cameras of Table 5 within D_t = 0.015 and 0.030 mm at their half-field."""
    rows = []
    for tol in paper_values.D_T_TOLERANCES_MM:
        for k, f in enumerate(FOCAL_MM):
            beta = HALF_FIELD_DEG[f]
            limit = f_tan_eps0_limit(tol, beta)
            total = sum(b[1 + k] for b in CENSUS)
            within = sum(b[1 + k] for b in CENSUS if b[0][0] < limit)
            straddle = sum(b[1 + k] for b in CENSUS if b[0][0] < limit < b[0][1])
            rows.append((f, beta, tol, limit, within, total, total - within, straddle,
                         PAPER_COUNTS.get((f, beta, tol), "")))
    columns = ("focal_length_mm", "half_field_deg", "D_t_tolerance_mm", "f_tan_eps0_limit_mm", "cameras_within",
               "cameras_total", "cameras_outside", "in_straddling_bin", "paper")
    return Table(columns, tuple(rows), title="Sec. 4.3 computed: Table 5's cameras within a tolerance on D_t",
                 digits={"half_field_deg": 0, "D_t_tolerance_mm": 3, "f_tan_eps0_limit_mm": 4, "focal_length_mm": 0},
                 notes=("f_tan_eps0_limit: Eq. (13) inverted with Eq. (7)'s eps_P/eps_0 for n = 1.5 (Table 7's "
                        "model); a camera is within when its Table 5 bin starts below the limit; "
                        "in_straddling_bin: cameras of a bin the limit cuts (counted within, as the paper does).",
                        "The paper's 68 of 87 (78 %) are the bins up to 0.020 mm; its 10 of 18 the 210 mm cameras "
                        "up to 0.060 mm (total field 60 deg). The 130 mm cameras are not discussed in the paper."))


def tolerance_separations() -> Table:
    """Sec. 4.3's D_r and separations at beta = 45 deg for the tolerances D_t = 0.015 and 0.030 mm (f = 150 mm)."""
    beta = math.radians(45.0)
    rows = []
    for tol, paper in paper_values.SEC43_SEPARATIONS_MM.items():
        fe0 = f_tan_eps0_limit(tol, 45.0)
        d_r = fe0 * (w.eps_ratio(N, beta) / math.cos(beta) ** 2 - 1.0)  # Eq. (6) with f tan eps_0
        f_eps_T = d_r / math.tan(beta) ** 2                                 # Eq. (3) halved: the point of symmetry
        rows.append((tol, fe0, d_r, f_eps_T, f_eps_T - fe0, *paper))
    columns = ("D_t_tolerance_mm", "principal_point_from_centre_mm", "D_r_45deg_mm", "point_of_symmetry_from_centre_mm",
               "point_of_symmetry_from_principal_point_mm", "D_r_and_symmetry_paper_mm", "principal_point_paper_mm",
               "symmetry_from_principal_point_paper_mm")
    return Table(columns, tuple(rows), title="Sec. 4.3 computed: D_r and the separations a tolerance on D_t allows "
                 "(f = 150 mm, beta = 45 deg)", digits={c: 4 for c in columns},
                 notes=("principal point from the centre image: f tan eps_0 at the limit; D_r by Eq. (6); the point "
                        "of symmetry from the centre image: f eps_T = D_r / tan^2 45 (Eq. (3) halved); the paper "
                        "quotes D_r = point of symmetry = 0.100 mm and 0.040 mm for 0.030, 0.050 / 0.020 / 0.030 mm "
                        "for 0.015.",))


# --------------------------------------------------------------------------- Eqs. (14) and (15)


def _mean(quantities: dict[str, dict[str, float]], labels: list[str], key: str) -> float | None:
    values = [quantities[lab][key] for lab in labels if lab in quantities]
    return float(np.mean(values)) if len(values) == len(labels) else None


def _halves(pairs: list[distortion.PairEstimate]) -> dict[str, dict[tuple[str, str], float]]:
    return {e.number: e.half_difference_mm for e in pairs}


def _eq_values(q6, halves6, q9, halves9, number: str) -> list[float | None]:
    """D_t0, sqrt(D_t1^2 + D_t2^2), the Eq. (14) residual, |D_r0|, sqrt(D_r1^2 + D_r2^2), the Eq. (15) residual
    at one target number, from fig6's and fig9's quantities and half-differences."""
    dt0 = _mean(q6, [f"I-{number}", f"II-{number}"], "D_t")
    dt1 = _mean(q9, [f"I-{number}", f"II-{number}"], "D_t")
    dt2 = _mean(q9, [f"III-{number}", f"IV-{number}"], "D_t")
    h6, h9 = halves6.get(number, {}), halves9.get(number, {})
    dr0, dr1, dr2 = h6.get(("III", "IV")), h9.get(("I", "II")), h9.get(("III", "IV"))
    t_rhs = None if dt1 is None or dt2 is None else math.hypot(dt1, dt2)
    r_rhs = None if dr1 is None or dr2 is None else math.hypot(dr1, dr2)
    return [dt0, t_rhs, None if dt0 is None or t_rhs is None else abs(dt0) - t_rhs,
            None if dr0 is None else abs(dr0), r_rhs, None if dr0 is None or r_rhs is None else abs(dr0) - r_rhs]


def _variant_halves(result: AnalysisResult, quantities) -> dict[str, dict[tuple[str, str], float]]:
    """The half-differences of a variant's quantities (``uncertainty.Variant.measured``), the measured apex."""
    a = result.analysis
    return _halves(distortion.pair_estimates(a.scene, a.labels.targets, quantities, a.apex_azimuth_deg))


EQ_VALUES = ("D_t0", "hypot_D_t1_D_t2", "eq14_residual", "D_r0", "hypot_D_r1_D_r2", "eq15_residual")


def eqs_14_15(fig6: AnalysisResult, fig9: AnalysisResult) -> Table:
    """Eq. (14) D_t0^2 = D_t1^2 + D_t2^2 and Eq. (15) D_r0^2 = D_r1^2 + D_r2^2 from the two photographs.

    0: fig6 (principal section along III-IV): D_t0 across I-II (mean of I and II), D_r0 the half-difference along
    III-IV; 1, 2: fig9 (principal section at 45 deg): D_t across I-II and across III-IV, D_r half-differences along
    I-II and III-IV.  Both sides measured (each with its standard uncertainty: both photographs' pixels,
    ``uncertainty.joint_u``) and exact (centroid truth), and the residual lhs - rhs.
    """
    numbers = sorted({distortion.target_number(t) for t in fig9.analysis.labels.targets if t.label != "0"}, key=int)
    a6, a9 = fig6.analysis, fig9.analysis
    measured = {k: _eq_values(a6.measured, _halves(a6.pairs), a9.measured, _halves(a9.pairs), k) for k in numbers}
    known = [(k, j) for k in numbers for j, v in enumerate(measured[k]) if v is not None]

    u = {k: [None] * len(EQ_VALUES) for k in numbers}
    if known and a6.propagation is not None and a9.propagation is not None:
        base = [p.variants[0] for p in (a6.propagation, a9.propagation)]
        base_halves = [_variant_halves(r, v.measured) for r, v in zip((fig6, fig9), base)]  # once: a variant moves one

        def fn(vs):
            h6, h9 = (h if v is b else _variant_halves(r, v.measured)
                      for r, v, b, h in zip((fig6, fig9), vs, base, base_halves))
            v = {k: _eq_values(vs[0].measured, h6, vs[1].measured, h9, k) for k in numbers}
            return [math.nan if v[k][j] is None else v[k][j] for k, j in known]

        for (k, j), uk in zip(known, np.atleast_1d(uncertainty.joint_u(fn, [a6.propagation, a9.propagation]))):
            u[k][j] = float(uk)
    rows = []
    for number in numbers:
        beta = next(t.beta_deg for t in a9.labels.targets if distortion.target_number(t) == number)
        exact = _eq_values(a6.exact, _halves(a6.exact_pairs), a9.exact, _halves(a9.exact_pairs), number)
        rows.append((int(number), beta, *[x for pair in zip(measured[number], u[number]) for x in pair], *exact))
    columns = ["target", "beta_deg"]
    columns += [c for name in EQ_VALUES for c in (f"{name}_measured_mm", f"{name}_measured_u_mm")]
    columns += [f"{name}_exact_mm" for name in EQ_VALUES]
    digits = {c: 7 if c.endswith("_u_mm") else 4 for c in columns}
    digits.update({"target": 0, "beta_deg": 1})
    return Table(tuple(columns), tuple(rows),
                 title="Eqs. (14) and (15) from the fig6 and fig9 photographs: D_0^2 = D_1^2 + D_2^2",
                 digits=digits,
                 notes=("0: fig6 (principal section along III-IV): D_t0 across I-II, D_r0 the half-difference along "
                        "III-IV; 1, 2: fig9 (principal section at 45 deg to both rows): D_t across I-II and "
                        "across III-IV (means of the two sides), D_r half-differences along each row.",
                        "D_r0 exists only where fig6's row III-IV keeps the hole (every third); the residuals are "
                        "lhs - rhs in mm: first order, the vector resolution is exact only for a thin prism.",
                        "*_measured_u_mm: standard uncertainty (k = 1) from both photographs' pixels; *_exact: the "
                        "same definitions on the exact trace's image centroids."))

