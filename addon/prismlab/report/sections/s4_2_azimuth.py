"""§4.2 of the paper: Fig. 9 and Eqs. (14)-(15), the principal section at 45° (``fig9`` beside ``fig6``), and the
azimuth of maximum D_r."""
from __future__ import annotations

import math

import numpy as np

from ...scene import model
from ...analysis import distortion
from ...outputs.tables import Table
from .. import conclusions, photographs, figures
from ..document import claim, figure, number
from ..people import Col, view
from .common import UM, Context, by, columns

# Machine name and heading of each column of Sec. 4.2's azimuths.
AZIMUTH_COLUMNS = (("target", None), ("beta_deg", None), ("D_r1_measured_mm", "D_r1 (I–II) measured (mm)"),
                   ("D_r1_exact_mm", "D_r1 exact (mm)"), ("D_r2_measured_mm", "D_r2 (III–IV) measured (mm)"),
                   ("D_r2_exact_mm", "D_r2 exact (mm)"), ("azimuth_measured_deg", "azimuth measured (°)"),
                   ("azimuth_exact_deg", "azimuth exact (°)"))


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


def fig9(ctx: Context) -> tuple[list[str], dict[str, bytes], list]:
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
    az_cols, az_heads = columns(AZIMUTH_COLUMNS)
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
        claim(f"Eq. (14): D_t0² = D_t1² + D_t2² at hole {k}", "4.2", "“it is found”",
              eqr[k]["eq14_residual_measured_mm"] * UM, eqr[k]["eq14_residual_exact_mm"] * UM,
              abs(eqr[k]["eq14_residual_measured_mm"]) <= 0.05 * abs(eqr[k]["D_t0_measured_mm"]),
              "residual ≤ 5 % of D_t0", unit="µm", digits=0, error_unit="µm", error_digits=0,
              versus="first order: exact residual not 0", key="eq14", u=_um(eqr[k]["eq14_residual_measured_u_mm"])),
        claim(f"Eq. (15): D_r0² = D_r1² + D_r2² at hole {k}", "4.2", "“it is found” (misprinted D_rc)",
              eqr[k]["eq15_residual_measured_mm"] * UM, eqr[k]["eq15_residual_exact_mm"] * UM,
              abs(eqr[k]["eq15_residual_measured_mm"]) <= 0.05 * abs(eqr[k]["D_r0_measured_mm"]),
              "residual ≤ 5 % of D_r0", unit="µm", digits=0, error_unit="µm", error_digits=0,
              versus="first order: exact residual not 0", key="eq15", u=_um(eqr[k]["eq15_residual_measured_u_mm"])),
        claim("§4.2 claim: azimuth of maximum D_r from D_r1, D_r2 (fig9)", "4.2",
              f"the principal section, {apex:.0f}°", wrap(overall_m), wrap(overall_e),
              abs(wrap(overall_m) - apex) <= 1.0, "within 1° of the principal section", unit="°", digits=2,
              error_unit="°", error_digits=3, versus=f"exact {number(wrap(overall_e) - apex, 2, True)}° off", key="claim_azimuth"),
    ]
    return blocks, pngs, out_rows


def _um(u_mm: float | None) -> float | None:
    """A standard uncertainty in mm as µm (None when the analysis propagated none)."""
    return None if u_mm is None else u_mm * UM
