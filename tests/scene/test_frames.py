"""prismlab.scene.frames and prismlab.optics.polygons: the conversions between frames, and the polygon helpers."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import prismlab
from prismlab.scene import frames
from prismlab.optics import polygons
from prismlab.scene.presets import PRESETS_DIR
from prismlab.scene import reader


@pytest.fixture(scope="module")
def scene():
    return reader.load(PRESETS_DIR / "fig6.toml")


def test_sensor_px_round_trip_with_seeded_random_points(scene):
    rng = np.random.default_rng(20261216)
    half = scene.camera.sensor_mm / 2
    xs, ys = rng.uniform(-half, half, 1000), rng.uniform(-half, half, 1000)
    x, y = frames.sensor_mm_to_px(scene, xs, ys)
    back = frames.px_to_sensor_mm(scene, x, y)
    assert np.max(np.abs(back[0] - xs)) < 1e-12 and np.max(np.abs(back[1] - ys)) < 1e-12
    px, py = rng.uniform(-0.5, 1999.5, 1000), rng.uniform(-0.5, 1999.5, 1000)
    again = frames.sensor_mm_to_px(scene, *frames.px_to_sensor_mm(scene, px, py))
    assert np.max(np.abs(again[0] - px)) < 1e-9 and np.max(np.abs(again[1] - py)) < 1e-9


def test_the_sensor_frame_is_y_up_and_the_pixel_frame_y_down(scene):
    p = scene.camera.pixel_pitch_mm
    assert scene.principal_point_px == frames.principal_point_px(2000, 2000) == (999.5, 999.5)
    assert frames.sensor_mm_to_px(scene, 0.0, 0.0) == (999.5, 999.5)
    x, y = frames.sensor_mm_to_px(scene, p, p)   # one pixel right and one up on the sensor
    assert (x, y) == pytest.approx((1000.5, 998.5), abs=1e-12)
    # the top-left pixel's centre is (0, 0); the frame's outer edges are half a pixel beyond the centres
    assert frames.px_to_sensor_mm(scene, 0.0, 0.0) == pytest.approx((-999.5 * p, 999.5 * p), abs=1e-12)
    assert frames.frame_extent_px(2000, 1000) == ((-0.5, 1999.5), (-0.5, 999.5))
    assert tuple(frames.up_to_down(0.6, 0.8)) == (0.6, -0.8)


def test_pixel_index_is_the_pixel_whose_square_holds_the_coordinate():
    coords = np.array([-0.5, -0.4999, 0.0, 0.4999, 0.5, 1.49, 1999.49])
    assert frames.pixel_index(coords).tolist() == [0, 0, 0, 0, 1, 1, 1999]


def test_normalized_coordinates_match_the_camera_matrix(scene):
    (fx, _, cx), (_, fy, cy), _ = scene.camera_matrix
    rng = np.random.default_rng(7)
    x, y = rng.uniform(0, 2000, 50), rng.uniform(0, 2000, 50)
    nx, ny = frames.px_to_normalized(x, y, fx, fy, cx, cy)
    # K (nx, ny, 1) gives the pixel back; in OpenCV's camera frame (y down) the direction is (nx, ny, 1)
    assert np.allclose(fx * nx + cx, x, atol=1e-9) and np.allclose(fy * ny + cy, y, atol=1e-9)
    sx, sy = frames.px_to_sensor_mm(scene, x, y)
    v = scene.image_distance_mm
    assert np.allclose(nx, sx / v, atol=1e-12) and np.allclose(ny, -sy / v, atol=1e-12)


@pytest.mark.parametrize("size", [(240, 200), (2000, 2000), (7, 5)])
def test_blender_border_selects_exactly_the_window_whether_blender_truncates_or_rounds(size):
    w, h = size
    rng = np.random.default_rng(w * h)
    for _ in range(200):
        x0, x1 = sorted(rng.integers(0, w, 2))
        y0, y1 = sorted(rng.integers(0, h, 2))
        min_x, max_x, min_y, max_y = frames.blender_border((int(x0), int(y0), int(x1), int(y1)), w, h)
        for to_int in (math.floor, round):
            # Blender's columns [min_x W, max_x W) and rows [min_y H, max_y H) counted from the bottom
            assert (to_int(min_x * w), to_int(max_x * w)) == (x0, x1 + 1)
            bottom, top = to_int(min_y * h), to_int(max_y * h)
            assert (h - top, h - 1 - bottom + 1) == (y0, y1 + 1)


def test_blender_rows_is_its_own_inverse_and_puts_the_bottom_row_first():
    frame = np.arange(24, dtype=np.float32).reshape(3, 2, 4)
    assert np.array_equal(frames.blender_rows(frame)[0], frame[-1])
    assert np.array_equal(frames.blender_rows(frames.blender_rows(frame)), frame)


def test_blender_sensor_keeps_the_pixels_square():
    scene = reader.from_dict({"camera": {"focal_length_mm": 90.9, "reduction": 1.97, "sensor_mm": 240.0,
                                       "resolution_px": [400, 300]},
                            "plate": {"pitch_mm": 12.7, "holes_per_semidiagonal": 3, "hole_diameter_mm": 3.175}})
    width, height = frames.blender_sensor_mm(scene)
    assert width == 240.0 and height == pytest.approx(180.0, abs=1e-12)
    assert width / 400 == pytest.approx(height / 300, rel=1e-15)


def test_pixel_convention_is_stated_once():
    # the convention's words stand in scene/frames.py alone; every other module takes them from there
    package = Path(prismlab.__file__).parent
    stating = sorted(str(p.relative_to(package)) for p in package.rglob("*.py")
                     if "top-left pixel centre" in p.read_text(encoding="utf-8"))
    assert stating == ["scene/frames.py"]


def test_the_stated_convention_is_the_one_the_conversions_use():
    # "pixel centres at integers, origin at the top-left pixel centre, x right, y down": a point at the top-left
    # pixel's centre is (0, 0); one pixel pitch right on the sensor is +1 in x, one pixel pitch up is -1 in y
    scene = reader.from_dict({"camera": {"focal_length_mm": 100.0, "reduction": 2.0, "sensor_mm": 40.0,
                                         "resolution_px": [400, 300]},
                              "plate": {"pitch_mm": 10.0, "holes_per_semidiagonal": 2, "hole_diameter_mm": 1.0}})
    p = scene.camera.pixel_pitch_mm
    half_w, half_h = 200 * p, 150 * p  # the sensor's half extent: the outer edges of the outer pixels
    x, y = frames.sensor_mm_to_px(scene, -half_w + p / 2, half_h - p / 2)  # the top-left pixel's centre
    assert (x, y) == pytest.approx((0.0, 0.0), abs=1e-9)
    x1, y1 = frames.sensor_mm_to_px(scene, -half_w + 1.5 * p, half_h - 1.5 * p)
    assert (x1, y1) == pytest.approx((1.0, 1.0), abs=1e-9)  # x right, y down
    assert frames.pixel_index(np.array([-0.5, 0.49, 0.5])).tolist() == [0.0, 0.0, 1.0]  # pixel i spans [i-0.5, i+0.5)
    assert frames.frame_extent_px(400, 300) == ((-0.5, 399.5), (-0.5, 299.5))
    assert "top-left pixel centre" in frames.PIXEL_CONVENTION and "y down" in frames.PIXEL_CONVENTION


# --------------------------------------------------------------------------- polygons


def _regular(n: int, r: float, centre=(0.0, 0.0), phase: float = 0.0) -> np.ndarray:
    t = phase + 2 * math.pi * np.arange(n) / n
    return np.column_stack([centre[0] + r * np.cos(t), centre[1] + r * np.sin(t)])


def test_polygon_area_and_centroid_of_seeded_random_polygons():
    rng = np.random.default_rng(3)
    for _ in range(50):
        n, r = int(rng.integers(3, 40)), float(rng.uniform(0.1, 100))
        c = rng.uniform(-1e3, 1e3, 2)
        poly = _regular(n, r, c, float(rng.uniform(0, 6)))
        assert polygons.polygon_area(poly) == pytest.approx(0.5 * n * r * r * math.sin(2 * math.pi / n), rel=1e-9)
        assert polygons.polygon_area(poly[::-1]) == pytest.approx(-polygons.polygon_area(poly), rel=1e-12)
        assert polygons.polygon_centroid(poly) == pytest.approx(tuple(c), abs=1e-9 * max(r, 1))
        assert polygons.polygon_area(polygons.counter_clockwise(poly[::-1])) > 0
    triangle = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 6.0]])
    assert polygons.polygon_centroid(triangle) == pytest.approx((1.0, 2.0), abs=1e-12)


def test_clip_convex_gives_the_overlap():
    a = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    b = a + 1.0
    overlap = polygons.clip_convex(a, b)
    assert polygons.polygon_area(overlap) == pytest.approx(1.0, abs=1e-12)
    assert polygons.polygon_centroid(overlap) == pytest.approx((1.5, 1.5), abs=1e-12)
    assert len(polygons.clip_convex(a, a + 5.0)) == 0
    disc, square = _regular(256, 1.0), np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    quarter = polygons.clip_convex(disc, square)
    assert polygons.polygon_area(quarter) == pytest.approx(polygons.polygon_area(disc) / 4, rel=1e-9)


@pytest.mark.parametrize("segments", [16, 64, 256])
def test_the_minimax_hole_polygon_departs_equally_outside_and_inside(segments):
    r = 1.5875
    rv = polygons.minimax_vertex_radius(r, segments)
    outside, inside = rv - r, r - rv * math.cos(math.pi / segments)   # at a vertex, at an edge's midpoint
    assert outside == pytest.approx(inside, rel=1e-9)
    assert outside == pytest.approx(r * math.tan(math.pi / (2 * segments)) ** 2, rel=1e-9)
    # minimax_segments inverts it: N segments depart by exactly the tolerance they were chosen for
    assert polygons.minimax_segments(r, outside) == pytest.approx(segments, rel=1e-9)
    poly = _regular(segments, rv)
    assert polygons.polygon_area(poly) == pytest.approx(math.pi * r * r, rel=2 * outside / r)
