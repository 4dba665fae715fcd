"""Footnote 1, Sec. 3 and Sec. 5 of the paper photographed: a real lens element, decentred and turned.

* Footnote 1 (``decentered_lens``): the decentred element's photographs fitted
  with Washer's thin prism and with Brown-Conrady's decentering; the equivalent
  prism against Prentice's rule P = c F.
* Sec. 5: the residual after the prism fit against the asymmetric distortion
  it explains (the radial-only fit's residual), a number and a figure.
* Sec. 3 (``lens_tipping``): the element centred and turned -0.6, 0, +0.6 deg,
  the camera (element with it) turned -0.6 and +0.6 deg: the equivalent focal
  length and distortion per negative, and the asymmetric distortion of the lens
  turn against the camera turn, their ratio against the paper's 1/20.

Every number has the measured value (from the pixels, ``photos.measure``) and
the same definition applied to the exact trace's image centroids beside it.
Definitions: ``analysis.lens_fits`` and docs/model.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..analysis import lens_fits
from ..outputs.tables import Table
from ..scene.presets import preset_path
from ..scene.reader import from_dict, load
from . import plots
from .analysis_report import AnalysisResult

UM = 1000.0
TURN_DEG = 0.6
PAPER_RATIO = 1.0 / 20.0


# Sec. 3's negatives: name -> (what turns, signed angle in degrees about the axis normal to III-IV)
NEGATIVES = (("lens_minus", "lens", -TURN_DEG), ("lens_zero", "lens", 0.0), ("lens_plus", "lens", TURN_DEG),
             ("camera_minus", "camera", -TURN_DEG), ("camera_plus", "camera", TURN_DEG))


def negative_scene(kind: str, angle_deg: float):
    """``lens_tipping`` with the element (kind "lens") or the whole camera ("camera") turned by ``angle_deg``
    about the axis normal to III-IV (positive: toward IV, the preset's azimuth); the element is the scene's
    one optic (``[[optics]] kind = "lens"``)."""
    base = load(preset_path("lens_tipping"))
    data = base.to_dict()
    element = data["optics"][0]
    azimuth = element["tilt_azimuth_deg"]
    if angle_deg < 0:
        azimuth = (azimuth + 180.0) % 360.0
    element["tilt_deg"] = 0.0
    if kind == "lens":
        element["tilt_deg"], element["tilt_azimuth_deg"] = abs(angle_deg), azimuth
    else:
        data["camera"]["tip_deg"], data["camera"]["tip_azimuth_deg"] = abs(angle_deg), azimuth
    data["title"] = f"Sec. 3: the {kind} turned {angle_deg:+g} deg about the axis normal to III-IV"
    return from_dict(data, f"{kind}{angle_deg:+g}.toml")


# --------------------------------------------------------------------------- one definition, two sources


def _positions(result: AnalysisResult, source: str):
    """(labels, before px (N, 2), after px (N, 2)) of the matched targets, the centre first."""
    rows = [m for m in result.analysis.targets if m.before is not None and m.after is not None]
    rows.sort(key=lambda m: m.target.label != "0")
    if source == "measured":
        b, a = [m.before for m in rows], [m.after for m in rows]
    else:
        b, a = [m.true_before for m in rows], [m.true_after for m in rows]
    return tuple(m.target.label for m in rows), np.array(b, float), np.array(a, float)


def fits(result: AnalysisResult, source: str) -> dict[str, lens_fits.Fit]:
    scene = result.analysis.scene
    labels, b, a = _positions(result, source)
    return {name: fit(scene, labels, b, a) for name, fit in lens_fits.FITS.items()}


def fits_variants(result: AnalysisResult, fn, models: tuple[str, ...] = tuple(lens_fits.FITS)) -> np.ndarray:
    """fn({model: Fit}) on each of the photograph's propagation variants (positions moved along one noise
    source; ``Propagation.u_of`` and ``gradients_of`` read them): each of ``models`` refitted from the
    measured fit's solution (``lens_fits.START_ITERATIONS``)."""
    scene = result.analysis.scene
    labels, _, _ = _positions(result, "measured")
    measured = fits(result, "measured")

    def value(v):
        b = np.array([v.before[lab] for lab in labels], float)
        a = np.array([v.after[lab] for lab in labels], float)
        return fn({name: lens_fits.FITS[name](scene, labels, b, a, start=measured[name].solution)
                   for name in models})

    return np.array([np.asarray(value(v), float) for v in result.analysis.propagation.variants])


def rms_noise_square(residual_gradients: np.ndarray) -> float:
    """s^2, the pixels' noise's share of a fit's squared residual RMS (px^2): the sum over sources and points
    of |d residual / d source|^2 (``residual_gradients`` (sources, points, 2)) over the points."""
    return float(np.sum(residual_gradients ** 2)) / residual_gradients.shape[1]


def rms_noise_bias(rms: float, residual_gradients: np.ndarray) -> float:
    """How much the pixels' noise raises a fit's residual RMS (px): its expected square is the noise-free one's
    plus s^2 (``rms_noise_square``), so the noise-free RMS is about sqrt(RMS^2 - s^2).  An uncorrected known
    bias, counted in quadrature (RSSu) beside u."""
    return rms - math.sqrt(max(rms * rms - rms_noise_square(residual_gradients), 0.0))


# --------------------------------------------------------------------------- footnote 1 and Sec. 5


FOOTNOTE1_COLUMNS = ("quantity", "measured", "exact", "error", "unit")


def footnote1(result: AnalysisResult) -> tuple[Table, dict]:
    """The decentred element as a thin prism and as Brown-Conrady decentering, against Prentice's rule."""
    scene = result.analysis.scene
    lens = scene.part("lens")
    pitch_um = scene.camera.pixel_pitch_mm * UM
    m, e = fits(result, "measured"), fits(result, "exact")
    rows = []

    def row(name, fm, fe, unit, scale=1.0):
        rows.append((name, fm * scale, fe * scale, (fm - fe) * scale, unit))

    tp_m, tp_e = m["thin_prism"].parameters, e["thin_prism"].parameters
    row("thin prism: ε₀", tp_m["eps0_arcmin"], tp_e["eps0_arcmin"], "′")
    row("thin prism: equivalent prism 100 tan ε₀", tp_m["prism_dioptres"], tp_e["prism_dioptres"],
        "prism dioptres")
    row("thin prism: f′ tan ε₀", tp_m["f_tan_eps0_mm"], tp_e["f_tan_eps0_mm"], "mm")
    row("thin prism: principal-section azimuth (base)", tp_m["base_azimuth_deg"], tp_e["base_azimuth_deg"], "°")
    row("thin prism: f′", tp_m["f_mm"], tp_e["f_mm"], "mm")
    bc_m, bc_e = m["brown_conrady"].parameters, e["brown_conrady"].parameters
    for k in ("p1", "p2"):
        row(f"Brown–Conrady: {k} (OpenCV frame)", bc_m[k], bc_e[k], "1e-6", 1e6)
    row("Brown–Conrady: principal point shift x", bc_m["cx_px"] - scene.principal_point_px[0],
        bc_e["cx_px"] - scene.principal_point_px[0], "px")
    row("Brown–Conrady: principal point shift y", bc_m["cy_px"] - scene.principal_point_px[1],
        bc_e["cy_px"] - scene.principal_point_px[1], "px")
    for name in ("radial", "thin_prism", "brown_conrady"):
        row(f"residual RMS after the {name.replace('_', ' ')} fit", m[name].rms_px, e[name].rms_px, "µm", pitch_um)
    prentice = lens.prentice_prism_dioptres
    summary = {
        "prentice_prism_dioptres": prentice, "prentice_base_azimuth_deg": lens.prentice_base_azimuth_deg,
        "prism_dioptres_measured": tp_m["prism_dioptres"], "prism_dioptres_exact": tp_e["prism_dioptres"],
        "residual_thin_prism_um": {"measured": m["thin_prism"].rms_px * pitch_um,
                                   "exact": e["thin_prism"].rms_px * pitch_um},
        "residual_brown_conrady_um": {"measured": m["brown_conrady"].rms_px * pitch_um,
                                      "exact": e["brown_conrady"].rms_px * pitch_um},
        "asymmetric_um": {"measured": m["radial"].rms_px * pitch_um, "exact": e["radial"].rms_px * pitch_um},
    }
    # footnote 1's and Sec. 5's summary numbers with their standard uncertainties from the pixels; the residual
    # RMS also carries the noise's own share (a known bias, in quadrature)
    prop = result.analysis.propagation
    values = fits_variants(result, lambda f: np.concatenate([
        [f["thin_prism"].parameters["prism_dioptres"], f["thin_prism"].rms_px / f["radial"].rms_px],
        f["thin_prism"].residuals_px.ravel()]), ("radial", "thin_prism"))
    u_prism, u_left = prop.u_of(values[:, :2])
    residuals = prop.gradients_of(values[:, 2:])
    bias = rms_noise_bias(m["thin_prism"].rms_px, residuals.reshape(len(residuals), -1, 2)) / m["radial"].rms_px
    summary["prism_dioptres_measured_u"] = float(u_prism)
    summary["residual_over_asymmetric_measured_u"] = math.hypot(float(u_left), bias)
    summary["residual_over_asymmetric_noise_bias"] = bias
    notes = (
        f"Element: R1 = {lens.front_radius_mm:g} mm, R2 = {lens.back_radius_mm:g} mm, t = {lens.thickness_mm:g} mm, "
        f"n = {lens.refractive_index:g} (F = {lens.power_dioptres:.4f} D), {lens.distance_mm:g} mm before the lens "
        f"centre, decentred c = {lens.decentre_mm:.4f} mm toward {math.degrees(math.atan2(lens.decentre_y_mm, lens.decentre_x_mm)) % 360:.0f} deg.",
        f"Prentice's rule P = c F = {lens.decentre_mm / 10:.5f} cm x {lens.power_dioptres:.4f} D = {prentice:.5f} prism "
        f"dioptres, base toward {lens.prentice_base_azimuth_deg:.0f} deg; the thin-prism fit: "
        f"{tp_m['prism_dioptres']:.5f} measured, {tp_e['prism_dioptres']:.5f} exact "
        f"({100 * (tp_m['prism_dioptres'] / prentice - 1):+.2f} % and {100 * (tp_e['prism_dioptres'] / prentice - 1):+.2f} % from the rule).",
        "Fits (analysis.lens_fits): radial = the ideal lens f', k1, k2, k3 about the principal point; thin prism = "
        "the same behind Washer's thin prism of index 1.5 (eps_0, base azimuth); Brown-Conrady = OpenCV's "
        "k1, k2, k3, p1, p2 with f' and the principal point free. Least squares over every collimator image.",
        "The radial fit's residual is the asymmetric distortion; the thin-prism fit's residual is what a thin "
        "prism leaves of it (Sec. 5's 'small residual').",
        f"Measured from {result.folder} ({scene.camera.resolution_px[0]} px, {scene.render.samples} samples, "
        f"the {result.analysis.method} method); exact: the same fits to the exact trace's image centroids.",
    )
    return Table(FOOTNOTE1_COLUMNS, tuple(rows), title="Footnote 1: the decentred element as a thin prism "
                 "(Washer) and as decentering (Brown-Conrady), against Prentice's rule", places=5,
                 digits={"error": 5}, notes=notes), summary


def residual_png(result: AnalysisResult, mark: str = "") -> bytes:
    """Sec. 5's figure: the asymmetric distortion (radial fit's residual) and what the thin prism leaves."""
    plt = plots.pyplot()
    scene = result.analysis.scene
    pitch_um = scene.camera.pixel_pitch_mm * UM
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.8))
    m, e = fits(result, "measured"), fits(result, "exact")
    labels, b, _ = _positions(result, "measured")
    for ax, (fit, title) in zip(axes, ((m["radial"], "asymmetric distortion (radial fit's residual)"),
                                       (m["thin_prism"], "left by the thin prism, measured"),
                                       (e["thin_prism"], "left by the thin prism, exact trace"))):
        v = fit.residuals_px * pitch_um
        scale = np.max(np.hypot(*v.T)) or 1.0
        ax.quiver(b[:, 0], b[:, 1], v[:, 0], v[:, 1], angles="xy", scale_units="xy",
                  scale=scale / (0.08 * scene.camera.resolution_px[0]), color="k", width=0.004)
        w, h = scene.camera.resolution_px
        ax.set_xlim(-0.1 * w, 1.1 * w)  # the frame and room for the corners' arrows
        ax.set_ylim(1.1 * h, -0.1 * h)
        ax.set_aspect("equal")
        ax.set_title(f"{title}\nRMS {fit.rms_px * pitch_um:.3f} µm, longest arrow {scale:.3f} µm", fontsize=9)
        ax.set_xlabel("x px (OpenCV)")
    axes[0].set_ylabel("y px (OpenCV)")
    title = "Sec. 5: the decentred element's asymmetric distortion and its residual after the thin-prism fit"
    fig.suptitle(f"{title}\n{mark}" if mark else title, color="#b3261e" if mark else "black")
    return plots.png_bytes(fig)


# --------------------------------------------------------------------------- Sec. 3


SEC3_COLUMNS = ("negative", "turned", "angle_deg", "efl_measured_mm", "efl_exact_mm", "beta_deg",
                "D_symmetric_measured_mm", "D_symmetric_exact_mm", "D_asymmetric_measured_um",
                "D_asymmetric_exact_um", "D_asymmetric_error_um")


def _turn(result: AnalysisResult, source: str) -> lens_fits.TurnDistortion:
    rows = {m.target.label: (m.after if source == "measured" else m.true_after) for m in result.analysis.targets}
    return lens_fits.turn_distortion(result.analysis.scene, {k: v for k, v in rows.items() if v is not None})


def sec3(negatives: dict[str, AnalysisResult]) -> tuple[Table, Table, dict]:
    """Per negative: EFL, symmetric and asymmetric distortion; then lens turn against camera turn, per beta."""
    rows = []
    turns = {}
    for name, kind, angle in NEGATIVES:
        tm, te = _turn(negatives[name], "measured"), _turn(negatives[name], "exact")
        turns[name] = (tm, te)
        for i, beta in enumerate(tm.betas_deg):
            rows.append((name, kind, angle, tm.efl_mm, te.efl_mm, beta, tm.symmetric_mm[i], te.symmetric_mm[i],
                         tm.asymmetric_mm[i] * UM, te.asymmetric_mm[i] * UM,
                         (tm.asymmetric_mm[i] - te.asymmetric_mm[i]) * UM))
    per_negative = Table(SEC3_COLUMNS, tuple(rows), title="Sec. 3: equivalent focal length and distortion of each "
                         "negative, measured from the photographs", places=4,
                         digits={"angle_deg": 1, "beta_deg": 1, "D_asymmetric_measured_um": 3,
                                 "D_asymmetric_exact_um": 3, "D_asymmetric_error_um": 3},
                         notes=("EFL: mean r / tan beta of the images at the smallest beta (r from the central image); "
                                "D_symmetric = mean r over the row's semi-diagonals (III, IV) - EFL tan beta; "
                                "D_asymmetric = (r(IV) - r(III))/2 over the row III-IV, the principal section of "
                                "the turns.",))
    ratio_rows = []
    worst = {"measured": 0.0, "exact": 0.0}
    for i, beta in enumerate(turns["lens_plus"][0].betas_deg):
        vals = {}
        for source, k in (("measured", 0), ("exact", 1)):
            lens_turn = 0.5 * (turns["lens_plus"][k].asymmetric_mm[i] - turns["lens_minus"][k].asymmetric_mm[i])
            camera_turn = 0.5 * (turns["camera_plus"][k].asymmetric_mm[i] - turns["camera_minus"][k].asymmetric_mm[i])
            ratio = abs(lens_turn / camera_turn)
            worst[source] = max(worst[source], ratio)
            vals[source] = (lens_turn * UM, camera_turn * UM, ratio)
        ratio_rows.append((beta, *vals["measured"], *vals["exact"], PAPER_RATIO))
    ratio = Table(("beta_deg", "lens_turn_measured_um", "camera_turn_measured_um", "ratio_measured",
                   "lens_turn_exact_um", "camera_turn_exact_um", "ratio_exact", "paper_bound"),
                  tuple(ratio_rows), title="Sec. 3: asymmetric distortion of the 0.6 deg lens turn against the "
                  "0.6 deg camera turn", places=4, digits={"beta_deg": 1},
                  notes=("Each turn: half the difference of the +0.6 and -0.6 deg negatives' D_asymmetric (the "
                         "odd part in the angle); ratio = |lens turn| / |camera turn|; the paper: 'less than 1/20'.",
                         f"Largest ratio over beta: {worst['measured']:.4f} measured (1/{1 / worst['measured']:.1f}), "
                         f"{worst['exact']:.4f} exact (1/{1 / worst['exact']:.1f}); the paper's bound {PAPER_RATIO:.2f}."))
    return per_negative, ratio, {"worst_ratio_measured": worst["measured"], "worst_ratio_exact": worst["exact"],
                                 "worst_ratio_measured_u": _worst_ratio_u(negatives, turns)}


def _worst_ratio_u(negatives: dict[str, AnalysisResult], turns: dict) -> float:
    """The standard uncertainty of the largest measured |lens turn| / |camera turn| (at its beta), from the four
    negatives' pixels (independent renders, ``uncertainty.joint_u``)."""
    from ..analysis import uncertainty

    names = [name for name, _, _ in NEGATIVES]

    def ratios(t):
        lens_turn = 0.5 * (np.array(t["lens_plus"].asymmetric_mm) - np.array(t["lens_minus"].asymmetric_mm))
        camera_turn = 0.5 * (np.array(t["camera_plus"].asymmetric_mm) - np.array(t["camera_minus"].asymmetric_mm))
        return np.abs(lens_turn / camera_turn)

    i = int(np.argmax(ratios({name: turns[name][0] for name in names})))

    props = [negatives[name].analysis.propagation for name in names]

    def turn(name, v):
        return lens_fits.turn_distortion(negatives[name].analysis.scene, dict(v.after))

    base = {name: turn(name, p.variants[0]) for name, p in zip(names, props)}  # once: each variant moves one negative

    def fn(variants):
        t = {name: base[name] if v is p.variants[0] else turn(name, v) for name, v, p in zip(names, variants, props)}
        return ratios(t)[i]

    return uncertainty.joint_u(fn, props)
