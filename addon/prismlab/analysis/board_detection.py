"""The board's features in one capture, from the pixels alone (OpenCV's detectors, refined) or from the
user's detections file: the first step of ``prismlab calibrate`` (``analysis.calibrate``).  OpenCV pixels."""
from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from ..scene.errors import InputError
from ..scene.reader import DETECTIONS, csv_rows
from .board_corners import refine_corners

DETECTION_COLUMNS = ("capture", "id", "x_px", "y_px")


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
