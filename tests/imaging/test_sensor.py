"""The sensor model (Blender-free): PSFs that do not move centroids, the noise it promises, seeding, bounds."""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from prismlab.analysis.synthetic import paint_discs
from prismlab.imaging.sensor import Sensor, airy_first_zero_px, bessel_j1, blur, expose, exposure_rng, kernel_side_px, parse_sensor, png_bytes, psf_kernel
from prismlab.scene.errors import InputError
from prismlab.scene import reader

CENTRES = [(40.37, 52.81), (111.5, 40.25), (63.125, 117.9)]  # > 50 px apart: windows hold one blurred disc
RADIUS_PX = 4.3


def _centroids(image: np.ndarray, centres, half: int = 32) -> list[tuple[float, float]]:
    """Plain intensity centroid of a square window about each centre (no threshold, no clipping)."""
    out = []
    for cx, cy in centres:
        x0, y0 = int(round(cx)) - half, int(round(cy)) - half
        win = image[y0:y0 + 2 * half + 1, x0:x0 + 2 * half + 1]
        ys, xs = np.mgrid[y0:y0 + 2 * half + 1, x0:x0 + 2 * half + 1]
        out.append((float((win * xs).sum() / win.sum()), float((win * ys).sum() / win.sum())))
    return out


def test_bessel_j1_known_values():
    x = np.array([0.0, 1.0, 2.0, 3.8317059702075125, 10.0])
    expected = np.array([0.0, 0.44005058574493355, 0.5767248077568734, 0.0, 0.04347274616886144])
    assert np.allclose(bessel_j1(x), expected, atol=1e-12)


@pytest.mark.parametrize("sensor", [Sensor(psf="gaussian", psf_sigma_px=1.3),
                                    Sensor(psf="airy", f_number=16.0, wavelength_nm=600.0)])
def test_symmetric_psf_does_not_move_the_centroid_of_exact_coverage_discs(sensor):
    pitch_mm = 0.005  # the Airy pattern's first dark ring at 2.3 px
    kernel = psf_kernel(sensor, pitch_mm)
    assert kernel.shape[0] == kernel.shape[1] == kernel_side_px(sensor, pitch_mm) and kernel.shape[0] % 2 == 1
    assert kernel.sum() == pytest.approx(1.0, abs=1e-12)
    assert np.array_equal(kernel, kernel[::-1, ::-1]) and np.array_equal(kernel, kernel.T)
    image = paint_discs((160, 160), CENTRES, RADIUS_PX)
    sharp = _centroids(image, CENTRES)
    assert np.allclose(sharp, CENTRES, atol=0.01)  # pixel-centre weighting of exact coverage: close, not exact
    blurred = blur(image, kernel)
    assert blurred.sum() == pytest.approx(image.sum(), rel=1e-12)
    assert np.allclose(_centroids(blurred, CENTRES), sharp, atol=1e-9)  # the PSF moved nothing
    assert np.abs(blurred - image).max() > 0.1  # and it did blur


def test_gaussian_kernel_width_and_airy_ring():
    sensor = Sensor(psf="gaussian", psf_sigma_px=1.5)
    k = psf_kernel(sensor, 0.01)
    half = k.shape[0] // 2
    xs = np.arange(-half, half + 1)
    var_x = float((k.sum(axis=0) * xs**2).sum())
    assert var_x == pytest.approx(1.5**2 + 1.0 / 12.0, rel=1e-3)  # a Gaussian integrated over a pixel
    airy = Sensor(psf="airy", f_number=8.0, wavelength_nm=550.0)
    assert airy_first_zero_px(airy, 0.001) == pytest.approx(1.22 * 550e-6 * 8.0 / 0.001, rel=1e-3)


def test_noise_levels_and_quantization():
    sensor = Sensor(full_well_e=10000.0, fill=0.5, read_noise_e=20.0, bit_depth=12)
    flat = np.full((300, 300), 2.0)  # backlight level 2.0 everywhere: 5000 e per pixel
    dn = expose(flat, 2.0, sensor, 0.01, exposure_rng(1, 0, 0))
    assert dn.dtype == np.uint16 and dn.max() <= 4095
    g = sensor.gain_dn_per_e
    assert dn.mean() == pytest.approx(5000.0 * g + sensor.black_level_dn, abs=0.5)  # 5 sigma of the mean
    expected_var = g**2 * (5000.0 + 20.0**2) + 1.0 / 12.0
    assert dn.astype(float).var() == pytest.approx(expected_var, rel=0.03)
    dark = expose(np.zeros((300, 300)), 2.0, sensor, 0.01, exposure_rng(1, 0, 0))
    assert dark.astype(float).mean() == pytest.approx(sensor.black_level_dn, abs=0.05)  # the black level keeps noise unclipped
    saturated = expose(np.full((10, 10), 10.0), 2.0, sensor, 0.01, exposure_rng(1, 0, 0))
    assert saturated.max() == 4095  # clipped at 2^bit_depth - 1


def test_seeded_and_png_round_trip():
    image = paint_discs((64, 64), [(30.2, 31.7)], 5.0)
    sensor = Sensor(psf="gaussian", psf_sigma_px=0.7)
    a = expose(image, 1.0, sensor, 0.01, exposure_rng(7, 3, 1))
    b = expose(image, 1.0, sensor, 0.01, exposure_rng(7, 3, 1))
    c = expose(image, 1.0, sensor, 0.01, exposure_rng(7, 4, 1))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    back = cv2.imdecode(np.frombuffer(png_bytes(a), np.uint8), cv2.IMREAD_UNCHANGED)
    assert back.dtype == np.uint16 and np.array_equal(back, a)


@pytest.mark.parametrize("table, key", [({"psf": "box"}, "sensor.psf"), ({"bit_depth": 17}, "sensor.bit_depth"),
                                        ({"colour": 1}, "sensor.colour"), ({"full_well_e": -1}, "sensor.full_well_e"),
                                        ({"psf": "gaussian", "psf_sigma_px": 0}, "sensor.psf_sigma_px")])
def test_bad_sensor_tables_are_refused_naming_the_key(table, key):
    with pytest.raises(InputError, match=key.replace(".", r"\.")):
        parse_sensor(table, "sweep.toml: item 0001: ")


def test_analyzer_reads_sensor_pngs_estimating_background_and_noise(tmp_path):
    """A synthetic fig6 render folder (exact coverage at the exact centroid truth), through the sensor to PNGs:
    ``prismlab analyze --images png`` finds, labels and matches every target, with the black level and read noise
    estimated (its summary.json: the analysis measured once)."""
    import json

    from prismlab import cli
    from prismlab.analysis import synthetic
    from prismlab.optics import trace
    from prismlab.scene.presets import preset_path

    data = reader.load(preset_path("fig6")).to_dict()
    data["camera"]["resolution_px"] = [1000, 1000]
    scene = reader.from_dict(data, "fig6@1000")
    truth = trace.truth(scene)
    folder = synthetic.write_render_folder(tmp_path / "item", scene, [t.centroid_before for t in truth],
                                           [t.centroid_after for t in truth])
    sensor = Sensor(psf="gaussian", psf_sigma_px=1.0, full_well_e=20000.0, read_noise_e=50.0, bit_depth=12)
    from prismlab.studies.sweep_worker import write_sensor_images

    write_sensor_images(folder, scene, sensor, seed=1, index=0)
    assert cli.main(["analyze", str(folder), "--images", "png", "--no-figures"]) == 0
    summary = json.loads((folder / "summary.json").read_text())
    targets = summary["targets"]
    assert targets["found_before"] == targets["matched_after"] == targets["in_layout"] == len(scene.targets())
    b = summary["images"]["before"]
    assert summary["images"]["kind"] == "png" and b["file"].endswith(".png")
    assert b["background"] == pytest.approx(sensor.black_level_dn, abs=0.5)
    expected_noise = math.sqrt((sensor.gain_dn_per_e * 50.0) ** 2 + 1.0 / 12.0)
    assert b["noise"] == pytest.approx(expected_noise, rel=0.05)
    assert summary["error_vs_centroid_truth_px"]["after"]["rms_px"] < 0.03  # noise and blur: a small fraction of a px
