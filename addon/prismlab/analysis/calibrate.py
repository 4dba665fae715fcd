"""``prismlab calibrate DIR``: detect the board in every capture, calibrate with ``cv2.calibrateCamera``, and
score the result against the exact truth -- what no calibration tool can do for itself.

The detections come from the pixels alone (``detect_chessboard``: OpenCV's ``findChessboardCornersSB``,
by default refined by ``board_corners.refine_corners``), from the truth (``--detector truth``:
the ideal detector, isolating the model's own error) or from the user's file (``--detections``).  The
truth is read only to score: (a) detection error against the exact corner images; (b) the reprojection
RMS OpenCV reports; (c) the true projection error of the recovered model over a dense grid of the frame,
at the boards' distances, after fitting the transform between the calibrated and the true camera frames
(rotation and translation, as mrcal's projection-diff fits them at finite distances: without it the
prism's deviation would count as error); (d) the
recovered p1, p2, s1..s4 beside Washer's first-order thin prism (``optics.opencv_prism``); (e) the true
error against distance: a prism before the lens makes the camera non-central.  docs/calibration.md.
"""
from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ..optics.captures import _rays_opencv, poses
from ..optics.checks import check_scene
from ..optics.opencv_prism import fitted_coefficients, predicted_coefficients
from ..outputs import commit as folders
from ..outputs.atomic import write_bytes, write_text
from ..outputs.tables import Table
from ..render_folder import read_captures_record, read_truth
from ..scene.errors import InputError
from ..scene.frames import PIXEL_CONVENTION, px_to_sensor_mm
from ..scene.model import Scene
from ..scene.reader import DETECTIONS, csv_rows, from_dict
from .board_corners import refine_corners
from .inputs import read_exposure
from .mrcal_io import CORNERS_VNL, LENSMODELS, MRCAL_COMMAND, corners_vnl, mrcal_command, read_cameramodel
from .opencv_fit import COEFFICIENTS

CALIBRATION_FORMAT = "prismlab-calibration/1"
CALIBRATION_JSON, CALIBRATION_YML, CALIBRATION_MD = "calibration.json", "calibration.yml", "calibration.md"
DETECTIONS_CSV = "detections.csv"
HEATMAP_PNG = "true_error.png"
DETECTIONS_PNG = "detections.png"
COEFFICIENTS_PNG = "coefficients.png"
CALIBRATE_FILES = (CALIBRATION_JSON, CALIBRATION_YML, CALIBRATION_MD, DETECTIONS_CSV, HEATMAP_PNG, DETECTIONS_PNG,
                   COEFFICIENTS_PNG, CORNERS_VNL, MRCAL_COMMAND)
DETECTORS = ("edges", "opencv", "truth")
DETECTION_COLUMNS = ("capture", "id", "x_px", "y_px")

_FIX_RATIONAL = cv2.CALIB_FIX_K4 | cv2.CALIB_FIX_K5 | cv2.CALIB_FIX_K6
MODEL_FLAGS = {
    "pinhole": cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST,
    "radial": cv2.CALIB_ZERO_TANGENT_DIST,
    "radial_tangential": 0,
    "thin_prism": cv2.CALIB_THIN_PRISM_MODEL,
    "rational": cv2.CALIB_RATIONAL_MODEL,
    "tilted": cv2.CALIB_TILTED_MODEL | cv2.CALIB_THIN_PRISM_MODEL | _FIX_RATIONAL,
}
"""``--model`` -> ``cv2.calibrateCamera`` flags (fx, fy, cx, cy always free)."""
MODEL_FREE = {
    "pinhole": (),
    "radial": ("k1", "k2", "k3"),
    "radial_tangential": ("k1", "k2", "p1", "p2", "k3"),
    "thin_prism": ("k1", "k2", "p1", "p2", "k3", "s1", "s2", "s3", "s4"),
    "rational": ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"),
    "tilted": ("k1", "k2", "p1", "p2", "k3", "s1", "s2", "s3", "s4", "tau_x", "tau_y"),
}
CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 300, 1e-15)
GRID_STEP_PX = 16  # the dense grid of (c): one point every this many pixels
DISTANCE_FACTORS = (0.5, 0.75, 1.0, 1.5, 2.0, 4.0, 10.0)  # (e): the error at these multiples of the boards' distance


# --------------------------------------------------------------------------- detection


def to_8bit(image: np.ndarray) -> np.ndarray:
    """A linear render (white = its largest value) as the 8-bit grey image OpenCV's detectors take."""
    top = float(image.max()) or 1.0
    return np.clip(np.rint(255.0 * image / top), 0, 255).astype(np.uint8)


def detect_chessboard(image: np.ndarray, board) -> np.ndarray | None:
    """``cv2.findChessboardCornersSB`` (exhaustive, accuracy flags) on one capture: the inner corners (N, 2)
    in the board's order, or None when not every corner is found.

    OpenCV may list the corners from either end; the order is fixed from the pixels alone: the grid must
    not be mirrored (seen from its lit side the board's x to y turns clockwise on screen) and the square
    before the first corner must be black (square (0, 0); undecidable only when cols + rows is even,
    where a board turned half round looks the same)."""
    gray = to_8bit(image)
    flags = cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY
    found, corners = cv2.findChessboardCornersSB(gray, board.pattern_size, flags=flags)
    if not found or corners is None or len(corners) != board.cols * board.rows:
        return None
    c = corners.reshape(board.rows, board.cols, 2).astype(np.float64)
    ex, ey = c[0, 1] - c[0, 0], c[1, 0] - c[0, 0]
    if ex[0] * ey[1] - ex[1] * ey[0] < 0:  # mirrored: reverse each row
        c = c[:, ::-1]
    first, ex, ey = c[0, 0], c[0, 1] - c[0, 0], c[1, 0] - c[0, 0]
    probe = first - 0.5 * ex - 0.5 * ey  # the centre of square (0, 0)
    x, y = int(round(probe[0])), int(round(probe[1]))
    h, w = gray.shape
    if 0 <= x < w and 0 <= y < h and gray[y, x] > 127:
        c = c[::-1, ::-1]
    return c.reshape(-1, 2)


def detect_circles(image: np.ndarray, board) -> np.ndarray | None:
    """``cv2.findCirclesGrid`` (CALIB_CB_ASYMMETRIC_GRID) on one capture, white discs made dark as its blob
    detector wants them: the centres (N, 2) in its order, or None when the grid is not found."""
    gray = 255 - to_8bit(image)
    found, centres = cv2.findCirclesGrid(gray, board.pattern_size, flags=cv2.CALIB_CB_ASYMMETRIC_GRID)
    if not found or centres is None or len(centres) != board.cols * board.rows:
        return None
    return centres.reshape(-1, 2).astype(np.float64)


def refine_centroids(image: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Each disc's area centroid from the pixels: the intensity-weighted mean position of the pixels within
    half the distance to the nearest other centre (the background is 0, a disc's pixels its coverage)."""
    d = np.sqrt(((centres[:, None] - centres[None]) ** 2).sum(-1))
    np.fill_diagonal(d, np.inf)
    radius = 0.5 * d.min(axis=1)
    h, w = image.shape
    out = centres.copy()
    for k, ((cx, cy), r) in enumerate(zip(centres, radius)):
        x0, x1 = max(int(cx - r) - 1, 0), min(int(cx + r) + 2, w)
        y0, y1 = max(int(cy - r) - 1, 0), min(int(cy + r) + 2, h)
        gx, gy = np.meshgrid(np.arange(x0, x1), np.arange(y0, y1))
        v = image[y0:y1, x0:x1] * ((gx - cx) ** 2 + (gy - cy) ** 2 <= r * r)
        if v.sum() > 0:
            out[k] = ((v * gx).sum() / v.sum(), (v * gy).sum() / v.sum())
    return out


MIN_FEATURES = 6  # a capture of a board detected in part (ChArUco) is calibrated from at least this many


def detect_charuco(image: np.ndarray, board) -> np.ndarray | None:
    """``cv2.aruco.CharucoDetector`` on one capture (its markers found, the corners between them interpolated
    and refined by its own cornerSubPix): (N, 2) in the board's id order, NaN where a corner was not found,
    or None when fewer than MIN_FEATURES were."""
    from ..optics.charuco import aruco_dictionary

    cv_board = cv2.aruco.CharucoBoard((board.cols, board.rows), board.square_mm, board.marker_mm,
                                      aruco_dictionary(board.dictionary))
    corners, ids, _, _ = cv2.aruco.CharucoDetector(cv_board).detectBoard(to_8bit(image))
    out = np.full((len(board.object_points()), 2), np.nan)
    if ids is None or len(ids) < MIN_FEATURES:
        return None
    out[ids.ravel()] = corners.reshape(-1, 2)
    return out


def found_rows(d: np.ndarray) -> np.ndarray:
    """(N,) bool: the features a detection found (a partial one, ChArUco's, holds NaN for the others)."""
    return np.isfinite(d).all(axis=1)


def refine_charuco(image: np.ndarray, found: np.ndarray, board) -> np.ndarray:
    """ChArUco corners refined from the pixels: each by ``cv2.cornerSubPix`` (a 7 x 7 window; it also removes
    the +0.5 px bias of CharucoDetector before OpenCV 4.13, opencv#25539), then, with every corner found, by
    the exact area sums along the board's lines (``refine_corners``, each transect reaching half the white
    strip between a square's edge and its marker: wider ones meet the markers)."""
    ok = found_rows(found)
    out = found.copy()
    out[ok] = cv2.cornerSubPix(to_8bit(image), found[ok].astype(np.float32).reshape(-1, 1, 2), (3, 3), (-1, -1),
                               (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-6)).reshape(-1, 2)
    if ok.all():
        inset = (board.square_mm - board.marker_mm) / (2.0 * board.square_mm)
        out = refine_corners(image, out, board.cols - 1, board.rows - 1, half_width=0.5 * inset)
    return out


def detect(image: np.ndarray, board, refine: bool) -> np.ndarray | None:
    """The board's features from the pixels: chessboard corners, circle centres or ChArUco corners, refined
    if asked."""
    if board.kind == "charuco":
        found = detect_charuco(image, board)
        return refine_charuco(image, found, board) if found is not None and refine else found
    if board.kind == "circles":
        found = detect_circles(image, board)
        return refine_centroids(image, found) if found is not None and refine else found
    found = detect_chessboard(image, board)
    return refine_corners(image, found, board.cols, board.rows) if found is not None and refine else found


def read_detections(path: Path, count: int, n_points: int, partial: bool = False) -> list[np.ndarray | None]:
    """The user's detections: CSV ``capture, id, x_px, y_px`` (OpenCV pixels; the bounded reader); a capture
    without every id is not detected (``partial``, a ChArUco board: without MIN_FEATURES ids; the others
    NaN).  ``id`` indexes the board's object points."""
    rows = csv_rows(path, DETECTIONS)
    first = next(rows, None)
    if first is None or tuple(c.strip() for c in first[1][:4]) != DETECTION_COLUMNS:
        raise InputError(f"{path}: expected the columns {', '.join(DETECTION_COLUMNS)}")
    out: list[dict[int, tuple[float, float]]] = [dict() for _ in range(count)]
    for line, row in rows:
        try:
            k, i, x, y = int(row[0]), int(row[1]), float(row[2]), float(row[3])
        except (ValueError, IndexError):
            raise InputError(f"{path}: line {line}: expected capture, id, x_px, y_px") from None
        if not (0 <= k < count and 0 <= i < n_points and math.isfinite(x) and math.isfinite(y)):
            raise InputError(f"{path}: line {line}: capture or id out of range, or a coordinate not finite")
        out[k][i] = (x, y)
    if partial:
        return [np.array([d.get(i, (np.nan, np.nan)) for i in range(n_points)], float)
                if len(d) >= MIN_FEATURES else None for d in out]
    return [np.array([d[i] for i in range(n_points)], float) if len(d) == n_points else None for d in out]


# --------------------------------------------------------------------------- calibration


@dataclass(frozen=True)
class Calibration:
    """What ``cv2.calibrateCameraExtended`` returned for one model."""

    model: str
    rms_px: float
    camera_matrix: np.ndarray
    dist: np.ndarray  # all 14 of OpenCV's coefficients, 0 where the model fixes them
    rvecs: tuple[np.ndarray, ...]
    tvecs: tuple[np.ndarray, ...]
    std_intrinsics: np.ndarray
    per_view_px: np.ndarray
    views: tuple[int, ...]  # the captures calibrated (those detected)

    def coefficients(self) -> dict[str, float]:
        return dict(zip(COEFFICIENTS, map(float, self.dist)))


def calibrate(model: str, object_points: np.ndarray, detections: list[np.ndarray | None],
              image_size: tuple[int, int]) -> Calibration:
    """``cv2.calibrateCameraExtended`` with ``model``'s flags over every detected capture (of a partial
    detection, the features it found)."""
    views = tuple(k for k, d in enumerate(detections) if d is not None)
    if len(views) < 3:
        raise InputError(f"calibrate: {len(views)} captures detected; at least 3 are needed")
    found = [found_rows(detections[k]) for k in views]
    obj = [object_points[ok].astype(np.float32) for ok in found]
    img = [detections[k][ok].astype(np.float32).reshape(-1, 1, 2) for k, ok in zip(views, found)]
    rms, k, dist, rvecs, tvecs, std_in, _, per_view = cv2.calibrateCameraExtended(
        obj, img, image_size, None, None, flags=MODEL_FLAGS[model], criteria=CRITERIA)
    full = np.zeros(len(COEFFICIENTS))
    full[:dist.size] = dist.ravel()
    std = np.full(4 + len(COEFFICIENTS), np.nan)
    std[:std_in.size] = std_in.ravel()[:std.size]
    return Calibration(model, float(rms), k, full, tuple(r.ravel() for r in rvecs), tuple(t.ravel() for t in tvecs),
                       std, per_view.ravel(), views)


def opencv_dist(dist14: np.ndarray) -> np.ndarray:
    """The shortest OpenCV distortion vector holding every non-zero coefficient (5, 8, 12 or 14)."""
    for n in (5, 8, 12, 14):
        if not np.any(dist14[n:]):
            return np.asarray(dist14[:n], float)
    return np.asarray(dist14, float)


# --------------------------------------------------------------------------- the truth: (c), (e)


def grid_px(image_size: tuple[int, int], step: int = GRID_STEP_PX) -> np.ndarray:
    """The dense grid of (c): (N, 2) pixel centres every ``step`` px, the frame's edges included."""
    w, h = image_size
    xs = np.unique(np.r_[np.arange(0, w, step), w - 1]).astype(float)
    ys = np.unique(np.r_[np.arange(0, h, step), h - 1]).astype(float)
    gx, gy = np.meshgrid(xs, ys)
    return np.column_stack([gx.ravel(), gy.ravel()])


def exact_points_at_depth(scene: Scene, px: np.ndarray, depth_mm: float) -> np.ndarray:
    """For pixels (N, 2): the points (N, 3), OpenCV camera frame, where their exact rays (leaving the camera
    through the prism) reach the depth z = ``depth_mm``."""
    sx, sy = px_to_sensor_mm(scene, px[:, 0], px[:, 1])
    o, d = _rays_opencv(scene, np.column_stack([sx, sy]))
    lam = (depth_mm - o[:, 2:3]) / d[:, 2:3]
    return o + lam * d


def project(cal_k: np.ndarray, dist: np.ndarray, points: np.ndarray, rvec: np.ndarray,
            tvec: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``cv2.projectPoints`` (N, 2) and its Jacobian (2N, ...)."""
    tvec = np.zeros(3) if tvec is None else tvec
    img, jac = cv2.projectPoints(points.reshape(-1, 1, 3), rvec, tvec, cal_k, opencv_dist(dist))
    return img.reshape(-1, 2), jac


def fit_transform(cal: Calibration, points: np.ndarray, px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rigid transform (rvec, tvec mm) of the true camera frame into the calibrated one that best maps the
    exact points (N, 3) onto their pixels (N, 2) through the calibrated model, as mrcal's projection-diff
    fits it at a finite distance: Gauss-Newton on projectPoints' Jacobian (rvec, tvec columns; least norm
    where a plane of points leaves a direction undetermined)."""
    rvec, tvec = np.zeros(3), np.zeros(3)
    for _ in range(50):
        img, jac = project(cal.camera_matrix, cal.dist, points, rvec, tvec)
        step = np.linalg.lstsq(jac[:, :6], (px - img).reshape(-1), rcond=1e-12)[0]
        rvec, tvec = rvec + step[:3], tvec + step[3:]
        if np.max(np.abs(step)) < 1e-13:
            break
    return rvec, tvec


@dataclass(frozen=True)
class TrueError:
    """(c): the recovered model against the exact trace over the grid, after the fitted transform."""

    depth_mm: float
    rvec: np.ndarray
    tvec_mm: np.ndarray
    rms_px: float
    worst_px: float
    covered_rms_px: float
    covered_worst_px: float
    errors_px: np.ndarray  # per grid point
    grid_px: np.ndarray
    covered: np.ndarray  # grid points inside the hull of the detections
    by_distance: tuple[tuple[float, float, float], ...] = field(default=())  # (e): (depth, rms, worst)


def true_error(scene: Scene, cal: Calibration, depth_mm: float, covered_hull: np.ndarray | None,
               step: int = GRID_STEP_PX, depths_mm: tuple[float, ...] | None = None) -> TrueError:
    """(c) and (e) for one calibration.  The transform between the frames is fitted over the covered grid
    (the whole grid without a hull) at the boards' depths ``depths_mm`` (their nearest, median and farthest
    distance; ``depth_mm`` alone if not given), as mrcal's projection-diff fits it at finite distances;
    (c) is the error over the grid at those depths (the heatmap at ``depth_mm``), (e) the error at
    DISTANCE_FACTORS times ``depth_mm`` with the same transform."""
    grid = grid_px(scene.camera.resolution_px, step)
    covered = np.ones(len(grid), bool)
    if covered_hull is not None and len(covered_hull) >= 3:
        hull = covered_hull.astype(np.float32).reshape(-1, 1, 2)
        covered = np.array([cv2.pointPolygonTest(hull, (float(x), float(y)), False) >= 0 for x, y in grid])
    depths = tuple(depths_mm) if depths_mm else (depth_mm,)
    at = [exact_points_at_depth(scene, grid, d) for d in depths]
    rvec, tvec = fit_transform(cal, np.concatenate([p[covered] for p in at]), np.concatenate([grid[covered]] * len(at)))

    def errors(points):
        return np.linalg.norm(project(cal.camera_matrix, cal.dist, points, rvec, tvec)[0] - grid, axis=1)

    err = errors(exact_points_at_depth(scene, grid, depth_mm))
    every = np.concatenate([errors(p) for p in at])
    every_covered = np.concatenate([errors(p)[covered] for p in at])
    rows = []
    for factor in DISTANCE_FACTORS:
        e = errors(exact_points_at_depth(scene, grid, depth_mm * factor))[covered]
        rows.append((depth_mm * factor, float(np.sqrt(np.mean(e ** 2))), float(e.max())))
    return TrueError(depth_mm, rvec, tvec, float(np.sqrt(np.mean(every ** 2))), float(every.max()),
                     float(np.sqrt(np.mean(every_covered ** 2))), float(every_covered.max()), err, grid, covered,
                     tuple(rows))


def board_depths_mm(scene: Scene, truth_points=None) -> tuple[float, float, float]:
    """The nearest, median and farthest distance (OpenCV z, mm) of the boards' features over the captures."""
    z = np.concatenate([(scene.target.object_points() @ p.rotation().T + np.asarray(p.tvec_mm))[:, 2] for p in poses(scene)])
    return (float(z.min()), float(np.median(z)), float(z.max()))


# --------------------------------------------------------------------------- the whole run


@dataclass(frozen=True)
class CalibrationRun:
    folder: Path
    detector: str
    board: object
    detections: list
    truth: list  # per capture (N, 2) exact px
    detection_errors: list  # per capture (N,) px or None
    calibrations: tuple[Calibration, ...]
    true_errors: tuple[TrueError, ...]
    predicted: tuple[dict, ...]
    image_size: tuple[int, int]


def detection_summary(run: CalibrationRun) -> dict:
    """(a): detection error against the exact corner images."""
    errs = [e[np.isfinite(e)] for e in run.detection_errors if e is not None]
    every = np.concatenate(errs) if errs else np.zeros(0)
    per = [{"capture": k, "detected": e is not None,
            "rms_px": float(np.sqrt(np.nanmean(e ** 2))) if e is not None else None,
            "worst_px": float(np.nanmax(e)) if e is not None else None,
            **({"found": int(np.isfinite(e).sum())} if run.board.PARTIAL and e is not None else {})}
           for k, e in enumerate(run.detection_errors)]
    return {"captures": len(run.detections), "detected": len(errs),
            "corners_found": int(every.size), "corners_expected": len(run.detections) * len(run.board.object_points()),
            "rms_px": float(np.sqrt(np.mean(every ** 2))) if every.size else None,
            "worst_px": float(every.max()) if every.size else None, "per_capture": per}


def read_captures(folder: Path) -> tuple[Scene, dict]:
    """``captures.json`` of ``folder`` and its board scene rebuilt and checked (the poses as recorded)."""
    data = read_captures_record(folder)
    scene = from_dict(data["scene"], source=str(Path(folder) / "captures.json"))
    check_scene(scene)
    if len(data["captures"]) != len(poses(scene)):
        raise InputError(f"{folder}: captures.json lists {len(data['captures'])} captures and {len(poses(scene))} poses")
    return scene, data


def run_calibration(folder: Path, models: tuple[str, ...], detector: str = "edges",
                    detections_file: Path | None = None) -> CalibrationRun:
    """Detect, calibrate each model, and score against the truth (nothing written)."""
    scene, record = read_captures(folder)
    board = scene.target
    truth, detections = [], []
    for k, item in enumerate(record["captures"]):
        _, _, px = read_truth(Path(folder) / str(item.get("truth", "")))
        truth.append(px)
    if detections_file is not None:
        detector = "file"
        detections = read_detections(Path(detections_file), len(truth), len(board.object_points()), board.PARTIAL)
    elif detector == "truth":
        detections = [t.copy() for t in truth]
    elif detector in ("opencv", "edges"):
        for item in record["captures"]:
            image = read_exposure(Path(folder) / str(item.get("image", "")), "capture").image
            detections.append(detect(image, board, detector == "edges"))
    else:
        raise InputError(f"--detector: must be one of {', '.join(DETECTORS)}, got {detector!r}")
    errors = []
    for d, t in zip(detections, truth):
        if d is None:
            errors.append(None)
            continue
        e = np.linalg.norm(d - t, axis=1)
        if board.symmetric:  # either order: half round alike
            e = min(e, np.linalg.norm(d[::-1] - t, axis=1), key=lambda v: float(np.sum(v ** 2)))
        errors.append(e)
    size = tuple(scene.camera.resolution_px)
    object_points = board.object_points()
    cals = tuple(calibrate(m, object_points, detections, size) for m in models)
    depths = board_depths_mm(scene)
    found = [d[found_rows(d)] for d in detections if d is not None]
    hull = cv2.convexHull(np.concatenate(found).astype(np.float32)).reshape(-1, 2) if found else None
    true_errors = tuple(true_error(scene, c, depths[1], hull, depths_mm=depths) for c in cals)
    predicted: list[dict] = []
    for c in cals:
        if scene.prism is None:
            predicted.append({})
            continue
        (fx0, _, cx0), (_, fy0, cy0), _ = scene.camera_matrix
        k = c.camera_matrix
        offset = ((k[0, 2] - cx0) / k[0, 0], (k[1, 2] - cy0) / k[1, 1])
        p = scene.prism
        te = true_errors[len(predicted)]
        g = te.grid_px[te.covered]
        w = np.column_stack([(g[:, 0] - cx0) / fx0, (g[:, 1] - cy0) / fy0])
        predicted.append({"series": predicted_coefficients(p.apex_rad, p.refractive_index, p.base_azimuth_deg, offset),
                          "fitted": fitted_coefficients(w, p.apex_rad, p.refractive_index, p.base_azimuth_deg,
                                                        offset)})
    return CalibrationRun(Path(folder), detector, board, detections, truth, errors, cals, true_errors,
                          tuple(predicted), size)


def calibration_dict(run: CalibrationRun) -> dict:
    models = []
    for cal, te, pred in zip(run.calibrations, run.true_errors, run.predicted):
        coeffs = cal.coefficients()
        recovered = {name: coeffs[name] for name in ("p1", "p2", "s1", "s2", "s3", "s4")}
        recovered["s1_plus_p2"] = coeffs["s1"] + coeffs["p2"]
        recovered["s3_plus_p1"] = coeffs["s3"] + coeffs["p1"]
        models.append({
            "model": cal.model,
            "free": ["fx", "fy", "cx", "cy", *MODEL_FREE[cal.model]],
            "reprojection_rms_px": cal.rms_px,
            "camera_matrix": cal.camera_matrix.tolist(),
            "dist_coeffs": coeffs,
            "std_intrinsics": dict(zip(["fx", "fy", "cx", "cy", *COEFFICIENTS],
                                       [None if not math.isfinite(v) else float(v) for v in cal.std_intrinsics])),
            "views": list(cal.views),
            "per_view_rms_px": cal.per_view_px.tolist(),
            "rvecs": [r.tolist() for r in cal.rvecs],
            "tvecs_mm": [t.tolist() for t in cal.tvecs],
            "true_error": {
                "depth_mm": te.depth_mm, "rotation_rvec": te.rvec.tolist(),
                "rotation_deg": float(np.degrees(np.linalg.norm(te.rvec))), "translation_mm": te.tvec_mm.tolist(),
                "grid_step_px": GRID_STEP_PX, "grid_points": int(len(te.grid_px)),
                "rms_px": te.rms_px, "worst_px": te.worst_px,
                "covered_points": int(te.covered.sum()),
                "covered_rms_px": te.covered_rms_px, "covered_worst_px": te.covered_worst_px,
                "by_distance": [{"depth_mm": d, "rms_px": r, "worst_px": w} for d, r, w in te.by_distance],
            },
            "thin_prism": {"recovered": recovered, "predicted": pred} if pred else None,
        })
    return {
        "format": CALIBRATION_FORMAT,
        "pixel_convention": PIXEL_CONVENTION,
        "folder": str(run.folder),
        "detector": run.detector,
        "board": {"kind": run.board.kind, "pattern_size": list(run.board.pattern_size),
                  "spacing_mm": getattr(run.board, "square_mm", getattr(run.board, "spacing_mm", None))},
        "image_size": list(run.image_size),
        "coefficient_order": list(COEFFICIENTS),
        "detection": detection_summary(run),
        "models": models,
    }


def calibration_yml(run: CalibrationRun, path: Path) -> bytes:
    """OpenCV FileStorage YAML of the first model (K, distortion, rvecs, tvecs, RMS), as ``cv::FileStorage``
    writes it; read back with ``cv2.FileStorage(path, cv2.FILE_STORAGE_READ)``."""
    cal = run.calibrations[0]
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("model", cal.model)
    fs.write("image_width", int(run.image_size[0]))
    fs.write("image_height", int(run.image_size[1]))
    fs.write("camera_matrix", cal.camera_matrix)
    fs.write("distortion_coefficients", opencv_dist(cal.dist).reshape(1, -1))
    fs.write("rms", cal.rms_px)
    fs.write("rvecs", np.array(cal.rvecs, float).reshape(-1, 3))
    fs.write("tvecs", np.array(cal.tvecs, float).reshape(-1, 3))
    fs.release()
    data = Path(path).read_bytes()
    Path(path).unlink()
    return data


def calibration_table(run: CalibrationRun) -> Table:
    rows = []
    for cal, te in zip(run.calibrations, run.true_errors):
        rows.append((cal.model, cal.rms_px, te.covered_rms_px, te.covered_worst_px, te.rms_px, te.worst_px,
                     float(cal.camera_matrix[0, 0]), float(cal.camera_matrix[1, 1]),
                     float(cal.camera_matrix[0, 2]), float(cal.camera_matrix[1, 2])))
    det = detection_summary(run)
    return Table(
        ("model", "reprojection RMS (px)", "true RMS, covered (px)", "true worst, covered (px)",
         "true RMS, frame (px)", "true worst, frame (px)", "fx", "fy", "cx", "cy"),
        tuple(rows),
        title=f"Calibration of {run.folder} ({det['detected']}/{det['captures']} captures, detector {run.detector})",
        digits={"fx": 3, "fy": 3, "cx": 3, "cy": 3}, places=4,
        notes=(f"(a) detection error against the exact corners: RMS {det['rms_px']:.4f} px, worst "
               f"{det['worst_px']:.4f} px over {det['corners_found']} of {det['corners_expected']} corners."
               if det["rms_px"] is not None else "(a) no capture detected.",
               "(b) reprojection RMS: what cv2.calibrateCamera reports (the model against its own detections).",
               "(c) true error: the recovered model against the exact trace over a grid every "
               f"{GRID_STEP_PX} px at the boards' nearest, median and farthest distance, after the transform "
               "between the frames fitted there; "
               "covered = inside the hull of the detections.",
               f"Pixels: {PIXEL_CONVENTION}."),
    )


def coefficient_table(run: CalibrationRun) -> Table:
    """(d): recovered p1, p2, s1..s4 beside the first-order thin prism's prediction."""
    names = ("p1", "p2", "s1", "s2", "s3", "s4", "s1_plus_p2", "s3_plus_p1")
    rows = []
    for cal, pred in zip(run.calibrations, run.predicted):
        if not pred or not {"s1", "p1"} <= set(MODEL_FREE[cal.model]):
            continue
        c = cal.coefficients()
        rec = {**{n: c[n] for n in names[:6]}, "s1_plus_p2": c["s1"] + c["p2"], "s3_plus_p1": c["s3"] + c["p1"]}
        series, fitted = pred["series"], pred["fitted"]
        for n in names:
            ratio = rec[n] / fitted[n] if abs(fitted[n]) > 1e-12 else math.nan
            rows.append((cal.model, n, rec[n], series[n], fitted[n], ratio))
    return Table(("model", "coefficient", "recovered", "predicted: series", "predicted: fitted over the field",
                  "recovered / fitted"),
                 tuple(rows), title="(d) thin-prism coefficients against Washer's prism to first order",
                 places=6, digits={"recovered / fitted": 3},
                 notes=("series: optics.opencv_prism.predicted_coefficients (the r^2 and r^4 terms of the first-order "
                        "prism); fitted: the first-order prism fitted by OpenCV's model over the grid the boards "
                        "cover (fitted_coefficients); both with the recovered principal point's offset (p1, p2 and "
                        "s1, s3 trade with it; s1 + p2 and s3 + p1 do not).",))


def distance_table(run: CalibrationRun) -> Table:
    rows = []
    for cal, te in zip(run.calibrations, run.true_errors):
        for d, r, w in te.by_distance:
            rows.append((cal.model, d, r, w))
    return Table(("model", "depth (mm)", "true RMS (px)", "true worst (px)"), tuple(rows),
                 title="(e) true error against distance (the transform of (c); covered grid)",
                 places=4, digits={"depth (mm)": 1})


def heatmap_png(run: CalibrationRun) -> bytes:
    """The true error of each model over the image (one panel per model)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(run.calibrations)
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.6), squeeze=False)
    w, h = run.image_size
    for ax, cal, te in zip(axes[0], run.calibrations, run.true_errors):
        xs, ys = np.unique(te.grid_px[:, 0]), np.unique(te.grid_px[:, 1])
        z = te.errors_px.reshape(len(ys), len(xs))
        im = ax.imshow(z, extent=(xs[0], xs[-1], ys[-1], ys[0]), cmap="viridis", aspect="equal")
        found = [d[found_rows(d)] for d in run.detections if d is not None]
        if found:
            pts = np.concatenate(found)
            ax.plot(pts[:, 0], pts[:, 1], ",", color="white", alpha=0.4)
        ax.set_title(f"{cal.model}: true error (px)\ncovered RMS {te.covered_rms_px:.3g}, reproj {cal.rms_px:.3g}",
                     fontsize=9)
        ax.set_xlim(-0.5, w - 0.5)
        ax.set_ylim(h - 0.5, -0.5)
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.tight_layout()
    return _png(fig)


def _png(fig) -> bytes:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


def detections_png(run: CalibrationRun) -> bytes:
    """Every detection's error against the exact image, as arrows magnified 1000 x over the frame."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 5.0))
    w, h = run.image_size
    for d, t in zip(run.detections, run.truth):
        if d is None:
            continue
        ok = found_rows(d)
        d, t = d[ok], t[ok]
        e = d - t
        ax.quiver(t[:, 0], t[:, 1], e[:, 0], e[:, 1], angles="xy", scale_units="xy", scale=1e-3, width=0.002)
        ax.plot(t[:, 0], t[:, 1], ".", ms=1.5, color="grey")
    det = detection_summary(run)
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_aspect("equal")
    rms = det["rms_px"] if det["rms_px"] is not None else float("nan")
    ax.set_title(f"detector {run.detector}: error against the exact images x 1000\n"
                 f"{det['corners_found']} of {det['corners_expected']} found, RMS {rms:.4f} px", fontsize=9)
    fig.tight_layout()
    return _png(fig)


def coefficients_png(run: CalibrationRun) -> bytes:
    """(d) as bars: each thin-prism model's p1, p2, s1..s4 and the gauge-free sums beside the predictions."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table = coefficient_table(run)
    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    if table.rows:
        labels = [f"{m}\n{c}" if len({r[0] for r in table.rows}) > 1 else c
                  for m, c in zip(table.column("model"), table.column("coefficient"))]
        x = np.arange(len(labels))
        for k, (name, col) in enumerate((("recovered", "recovered"), ("series", "predicted: series"),
                                         ("fitted over the field", "predicted: fitted over the field"))):
            ax.bar(x + (k - 1) * 0.27, table.column(col), 0.27, label=name)
        ax.set_xticks(x, labels, fontsize=6)
        ax.axhline(0.0, color="black", lw=0.5)
        ax.legend(fontsize=7)
    ax.set_title("(d) OpenCV's coefficients against Washer's prism to first order", fontsize=9)
    fig.tight_layout()
    return _png(fig)


def detections_csv(run: CalibrationRun) -> str:
    buf = io.StringIO()
    wr = csv.writer(buf, lineterminator="\n")
    wr.writerow(DETECTION_COLUMNS)
    for k, d in enumerate(run.detections):
        if d is not None:
            for i, (x, y) in enumerate(d):
                if math.isfinite(x) and math.isfinite(y):
                    wr.writerow([k, i, repr(float(x)), repr(float(y))])
    return buf.getvalue()


def resolve_calibration_models(name: str) -> tuple[str, ...]:
    if name == "all":
        return tuple(MODEL_FLAGS)
    if name not in MODEL_FLAGS:
        raise InputError(f"--model: unknown model {name!r}; choose one of {', '.join(MODEL_FLAGS)} or all")
    return (name,)


def calibrate_dir(folder: Path, model: str = "thin_prism", detector: str = "edges",
                  detections_file: Path | None = None, figures: bool = True) -> CalibrationRun:
    """``prismlab calibrate``: run and write ``CALIBRATE_FILES`` into the captures folder (all or nothing):
    calibration.json, .yml, .md (with the figures), detections.csv, true_error.png, detections.png,
    coefficients.png, and for a chessboard mrcal's corners.vnl with its command."""
    models = resolve_calibration_models(model)
    if detector not in DETECTORS:
        raise InputError(f"--detector: must be one of {', '.join(DETECTORS)}, got {detector!r}")
    folder = Path(folder)
    folders.check_writable(folder, "calibrate")
    folders.check_names_free(folder, CALIBRATE_FILES, "calibrate")
    with folders.locked(folder):
        run = run_calibration(folder, models, detector, detections_file)
        with folders.writing(folder, CALIBRATE_FILES, "calibrate", lock=False) as stage:
            write_text(stage / CALIBRATION_JSON, json.dumps(calibration_dict(run), indent=2) + "\n")
            write_bytes(stage / CALIBRATION_YML, calibration_yml(run, folders.scratch(stage) / "c.yml"))
            md = "\n".join(t.to_markdown() for t in (calibration_table(run), coefficient_table(run),
                                                      distance_table(run)))
            write_text(stage / DETECTIONS_CSV, detections_csv(run))
            if figures:
                write_bytes(stage / HEATMAP_PNG, heatmap_png(run))
                write_bytes(stage / DETECTIONS_PNG, detections_png(run))
                write_bytes(stage / COEFFICIENTS_PNG, coefficients_png(run))
                md += "".join(f"\n![{name}]({name})\n" for name in (DETECTIONS_PNG, HEATMAP_PNG, COEFFICIENTS_PNG))
            write_text(stage / CALIBRATION_MD, md)
            if run.board.kind == "chessboard":  # mrcal-calibrate-cameras takes chessboards only
                write_text(stage / CORNERS_VNL, corners_vnl(run.detections, len(run.truth)))
                model = next((c.model for c in run.calibrations if c.model in LENSMODELS), "thin_prism")
                focal = float(run.calibrations[0].camera_matrix[0, 0])
                write_text(stage / MRCAL_COMMAND, "#!/bin/sh\n# fits corners.vnl with mrcal (run in this folder)\n"
                           + mrcal_command(model, run.board, run.image_size, focal) + "\n")
    return run


def import_model(folder: Path, model_path: Path) -> tuple[str, TrueError]:
    """``--import-model``: a ``.cameramodel`` (mrcal's, or any in its format) scored against the captures' truth
    like (c): the transform fitted over the grid the boards cover, at their distances."""
    scene, record = read_captures(folder)
    lens, k, dist, size = read_cameramodel(Path(model_path))
    if tuple(size) != tuple(scene.camera.resolution_px):
        raise InputError(f"{model_path}: imagersize {list(size)} is not the captures' {list(scene.camera.resolution_px)}")
    truth = [read_truth(Path(folder) / str(item.get("truth", "")))[2] for item in record["captures"]]
    hull = cv2.convexHull(np.concatenate(truth).astype(np.float32)).reshape(-1, 2)
    cal = Calibration(lens, float("nan"), k, dist, (), (), np.full(18, np.nan), np.zeros(0), ())
    depths = board_depths_mm(scene)
    return lens, true_error(scene, cal, depths[1], hull, depths_mm=depths)
