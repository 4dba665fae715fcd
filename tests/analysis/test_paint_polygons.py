"""The one-pass painter (``synthetic.paint_polygons``) against the per-polygon painter (``paint_polygon``), and
the board outlines traced in one solve (``capture_regions.white_regions_px``) against each traced alone."""
from __future__ import annotations

import numpy as np

from board_scenes import board_scene, small_charuco
from prismlab.analysis.synthetic import paint_polygon, paint_polygons
from prismlab.analysis.synthetic_captures import paint_capture
from prismlab.optics.capture_regions import rectangle_outline_px, white_regions_px
from prismlab.optics.captures import poses

EPS = np.finfo(float).eps


def _per_polygon(shape, polys, levels) -> np.ndarray:
    image = np.zeros(shape)
    for poly, level in zip(polys, levels):
        paint_polygon(image, poly, level)
    return image


def test_random_polygons_are_painted_as_one_by_one():
    """200 star-shaped polygons of either orientation and level in (-2, 2), overlapping and partly outside the
    image, and two squares with vertices on pixel centres and on pixel sides: equal to 1e-12 per pixel."""
    rng = np.random.default_rng(1)
    polys, levels = [], []
    for _ in range(200):
        n = int(rng.integers(3, 40))
        angle = np.sort(rng.uniform(0.0, 2 * np.pi, n))
        radius = rng.uniform(0.3, 15.0) * rng.uniform(0.5, 1.0, n)
        poly = rng.uniform(-10.0, 70.0, 2) + np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
        polys.append(poly if rng.random() < 0.5 else poly[::-1])
        levels.append(float(rng.uniform(-2.0, 2.0)))
    polys += [np.array([[3.0, 2.0], [10.0, 2.0], [10.0, 9.0], [3.0, 9.0]]),
              np.array([[3.5, 2.5], [10.5, 2.5], [10.5, 9.5], [3.5, 9.5]])[::-1]]
    levels += [1.0, 0.5]
    new = np.zeros((50, 60))
    paint_polygons(new, polys, levels)
    old = _per_polygon(new.shape, polys, levels)
    assert np.abs(new - old).max() < 1e-12
    assert np.abs(new).max() > 1.0  # the polygons do overlap and lie in the image
    square = np.zeros((12, 12))
    paint_polygons(square, polys[-2:-1], [1.0])
    assert np.array_equal(square[3:9, 4:10] == 1.0, np.ones((6, 6), bool))  # whole pixels exactly
    assert square.sum() == 49.0


def test_a_charuco_capture_is_painted_as_by_the_per_polygon_painter():
    """One capture of a small ChArUco board through the prism (its margin's outline and 300-odd black cells,
    each traced at 64 points): the outlines traced in one solve are bit for bit each traced alone; the one-pass
    painting equals the per-polygon painter's to 1e-12 on the black cells, and on the board's outline to that
    painter's own rounding (its quadrant areas cancel: eps times its box's area); where that painter gives a
    whole pixel of one colour, the one-pass painter gives it to 1e-14."""
    data = small_charuco(count=1)
    data["board"].update(cols=4, rows=3)
    scene = board_scene(data)
    pose = poses(scene)[0]
    outline, black = white_regions_px(scene, scene.target, pose)
    rectangles = scene.target.black_rectangles_mm()
    assert len(black) == len(rectangles) > 300
    assert np.array_equal(outline, rectangle_outline_px(scene, pose, *scene.target.extent_mm()))
    for k in range(0, len(black), 37):
        assert np.array_equal(black[k], rectangle_outline_px(scene, pose, *rectangles[k]))
    w, h = scene.camera.resolution_px
    new_black, new_outline = np.zeros((h, w)), np.zeros((h, w))
    paint_polygons(new_black, black, [-1.0] * len(black))
    paint_polygons(new_outline, [outline], [1.0])
    old_black = _per_polygon((h, w), black, [-1.0] * len(black))
    assert np.abs(new_black - old_black).max() < 1e-12
    box = np.ptp(outline, axis=0).prod()
    tol = 1e-12 + 4 * EPS * box
    old_outline = _per_polygon((h, w), [outline], [1.0])
    assert np.abs(new_outline - old_outline).max() < tol < 1e-10
    old = np.clip(old_outline + old_black, 0.0, 1.0)
    new = paint_capture(scene, pose)
    assert np.abs(new - old).max() < tol
    whole = np.minimum(old, 1.0 - old) < 1e-9
    assert 0.5 < whole.mean() < 1.0 and (old[whole] > 0.5).any() and (old[whole] < 0.5).any()
    assert np.minimum(np.abs(new[whole]), np.abs(1.0 - new[whole])).max() < 1e-14
