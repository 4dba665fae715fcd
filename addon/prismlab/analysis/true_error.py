"""(c) and (e) of ``prismlab calibrate``: a calibrated model against the exact trace over a dense grid of the
frame, after fitting the rigid transform between the calibrated and the true camera frames (as mrcal's
projection-diff does), at the boards' distances and at multiples of them."""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from ..optics.captures import _rays_opencv, poses
from ..scene.frames import px_to_sensor_mm
from ..scene.model import Scene
from .opencv_calibration import Calibration, opencv_dist

GRID_STEP_PX = 16  # the dense grid of (c): one point every this many pixels
DISTANCE_FACTORS = (0.5, 0.75, 1.0, 1.5, 2.0, 4.0, 10.0)  # (e): the error at these multiples of the boards' distance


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
