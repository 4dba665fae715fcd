"""The exact trace: pinhole exactness, Snell's law, reversibility, Newton convergence, centroid truth."""
from __future__ import annotations

import csv
import dataclasses
import io
import math

import numpy as np
import pytest

from conftest import SCENES
from prismlab import cli
from prismlab.report import paper_values
from prismlab.optics import polygons
from prismlab.optics import checks, trace
from prismlab.analysis.truth import TRUTH_COLUMNS
from prismlab.scene import reader


@pytest.fixture(scope="module")
def fig6():
    return checks.load_scene(SCENES / "fig6.toml")


def _target(scene, label):
    return next(t for t in scene.targets() if t.label == label)


def test_pinhole_before_matches_central_projection_exactly(fig6):
    u, v, p = fig6.object_distance_mm, fig6.image_distance_mm, fig6.camera.pixel_pitch_mm
    w, h = fig6.camera.resolution_px
    for t in fig6.targets():
        x_mm, y_mm, _ = t.position_mm
        x, y = trace.image_point_px(fig6, t, "before")
        assert x == pytest.approx((w - 1) / 2 + v * x_mm / (u * p), abs=1e-9)
        assert y == pytest.approx((h - 1) / 2 - v * y_mm / (u * p), abs=1e-9)


def test_pinhole_centroid_of_a_circle_parallel_to_the_sensor_is_its_centre(fig6):
    for label in ("0", "I-18", "IV-15"):
        t = _target(fig6, label)
        assert trace.image_centroid_px(fig6, t, "before") == pytest.approx(trace.image_point_px(fig6, t, "before"), abs=1e-9)


def _rays_through_prism(scene, n=200, seed=1):
    rng = np.random.default_rng(seed)
    d = np.column_stack([rng.uniform(-0.7, 0.7, n), rng.uniform(-0.7, 0.7, n), -np.ones(n)])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    (p1, d1), (p2, d2) = scene.prism.surfaces(np.zeros_like(d), d)
    return d, (p1, p2, p2, d2)


def _check_snell(d_in, d_out, normal, n1, n2):
    normal = normal / np.linalg.norm(normal)
    sin_in = np.linalg.norm(np.cross(d_in, normal), axis=1)
    sin_out = np.linalg.norm(np.cross(d_out, normal), axis=1)
    assert np.allclose(n1 * sin_in, n2 * sin_out, atol=1e-13)
    # incident ray, refracted ray and the normal are coplanar
    assert np.allclose(np.einsum("ij,ij->i", np.cross(d_in, normal), d_out), 0.0, atol=1e-13)


def test_trace_obeys_snells_law_at_both_faces(fig6):
    prism = fig6.prism
    d, (p1, p2, _, d2) = _rays_through_prism(fig6)
    inside = (p2 - p1) / np.linalg.norm(p2 - p1, axis=1, keepdims=True)
    n = prism.refractive_index
    _check_snell(d, inside, np.array([0.0, 0.0, 1.0]), 1.0, n)
    _check_snell(inside, d2, prism.second_face_normal(), n, 1.0)
    # the hit points lie on the faces
    assert np.allclose(p1[:, 2], -prism.distance_mm, atol=1e-12)
    assert np.allclose(p2[:, 2], prism.second_face_z(p2[:, 0], p2[:, 1]), atol=1e-12)


def test_trace_is_reversible(fig6):
    """A ray sent back from where the outgoing ray ends returns through the prism to the lens centre."""
    prism = fig6.prism
    d, (p1, p2, _, d2) = _rays_through_prism(fig6)
    n = prism.refractive_index
    far = p2 + 250.0 * d2
    back = -d2
    # back through the second face (from far to p2), then the first face
    inside = trace.refract(back, prism.second_face_normal(), 1.0, n)
    s = (-prism.distance_mm - p2[:, 2:3]) / inside[:, 2:3]
    q1 = p2 + s * inside
    assert np.allclose(q1, p1, atol=1e-10)
    out = trace.refract(inside, np.array([0.0, 0.0, 1.0]), n, 1.0)
    assert np.allclose(out, -d, atol=1e-13)
    assert np.allclose(far - 250.0 * d2, p2)


def test_newton_inversion_converges_to_1e_9_px(fig6):
    labels = [t.label for t in fig6.targets()]
    object_xy = np.array([t.position_mm[:2] for t in fig6.targets()])
    plate = trace.PlaneZ(-fig6.object_distance_mm)
    s = trace._solve(fig6, "after", object_xy, plate)
    landed = plate.land(*trace._forward(fig6, "after", s))
    # a residual on the plate, mapped back to the image by the magnification v/u, in px
    residual_px = np.abs(landed - object_xy).max() * fig6.image_distance_mm / fig6.object_distance_mm
    residual_px /= fig6.camera.pixel_pitch_mm
    assert residual_px < 1e-9, labels


def test_centroid_truth_converges_with_outline_points(fig6):
    t = _target(fig6, "IV-18")
    coarse = trace.image_centroid_px(fig6, t, "after", 256)
    fine = trace.image_centroid_px(fig6, t, "after", 4096)
    assert coarse == pytest.approx(fine, abs=1e-6)
    # and it differs measurably from the point truth through the prism
    point = trace.image_point_px(fig6, t, "after")
    assert math.dist(point, fine) > 1e-3


def test_prism_deviates_the_central_image_toward_the_apex(fig6):
    """Base toward III: light bends toward the base, so the image moves toward IV by about v tan(eps0)."""
    c = _target(fig6, "0")
    x, y = trace.image_point_mm(fig6, c, "after")
    assert x > 0 and y > 0 and x == pytest.approx(y, abs=1e-12)
    # Table 2: the deviated central image lies 6.40 mm from the undeviated one
    assert math.hypot(x, y) == pytest.approx(paper_values.TABLE2["0"][1], abs=0.005)


def test_thick_plate_vignettes_off_axis_holes_toward_the_centre(fig6):
    thick = dataclasses.replace(fig6, target=dataclasses.replace(fig6.plate, thickness_mm=1.0))
    t = _target(thick, "IV-18")
    thin_poly = trace.image_outline_px(fig6, t, "before")
    thick_poly = trace.image_outline_px(thick, t, "before")
    assert abs(polygons.polygon_area(thick_poly)) < abs(polygons.polygon_area(thin_poly))
    cx, cy = trace.image_centroid_px(thick, t, "before")
    px, py = trace.image_point_px(fig6, t, "before")
    # IV points to +x, -y in pixels; the back rim is seen nearer the centre
    assert cx < px and cy > py
    centre = _target(thick, "0")
    assert trace.image_centroid_px(thick, centre, "before") == pytest.approx((999.5, 999.5), abs=1e-9)


def test_camera_tipping_matches_exact_tipping_formula():
    """r = f[tan(beta - eps) + tan eps] on the side toward which the axis tilts (Eq. 1, exact form)."""
    scene = checks.load_scene(SCENES / "tipping.toml")
    f = scene.image_distance_mm
    eps = math.radians(scene.camera.tip_deg)
    c = trace.image_point_mm(scene, _target(scene, "0"), "after")
    assert math.hypot(*c) == pytest.approx(f * math.tan(eps), abs=1e-9)
    for label, sign in (("IV-45", -1), ("III-45", +1)):
        t = _target(scene, label)
        x, y = trace.image_point_mm(scene, t, "after")
        r = math.hypot(x - c[0], y - c[1])
        beta = math.radians(t.beta_deg)
        expected = f * (math.tan(beta + sign * eps) - sign * math.tan(eps))
        assert r == pytest.approx(expected, abs=1e-9)


def test_collimator_image_is_at_f_tan_beta_without_prism():
    scene = checks.load_scene(SCENES / "aerial_150mm.toml")
    for t in scene.targets():
        x, y = trace.image_point_mm(scene, t, "before")
        assert math.hypot(x, y) == pytest.approx(150.0 * math.tan(math.radians(t.beta_deg)), abs=1e-9)


def test_truth_cli_writes_one_row_per_target(capsys):
    assert cli.main(["truth", str(SCENES / "fig6.toml"), "--format", "csv"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    scene = reader.load(SCENES / "fig6.toml")
    assert [r["label"] for r in rows] == [t.label for t in scene.targets()]
    assert list(rows[0]) == list(TRUTH_COLUMNS)
    iv15 = next(r for r in rows if r["label"] == "IV-15")
    assert float(iv15["beta_deg"]) == pytest.approx(35.2, abs=0.1)  # Table 1: 35.1
    assert float(iv15["x_point_after"]) > float(iv15["x_point_before"])


def _per_probe_forward(forward):
    """``trace._forward`` as the Newton step called it before its probes were batched: a call of 5N rows
    (N >= 2: the point and its four central-difference probes) traced as five calls of N rows."""
    def split(scene, exposure, sensor_mm):
        n = len(sensor_mm)
        if n < 10 or n % 5:
            return forward(scene, exposure, sensor_mm)
        parts = [forward(scene, exposure, q) for q in np.split(sensor_mm, 5)]
        return np.concatenate([o for o, _ in parts]), np.concatenate([d for _, d in parts])
    return split


@pytest.mark.parametrize("preset, changes", [
    ("fig6", {}), ("fig6", {"camera.tip_deg": 0.5, "camera.tip_azimuth_deg": 137.0}),
    ("aerial_150mm", {}), ("lens_tipping", {}), ("fig9", {"prism.base_azimuth_deg": 45.0})])
def test_newton_probes_traced_together_give_the_per_probe_solves_bit_for_bit(preset, changes, monkeypatch):
    # one forward trace of 5N rows per Newton step instead of five of N: each ray is its own, so the points,
    # outlines and truth must not move in the last bit (a BLAS whose kernel depends on the row count would)
    from prismlab.scene import presets

    scene = reader.with_changes(reader.load(presets.preset_path(preset)), changes)
    targets = scene.targets()
    batched_calls = []
    forward = trace._forward
    monkeypatch.setattr(trace, "_forward", lambda s, e, m: batched_calls.append(len(m)) or forward(s, e, m))

    def solve():
        out = []
        for exposure in trace.EXPOSURES:
            out.append(np.array(trace.image_points_px(scene, targets, exposure)))
            out.append(np.array(trace.image_point_px(scene, targets[0], exposure)))
            out.extend(o for o in trace.image_outlines_px(scene, targets, exposure, 32) if o is not None)
        out.append(np.array([[t.point_after, t.centroid_after] for t in trace._truth(scene, 32)]))
        return out

    batched = solve()
    assert max(batched_calls) >= 5 * len(targets)  # the batched path ran (the probes of all features at once)
    monkeypatch.setattr(trace, "_forward", _per_probe_forward(forward))
    per_probe = solve()
    assert len(batched) == len(per_probe)
    for a, b in zip(batched, per_probe):
        assert a.dtype == b.dtype == np.float64 and np.array_equal(a.view(np.uint64), b.view(np.uint64))
