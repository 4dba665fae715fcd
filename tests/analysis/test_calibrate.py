"""``prismlab calibrate`` on painted captures (exact area coverage of the exact images, no Blender): detection,
calibration, and the truth's scores (a)-(e)."""
from __future__ import annotations

import json
import shutil

import cv2
import numpy as np
import pytest

from board_scenes import board_scene, small
from prismlab import cli
from prismlab.analysis import calibration_run
from prismlab.analysis.synthetic_captures import write_captures_folder


@pytest.fixture(scope="module")
def prism_folder(small_captures):
    return small_captures


@pytest.fixture(scope="module")
def pinhole_folder(tmp_path_factory):
    return write_captures_folder(tmp_path_factory.mktemp("pinhole"), board_scene(small(prism=False)))


def test_opencv_finds_every_corner_and_the_edges_refine_them_to_the_exact(prism_folder):
    sb = calibration_run.run_calibration(prism_folder, ("radial",), "opencv")
    edges = calibration_run.run_calibration(prism_folder, ("radial",), "edges")
    a, b = calibration_run.detection_summary(sb), calibration_run.detection_summary(edges)
    assert a["detected"] == b["detected"] == 8 and a["corners_found"] == a["corners_expected"] == 8 * 24
    assert 0.003 < a["rms_px"] < 0.06  # findChessboardCornersSB's own error on exact images
    assert b["rms_px"] < 1e-3 and b["worst_px"] < 3e-3


def test_a_pinhole_camera_calibrates_to_the_truth(pinhole_folder):
    run = calibration_run.run_calibration(pinhole_folder, ("pinhole", "radial_tangential"), "truth")
    for cal, te in zip(run.calibrations, run.true_errors):
        assert cal.rms_px < 1e-4  # the truth fits a pinhole exactly
        assert te.rms_px < 1e-3 and te.worst_px < 5e-3
        assert np.allclose(cal.camera_matrix, [[533.333333, 0, 239.5], [0, 533.333333, 179.5], [0, 0, 1]], atol=1e-3)
        assert all(r < 1e-3 for _, r, _ in te.by_distance)  # a central camera: no error at any distance


def test_the_prism_is_reported_beside_the_reprojection_rms(prism_folder):
    run = calibration_run.run_calibration(prism_folder, ("pinhole", "thin_prism"), "truth")
    pinhole, thin = run.true_errors
    assert pinhole.covered_rms_px > 0.15 and pinhole.rms_px > 0.8  # the prism's distortion: a pinhole cannot fit it
    assert thin.covered_rms_px < 0.1 * pinhole.covered_rms_px
    assert run.calibrations[1].rms_px < thin.covered_rms_px < thin.rms_px  # reprojection RMS is not accuracy
    rms = [r for _, r, _ in thin.by_distance]
    assert rms[0] > 5 * rms[2] and rms[-1] > 5 * rms[2]  # non-central: the error grows away from the boards
    pred = run.predicted[1]["fitted"]
    c = run.calibrations[1].coefficients()
    assert c["s1"] + c["p2"] == pytest.approx(pred["s1_plus_p2"], rel=0.15)
    assert c["s3"] + c["p1"] == pytest.approx(pred["s3_plus_p1"], rel=0.15)


def test_calibrate_writes_json_yml_md_csv_png_and_refuses_bad_input(prism_folder, tmp_path, capsys):
    folder = tmp_path / "caps"
    shutil.copytree(prism_folder, folder)
    assert cli.main(["calibrate", str(folder), "--model", "radial_tangential"]) == 0
    out = capsys.readouterr().out
    assert "radial_tangential" in out and "(a) detection error" in out
    data = json.loads((folder / "calibration.json").read_text())
    assert data["format"] == "prismlab-calibration/1" and data["detection"]["detected"] == 8
    model = data["models"][0]
    fs = cv2.FileStorage(str(folder / "calibration.yml"), cv2.FILE_STORAGE_READ)
    assert np.allclose(fs.getNode("camera_matrix").mat(), model["camera_matrix"])
    assert fs.getNode("rms").real() == pytest.approx(model["reprojection_rms_px"])
    fs.release()
    for png in ("true_error.png", "detections.png", "coefficients.png"):
        assert (folder / png).read_bytes()[:4] == b"\x89PNG" and f"![{png}]({png})" in (folder / "calibration.md").read_text()
    rows = (folder / "detections.csv").read_text().splitlines()
    assert rows[0] == "capture,id,x_px,y_px" and len(rows) == 1 + 8 * 24
    # the user's own detections: the file just written, read back
    assert cli.main(["calibrate", str(folder), "--detections", str(folder / "detections.csv"), "--no-figures"]) == 0
    assert json.loads((folder / "calibration.json").read_text())["detector"] == "file"
    assert cli.main(["calibrate", str(folder), "--model", "fisheye"]) == 2
    assert "--model: unknown model 'fisheye'" in capsys.readouterr().err
    assert cli.main(["calibrate", str(tmp_path)]) == 2
    assert "captures.json: missing" in capsys.readouterr().err


def test_circle_grids_are_found_and_their_centroids_refined(tmp_path):
    from board_scenes import board_scene, small_circles

    folder = write_captures_folder(tmp_path / "circles", board_scene(small_circles(count=4)))
    opencv = calibration_run.detection_summary(calibration_run.run_calibration(folder, ("radial_tangential",), "opencv"))
    refined = calibration_run.detection_summary(calibration_run.run_calibration(folder, ("radial_tangential",), "edges"))
    assert opencv["detected"] == refined["detected"] == 4
    assert 0.005 < opencv["rms_px"] < 0.1  # findCirclesGrid's blob centres
    assert refined["rms_px"] < 0.005  # the area centroid of each disc from the pixels


def test_truth_of_a_board_scene_lists_every_feature_of_every_capture(tmp_path, capsys):
    import tomllib

    from board_scenes import board_scene, SMALL

    scene = tmp_path / "board.toml"
    scene.write_text(SMALL.replace("count = 8", "count = 2"))
    assert tomllib.loads(scene.read_text())["captures"]["count"] == 2
    assert cli.main(["truth", str(scene), "--format", "csv"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "capture,id,X_mm,Y_mm,x_px,y_px,forward_check_px" and len(lines) == 1 + 2 * 24
    assert max(float(line.split(",")[-1]) for line in lines[1:]) < 1e-6
