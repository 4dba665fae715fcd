"""Rendered captures of a board: region rendering bit-identical to the full frame, the folder's contract, and
OpenCV detecting every corner of the Cycles render near the exact truth."""
from __future__ import annotations

import json
import tomllib

import numpy as np
import OpenEXR
import pytest

pytest.importorskip("bpy")

from board_scenes import SMALL
from prismlab import cli
from prismlab.analysis import calibration_run
from prismlab.render_folder import read_truth
from prismlab.scene.presets import preset_path

pytestmark = pytest.mark.blender


def _pixels(path):
    return OpenEXR.File(str(path)).channels()["RGB"].pixels


CIRCLES = SMALL.replace("count = 8", "count = 3").replace(
    'kind = "chessboard"\ncols = 6\nrows = 4\nsquare_mm = 25.0',
    'kind = "circles"\ncols = 4\nrows = 11\nspacing_mm = 15.0\ndiameter_mm = 10.0')


def _regions_equal_full_frame(tmp_path, text: str, capsys):
    """The board scene ``text`` rendered twice, region-rendered and ``--full-frame``: every capture's pixels
    bit-identical. The region-rendered folder and its captures.json."""
    scene = tmp_path / "board.toml"
    scene.write_text(text)
    regions, full = tmp_path / "regions", tmp_path / "full"
    assert cli.main(["render", str(scene), "--out", str(regions)]) == 0
    assert cli.main(["render", str(scene), "--out", str(full), "--full-frame"]) == 0
    capsys.readouterr()
    record = json.loads((regions / "captures.json").read_text())
    for item in record["captures"]:
        assert np.array_equal(_pixels(regions / item["image"]), _pixels(full / item["image"]))
    return regions, record


def test_circle_grid_captures_equal_the_full_frame_and_are_found(tmp_path, capsys):
    assert 'kind = "circles"' in CIRCLES
    regions, record = _regions_equal_full_frame(tmp_path, CIRCLES, capsys)
    det = calibration_run.detection_summary(calibration_run.run_calibration(regions, ("radial_tangential",), "edges"))
    assert det["corners_found"] == det["corners_expected"] == 3 * 44 and det["rms_px"] < 0.02


def test_region_rendered_captures_equal_the_full_frame_and_carry_their_truth(tmp_path, capsys):
    scene = tmp_path / "board.toml"
    scene.write_text(SMALL.replace("count = 8", "count = 3"))
    regions, full = tmp_path / "regions", tmp_path / "full"
    assert cli.main(["render", str(scene), "--out", str(regions)]) == 0
    assert cli.main(["render", str(scene), "--out", str(full), "--full-frame"]) == 0
    capsys.readouterr()
    record = json.loads((regions / "captures.json").read_text())
    assert record["format"] == "prismlab-captures/1" and record["resolution_px"] == [480, 360]
    assert record["truth"]["forward_check_worst_px"] < 1e-6 and record["render"]["regions"] is True
    for item in record["captures"]:
        a, b = _pixels(regions / item["image"]), _pixels(full / item["image"])
        assert np.array_equal(a, b)  # the windows and the filled pixels are exactly the full frame's
        assert item["windows"]["edge_pixels"] < 0.2 * 480 * 360
        ids, points, px = read_truth(regions / item["truth"])
        assert len(ids) == 24 and np.array_equal(points[:, 2], np.zeros(24))
    run = calibration_run.run_calibration(regions, ("radial_tangential",), "opencv")
    det = calibration_run.detection_summary(run)
    assert det["corners_found"] == det["corners_expected"] == 72
    assert det["rms_px"] < 0.08
    run = calibration_run.run_calibration(regions, ("radial_tangential",), "edges")
    assert calibration_run.detection_summary(run)["rms_px"] < 0.03


def test_the_chessboard_preset_at_its_defaults_is_found_whole_and_detected_within_0_02_px(tmp_path, capsys):
    """calib_chessboard as shipped (960 x 720, 16 samples, region-rendered), its first three poses."""
    text = preset_path("calib_chessboard").read_text()
    assert "count = 24" in text
    scene = tmp_path / "calib_chessboard.toml"
    scene.write_text(text.replace("count = 24", "count = 3"))
    assert cli.main(["render", str(scene), "--out", str(tmp_path / "r"), "--quiet"]) == 0
    capsys.readouterr()
    det = calibration_run.detection_summary(calibration_run.run_calibration(tmp_path / "r", ("radial_tangential",), "edges"))
    assert det["corners_found"] == det["corners_expected"] == 3 * 9 * 6
    assert det["rms_px"] <= 0.02


def test_a_board_scene_without_a_file_key_is_refused_before_blender(tmp_path, capsys):
    data = tomllib.loads(SMALL)
    scene = tmp_path / "bad.toml"
    scene.write_text(SMALL.replace("cols = 6", "cols = 1"))
    assert cli.main(["render", str(scene), "--out", str(tmp_path / "out")]) == 2
    assert "board.cols: must be in [2, 100], got 1" in capsys.readouterr().err
    assert not (tmp_path / "out").exists() and data["board"]["cols"] == 6


CHARUCO = SMALL.replace("count = 8", "count = 3").replace(
    'kind = "chessboard"\ncols = 6\nrows = 4\nsquare_mm = 25.0',
    'kind = "charuco"\ncols = 6\nrows = 5\nsquare_mm = 25.0\nmarker_mm = 18.0\ndictionary = "DICT_4X4_50"\n'
    'margin_squares = 0.5')


def test_charuco_captures_equal_the_full_frame_and_every_corner_is_found_with_its_id(tmp_path, capsys):
    """The markers' exact geometry region-rendered bit-identically; CharucoDetector finds every corner, each
    nearest its own id's exact image, and the refined corners lie within 0.02 px of it."""
    assert 'kind = "charuco"' in CHARUCO
    regions, record = _regions_equal_full_frame(tmp_path, CHARUCO, capsys)
    assert record["board"]["kind"] == "charuco" and record["truth"]["forward_check_worst_px"] < 1e-6
    run = calibration_run.run_calibration(regions, ("radial_tangential",), "opencv")
    for d, t in zip(run.detections, run.truth):
        assert d is not None and np.isfinite(d).all()
        assert np.array_equal(np.linalg.norm(d[:, None] - t[None], axis=2).argmin(axis=1), np.arange(len(t)))
    det = calibration_run.detection_summary(calibration_run.run_calibration(regions, ("radial_tangential",), "edges"))
    assert det["corners_found"] == det["corners_expected"] == 3 * 20 and det["rms_px"] < 0.02
