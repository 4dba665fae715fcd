"""The ChArUco board: its corners, ids, markers and pattern exactly cv2.aruco.CharucoBoard's, its truth against
the forward check, its [board] keys refused naming the key, and a painted capture detected by OpenCV's
CharucoDetector with every corner's id right."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from board_scenes import board_scene, small_charuco
from prismlab import api
from prismlab.optics.captures import capture_truth, poses
from prismlab.optics.charuco import Charuco
from prismlab.scene.errors import SpecError

CASES = [(5, 4, "DICT_4X4_50", 15.0), (8, 6, "DICT_5X5_100", 14.0), (7, 7, "DICT_6X6_250", 16.0),
         (4, 6, "DICT_APRILTAG_36h11", 16.0), (6, 5, "DICT_ARUCO_ORIGINAL", 14.0)]


def _opencv(cols, rows, name, marker):
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))
    return cv2.aruco.CharucoBoard((cols, rows), 20.0, marker, d)


@pytest.mark.parametrize("cols, rows, name, marker", CASES)
def test_corners_ids_and_markers_are_opencvs(cols, rows, name, marker):
    board, cv_board = Charuco(cols, rows, 20.0, marker, name, 0.0), _opencv(cols, rows, name, marker)
    assert np.array_equal(board.object_points(), cv_board.getChessboardCorners().astype(np.float64))
    assert board.labels() == [str(k) for k in range(len(cv_board.getChessboardCorners()))]
    assert [k for k, _, _ in board.markers()] == cv_board.getIds().ravel().tolist()
    assert np.array_equal(board.marker_corners_mm(), np.array(cv_board.getObjPoints())[:, :, :2].astype(np.float64))


@pytest.mark.parametrize("cols, rows, name, marker", CASES)
def test_the_pattern_is_opencvs_image_of_the_board_cell_for_cell(cols, rows, name, marker):
    """OpenCV's own drawing at 10 px per mm (every marker cell a whole number of pixels) against the board's
    colour at each pixel's centre: not one pixel differs; the mesh's faces carry the same colours."""
    board, px = Charuco(cols, rows, 20.0, marker, name, 0.0), 10
    image = _opencv(cols, rows, name, marker).generateImage((cols * 20 * px, rows * 20 * px), marginSize=0,
                                                            borderBits=1)
    gy, gx = np.mgrid[0:image.shape[0], 0:image.shape[1]]
    colour = board.colour_at(np.column_stack([(gx.ravel() + 0.5) / px, (gy.ravel() + 0.5) / px]))
    assert np.array_equal(colour.reshape(image.shape), (image > 127).astype(np.int64))
    verts, quads, material = board.mesh()
    centres = verts[quads].mean(axis=1)[:, :2]
    assert np.array_equal(board.colour_at(centres), (material == 0).astype(np.int64))  # WHITE = 0


def test_edges_bound_every_change_of_colour():
    """Points just either side of each edge differ in colour somewhere along it (no edge between two whites)
    and every colour change along a line across the board lies on an edge."""
    board = Charuco(5, 4, 20.0, 15.0, "DICT_4X4_50", 0.5)
    for seg in board.edges_mm():
        (x0, y0), (x1, y1) = seg
        t = np.linspace(0.02, 0.98, 25)[:, None]
        mid = seg[0] + t * (seg[1] - seg[0])
        normal = np.array([y1 - y0, x0 - x1]) / np.hypot(x1 - x0, y1 - y0) * 1e-6
        assert (board.colour_at(mid + normal) != board.colour_at(mid - normal)).all()
    xs = np.linspace(-10.0, 110.0, 120001)
    line = np.column_stack([xs, np.full_like(xs, 31.3)])
    change = xs[1:][np.diff(board.colour_at(line)) != 0]
    verticals = np.array(sorted({s[0, 0] for s in board.edges_mm() if s[0, 0] == s[1, 0]
                                 and min(s[:, 1]) <= 31.3 <= max(s[:, 1])}))
    assert np.abs(change[:, None] - verticals[None]).min(axis=1).max() <= 1e-3


def test_the_preset_truth_passes_its_forward_check():
    scene = api.load_scene("calib_charuco")
    assert len(poses(scene)) == 24 and scene.target.KIND == "charuco"
    assert max(float(miss.max()) for _, _, miss in capture_truth(scene)) < 1e-6


@pytest.mark.parametrize("key, value, message", [
    ("dictionary", "DICT_4X4_5", r"board\.dictionary: must name one of cv2\.aruco's predefined dictionaries"),
    ("dictionary", "getPredefinedDictionary", r"board\.dictionary: must name one of"),
    ("marker_mm", 25.0, r"board\.marker_mm: must be smaller than square_mm \(25 mm\), got 25"),
    ("square_mm", -1.0, r"board\.square_mm: must be in \(0, 10000\] mm"),
    ("colour", 1, r"board\.colour: unknown key"),
])
def test_bad_charuco_keys_are_refused_naming_the_key(key, value, message):
    data = small_charuco()
    data["board"][key] = value
    with pytest.raises(SpecError, match=message):
        board_scene(data)


def test_a_dictionary_too_small_for_the_board_is_refused():
    data = small_charuco()
    data["board"].update(cols=12, rows=10, dictionary="DICT_4X4_50")
    with pytest.raises(SpecError, match=r"board\.dictionary: DICT_4X4_50 has 50 markers; 12 x 10 squares need 60"):
        board_scene(data)


@pytest.fixture(scope="module")
def painted(tmp_path_factory):
    """Four captures of the small ChArUco board through the prism, painted with exact coverage once for the
    module (the painting is most of these tests' cost; ``run_calibration`` only reads the folder)."""
    from prismlab.analysis.synthetic_captures import write_captures_folder

    return write_captures_folder(tmp_path_factory.mktemp("painted") / "charuco", board_scene(small_charuco(count=4)))


def test_painted_captures_are_detected_with_every_corner_and_its_id(painted):
    """CharucoDetector on exact-coverage paintings through the prism: every corner found, each nearest its
    own id's exact image (within its ~0.5 px bias, opencv#25539); refined from the pixels (``edges``) to the
    exact corners; then calibrated and scored like any board."""
    from prismlab.analysis import calibration_run

    folder = painted
    run = calibration_run.run_calibration(folder, ("thin_prism",), "opencv")
    for d, t in zip(run.detections, run.truth):
        assert d is not None and np.isfinite(d).all()
        nearest = np.linalg.norm(d[:, None] - t[None], axis=2).argmin(axis=1)
        assert np.array_equal(nearest, np.arange(len(t)))
    det = calibration_run.detection_summary(run)
    assert det["corners_found"] == det["corners_expected"] == 4 * 20 and det["rms_px"] < 0.75
    run = calibration_run.run_calibration(folder, ("thin_prism",), "edges")
    det = calibration_run.detection_summary(run)
    assert det["corners_found"] == 80 and det["rms_px"] < 1e-3
    assert run.calibrations[0].rms_px < 0.01  # the thin-prism model against the real prism: 0.003 px


def test_a_partial_detection_is_calibrated_from_the_corners_it_found(painted, tmp_path):
    """A detections file naming only some corners of each capture (ChArUco's detector may): the missing ones
    stay out of the calibration and of the scores; a capture with fewer than 6 is not detected."""
    from prismlab.analysis import calibrate, calibration_run

    folder = painted
    run = calibration_run.run_calibration(folder, ("radial_tangential",), "truth")
    lines = ["capture,id,x_px,y_px"]
    for k, t in enumerate(run.truth):
        keep = range(0, 20, 2) if k < 3 else range(5)  # 10 corners of the first three, 5 of the last
        lines += [f"{k},{i},{t[i, 0]!r},{t[i, 1]!r}" for i in keep]
    (tmp_path / "mine.csv").write_text("\n".join(lines) + "\n")
    run = calibration_run.run_calibration(folder, ("radial_tangential",), detections_file=tmp_path / "mine.csv")
    det = calibration_run.detection_summary(run)
    assert det["detected"] == 3 and det["corners_found"] == 30 and det["rms_px"] == 0.0
    assert [c["found"] for c in det["per_capture"][:3]] == [10, 10, 10] and run.calibrations[0].views == (0, 1, 2)
    assert calibrate.detections_csv(run).count("\n") == 31
