"""The footnote-1 fits recover the parameters of synthetic images made by their own models; Sec. 3's EFL."""
import math

import numpy as np
import pytest

from prismlab.analysis import lens_fits as F
from prismlab.analysis.opencv_fit import project
from prismlab.scene import frames
from prismlab.scene.reader import from_dict

SCENE = from_dict({"camera": {"focal_length_mm": 150.0, "sensor_mm": 240.0, "resolution_px": [2400, 2400]},
                   "collimators": {"angles_deg": [0, 7.5, 15, 22.5, 30, 37.5, 45], "diameter_arcmin": 20.0}})


def _before():
    targets = SCENE.targets()
    d = np.array([t.direction for t in targets])
    x, y = d[:, 0] / -d[:, 2] * 150.0, d[:, 1] / -d[:, 2] * 150.0
    return tuple(t.label for t in targets), np.column_stack(frames.sensor_mm_to_px(SCENE, x, y)), d


def test_thin_prism_fit_recovers_the_prism_and_the_lens():
    labels, before, d = _before()
    alpha, base = math.radians(3 / 60), math.radians(225.0)
    after = F._radial_image_px(SCENE, F.thin_prism_inward(d, alpha, base), 151.0, 0.02, -0.01, 0.003)
    fit = F.fit_thin_prism(SCENE, labels, before, after)
    p = fit.parameters
    assert p["apex_rad"] == pytest.approx(alpha, rel=1e-6)
    assert p["base_azimuth_deg"] == pytest.approx(225.0, abs=1e-5)
    assert p["principal_section_azimuth_deg"] == pytest.approx(45.0, abs=1e-5)
    assert p["eps0_arcmin"] == pytest.approx(1.5, rel=1e-4)  # Table 4's prism: eps_0 = alpha (n - 1)
    assert (p["f_mm"], p["k1"]) == (pytest.approx(151.0, rel=1e-9), pytest.approx(0.02, abs=1e-7))
    assert fit.rms_px < 1e-7
    # the radial fit cannot explain the prism: its residual is the asymmetric distortion
    assert F.fit_radial(SCENE, labels, before, after).rms_px > 100 * fit.rms_px + 0.1


def test_brown_conrady_fit_recovers_p1_p2():
    labels, before, _ = _before()
    (fx, _, cx), (_, fy, cy), _ = SCENE.camera_matrix
    normalized = np.column_stack(frames.px_to_normalized(before[:, 0], before[:, 1], fx, fy, cx, cy))
    after = project(normalized, 1.01 * fx, 1.01 * fx, cx + 1.5, cy - 0.7, np.array([0.01, -0.02, 3e-4, -2e-4, 0.005]))
    fit = F.fit_brown_conrady(SCENE, labels, before, after)
    p = fit.parameters
    assert (p["p1"], p["p2"]) == (pytest.approx(3e-4, rel=1e-6), pytest.approx(-2e-4, rel=1e-6))
    assert p["f_mm"] == pytest.approx(1.01 * 150.0, rel=1e-9)
    assert (p["cx_px"], p["cy_px"]) == (pytest.approx(cx + 1.5, abs=1e-6), pytest.approx(cy - 0.7, abs=1e-6))
    assert fit.rms_px < 1e-6


def test_turn_distortion_of_an_ideal_lens_and_of_a_tipped_camera():
    """An ideal lens of f' = 152 mm: EFL 152, no distortion; a camera tipped toward IV by eps: Eq. (1)-(2)'s
    asymmetric part, (D_T1 - D_T2)/2, to first order -f eps tan^2 beta."""
    labels, _, d = _before()
    after = F._radial_image_px(SCENE, d, 152.0, 0.0, 0.0, 0.0)
    turn = F.turn_distortion(SCENE, dict(zip(labels, map(tuple, after))))
    assert turn.efl_mm == pytest.approx(152.0, rel=1e-12)
    assert max(map(abs, turn.symmetric_mm + turn.asymmetric_mm)) < 1e-9
    eps = math.radians(0.01)
    k = np.array([math.sin(math.radians(45)), -math.cos(math.radians(45)), 0.0])
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    rot = np.eye(3) + math.sin(eps) * kx + (1 - math.cos(eps)) * kx @ kx  # camera -> world
    tipped = F._radial_image_px(SCENE, d @ rot, 150.0, 0.0, 0.0, 0.0)
    turn = F.turn_distortion(SCENE, dict(zip(labels, map(tuple, tipped))))
    for beta, asym in zip(turn.betas_deg, turn.asymmetric_mm):
        assert asym == pytest.approx(-150.0 * eps * math.tan(math.radians(beta)) ** 2, rel=2e-3)


def test_the_fits_uncertainty_and_the_residuals_noise_bias_against_a_monte_carlo():
    """Footnote 1's and Sec. 5's U (report.lens): each model refitted from the measured solution on the
    propagation's variants gives the prism's u, and rms_noise_bias how much the noise raises the residual RMS;
    both against 120 draws of fresh noise on the after images (sigma 0.003 px), within 15 % and 5 %."""
    from prismlab.analysis import uncertainty
    from prismlab.report.lens import rms_noise_bias, rms_noise_square

    labels, before, d = _before()
    alpha, base = math.radians(3 / 60), math.radians(225.0)
    after = F._radial_image_px(SCENE, F.thin_prism_inward(d, alpha, base), 151.0, 0.02, -0.01, 0.003)
    sigma = 0.003
    rng = np.random.default_rng(3)
    noisy = after + rng.normal(0.0, sigma, after.shape)
    fit = F.fit_thin_prism(SCENE, labels, before, noisy)
    # from a nearby fit's solution the refit converges to the cold fit's
    again = F.fit_thin_prism(SCENE, labels, before, noisy + 0.01, start=fit.solution)
    cold = F.fit_thin_prism(SCENE, labels, before, noisy + 0.01)
    assert again.parameters["prism_dioptres"] == pytest.approx(cold.parameters["prism_dioptres"], rel=1e-9)
    cov = {lab: (sigma ** 2, 0.0, sigma ** 2) for lab in labels}
    prop = uncertainty.propagation(labels, dict(zip(labels, map(tuple, before))), dict(zip(labels, map(tuple, noisy))),
                                   {lab: None for lab in labels}, cov)
    b, a = prop.stacked()
    fits = [F.fit_thin_prism(SCENE, labels, b[v], a[v], start=fit.solution) for v in range(len(a))]
    u = float(prop.u_of(np.array([f.parameters["prism_dioptres"] for f in fits])))
    grads = prop.gradients_of(np.array([f.residuals_px for f in fits]))
    s2 = rms_noise_square(grads)
    draws = [F.fit_thin_prism(SCENE, labels, before, after + rng.normal(0.0, sigma, after.shape), start=fit.solution)
             for _ in range(120)]
    spread = np.std([f.parameters["prism_dioptres"] for f in draws])
    assert u == pytest.approx(spread, rel=0.15)
    # the noise-free residual is ~0: the expected squared RMS is the noise's s^2 alone
    assert s2 == pytest.approx(np.mean([f.rms_px ** 2 for f in draws]), rel=0.05)
    bias = rms_noise_bias(fit.rms_px, grads)
    assert 0.0 < bias <= fit.rms_px and (fit.rms_px - bias) ** 2 == pytest.approx(max(fit.rms_px ** 2 - s2, 0.0))
