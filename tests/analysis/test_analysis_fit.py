"""The ellipse-fit measurement (``analysis.fit``) on exact-coverage synthetic images (numpy only, no Blender)."""
from __future__ import annotations

import csv
import dataclasses
import json
import math
import tomllib

import numpy as np
import pytest

from conftest import SCENES
import small_scenes
from prismlab.render_folder import EXPOSURES
from prismlab import cli
from prismlab.analysis import coverage, fit, synthetic
from prismlab.analysis.blobs import find_blobs
from prismlab.analysis.measure import analyze_folder
from prismlab.optics import checks, trace
from prismlab.scene import model, reader

FIG6_RADIUS_PX = 3.175 / 2 * (90.9 * (1 + 1 / 1.97)) / (90.9 * 2.97) / 0.12


def _errors(blobs, centres):
    found = blobs.positions()
    assert len(found) == len(centres)
    d = np.hypot(*(found[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
    return d.min(axis=1)


def _measure(image, method):
    return fit.measure_targets(image, find_blobs(image, "synthetic"), method)


# --------------------------------------------------------------------------- exact coverage


def test_ellipse_coverage_is_exact():
    ys, xs = np.mgrid[0:40, 0:40].astype(float)
    # Axis-aligned: against the independent closed form of ``synthetic``.
    ref = np.zeros((40, 40))
    synthetic.paint_ellipse(ref, 19.37, 20.81, 7.3, 4.1)
    cover = coverage.ellipse_coverage(xs, ys, 19.37, 20.81, 7.3, 0.0, 4.1)
    assert np.abs(cover - ref).max() < 1e-12
    # Rotated: against exact polygon coverage of a 4000-gon on the ellipse (A = [[a11, 0], [a21, a22]]).
    a11, a21, a22 = 7.2, 1.3, 5.1
    t = 2 * np.pi * np.arange(4000) / 4000
    poly = np.column_stack([14.37 + a11 * np.cos(t), 15.71 + a21 * np.cos(t) + a22 * np.sin(t)])
    ref = np.zeros((40, 40))
    synthetic.paint_polygon(ref, poly)
    cover = coverage.ellipse_coverage(xs, ys, 14.37, 15.71, a11, a21, a22)
    assert np.abs(cover - ref).max() < 1e-5
    assert cover.sum() == pytest.approx(math.pi * a11 * a22, rel=1e-13)
    assert cover.min() >= -1e-14 and cover.max() <= 1 + 1e-14


def test_coverage_derivatives_match_finite_differences():
    ys, xs = np.mgrid[0:30, 0:30].astype(float)
    p = np.array([14.37, 15.71, 7.2, 1.3, 5.1])
    _, grad = coverage.ellipse_coverage(xs, ys, *p, derivatives=True)
    for j in range(5):
        h = 1e-6
        up, down = p.copy(), p.copy()
        up[j] += h
        down[j] -= h
        fd = (coverage.ellipse_coverage(xs, ys, *up) - coverage.ellipse_coverage(xs, ys, *down)) / (2 * h)
        assert np.abs(fd - grad[..., j]).max() < 1e-7


def test_polygon_coverage_is_exact():
    square = np.array([[10.2, 10.3], [12.7, 10.3], [12.7, 11.1], [10.2, 11.1]])
    image = np.zeros((20, 20))
    synthetic.paint_polygon(image, square[::-1])
    assert image[10, 10] == pytest.approx(0.3 * 0.2, abs=1e-14)
    assert image[11, 12] == pytest.approx(1.0 * 0.6, abs=1e-14)
    assert image.sum() == pytest.approx(2.5 * 0.8, abs=1e-13)


def _coverage_point_by_point(poly, xs0, xs1, ys0, ys1):
    """The reference: Green's theorem at every grid corner, every edge clipped to the quadrant directly."""
    X, Y = np.meshgrid(np.arange(xs0, xs1 + 1) - 0.5, np.arange(ys0, ys1 + 1) - 0.5)
    p, q = poly, np.roll(poly, -1, axis=0)
    F = np.zeros(X.shape)
    for (px, py), (qx, qy) in zip(p, q):
        dx, dy = qx - px, qy - py
        lo, hi = np.zeros(X.shape), np.ones(X.shape)
        for start, delta, bound in ((px, dx, X), (py, dy, Y)):  # t in [0, 1] with start + t delta < bound
            if delta == 0:
                hi = np.where(start >= bound, 0.0, hi)
            else:
                cut = (bound - start) / delta
                lo, hi = (np.maximum(lo, cut), hi) if delta < 0 else (lo, np.minimum(hi, cut))
        hi = np.maximum(hi, lo)
        F += dy * ((px - X) * (hi - lo) + dx * (hi * hi - lo * lo) / 2.0)
    sign = 1.0 if synthetic.polygon_area(poly) > 0 else -1.0
    return sign * (F[1:, 1:] - F[1:, :-1] - F[:-1, 1:] + F[:-1, :-1])


def test_polygon_coverage_equals_greens_theorem_point_by_point():
    rng = np.random.default_rng(5)
    for k in range(24):
        n = int(rng.integers(3, 200))
        t = np.sort(rng.uniform(0.0, 2.0 * np.pi, n))
        r = rng.uniform(2.0, 25.0, n) if k % 2 else np.full(n, 18.0)  # star-shaped, or convex
        poly = np.column_stack([40.3 + r * np.cos(t), 35.6 + r * np.sin(t)])
        if k % 3 == 0:
            poly = np.round(poly)  # vertices on pixel corners' lines: vertical and horizontal edges
        if k % 4 == 0:
            poly = poly[::-1]
        got = synthetic.polygon_coverage(poly, 5, 80, 3, 70)
        assert np.abs(got - _coverage_point_by_point(poly, 5, 80, 3, 70)).max() < 1e-11
        assert got.sum() == pytest.approx(abs(synthetic.polygon_area(poly)), abs=1e-9)


# --------------------------------------------------------------------------- bias over the grid


def test_fit_has_no_bias_over_hole_size_stretch_and_phase():
    """Diameters 4-40 px, stretch 1-1.3, the long axis along x and at 30 deg, 3 x 3 sub-pixel phases."""
    worst = {"centroid": 0.0, "fit": 0.0}
    for d in (4, 8, 13.4, 24, 40):
        for s in (1.0, 1.15, 1.3):
            for angle in ((0.0,) if s == 1.0 or d in (8, 24) else (0.0, 30.0)):
                image, centres = synthetic.ellipse_grid(d, s, angle, (0.0, 1 / 3, 2 / 3))
                for method in worst:
                    blobs, record = _measure(image, method)
                    worst[method] = max(worst[method], float(_errors(blobs, centres).max()))
                assert record["fitted"] == len(centres)
    assert worst["fit"] <= 0.0005
    # The plain centroid's pixelisation bias on the same grid (docs/analysis.md: 0.013 px worst, on 4-px holes).
    assert worst["centroid"] > 0.005


def test_fit_is_independent_of_level_background_and_neighbours():
    # Gaps of 3 px between the first two discs' edges: each window reaches into the neighbour's territory.
    image = np.zeros((80, 120))
    centres = np.array([(20.3, 30.1), (20.3 + 2 * FIG6_RADIUS_PX + 3.0, 30.4), (80.0, 50.7)])
    for cx, cy in centres:
        synthetic.paint_ellipse(image, cx, cy, FIG6_RADIUS_PX, level=3.7)
    image += 0.02
    image[50, 80 + 9] = 40.0      # a firefly inside the third window, 2 px off its disc
    found = find_blobs(image, "synthetic")
    assert len(found.blobs) == 4            # the firefly is a blob of its own
    fitted, record = fit.measure_targets(image, found, "fit")
    assert record["fitted"] >= 3
    big = dataclasses.replace(fitted, blobs=tuple(b for b in fitted.blobs if b.area_px > 10))
    assert _errors(big, centres).max() <= 0.0005
    fits = [f for f in fit.fit_ellipses(image, found) if f.area_px > 10]
    assert all(f.converged for f in fits)
    assert [f.level for f in fits] == pytest.approx([3.7] * 3, abs=1e-6)
    assert [f.background for f in fits] == pytest.approx([0.02] * 3, abs=1e-6)
    assert fits[0].semi_axes_px == pytest.approx((FIG6_RADIUS_PX, FIG6_RADIUS_PX), abs=1e-8)


def test_fit_under_sampling_and_sensor_noise_is_no_worse_than_the_centroid():
    rng = np.random.default_rng(3)
    clean = np.zeros((330, 330))
    centres = []
    for gy in range(40, 300, 40):
        for gx in range(40, 300, 40):
            c = (gx + rng.random(), gy + rng.random())
            synthetic.paint_ellipse(clean, *c, 1.2 * FIG6_RADIUS_PX, FIG6_RADIUS_PX)
            centres.append(c)
    centres = np.array(centres)
    for image in (rng.binomial(64, np.clip(clean, 0, 1)) / 64.0,     # edge pixels' sampling noise
                  clean + rng.normal(0.0, 0.02, clean.shape)):        # a sensor's noise everywhere
        centroid = _errors(find_blobs(image, "noisy"), centres)
        fitted, record = _measure(image, "fit")
        assert record["fitted"] == len(centres)
        err = _errors(fitted, centres)
        assert np.sqrt(np.mean(err**2)) <= 1.05 * np.sqrt(np.mean(centroid**2))


def test_fit_models_cycles_first_sample_through_the_pixel_centre():
    """A Cycles pixel of N samples is, in expectation, (1 - 1/N) x coverage + 1/N x [centre inside] (its
    first sample goes through the pixel centre): modelled, the fit is exact; ignored, it is biased."""
    assert fit.first_sample_weight({"engine": "CYCLES", "samples": 16}) == 1 / 16
    assert fit.first_sample_weight({"engine": "CYCLES"}) == 0.0
    assert fit.first_sample_weight({"engine": "EEVEE", "samples": 16}) == 0.0
    assert fit.first_sample_weight(None) == 0.0
    rng = np.random.default_rng(5)
    ys, xs = np.mgrid[0:200, 0:200].astype(float)
    w = 1 / 16
    image, centres = np.zeros((200, 200)), []
    for gy in range(25, 200, 50):
        for gx in range(25, 200, 50):
            c = (gx + rng.random(), gy + rng.random())
            a11, a21, a22 = 7.7, 1.9, 6.1                     # a 13-px hole stretched and skewed
            ux = (xs - c[0]) / a11
            centre_inside = np.hypot(ux, (ys - c[1] - a21 * ux) / a22) < 1.0
            image += (1 - w) * coverage.ellipse_coverage(xs, ys, *c, a11, a21, a22) + w * centre_inside
            centres.append(c)
    centres = np.array(centres)
    found = find_blobs(image, "synthetic")
    modelled, record = fit.measure_targets(image, found, "fit", first_sample=w)
    ignored, _ = fit.measure_targets(image, found, "fit")
    assert record["fitted"] == len(centres) and record["first_sample_weight"] == w
    assert _errors(modelled, centres).max() <= 1e-6
    assert _errors(ignored, centres).max() > 0.001


def test_unknown_method_is_refused():
    image = np.zeros((40, 40))
    synthetic.paint_ellipse(image, 20.0, 20.0, 5.0)
    with pytest.raises(ValueError, match="method"):
        _measure(image, "moments")


# --------------------------------------------------------------------------- exact images of real scenes


def _scene(text: str) -> model.Scene:
    return reader.from_dict(tomllib.loads(text), source="test")


@pytest.mark.parametrize("name, text", [
    ("tipped plate behind a prism", 'title = "t"\n' + small_scenes.PLATE),
    ("tipped collimators behind a prism", 'title = "t"\n' + small_scenes.COLLIMATORS
     + "[collimators]\nangles_deg = [0, 5, 10]\ndiameter_arcmin = 60.0\n"),
])
def test_fit_measures_the_centroid_truth_of_exact_outline_images(tmp_path, name, text):
    """The images of the trace's exact outlines (stretched and skewed by prism and tipping, not quite
    ellipses): the fitted centre is the centroid truth within 0.0005 px."""
    scene = _scene(text)
    folder = synthetic.write_outline_render_folder(tmp_path / "exact", scene)
    fitted = analyze_folder(folder, method="fit")
    centroid = analyze_folder(folder, method="centroid")
    for exposure in EXPOSURES:
        assert fitted.error(exposure).count == len(scene.targets())
        assert fitted.error(exposure).worst_px <= 0.0005
        assert centroid.error(exposure).worst_px > 3 * fitted.error(exposure).worst_px


def test_analyze_method_fit_end_to_end_on_fig6(tmp_path, capsys):
    scene = checks.load_scene(SCENES / "fig6.toml")
    folder = synthetic.write_outline_render_folder(tmp_path / "fig6", scene, scene_file="scenes/fig6.toml")
    # --no-figures: the figures are drawn from the analysis whatever its method (seconds each, not needed here)
    assert cli.main(["analyze", str(folder), "--method", "fit", "--strict", "--threshold", "0.0005", "--no-figures"]) == 0
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["method"] == "fit"
    assert summary["method_detail"]["after"]["fitted"] == 49
    assert summary["error_vs_centroid_truth_px"]["after"]["worst_px"] <= 0.0005
    with open(folder / "distortion.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert {r["method"] for r in rows} == {"fit"}
    for r in rows:
        if r["label"] != "0":
            assert float(r["D_r_mm"]) == pytest.approx(float(r["D_r_exact_mm"]), abs=0.0005 * 0.12 * 2)
    # The default stays the centroid, and says so.
    assert cli.main(["analyze", str(folder), "--no-figures"]) == 0
    assert json.loads((folder / "summary.json").read_text())["method"] == "centroid"
    capsys.readouterr()
    with pytest.raises(SystemExit) as info:
        cli.main(["analyze", str(folder), "--method", "moments"])
    assert info.value.code == 2
