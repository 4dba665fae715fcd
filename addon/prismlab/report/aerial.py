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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import paper_values
from ..analysis import distortion
from ..outputs.atomic import write_text
from ..optics import washer as w
from ..scene.presets import PRESETS_DIR
from ..outputs.tables import Table
from . import model_tables as mt
from .analysis_report import AnalysisResult
from .photos import Shots, photograph
from ..scene import model, reader

AERIAL_SCENE = PRESETS_DIR / "aerial_150mm.toml"
TIPPING_SCENE = PRESETS_DIR / "tipping.toml"
BENCH_SCENE = PRESETS_DIR / "bench.toml"
U_APEX = np.array(model.SEMIDIAGONAL_UNIT["IV"])
UM = 1000.0


@dataclass(frozen=True)
class Settings:
    """Pixels and samples of one render (the sensor keeps its width)."""

    resolution: tuple[int, int]
    samples: int


# Table 4's 1-160 um effects to +-0.3 um: 0.05 mm pixels (4800 px over 240 mm), 512 samples (at 2400 px and 256
# samples the centroider is off by up to 0.01 px, 1 um: tipping.toml gave f eps_T 0.67 um off).  The bench's ratios
# need 0.05 %: 0.1 mm pixels and 64 samples give 0.012 %.
SETTINGS = {"aerial": Settings((4800, 4800), 512), "tipping": Settings((4800, 4800), 512),
            "bench": Settings((3200, 3200), 64)}
QUICK_SETTINGS = {"aerial": Settings((1200, 1200), 16), "tipping": Settings((1200, 1200), 16),
                  "bench": Settings((1600, 1600), 16)}

# The measurement of every collimator image: the least-squares fit of its exact pixel coverage, which has no
# centroid bias (docs/analysis.md: 0.0008 against 0.0012 px RMS on aerial_150mm at 4800 px, 512 samples).
METHOD = "fit"

# As printed (prismlab.report.paper_values): Table 4's beta -> (D_r mm, D_t mm); Fig. 4's f eps_T of curves 2-5; Fig. 3's.
PAPER_TABLE4 = {beta: row[:2] for beta, row in paper_values.TABLE4.items()}
PAPER_FIG4_F_EPS_T = paper_values.FIG4_F_EPS_T_MM
PAPER_F_EPS_T_TIPPING = paper_values.FIG3_F_EPS_T_MM


@dataclass(frozen=True)
class AerialPhotos:
    """The measured renders: curves[0] is aerial_150mm (curve 1, Table 4), curves[1:] the tipped cameras."""

    curves: tuple[AnalysisResult, ...]
    tipping: AnalysisResult
    bench: AnalysisResult
    settings: dict[str, Settings]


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


PHOTOGRAPH_COUNT = 7
"""Photographs ``photograph_all`` takes: aerial_150mm, curve2-curve5, tipping, bench."""


def photograph_all(out: Path, force: bool, quick: bool, shots: Shots | None = None) -> AerialPhotos:
    """Render and measure every aerial scene into ``out`` (curve scene files into ``out/scenes/``)."""
    settings = QUICK_SETTINGS if quick else SETTINGS

    def shoot(scene_path: Path, name: str, kind: str) -> AnalysisResult:
        s = settings[kind]
        return photograph(scene_path, out / name, force, s.samples, s.resolution, pngs=False, method=METHOD,
                          shots=shots)

    curves = [shoot(AERIAL_SCENE, "aerial_150mm", "aerial")]
    for k in range(2, 6):
        path = out / "scenes" / f"curve{k}.toml"
        write_text(path, reader.dumps_toml(curve_scene(k)))
        curves.append(shoot(path, f"curve{k}", "aerial"))
    return AerialPhotos(tuple(curves), shoot(TIPPING_SCENE, "tipping", "tipping"),
                        shoot(BENCH_SCENE, "bench", "bench"), settings)


# --------------------------------------------------------------------------- one definition, two sources


def _quantities(result: AnalysisResult, source: str) -> dict[str, dict[str, float]]:
    """Washer's quantities per label (mm) from the measured images or the exact trace's image centroids."""
    return result.analysis.measured if source == "measured" else result.analysis.exact


def _label(semidiagonal: str, beta_deg: float) -> str:
    return "0" if beta_deg == 0 else f"{semidiagonal}-{beta_deg:g}"


def _betas(result: AnalysisResult) -> list[float]:
    return sorted({t.beta_deg for t in result.analysis.scene.targets()})


def D_r_half(quantities: dict[str, dict[str, float]], beta_deg: float) -> float:
    """Table 4's D_r: half-difference of r_p - r_m along IV and III (the principal section)."""
    if beta_deg == 0:
        return 0.0
    return 0.5 * (quantities[_label("IV", beta_deg)]["D_r"] - quantities[_label("III", beta_deg)]["D_r"])


def D_t_across(quantities: dict[str, dict[str, float]], beta_deg: float) -> float:
    """Table 4's D_t: t(beta) - t(0) along I and II (across the principal section), their mean."""
    if beta_deg == 0:
        return 0.0
    return float(np.mean([quantities[_label(s, beta_deg)]["D_t"] for s in ("I", "II")]))


def diameter_D(quantities: dict[str, dict[str, float]], signed_beta_deg: float) -> float:
    """r_p - r_m on the diameter III-IV at signed beta (> 0 on IV, the apex side)."""
    if signed_beta_deg == 0:
        return 0.0
    return quantities[_label("IV" if signed_beta_deg > 0 else "III", abs(signed_beta_deg))]["D_r"]


def central_toward_apex_mm(result: AnalysisResult, source: str) -> float:
    """The deviated central image from the undeviated one (the principal point of autocollimation), toward IV."""
    a = result.analysis
    d = a.central_displacement_mm if source == "measured" else a.exact_central_displacement_mm
    return float(np.asarray(d) @ U_APEX)


def _um(x: float | None, y: float | None) -> float | None:
    return None if x is None or y is None else (x - y) * UM


# --------------------------------------------------------------------------- Table 4 and Figs. 1-2


TABLE4_COLUMNS = ("beta_deg", "D_r_measured_mm", "D_t_measured_mm", "D_r_exact_mm", "D_t_exact_mm",
                  "D_r_washer_mm", "D_t_washer_mm", "D_r_paper_mm", "D_t_paper_mm",
                  "D_r_error_um", "D_t_error_um")


def table4(result: AnalysisResult) -> Table:
    """Table 4 measured from the aerial_150mm photograph beside the exact trace, Washer and the paper."""
    model = {row[0]: row for row in mt.table4().rows}
    i_r, i_t = mt.TABLE4_COLUMNS.index("D_r_model_mm"), mt.TABLE4_COLUMNS.index("D_t_model_mm")
    m, e = _quantities(result, "measured"), _quantities(result, "exact")
    rows = []
    for beta in _betas(result):
        dr, dt, er, et = D_r_half(m, beta), D_t_across(m, beta), D_r_half(e, beta), D_t_across(e, beta)
        paper = PAPER_TABLE4.get(beta, (None, None))
        rows.append((beta, dr, dt, er, et, model[beta][i_r], model[beta][i_t], *paper, _um(dr, er), _um(dt, et)))
    digits = {c: 6 for c in TABLE4_COLUMNS}
    digits.update({"beta_deg": 1, "D_r_paper_mm": 3, "D_t_paper_mm": 3, "D_r_error_um": 3, "D_t_error_um": 3})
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
               "*_error_um: measured - exact, micrometres."),
    )


FIG12_COLUMNS = ("beta_deg", "f_tan_eps0_measured_mm", "f_tan_eps0_exact_mm", "f_eps0_washer_mm",
                 "eps_P_measured_arcmin", "eps_P_exact_arcmin", "eps_P_washer_arcmin",
                 "f_eps_T_measured_mm", "f_eps_T_exact_mm", "f_eps_T_washer_mm",
                 "eps_T_measured_arcmin", "eps_T_washer_arcmin")


def fig12(result: AnalysisResult) -> Table:
    """Figs. 1-2 from the measured D_r: eps_P (Eq. (6) inverted, Eq. (7)), the neutralizing eps_T (Eq. (3) with
    its 1/2), f eps_0 and f eps_T at every beta of the bank."""
    f = result.analysis.scene.image_distance_mm
    m, e = _quantities(result, "measured"), _quantities(result, "exact")
    fig1 = {row[0]: row for row in mt.fig1().rows}
    rows = []
    for beta_deg in _betas(result):
        if beta_deg == 0:
            continue
        beta = math.radians(beta_deg)
        ratio = w.eps_ratio(mt.N, beta)
        dm, de = D_r_half(m, beta_deg), D_r_half(e, beta_deg)
        fe0_m, fe0_e = w.f_tan_eps0_from_D_r(dm, mt.N, beta), w.f_tan_eps0_from_D_r(de, mt.N, beta)
        fT_m, fT_e = dm / math.tan(beta) ** 2, de / math.tan(beta) ** 2
        eps_T_w = w.eps_T_neutralizing(mt.ALPHA, mt.N, beta)
        exact_eps_P = fig1[beta_deg][3] if beta_deg in fig1 else None
        rows.append((beta_deg, fe0_m, fe0_e, mt.F_MM * w.eps_0(mt.ALPHA, mt.N),
                     math.atan(fe0_m / f) * ratio / w.ARCMIN, exact_eps_P, w.eps_P(mt.ALPHA, mt.N, beta) / w.ARCMIN,
                     fT_m, fT_e, mt.F_MM * eps_T_w, math.atan(fT_m / f) / w.ARCMIN, eps_T_w / w.ARCMIN))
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
               "D_r is 6 um in f eps_T there."),
    )


# --------------------------------------------------------------------------- Figs. 3-4: compensation by tipping


COMPENSATION_COLUMNS = ("curve", "beta_deg", "D_measured_mm", "D_exact_mm", "D_washer_mm", "error_um")


def _signed_betas(result: AnalysisResult) -> list[float]:
    pos = [b for b in _betas(result) if b > 0]
    return [-b for b in reversed(pos)] + pos


def compensation(curves: tuple[AnalysisResult, ...]) -> Table:
    """Fig. 4 measured: curves 1-5 over the diameter III-IV, D from each photograph's central image."""
    rows = []
    for k, result in enumerate(curves, start=1):
        m, e = _quantities(result, "measured"), _quantities(result, "exact")
        for beta in _signed_betas(result):
            dm, de = diameter_D(m, beta), diameter_D(e, beta)
            rows.append((k, beta, dm, de, mt.curve_D_model_mm(k, beta), _um(dm, de)))
    digits = {"beta_deg": 1, "D_measured_mm": 6, "D_exact_mm": 6, "D_washer_mm": 6, "error_um": 3}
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
               "error_um: measured - exact."),
    )


CENTRAL_COLUMNS = ("curve", "f_eps_T_washer_mm", "f_eps_T_paper_mm", "bar_measured_mm", "bar_exact_mm",
                   "central_from_principal_point_measured_mm", "central_from_principal_point_exact_mm")


def central_images(curves: tuple[AnalysisResult, ...]) -> Table:
    """Fig. 4's bar graph from the photographs: each curve's central image from curve 1's, toward the base."""
    c1 = {s: central_toward_apex_mm(curves[0], s) for s in ("measured", "exact")}
    rows = []
    for k, (result, eps_T) in enumerate(zip(curves, mt.fig4_eps_T()), start=1):
        cm, ce = central_toward_apex_mm(result, "measured"), central_toward_apex_mm(result, "exact")
        rows.append((k, mt.F_MM * eps_T, PAPER_FIG4_F_EPS_T.get(k), c1["measured"] - cm, c1["exact"] - ce, cm, ce))
    digits = {c: 5 for c in CENTRAL_COLUMNS}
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
    p_m, p_e = _quantities(curve1, "measured"), _quantities(curve1, "exact")
    t_m, t_e = _quantities(tipping, "measured"), _quantities(tipping, "exact")
    rows = []
    for beta in _signed_betas(curve1):
        dp_m, dp_e, dp_w = diameter_D(p_m, beta), diameter_D(p_e, beta), mt.curve_D_model_mm(1, beta)
        # the tipping scene tips toward IV; Fig. 3's tipping toward III imitates the prism: mirror beta
        dt_m, dt_e = diameter_D(t_m, -beta), diameter_D(t_e, -beta)
        b = math.radians(abs(beta))
        dt_w = w.D_T2(f, eps_T, b) if beta > 0 else w.D_T1(f, eps_T, b)
        rows.append((beta, dp_m, dp_e, dp_w, dt_m, dt_e, dt_w, dt_m - dp_m, dt_e - dp_e, dt_w - dp_w))
    columns = ("beta_deg", "D_P_measured_mm", "D_P_exact_mm", "D_P_washer_mm", "D_T_measured_mm", "D_T_exact_mm",
               "D_T_washer_mm", "D_T_minus_D_P_measured_mm", "D_T_minus_D_P_exact_mm", "D_T_minus_D_P_washer_mm")
    digits = {c: 6 for c in columns}
    digits["beta_deg"] = 1
    return Table(
        columns, tuple(rows), title="Fig. 3 measured: D_P of the 3' prism, D_T of the tipped camera, D_T - D_P",
        digits=digits,
        notes=("D_P from the aerial_150mm photograph; D_T from the tipping photograph (f tan eps_T = "
               f"{f * math.tan(eps_T):.4f} mm toward IV) read at -beta, which is the tipping toward III that "
               "imitates the prism (mirror symmetry); beta > 0 on IV.",
               "Washer: Eqs. (4)/(5) and Eqs. (1)/(2); the model figure's f eps_T is Eq. (3) halved at 45 deg, "
               "0.1625 mm, the scene's the paper's printed 0.162 mm."),
    )


# --------------------------------------------------------------------------- camera tipping alone, Eqs. (1)-(3)


TIPPING_COLUMNS = ("beta_deg", "D_T1_measured_mm", "D_T2_measured_mm", "D_T1_exact_mm", "D_T2_exact_mm",
                   "D_T1_washer_mm", "D_T2_washer_mm", "f_eps_T_measured_mm", "f_eps_T_exact_mm")


def f_eps_T_fit(rows: list[tuple[float, float, float]]) -> float:
    """Eq. (3) with its 1/2 fitted over beta: (D_T1 - D_T2)/2 = -f eps_T tan^2 beta, least squares."""
    num = sum(-(d1 - d2) / 2.0 * math.tan(math.radians(b)) ** 2 for b, d1, d2 in rows)
    den = sum(math.tan(math.radians(b)) ** 4 for b, _, _ in rows)
    return num / den


def tipping(result: AnalysisResult) -> tuple[Table, dict[str, float]]:
    """tipping.toml measured: D_T1 (IV, toward which the camera tips) and D_T2 (III) against Eqs. (1)-(2);
    f eps_T recovered by Eq. (3) with its 1/2 per beta and fitted over all."""
    scene = result.analysis.scene
    f, eps_T = scene.image_distance_mm, math.radians(scene.camera.tip_deg)
    m, e = _quantities(result, "measured"), _quantities(result, "exact")
    rows, fit_m, fit_e = [], [], []
    for beta in _betas(result):
        if beta == 0:
            continue
        b = math.radians(beta)
        d1m, d2m = diameter_D(m, beta), diameter_D(m, -beta)
        d1e, d2e = diameter_D(e, beta), diameter_D(e, -beta)
        t2 = math.tan(b) ** 2
        rows.append((beta, d1m, d2m, d1e, d2e, w.D_T1(f, eps_T, b), w.D_T2(f, eps_T, b),
                     -(d1m - d2m) / (2 * t2), -(d1e - d2e) / (2 * t2)))
        fit_m.append((beta, d1m, d2m))
        fit_e.append((beta, d1e, d2e))
    recovered = {"measured_mm": f_eps_T_fit(fit_m), "exact_mm": f_eps_T_fit(fit_e),
                 "scene_mm": f * math.tan(eps_T), "paper_mm": PAPER_F_EPS_T_TIPPING}
    recovered["error_um"] = (recovered["measured_mm"] - recovered["scene_mm"]) * UM
    digits = {c: 6 for c in TIPPING_COLUMNS}
    digits["beta_deg"] = 1
    table = Table(
        TIPPING_COLUMNS, tuple(rows),
        title="Camera tipping alone (scenes/tipping.toml): D_T1, D_T2 against Eqs. (1)-(2), f eps_T by Eq. (3)",
        digits=digits,
        notes=("D_T1 on IV, the side toward which the camera is tipped (Eq. (1)), D_T2 on III (Eq. (2)); "
               "D = r_p - r_m from the tipped photograph's central image.",
               "f_eps_T = -(D_T1 - D_T2) / (2 tan^2 beta): Eq. (3) with the 1/2 it lacks as printed.",
               f"Fitted over every beta (least squares, weights tan^4 beta): f eps_T = "
               f"{recovered['measured_mm']:.5f} mm measured, {recovered['exact_mm']:.5f} mm exact, "
               f"{recovered['scene_mm']:.5f} mm in the scene (the paper's 0.162 mm); measured - scene = "
               f"{recovered['error_um']:+.3f} um."),
    )
    return table, recovered


# --------------------------------------------------------------------------- Table 3 and Fig. 8: the optical bench


TABLE3_COLUMNS = ("beta_deg", "eps_t_over_eps0_measured", "eps_r_over_eps0_measured", "eps_r_over_eps_t_measured",
                  "eps_t_over_eps0_exact", "eps_r_over_eps0_exact", "eps_r_over_eps_t_exact", "sec_beta",
                  "eps_t_over_eps0_washer", "eps_r_over_eps0_washer",
                  "eps_t_over_eps0_paper", "eps_r_over_eps0_paper", "eps_r_over_eps_t_paper", "sec_beta_paper",
                  "worst_ratio_error_percent")


def measured_deviations(result: AnalysisResult) -> dict[float, tuple[float, float]]:
    """beta -> (eps_r, eps_t) rad from the measured deviated images, the undeviated central image (the
    principal point) as origin, the scene's focal length as the pinhole distance."""
    a = result.analysis
    scene = a.scene
    origin = distortion.to_mm(scene, a.before_positions()["0"])
    points = {label: tuple(distortion.to_mm(scene, xy) - origin) for label, xy in a.after_positions().items()}
    return mt.deviations_from_images(points, scene.image_distance_mm, scene.targets())


def table3(result: AnalysisResult) -> Table:
    """Table 3 photographed: eps_t/eps_0, eps_r/eps_0 and eps_r/eps_t of the 5.00 prism-dioptre prism."""
    measured = measured_deviations(result)
    exact = mt.table3_deviations(result.analysis.scene)
    m0, e0 = measured[0.0][1], exact[0.0][1]
    rows = []
    for beta, (er_m, et_m) in measured.items():
        er_e, et_e = exact[beta]
        b = math.radians(beta)
        ratio = w.eps_ratio(result.analysis.scene.prism.refractive_index, b)
        paper = paper_values.TABLE3.get(int(beta))
        pm = (et_m / m0, er_m / m0, er_m / et_m)
        pe = (et_e / e0, er_e / e0, er_e / et_e)
        worst = max(abs(x / y - 1.0) for x, y in zip(pm, pe)) * 100.0
        rows.append((beta, *pm, *pe, 1.0 / math.cos(b), ratio * math.cos(b), ratio,
                     *((paper[1], paper[2], paper[3], paper[4]) if paper else (None,) * 4), worst))
    digits = {c: 5 for c in TABLE3_COLUMNS}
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
               "|measured/exact - 1| of the three ratios."),
    )


def aerial_csvs(tables: dict[str, Table]) -> dict[str, str]:
    """file name -> CSV text of the aerial tables."""
    return {f"{name}.csv": t.to_csv() for name, t in tables.items()}


def worst(table: Table, column: str) -> float:
    """The largest |value| of a column (None skipped)."""
    return max(abs(v) for v in table.column(column) if v is not None)


def summary_numbers(tables: dict[str, Table], recovered: dict[str, float]) -> dict[str, Any]:
    """The goals of the aerial half, measured: worst errors in um and percent."""
    return {
        "table4_worst_um": max(worst(tables["table4"], "D_r_error_um"), worst(tables["table4"], "D_t_error_um")),
        "compensation_worst_um": worst(tables["compensation"], "error_um"),
        "table3_worst_percent": worst(tables["table3"], "worst_ratio_error_percent"),
        "tipping_f_eps_T_error_um": recovered["error_um"],
        "tipping_f_eps_T_measured_mm": recovered["measured_mm"],
    }


# --------------------------------------------------------------------------- the figures with measured points


def _col(table: Table, name: str) -> list[Any]:
    return table.column(name)


def figures(tables: dict[str, Table], bench: AnalysisResult) -> dict[str, bytes]:
    """fig1.png - fig4.png and fig8.png: the model curves with the photographs' measured points."""
    from . import model_figures as mf

    f12, f3, comp, central = tables["fig12"], tables["fig3"], tables["compensation"], tables["central_images"]
    b = _col(f12, "beta_deg")
    fig1 = mf.fig1_png(mt.fig1(), (
        ("eps_P: measured (Eq. 6 inverted)", b, _col(f12, "eps_P_measured_arcmin"), "x", 0),
        ("eps_T: measured (Eq. 3 with 1/2)", b, _col(f12, "eps_T_measured_arcmin"), "o", 1)))
    fig2 = mf.fig2_png(mt.fig2(), (
        ("f eps_0: measured", b, _col(f12, "f_tan_eps0_measured_mm"), "x", 0),
        ("f eps_T: measured", b, _col(f12, "f_eps_T_measured_mm"), "o", 1)))
    b3 = _col(f3, "beta_deg")
    fig3 = mf.fig3_png(mt.fig3(), (
        ("D_P: measured", b3, _col(f3, "D_P_measured_mm"), "x", 0),
        ("D_T: measured", b3, _col(f3, "D_T_measured_mm"), "o", 1),
        ("D_T - D_P: measured", b3, _col(f3, "D_T_minus_D_P_measured_mm"), "s", 2)))
    fig4_table, bars = mt.fig4_with_central_images()
    points = []
    for k in range(1, 6):
        rows = [r for r in comp.rows if r[0] == k]
        points.append(("measured (o), one colour per curve" if k == 1 else "_nolegend_", [r[1] for r in rows],
                       [r[2] for r in rows], "o", k - 1))
    fig4 = mf.fig4_png(fig4_table, bars, points, _col(central, "bar_measured_mm"))
    t3 = tables["table3"]
    fig8 = mf.fig8_png(
        _col(t3, "beta_deg"),
        {"eps_r": _col(t3, "eps_r_over_eps0_washer"), "eps_t": _col(t3, "eps_t_over_eps0_washer")},
        {"eps_r": _col(t3, "eps_r_over_eps0_exact"), "eps_t": _col(t3, "eps_t_over_eps0_exact")},
        {"eps_r": _col(t3, "eps_r_over_eps0_measured"), "eps_t": _col(t3, "eps_t_over_eps0_measured")},
        "Fig. 8: eps_r/eps_0 and eps_t/eps_0 of the 5.00 prism-dioptre prism, photographed on the bench")
    return {"fig1.png": fig1, "fig2.png": fig2, "fig3.png": fig3, "fig4.png": fig4, "fig8.png": fig8}


# --------------------------------------------------------------------------- the report's part


@dataclass(frozen=True)
class AerialPart:
    """The aerial half measured: its tables, CSV texts, PNGs, report lines and goal numbers."""

    tables: dict[str, Table]
    csvs: dict[str, str]
    pngs: dict[str, bytes]
    numbers: dict[str, Any]
    photos: AerialPhotos


def measure_all(photos: AerialPhotos) -> AerialPart:
    """Every aerial table and figure from the measured photographs."""
    curve1 = photos.curves[0]
    tip_table, recovered = tipping(photos.tipping)
    tables = {
        "table4": table4(curve1),
        "fig12": fig12(curve1),
        "fig3": fig3(curve1, photos.tipping),
        "compensation": compensation(photos.curves),
        "central_images": central_images(photos.curves),
        "tipping": tip_table,
        "table3": table3(photos.bench),
    }
    csvs = {f"{name}.csv": tables[name].to_csv() for name in ("table4", "compensation", "tipping", "table3")}
    csvs.update({"fig1_fig2.csv": tables["fig12"].to_csv(), "fig3.csv": tables["fig3"].to_csv(),
                 "fig4_central_images.csv": tables["central_images"].to_csv()})
    return AerialPart(tables, csvs, figures(tables, photos.bench), summary_numbers(tables, recovered), photos)


GOALS = (("Table 4: D_r, D_t measured - exact, worst over beta", "table4_worst_um", 0.3, "um"),
         ("Figs. 3-4: curves 1-5 measured - exact, worst", "compensation_worst_um", 0.3, "um"),
         ("tipping.toml: f eps_T recovered (Eq. 3 with 1/2) - 0.162 mm", "tipping_f_eps_T_error_um", 0.5, "um"),
         ("Table 3: ratios measured / exact - 1, worst", "table3_worst_percent", 0.05, "%"))


def goals_table(numbers: dict[str, Any]) -> Table:
    """The issue's accuracy goals against what the photographs gave."""
    rows = tuple((name, f"+-{limit:g} {unit}", abs(numbers[key]), "yes" if abs(numbers[key]) <= limit else "NO")
                 for name, key, limit, unit in GOALS)
    return Table(("quantity", "goal", "measured_worst", "met"), rows,
                 title="The aerial half's accuracy goals, measured from the photographs", digits={"measured_worst": 4})


def markdown(part: AerialPart) -> list[str]:
    """report.md's lines of the aerial half."""
    t = part.tables
    s = part.photos.settings
    lines = ["## Sec. 2 photographed: the aerial camera, Table 4, Figs. 1-4 and camera tipping", "",
             "Collimator-bank scenes rendered by Cycles with region rendering and measured from the pixels alone "
             f"(aerial_150mm and curves 2-5 at {s['aerial'].resolution[0]} x {s['aerial'].resolution[1]} px, "
             f"{s['aerial'].samples} samples; tipping at {s['tipping'].resolution[0]} px, {s['tipping'].samples} "
             f"samples; bench at {s['bench'].resolution[0]} px, {s['bench'].samples} samples). The *measured* "
             "columns come from the images, *exact* from the same definitions applied to the exact trace's image "
             "centroids, *washer* from his equations, *paper* as printed. Measured and exact differ by the "
             "measurement's error (hundredths of a micrometre, the fit of each image's exact pixel coverage); Washer and exact by his first-order "
             "formulas (under 0.02 um in Table 4, up to 0.9 um on the tipped curves 2-5, where Eqs. (1)-(2) drop "
             "terms in eps_T^2 and the prism and the tipping are added as if independent); the paper by its "
             "rounding to 0.001 mm.", "",
             goals_table(part.numbers).to_markdown(), "",
             t["table4"].to_markdown(), "", t["fig12"].to_markdown(), "",
             "![Fig. 1: eps_P and eps_T, measured points](fig1.png)", "",
             "*Fig. 1: eps_P (Eq. 7) and the neutralizing eps_T; crosses and circles measured from the photograph.*",
             "", "![Fig. 2: f eps_0 and f eps_T, measured points](fig2.png)", "",
             "*Fig. 2: the principal point (f eps_0) and the point of symmetry (f eps_T) from the principal point of "
             "autocollimation, measured points from Eq. (6) and Eq. (3) inverted.*", "",
             t["fig3"].to_markdown(), "", "![Fig. 3: D_P, D_T, D_T - D_P with measured points](fig3.png)", "",
             "*Fig. 3: D_P of the prism, D_T of the tipped camera, D_T - D_P; points from the photographs.*", "",
             t["compensation"].to_markdown(), "", t["central_images"].to_markdown(), "",
             "![Fig. 4: compensation by tipping, measured points](fig4.png)", "",
             "*Fig. 4: curves 1-5 and the central images; circles and open bars measured from the five "
             "photographs.*", "", t["tipping"].to_markdown(), ""]
    return lines


def table3_markdown(part: AerialPart) -> list[str]:
    """report.md's lines of Table 3 and Fig. 8 photographed."""
    return ["## Table 3 and Fig. 8 photographed: the 5.00 prism-dioptre prism on the optical bench", "",
            part.tables["table3"].to_markdown(), "",
            "![Fig. 8: eps_r/eps_0 and eps_t/eps_0, measured](fig8.png)", "",
            "*Fig. 8: eps_r/eps_0 (x) and eps_t/eps_0 (o) measured from the bench photograph, Washer solid, "
            "exact dashed.*", ""]
