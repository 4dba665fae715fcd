"""Boards and captures: object points as OpenCV takes them, the mesh's pattern, the exact corner truth against its
forward check and against the pinhole, the first-order thin prism against the exact trace, refusals."""
from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
import pytest

from board_scenes import board_scene, small
from prismlab import api
from prismlab.optics import opencv_prism, trace
from prismlab.optics.capture_regions import edge_pixels, white_pixels
from prismlab.optics.captures import board_points_px, capture_truth, forward_miss_px, pinhole_points_px, poses
from prismlab.optics.chessboard import Chessboard
from prismlab.scene.errors import SpecError


def test_object_points_are_opencvs_row_major_grid():
    board = Chessboard(9, 6, 20.0)
    pts = board.object_points()
    expected = np.zeros((54, 3))
    expected[:, :2] = np.mgrid[0:9, 0:6].T.reshape(-1, 2) * 20.0  # the OpenCV tutorial's objp
    assert np.array_equal(pts, expected)
    assert board.pattern_size == (9, 6)


def test_the_mesh_is_the_pattern_with_a_white_margin():
    board = Chessboard(9, 6, 20.0, margin_squares=1.0)
    verts, quads, material = board.mesh()
    assert len(quads) == (9 + 3) * (6 + 3) and verts[:, 2].max() == 0.0
    centres = verts[quads].mean(axis=1)[:, :2]
    assert np.array_equal(board.colour_at(centres), (material == 0).astype(int))  # WHITE = 0
    assert board.colour_at(np.array([[-10.0, -10.0]]))[0] == 0  # square (0, 0), before the first corner: black
    assert board.colour_at(np.array([[10.0, -10.0]]))[0] == 1
    assert board.colour_at(np.array([[-30.0, 50.0], [1000.0, 0.0]])).tolist() == [1, 0]  # margin; off the board
    assert (material == 1).sum() == 35  # black squares of 10 x 7


@pytest.mark.parametrize("preset", ["calib_chessboard", "calib_circles"])  # calib_charuco: test_charuco.py
def test_preset_corner_truth_passes_its_forward_check_to_1e_6_px(preset):
    scene = api.load_scene(preset)
    assert len(poses(scene)) == 24
    worst = 0.0
    for points, px, miss in capture_truth(scene):
        w, h = scene.camera.resolution_px
        assert px[:, 0].min() > 8 and px[:, 0].max() < w - 9 and px[:, 1].min() > 8 and px[:, 1].max() < h - 9
        worst = max(worst, float(miss.max()))
    assert worst < 1e-6


def test_without_a_prism_the_truth_is_opencvs_pinhole():
    scene = board_scene(small(prism=False))
    k = np.array(scene.camera_matrix)
    points = scene.target.object_points()
    for pose in poses(scene):
        exact = board_points_px(scene, points, pose)
        cv, _ = cv2.projectPoints(points, np.array(pose.rvec), np.array(pose.tvec_mm), k, np.zeros(5))
        assert np.abs(exact - cv.reshape(-1, 2)).max() < 1e-8
        assert np.abs(exact - pinhole_points_px(scene, points, pose)).max() < 1e-8


def test_a_miss_is_measured_in_pixels():
    scene = board_scene(small())
    points, pose = scene.target.object_points()[:5], poses(scene)[0]
    px = board_points_px(scene, points, pose)
    assert np.allclose(forward_miss_px(scene, px + [0.3, 0.0], points, pose), 0.3, rtol=1e-3)


def test_the_first_order_thin_prism_is_exact_to_second_order_in_the_apex():
    base = board_scene(small())
    g = np.linspace(-0.45, 0.45, 7)
    w_img = np.column_stack([a.ravel() for a in np.meshgrid(g, g)])
    errors = []
    for apex_deg in (1.0, 0.25):
        prism = dataclasses.replace(base.prism, apex_deg=apex_deg)
        scene = dataclasses.replace(base, optics=(prism,))
        v = scene.image_distance_mm
        _, d = trace._forward(scene, "after", np.column_stack([w_img[:, 0] * v, -w_img[:, 1] * v]))
        d = d * [1.0, -1.0, -1.0]
        w_obj = d[:, :2] / d[:, 2:3]
        first = opencv_prism.first_order_image(w_obj, prism.apex_rad, 1.5, prism.base_azimuth_deg)
        assert np.abs(w_img - w_obj).max() > 50 * np.abs(first - w_img).max()
        errors.append(np.abs(first - w_img).max())
    assert 12.0 < errors[0] / errors[1] < 20.0  # 16 for a second-order remainder


def test_predicted_coefficients_follow_the_base_and_the_offset():
    apex = math.radians(3.0)
    pred = opencv_prism.predicted_coefficients(apex, 1.5, 0.0)  # base toward +x
    a2 = (1.5 ** 2 - 1) / 3.0
    assert pred["s1"] == pytest.approx(-apex * a2) and pred["s3"] == pytest.approx(0.0, abs=1e-15)
    assert pred["p1"] == pred["p2"] == 0.0 and pred["eps0_rad"] == pytest.approx(apex * 0.5)
    shifted = opencv_prism.predicted_coefficients(apex, 1.5, 0.0, (0.01, -0.02))
    assert shifted["s1_plus_p2"] == pytest.approx(pred["s1"]) and shifted["p1"] == pytest.approx(-0.01)


def test_region_masks_cover_every_edge_and_fill_the_rest():
    scene = board_scene(small(count=1))
    pose = poses(scene)[0]
    edges, white = edge_pixels(scene, scene.target, pose), white_pixels(scene, scene.target, pose)
    corners = board_points_px(scene, scene.target.object_points(), pose)
    assert edges[np.rint(corners[:, 1]).astype(int), np.rint(corners[:, 0]).astype(int)].all()
    assert 0.02 < edges.mean() < 0.2 and white.sum() > 10 * edges.sum() / 4


@pytest.mark.parametrize("key, value, message", [
    ("count", 0, r"captures\.count: must be in \[1, 200\]"),
    ("count", 201, r"captures\.count: must be in \[1, 200\]"),
    ("tilt_deg", [40.0, 30.0], r"captures\.tilt_deg: must satisfy 0 <= lo <= hi <= 80"),
    ("distance_mm", [10.0, 12.0], r"captures: capture 0: no pose in 2000 draws"),
    ("poses", [{"rvec": [0, 0, 0], "tvec_mm": [0, 0, 400]}], r"captures\.poses: give either poses or count"),
])
def test_bad_captures_are_refused_naming_the_key(key, value, message):
    with pytest.raises(SpecError, match=message):
        board_scene(small(**{key: value}))


def test_bad_boards_and_oversized_renders_are_refused():
    data = small()
    data["board"]["kind"] = "checkers"
    with pytest.raises(SpecError, match=r"board\.kind: unknown target kind 'checkers'; the registered kinds of "
                       r"\[board\] are 'charuco', 'chessboard', 'circles'"):
        board_scene(data)
    data = small()
    data["camera"]["resolution_px"] = [4096, 4096]
    data["captures"]["count"] = 40
    with pytest.raises(SpecError, match=r"captures\.count: 40 captures of 4096x4096 px"):
        board_scene(data)
    data = small()
    data["captures"] = {"poses": [{"rvec": [0.0, 0.0, 0.0], "tvec_mm": [0.0, 0.0, 4.0]}]}
    with pytest.raises(SpecError, match=r"captures\.poses\[0\]: the board comes within"):
        board_scene(data)


def test_circle_grid_points_are_opencvs_asymmetric_grid_and_their_truth_is_the_image_centroid():
    from board_scenes import small_circles
    from prismlab.optics.circle_grid import Circles

    board = Circles(4, 11, 15.0, 10.0)
    expected = [((2 * j + i % 2) * 15.0, i * 15.0, 0.0) for i in range(11) for j in range(4)]  # calibrate.cpp's
    assert np.array_equal(board.object_points(), np.array(expected))
    assert board.colour_at(np.array([[0.0, 0.0], [4.9, 0.0], [5.1, 0.0], [15.0, 15.0], [7.5, 7.5]])).tolist() == [1, 1, 0, 1, 0]
    scene = board_scene(small_circles(count=2))
    for points, px, miss in capture_truth(scene):
        assert miss.max() < 1e-6
        centre = board_points_px(scene, points, poses(scene)[0])
        bias = np.linalg.norm(px - centre, axis=1)  # a tilted circle's image centroid is not its centre's image
        assert 1e-4 < bias.max() < 0.5
        break
    data = small_circles()
    data["board"]["diameter_mm"] = 22.0
    with pytest.raises(SpecError, match=r"board\.diameter_mm: circles overlap"):
        board_scene(data)
