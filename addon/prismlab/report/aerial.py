"""The aerial-camera half of ``prismlab report``, photographed and measured.

Collimator-bank scenes rendered with region rendering and measured from the
pixels alone (``photos.measure``): ``aerial_150mm`` (Table 4, Figs. 1-2,
curve 1 of Fig. 4 and D_P of Fig. 3), the same camera tipped toward IV by the
eps_T of Fig. 4's curves 2-5 (scene files written into ``DIR/scenes/``),
``tipping`` (Eqs. (1)-(3), D_T of Fig. 3) and ``bench`` (Table 3, Fig. 8).
Every table has the columns measured | Washer | exact (the same definition
applied to the exact trace's image centroids) and the paper's where printed.
Definitions: ``model_tables`` and docs/model.md; pixel coordinates follow OpenCV.
"""
from __future__ import annotations

import math

import numpy as np

from . import paper_values
from ..analysis import aerial_quantities as aq
from ..analysis import distortion, uncertainty
from ..optics import washer as w
from ..scene.presets import PRESETS_DIR
from ..outputs.tables import Table
from . import model_tables as mt
from .analysis_report import AnalysisResult
from ..scene import model, reader

AERIAL_SCENE = PRESETS_DIR / "aerial_150mm.toml"
TIPPING_SCENE = PRESETS_DIR / "tipping.toml"
BENCH_SCENE = PRESETS_DIR / "bench.toml"
UM = 1000.0


# As printed (prismlab.report.paper_values): Table 4's beta -> (D_r mm, D_t mm); Fig. 4's f eps_T of curves 2-5; Fig. 3's.
PAPER_TABLE4 = {beta: row[:2] for beta, row in paper_values.TABLE4.items()}
PAPER_FIG4_F_EPS_T = paper_values.FIG4_F_EPS_T_MM
PAPER_F_EPS_T_TIPPING = paper_values.FIG3_F_EPS_T_MM


def curve_scene(curve: int) -> model.Scene:
    """aerial_150mm with the camera tipped toward IV (the apex side) by the eps_T of Fig. 4's curve 2-5."""
    base = reader.load(AERIAL_SCENE)
    data = base.to_dict()
    eps_T = mt.fig4_eps_T()[curve - 1]
    data["title"] = (f"Washer 1957, Fig. 4 curve {curve}: aerial_150mm with the camera tipped toward IV, "
                     f"f eps_T = {mt.F_MM * eps_T:.4f} mm")
    data["camera"]["tip_deg"] = math.degrees(eps_T)
    data["camera"]["tip_azimuth_deg"] = mt.TOWARD_APEX_AZIMUTH_DEG
    return reader.from_dict(data, f"curve{curve}.toml")


# --------------------------------------------------------------------------- one definition, two sources


def _um(x: float | None, y: float | None) -> float | None:
    return None if x is None or y is None else (x - y) * UM


def _u(result: AnalysisResult, fn) -> float:
    """The standard uncertainty of fn(measured quantities) of one photograph, from its pixels
    (``analysis.uncertainty``: every image's noise sources, the central images' correlations included)."""
    return result.analysis.propagation.u(lambda v: fn(v.measured))


def _u_joint(results: tuple[AnalysisResult, ...], fn) -> float:
    """The standard uncertainty of fn(list of measured quantities, one per photograph): independent renders."""
    return uncertainty.joint_u(lambda vs: fn([v.measured for v in vs]), [r.analysis.propagation for r in results])


PAPER_ROUNDING_MM = 0.0005
"""Half the last printed digit of Table 4 (0.001 mm)."""


def differs_from_paper(measured: float, paper: float | None, u: float, rounding: float = PAPER_ROUNDING_MM) -> bool | None:
    """A measured value differs from the paper's printed one only when by more than its rounding plus U (k = 2)."""
    if paper is None:
        return None
    return abs(measured - paper) > rounding + uncertainty.expanded(u)


# --------------------------------------------------------------------------- Table 4 and Figs. 1-2


TABLE4_COLUMNS = ("beta_deg", "D_r_measured_mm", "D_r_measured_u_mm", "D_t_measured_mm", "D_t_measured_u_mm",
                  "D_r_exact_mm", "D_t_exact_mm", "D_r_washer_mm", "D_t_washer_mm", "D_r_paper_mm", "D_t_paper_mm",
                  "D_r_error_um", "D_t_error_um", "D_r_U_um", "D_t_U_um", "D_r_differs_from_paper",
                  "D_t_differs_from_paper")


def table4(result: AnalysisResult) -> Table:
    """Table 4 measured from the aerial_150mm photograph beside the exact trace, Washer and the paper, each
    measured number with its standard uncertainty."""
    model = {row[0]: row for row in mt.table4().rows}
    i_r, i_t = mt.TABLE4_COLUMNS.index("D_r_model_mm"), mt.TABLE4_COLUMNS.index("D_t_model_mm")
    m, e = aq.quantities(result.analysis, "measured"), aq.quantities(result.analysis, "exact")
    rows = []
    for beta in aq.betas(result.analysis):
        dr, dt, er, et = aq.D_r_half(m, beta), aq.D_t_across(m, beta), aq.D_r_half(e, beta), aq.D_t_across(e, beta)
        ur = _u(result, lambda q: aq.D_r_half(q, beta))
        ut = _u(result, lambda q: aq.D_t_across(q, beta))
        paper = PAPER_TABLE4.get(beta, (None, None))
        rows.append((beta, dr, ur, dt, ut, er, et, model[beta][i_r], model[beta][i_t], *paper, _um(dr, er),
                     _um(dt, et), uncertainty.expanded(ur) * UM, uncertainty.expanded(ut) * UM,
                     differs_from_paper(dr, paper[0], ur), differs_from_paper(dt, paper[1], ut)))
    digits = {c: 6 for c in TABLE4_COLUMNS}
    digits.update({"beta_deg": 1, "D_r_paper_mm": 3, "D_t_paper_mm": 3, "D_r_error_um": 3, "D_t_error_um": 3,
                   "D_r_U_um": 3, "D_t_U_um": 3, "D_r_measured_u_mm": 7, "D_t_measured_u_mm": 7})
    s = result.analysis.scene
    return Table(
        TABLE4_COLUMNS, tuple(rows),
        title="Table 4 measured: D_r and D_t of the 3' prism (n = 1.5) before the 150 mm lens, from the photograph",
        digits=digits,
        notes=(f"Measured from {result.folder} ({s.camera.resolution_px[0]} x {s.camera.resolution_px[1]} px, "
               f"{s.camera.pixel_pitch_mm * UM:.1f} um pixels, {s.render.samples} samples, region rendering), "
               f"every image measured by the {result.analysis.method} method (docs/analysis.md).",
               "D_r: half-difference of r_p - r_m over the principal section's semi-diagonals IV and III; "
               "D_t = t(beta) - t(0) across it, along I and II (their mean).",
               "*_exact: the same definitions applied to the exact trace's image centroids; *_washer: Eq. (9) and "
               "Eq. (11) with Eq. (8); *_paper: Washer (1957), Table 4 as printed (to 0.001 mm); "
               "*_error_um: measured - exact, micrometres.",
               "*_u_mm: standard uncertainty from the pixels (k = 1), the central images' correlations included; "
               "*_U_um: U = 2u (k = 2, about 95 %), micrometres; *_differs_from_paper: |measured - paper| > "
               "0.0005 mm (the paper's rounding) + U."),
    )


FIG12_COLUMNS = ("beta_deg", "f_tan_eps0_measured_mm", "f_tan_eps0_measured_u_mm", "f_tan_eps0_exact_mm",
                 "f_eps0_washer_mm", "eps_P_measured_arcmin", "eps_P_measured_u_arcmin", "eps_P_exact_arcmin",
                 "eps_P_washer_arcmin", "f_eps_T_measured_mm", "f_eps_T_measured_u_mm", "f_eps_T_exact_mm",
                 "f_eps_T_washer_mm", "eps_T_measured_arcmin", "eps_T_measured_u_arcmin", "eps_T_washer_arcmin")


def fig12(result: AnalysisResult) -> Table:
    """Figs. 1-2 from the measured D_r: eps_P (Eq. (6) inverted, Eq. (7)), the neutralizing eps_T (Eq. (3) with
    its 1/2), f eps_0 and f eps_T at every beta of the bank."""
    f = result.analysis.scene.image_distance_mm
    m, e = aq.quantities(result.analysis, "measured"), aq.quantities(result.analysis, "exact")
    fig1 = {row[0]: row for row in mt.fig1().rows}
    rows = []
    for beta_deg in aq.betas(result.analysis):
        if beta_deg == 0:
            continue
        beta = math.radians(beta_deg)
        ratio = w.eps_ratio(mt.N, beta)
        dm, de = aq.D_r_half(m, beta_deg), aq.D_r_half(e, beta_deg)
        fe0_m, fe0_e = w.f_tan_eps0_from_D_r(dm, mt.N, beta), w.f_tan_eps0_from_D_r(de, mt.N, beta)
        fT_m, fT_e = dm / math.tan(beta) ** 2, de / math.tan(beta) ** 2
        eps_T_w = w.eps_T_neutralizing(mt.ALPHA, mt.N, beta)
        exact_eps_P = fig1[beta_deg][3] if beta_deg in fig1 else None
        u_dr = _u(result, lambda q: aq.D_r_half(q, beta_deg))
        u_fe0, u_fT = w.f_tan_eps0_from_D_r(u_dr, mt.N, beta), u_dr / math.tan(beta) ** 2
        # d atan(x / f) / dx = f / (f^2 + x^2)
        rows.append((beta_deg, fe0_m, u_fe0, fe0_e, mt.F_MM * w.eps_0(mt.ALPHA, mt.N),
                     math.atan(fe0_m / f) * ratio / w.ARCMIN, u_fe0 * f / (f * f + fe0_m ** 2) * ratio / w.ARCMIN,
                     exact_eps_P, w.eps_P(mt.ALPHA, mt.N, beta) / w.ARCMIN,
                     fT_m, u_fT, fT_e, mt.F_MM * eps_T_w, math.atan(fT_m / f) / w.ARCMIN,
                     u_fT * f / (f * f + fT_m ** 2) / w.ARCMIN, eps_T_w / w.ARCMIN))
    return Table(
        FIG12_COLUMNS, tuple(rows),
        title="Figs. 1-2 measured: eps_P, the neutralizing eps_T, f eps_0 and f eps_T from the measured D_r",
        places=5, digits={"beta_deg": 1},
        notes=("f_tan_eps0: Eq. (6) inverted with tan eps_0 for eps_0 and eps_P/eps_0 from Eq. (7); "
               "eps_P = atan(f tan eps_0 / f) times Eq. (7)'s ratio.",
               "f_eps_T: Eq. (3) with its 1/2, (D_T1 - D_T2)/2 = -f eps_T tan^2 beta, set equal and opposite to "
               "the measured D_r: f eps_T = D_r / tan^2 beta; the point of symmetry from the principal point of "
               "autocollimation (Fig. 2).",
               "*_exact: f eps_0 and f eps_T by the same inversions of the exact D_r; eps_P_exact: the traced "
               "deviation in the principal section (mean of IV and III); *_washer: Eq. (7), Eq. (3) halved.",
               "At small beta the inversions divide by small numbers (tan^2 7.5 deg = 0.017): a 0.1 um error in "
               "D_r is 6 um in f eps_T there.",
               "*_u_mm: standard uncertainty from the pixels (k = 1); both inversions are linear in D_r."),
    )


# --------------------------------------------------------------------------- Figs. 3-4: compensation by tipping


COMPENSATION_COLUMNS = ("curve", "beta_deg", "D_measured_mm", "D_measured_u_mm", "D_exact_mm", "D_washer_mm",
                        "error_um", "U_um")


def _signed_betas(result: AnalysisResult) -> list[float]:
    pos = [b for b in aq.betas(result.analysis) if b > 0]
    return [-b for b in reversed(pos)] + pos


def compensation(curves: tuple[AnalysisResult, ...]) -> Table:
    """Fig. 4 measured: curves 1-5 over the diameter III-IV, D from each photograph's central image."""
    rows = []
    for k, result in enumerate(curves, start=1):
        m, e = aq.quantities(result.analysis, "measured"), aq.quantities(result.analysis, "exact")
        for beta in _signed_betas(result):
            dm, de = aq.diameter_D(m, beta), aq.diameter_D(e, beta)
            u = _u(result, lambda q: aq.diameter_D(q, beta))
            rows.append((k, beta, dm, u, de, mt.curve_D_model_mm(k, beta), _um(dm, de), uncertainty.expanded(u) * UM))
    digits = {"beta_deg": 1, "D_measured_mm": 6, "D_measured_u_mm": 7, "D_exact_mm": 6, "D_washer_mm": 6,
              "error_um": 3, "U_um": 3}
    tips = ", ".join(f"{mt.F_MM * e:.4f}" for e in mt.fig4_eps_T())
    return Table(
        COMPENSATION_COLUMNS, tuple(rows),
        title="Fig. 4 measured: the 3' prism's distortion compensated by tipping the camera, curves 1-5",
        digits=digits,
        notes=("beta > 0 on the apex side IV, < 0 toward the base III; D = r_p - r_m from each photograph's central "
               "image (curve 1: the principal point of autocollimation; curves 3-5: the point of symmetry "
               "neutralized at 30, 37.5, 45 deg), as model_tables.fig4 defines it.",
               f"Camera and prism tipped together toward IV by f eps_T = {tips} mm (curves 1-5; the paper prints "
               "0.065, 0.135, 0.146, 0.162).",
               "*_washer: Eqs. (4)/(5) plus Eqs. (1)/(2); *_exact: the exact trace's image centroids; "
               "error_um: measured - exact; D_measured_u_mm: standard uncertainty from the pixels (k = 1), "
               "U_um = 2u (k = 2)."),
    )


CENTRAL_COLUMNS = ("curve", "f_eps_T_washer_mm", "f_eps_T_paper_mm", "bar_measured_mm", "bar_measured_u_mm",
                   "bar_exact_mm", "central_from_principal_point_measured_mm",
                   "central_from_principal_point_measured_u_mm", "central_from_principal_point_exact_mm")


def _central_toward_apex(scene: model.Scene, v: uncertainty.Variant) -> float:
    """C_a - C_b toward IV (mm) of one variant's positions (``central_toward_apex_mm``'s definition)."""
    return float(distortion.central_displacement_mm(scene, v.before, v.after) @ aq.U_APEX)


def central_images(curves: tuple[AnalysisResult, ...]) -> Table:
    """Fig. 4's bar graph from the photographs: each curve's central image from curve 1's, toward the base."""
    c1 = {s: aq.central_toward_apex_mm(curves[0].analysis, s) for s in ("measured", "exact")}
    rows = []
    for k, (result, eps_T) in enumerate(zip(curves, mt.fig4_eps_T()), start=1):
        cm, ce = aq.central_toward_apex_mm(result.analysis, "measured"), aq.central_toward_apex_mm(result.analysis, "exact")
        scene = result.analysis.scene
        u_c = result.analysis.propagation.u(lambda v: _central_toward_apex(scene, v))
        u_bar = 0.0 if k == 1 else uncertainty.joint_u(
            lambda vs: _central_toward_apex(curves[0].analysis.scene, vs[0]) - _central_toward_apex(scene, vs[1]),
            [curves[0].analysis.propagation, result.analysis.propagation])
        rows.append((k, mt.F_MM * eps_T, PAPER_FIG4_F_EPS_T.get(k), c1["measured"] - cm, u_bar, c1["exact"] - ce,
                     cm, u_c, ce))
    digits = {c: 5 for c in CENTRAL_COLUMNS}
    digits.update({"bar_measured_u_mm": 7, "central_from_principal_point_measured_u_mm": 7})
    digits.update({"curve": 0, "f_eps_T_paper_mm": 3})
    return Table(
        CENTRAL_COLUMNS, tuple(rows),
        title="Fig. 4's bar graph measured: the central image of each curve",
        digits=digits,
        notes=("bar: the central image from curve 1's (the principal point of autocollimation) toward the base, "
               "mm; central_from_principal_point: the deviated central image from the undeviated one (the "
               "principal point, where the before exposure's central image lies) toward the apex IV: curve 2 puts "
               "it on the principal point.",),
    )


def fig3(curve1: AnalysisResult, tipping: AnalysisResult) -> Table:
    """Fig. 3 measured: D_P (aerial_150mm), D_T (tipping, mirrored to a tip toward III) and D_T - D_P."""
    eps_T = math.radians(tipping.analysis.scene.camera.tip_deg)
    f = tipping.analysis.scene.image_distance_mm
    p_m, p_e = aq.quantities(curve1.analysis, "measured"), aq.quantities(curve1.analysis, "exact")
    t_m, t_e = aq.quantities(tipping.analysis, "measured"), aq.quantities(tipping.analysis, "exact")
    rows = []
    for beta in _signed_betas(curve1):
        dp_m, dp_e, dp_w = aq.diameter_D(p_m, beta), aq.diameter_D(p_e, beta), mt.curve_D_model_mm(1, beta)
        # the tipping scene tips toward IV; Fig. 3's tipping toward III imitates the prism: mirror beta
        dt_m, dt_e = aq.diameter_D(t_m, -beta), aq.diameter_D(t_e, -beta)
        b = math.radians(abs(beta))
        dt_w = w.D_T2(f, eps_T, b) if beta > 0 else w.D_T1(f, eps_T, b)
        u_p = _u(curve1, lambda q: aq.diameter_D(q, beta))
        u_t = _u(tipping, lambda q: aq.diameter_D(q, -beta))
        rows.append((beta, dp_m, u_p, dp_e, dp_w, dt_m, u_t, dt_e, dt_w, dt_m - dp_m, math.hypot(u_p, u_t),
                     dt_e - dp_e, dt_w - dp_w))
    columns = ("beta_deg", "D_P_measured_mm", "D_P_measured_u_mm", "D_P_exact_mm", "D_P_washer_mm", "D_T_measured_mm",
               "D_T_measured_u_mm", "D_T_exact_mm", "D_T_washer_mm", "D_T_minus_D_P_measured_mm",
               "D_T_minus_D_P_measured_u_mm", "D_T_minus_D_P_exact_mm", "D_T_minus_D_P_washer_mm")
    digits = {c: 7 if c.endswith("_u_mm") else 6 for c in columns}
    digits["beta_deg"] = 1
    return Table(
        columns, tuple(rows), title="Fig. 3 measured: D_P of the 3' prism, D_T of the tipped camera, D_T - D_P",
        digits=digits,
        notes=("D_P from the aerial_150mm photograph; D_T from the tipping photograph (f tan eps_T = "
               f"{f * math.tan(eps_T):.4f} mm toward IV) read at -beta, which is the tipping toward III that "
               "imitates the prism (mirror symmetry); beta > 0 on IV.",
               "Washer: Eqs. (4)/(5) and Eqs. (1)/(2); the model figure's f eps_T is Eq. (3) halved at 45 deg, "
               "0.1625 mm, the scene's the paper's printed 0.162 mm.",
               "*_u_mm: standard uncertainty from the pixels (k = 1); the two photographs are independent."),
    )


# --------------------------------------------------------------------------- camera tipping alone, Eqs. (1)-(3)


TIPPING_COLUMNS = ("beta_deg", "D_T1_measured_mm", "D_T1_measured_u_mm", "D_T2_measured_mm", "D_T2_measured_u_mm",
                   "D_T1_exact_mm", "D_T2_exact_mm", "D_T1_washer_mm", "D_T2_washer_mm", "f_eps_T_measured_mm",
                   "f_eps_T_measured_u_mm", "f_eps_T_exact_mm")


def tipping(result: AnalysisResult) -> tuple[Table, dict[str, float]]:
    """tipping.toml measured: D_T1 (IV, toward which the camera tips) and D_T2 (III) against Eqs. (1)-(2);
    f eps_T recovered by Eq. (3) with its 1/2 per beta and fitted over all."""
    scene = result.analysis.scene
    f, eps_T = scene.image_distance_mm, math.radians(scene.camera.tip_deg)
    m, e = aq.quantities(result.analysis, "measured"), aq.quantities(result.analysis, "exact")
    rows, fit_m, fit_e = [], [], []
    for beta in aq.betas(result.analysis):
        if beta == 0:
            continue
        b = math.radians(beta)
        d1m, d2m = aq.diameter_D(m, beta), aq.diameter_D(m, -beta)
        d1e, d2e = aq.diameter_D(e, beta), aq.diameter_D(e, -beta)
        t2 = math.tan(b) ** 2
        u1 = _u(result, lambda q: aq.diameter_D(q, beta))
        u2 = _u(result, lambda q: aq.diameter_D(q, -beta))
        u_f = _u(result, lambda q: -(aq.diameter_D(q, beta) - aq.diameter_D(q, -beta)) / (2 * t2))
        rows.append((beta, d1m, u1, d2m, u2, d1e, d2e, w.D_T1(f, eps_T, b), w.D_T2(f, eps_T, b),
                     -(d1m - d2m) / (2 * t2), u_f, -(d1e - d2e) / (2 * t2)))
        fit_m.append((beta, d1m, d2m))
        fit_e.append((beta, d1e, d2e))
    betas = [b for b in aq.betas(result.analysis) if b != 0]
    recovered = {"measured_mm": aq.f_eps_T_fit(fit_m), "exact_mm": aq.f_eps_T_fit(fit_e),
                 "measured_u_mm": _u(result, lambda q: aq.f_eps_T_fit([(b, aq.diameter_D(q, b), aq.diameter_D(q, -b))
                                                                     for b in betas])),
                 "scene_mm": f * math.tan(eps_T), "paper_mm": PAPER_F_EPS_T_TIPPING}
    recovered["error_um"] = (recovered["measured_mm"] - recovered["scene_mm"]) * UM
    digits = {c: 7 if c.endswith("_u_mm") else 6 for c in TIPPING_COLUMNS}
    digits["beta_deg"] = 1
    table = Table(
        TIPPING_COLUMNS, tuple(rows),
        title="Camera tipping alone (scenes/tipping.toml): D_T1, D_T2 against Eqs. (1)-(2), f eps_T by Eq. (3)",
        digits=digits,
        notes=("D_T1 on IV, the side toward which the camera is tipped (Eq. (1)), D_T2 on III (Eq. (2)); "
               "D = r_p - r_m from the tipped photograph's central image.",
               "f_eps_T = -(D_T1 - D_T2) / (2 tan^2 beta): Eq. (3) with the 1/2 it lacks as printed.",
               f"Fitted over every beta (least squares, weights tan^4 beta): f eps_T = "
               f"{recovered['measured_mm']:.5f} mm measured (U = {2 * recovered['measured_u_mm'] * UM:.3f} um, k = 2), "
               f"{recovered['exact_mm']:.5f} mm exact, "
               f"{recovered['scene_mm']:.5f} mm in the scene (the paper's 0.162 mm); measured - scene = "
               f"{recovered['error_um']:+.3f} um."),
    )
    return table, recovered


# --------------------------------------------------------------------------- Table 3 and Fig. 8: the optical bench


TABLE3_COLUMNS = ("beta_deg", "eps_t_over_eps0_measured", "eps_r_over_eps0_measured", "eps_r_over_eps_t_measured",
                  "eps_t_over_eps0_measured_u", "eps_r_over_eps0_measured_u", "eps_r_over_eps_t_measured_u",
                  "eps_t_over_eps0_exact", "eps_r_over_eps0_exact", "eps_r_over_eps_t_exact", "sec_beta",
                  "eps_t_over_eps0_washer", "eps_r_over_eps0_washer",
                  "eps_t_over_eps0_paper", "eps_r_over_eps0_paper", "eps_r_over_eps_t_paper", "sec_beta_paper",
                  "worst_ratio_error_percent")


def measured_deviations(result: AnalysisResult, variant: uncertainty.Variant | None = None) -> dict[float, tuple[float, float]]:
    """beta -> (eps_r, eps_t) rad from the measured deviated images, the undeviated central image (the
    principal point) as origin, the scene's focal length as the pinhole distance (``variant``: those
    positions instead, for the uncertainty)."""
    a = result.analysis
    scene = a.scene
    before, after = (a.before_positions(), a.after_positions()) if variant is None else (variant.before, variant.after)
    origin = distortion.to_mm(scene, before["0"])
    points = {label: tuple(distortion.to_mm(scene, xy) - origin) for label, xy in after.items()}
    return aq.deviations_from_images(points, scene.image_distance_mm, scene.targets())


def _table3_ratios(deviations: dict[float, tuple[float, float]]) -> np.ndarray:
    """(beta, 3): eps_t/eps_0, eps_r/eps_0, eps_r/eps_t in the order of the betas."""
    e0 = deviations[0.0][1]
    return np.array([(et / e0, er / e0, er / et) for er, et in deviations.values()])


def table3(result: AnalysisResult) -> Table:
    """Table 3 photographed: eps_t/eps_0, eps_r/eps_0 and eps_r/eps_t of the 5.00 prism-dioptre prism."""
    measured = aq.measured_deviations(result.analysis)
    exact = mt.table3_deviations(result.analysis.scene)
    m0, e0 = measured[0.0][1], exact[0.0][1]
    ratios_u = result.analysis.propagation.u(lambda v: _table3_ratios(measured_deviations(result, v)))
    rows = []
    for (beta, (er_m, et_m)), u3 in zip(measured.items(), ratios_u):
        er_e, et_e = exact[beta]
        b = math.radians(beta)
        ratio = w.eps_ratio(result.analysis.scene.prism.refractive_index, b)
        paper = paper_values.TABLE3.get(int(beta))
        pm = (et_m / m0, er_m / m0, er_m / et_m)
        pe = (et_e / e0, er_e / e0, er_e / et_e)
        worst = max(abs(x / y - 1.0) for x, y in zip(pm, pe)) * 100.0
        rows.append((beta, *pm, *u3, *pe, 1.0 / math.cos(b), ratio * math.cos(b), ratio,
                     *((paper[1], paper[2], paper[3], paper[4]) if paper else (None,) * 4), worst))
    digits = {c: 7 if c.endswith("_u") else 5 for c in TABLE3_COLUMNS}
    digits.update({"beta_deg": 0, "worst_ratio_error_percent": 4})
    for c in ("eps_t_over_eps0_paper", "eps_r_over_eps0_paper", "eps_r_over_eps_t_paper", "sec_beta_paper"):
        digits[c] = 4
    return Table(
        TABLE3_COLUMNS, tuple(rows),
        title="Table 3 photographed: the 5.00 prism-dioptre prism on the optical bench, measured from the pixels",
        digits=digits,
        notes=("eps_t: deviation parallel to the principal section (toward IV) of the rays along I and II, which "
               "lie in the plane normal to the principal section; eps_r: deviation within the principal section, "
               "the mean over IV and III; eps_0 = both at beta = 0 (docs/model.md).",
               "Measured from the deviated images' centroids, the undeviated central image as the principal point, "
               "f = the scene's focal length; *_exact: the exact trace (model_tables.table3_deviations).",
               "*_washer: Eq. (7) for eps_r/eps_0 and Eq. (8) eps_t = eps_r cos beta; *_paper: Washer (1957) Table 3 "
               "(its sec 25 deg = 1.0134 is a misprint of 1.1034); worst_ratio_error_percent: the largest "
               "|measured/exact - 1| of the three ratios; *_measured_u: standard uncertainty from the pixels (k = 1)."),
    )


def tables(curves: tuple[AnalysisResult, ...], tipping_result: AnalysisResult,
           bench: AnalysisResult) -> dict[str, Table]:
    """Every aerial table from the photographs: curves[0] is aerial_150mm (curve 1), curves[1:] curves 2-5."""
    return {"table4": table4(curves[0]), "fig12": fig12(curves[0]), "fig3": fig3(curves[0], tipping_result),
            "compensation": compensation(curves), "central_images": central_images(curves),
            "tipping": tipping(tipping_result)[0], "table3": table3(bench)}


CSV_FILES = {"table4": "table4.csv", "compensation": "compensation.csv", "tipping": "tipping.csv",
             "table3": "table3.csv", "fig12": "fig1_fig2.csv", "fig3": "fig3.csv",
             "central_images": "fig4_central_images.csv"}
"""The aerial tables' CSV files (machine names), by table."""
