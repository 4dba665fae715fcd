"""One camera model calibrated by ``cv2.calibrateCameraExtended`` from the detections (``--model``: which of
OpenCV's coefficients are free), and OpenCV's distortion vector of it."""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..scene.errors import InputError
from .board_detection import found_rows
from .opencv_fit import COEFFICIENTS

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


def resolve_calibration_models(name: str) -> tuple[str, ...]:
    if name == "all":
        return tuple(MODEL_FLAGS)
    if name not in MODEL_FLAGS:
        raise InputError(f"--model: unknown model {name!r}; choose one of {', '.join(MODEL_FLAGS)} or all")
    return (name,)
