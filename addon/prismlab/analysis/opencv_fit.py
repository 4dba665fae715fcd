"""Fits of OpenCV's distortion models to the synthetic photographs of a render folder.

The data are the measured centroids of every matched target (``measure``),
never the truth.  The *before* exposure is an ideal pinhole image with the
scene's K, so its normalized coordinates ((x - cx)/fx, (y - cy)/fy) are the
undistorted points; the *after* exposure is the distorted image.  OpenCV's
model (``cv2.projectPoints``, rvec = tvec = 0, object points (xn, yn, 1)) maps
them to the after image with fx, fy fixed at the scene's and the principal
point (cx, cy) of the after view free: it absorbs the prism's constant
deviation.  The free parameters are found by Gauss-Newton on
``cv2.projectPoints``' own Jacobian; ``radial``, ``radial_tangential`` and
``thin_prism`` are linear in them, so the first step is the linear
least-squares solution and the second only confirms it.  Definitions and
what the numbers mean for Washer's prism: ``docs/opencv-fit.md``.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..outputs import commit
from ..scene import frames
from ..outputs.atomic import write_text
from ..scene.frames import PIXEL_CONVENTION
from ..scene.errors import InputError
from ..outputs.tables import Table
from .measure import Analysis, analyze_folder

FIT_FORMAT = "prismlab-opencv-fit/1"
FIT_JSON = "opencv_fit.json"
FIT_MD = "opencv_fit.md"

COEFFICIENTS = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4", "tau_x", "tau_y")
"""OpenCV's order of the 14 distortion coefficients (``distCoeffs``)."""

MODELS = {
    "radial": ("k1", "k2", "k3"),
    "radial_tangential": ("k1", "k2", "p1", "p2", "k3"),
    "thin_prism": ("k1", "k2", "p1", "p2", "k3", "s1", "s2", "s3", "s4"),
    "tilted": ("k1", "k2", "p1", "p2", "k3", "s1", "s2", "s3", "s4", "tau_x", "tau_y"),
}
"""Model name -> its free distortion coefficients; every other coefficient is fixed at 0."""

ALL_MODELS = "all"
_MAX_ITERATIONS = 30
_STEP_TOLERANCE_PX = 1e-9  # a step that moves the projections by less than this (px, over all points) ends the fit
# Columns of cv2.projectPoints' Jacobian: 3 rvec, 3 tvec, fx, fy, cx, cy, then the distortion coefficients.
_JAC_CX = 8
_JAC_DIST = 10


@dataclass(frozen=True)
class Residuals:
    """Distances (px) between the fitted model's projections and a set of points."""

    rms_px: float
    worst_px: float
    worst_label: str

    def to_dict(self) -> dict:
        return {"rms_px": self.rms_px, "worst_px": self.worst_px, "worst_label": self.worst_label}


@dataclass(frozen=True)
class ModelFit:
    """One model fitted: the after view's principal point, all 14 coefficients (0 where fixed), residuals."""

    model: str
    cx: float
    cy: float
    coefficients: dict[str, float]
    iterations: int
    rank: int
    measured: Residuals
    truth: Residuals

    @property
    def free(self) -> tuple[str, ...]:
        return ("cx", "cy") + MODELS[self.model]

    def dist_coeffs(self) -> np.ndarray:
        return np.array([self.coefficients[c] for c in COEFFICIENTS])

    def to_dict(self) -> dict:
        return {
            "model": self.model,
            "free": list(self.free),
            "cx": self.cx,
            "cy": self.cy,
            "dist_coeffs": self.coefficients,
            "iterations": self.iterations,
            "rank": self.rank,
            "residual_measured": self.measured.to_dict(),
            "residual_truth": self.truth.to_dict(),
        }


@dataclass(frozen=True)
class OpenCVFit:
    """Every requested model fitted to one render folder's matched targets."""

    folder: Path
    scene_file: str
    fx: float
    fy: float
    labels: tuple[str, ...]
    fits: tuple[ModelFit, ...]

    def to_dict(self) -> dict:
        return {
            "format": FIT_FORMAT,
            "pixel_convention": PIXEL_CONVENTION,
            "folder": str(self.folder),
            "scene_file": self.scene_file,
            "method": "Gauss-Newton on cv2.projectPoints' Jacobian (rvec = tvec = 0, object points (xn, yn, 1)); "
            "linear least squares in one step for the models linear in their free parameters",
            "fixed": {"fx": self.fx, "fy": self.fy, "skew": 0.0},
            "undistorted_points": "measured before centroids, normalized with the scene's K",
            "distorted_points": "measured after centroids",
            "coefficient_order": list(COEFFICIENTS),
            "targets": list(self.labels),
            "fits": [f.to_dict() for f in self.fits],
        }


def resolve_models(name: str) -> tuple[str, ...]:
    """``all`` or one model name -> the models to fit; anything else is refused."""
    if name == ALL_MODELS:
        return tuple(MODELS)
    if name not in MODELS:
        raise InputError(f"--model: unknown model {name!r}; choose one of {', '.join(MODELS)} or {ALL_MODELS}")
    return (name,)


def camera_matrix(fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def project(normalized: np.ndarray, fx: float, fy: float, cx: float, cy: float, dist: np.ndarray) -> np.ndarray:
    """OpenCV's distorted pixel positions (N, 2) of undistorted normalized points (N, 2)."""
    obj = np.column_stack([normalized, np.ones(len(normalized))])
    img, _ = cv2.projectPoints(obj, np.zeros(3), np.zeros(3), camera_matrix(fx, fy, cx, cy), dist)
    return img.reshape(-1, 2)


def _residuals(projected: np.ndarray, points: np.ndarray, labels: tuple[str, ...]) -> Residuals:
    err = np.linalg.norm(projected - points, axis=1)
    worst = int(np.argmax(err))
    return Residuals(float(np.sqrt(np.mean(err**2))), float(err[worst]), labels[worst])


def fit_model(
    model: str,
    normalized: np.ndarray,
    observed: np.ndarray,
    fx: float,
    fy: float,
    principal_point: tuple[float, float],
    labels: tuple[str, ...],
    truth: np.ndarray | None = None,
) -> ModelFit:
    """Fit ``model`` (free: cx, cy and its coefficients) to observed px (N, 2) of normalized points (N, 2).

    ``principal_point`` is the starting (cx, cy); ``truth`` (N, 2), if given,
    is only compared with, never fitted.
    """
    free = MODELS[model]
    if len(normalized) * 2 < len(free) + 2:
        raise InputError(f"model {model}: {len(normalized)} matched targets are too few for {len(free) + 2} parameters")
    obj = np.column_stack([normalized, np.ones(len(normalized))])
    columns = [_JAC_CX, _JAC_CX + 1] + [_JAC_DIST + COEFFICIENTS.index(c) for c in free]
    cx, cy = principal_point
    dist = np.zeros(len(COEFFICIENTS))
    target = observed.reshape(-1)
    rank = 0
    iterations = 0
    for iterations in range(1, _MAX_ITERATIONS + 1):
        img, jac = cv2.projectPoints(obj, np.zeros(3), np.zeros(3), camera_matrix(fx, fy, cx, cy), dist)
        a = jac[:, columns]
        scale = np.linalg.norm(a, axis=0)
        scale[scale == 0.0] = 1.0
        scaled, _, rank, _ = np.linalg.lstsq(a / scale, target - img.reshape(-1), rcond=None)
        step = scaled / scale
        cx, cy = cx + step[0], cy + step[1]
        for c, d in zip(free, step[2:]):
            dist[COEFFICIENTS.index(c)] += d
        if np.max(np.abs(scaled)) < _STEP_TOLERANCE_PX:
            break
    projected = project(normalized, fx, fy, cx, cy, dist)
    measured = _residuals(projected, observed, labels)
    versus_truth = _residuals(projected, truth, labels) if truth is not None else Residuals(math.nan, math.nan, "")
    return ModelFit(model, float(cx), float(cy), dict(zip(COEFFICIENTS, map(float, dist))), iterations, int(rank),
                    measured, versus_truth)


def fit_analysis(analysis: Analysis, models: tuple[str, ...]) -> OpenCVFit:
    """Fit each model to the targets measured in both exposures of ``analysis``."""
    matched = [m for m in analysis.targets if m.before is not None and m.after is not None]
    (fx, _, cx0), (_, fy, cy0), _ = analysis.scene.camera_matrix
    labels = tuple(m.target.label for m in matched)
    before = np.array([m.before for m in matched], dtype=float).reshape(-1, 2)
    normalized = np.column_stack(frames.px_to_normalized(before[:, 0], before[:, 1], fx, fy, cx0, cy0))
    observed = np.array([m.after for m in matched], dtype=float).reshape(-1, 2)
    truth = np.array([m.true_after for m in matched], dtype=float).reshape(-1, 2)
    fits = tuple(fit_model(name, normalized, observed, fx, fy, (cx0, cy0), labels, truth) for name in models)
    return OpenCVFit(analysis.folder.path, analysis.folder.scene_file, fx, fy, labels, fits)


def fit_table(fit: OpenCVFit) -> Table:
    """One row per model: the after view's principal point, OpenCV's 14 coefficients (blank = fixed at 0), residuals."""
    columns = ("model", "cx", "cy") + COEFFICIENTS + (
        "rms_px", "worst_px", "worst_label", "truth_rms_px", "truth_worst_px")
    rows = []
    for f in fit.fits:
        coeffs = tuple(f.coefficients[c] if c in MODELS[f.model] else None for c in COEFFICIENTS)
        rows.append((f.model, f.cx, f.cy) + coeffs + (
            f.measured.rms_px, f.measured.worst_px, f.measured.worst_label, f.truth.rms_px, f.truth.worst_px))
    digits = {c: 3 for c in ("cx", "cy")} | {c: 4 for c in ("rms_px", "worst_px", "truth_rms_px", "truth_worst_px")}
    digits |= {c: 7 for c in COEFFICIENTS}
    return Table(
        columns,
        tuple(rows),
        title=f"OpenCV distortion models fitted to {fit.folder} ({len(fit.labels)} matched targets)",
        digits=digits,
        notes=(
            f"fx = {fit.fx:.3f} px, fy = {fit.fy:.3f} px fixed (the scene's K); cx, cy of the after view free.",
            "Undistorted points: measured before centroids, normalized with the scene's K; "
            "fitted to the measured after centroids.",
            "Coefficients in OpenCV's distCoeffs order; blank = not in the model (fixed at 0).",
            "rms_px, worst_px: cv2.projectPoints of the fit against the measured after centroids; "
            "truth_*: the same projections against the exact trace's centroid truth (comparison only).",
            f"Pixels: {PIXEL_CONVENTION}.",
        ),
    )


def write_fit(fit: OpenCVFit, out_dir: Path) -> tuple[Path, Path]:
    """Write ``opencv_fit.json`` and ``opencv_fit.md`` into ``out_dir`` (atomically)."""
    json_path, md_path = Path(out_dir) / FIT_JSON, Path(out_dir) / FIT_MD
    write_text(json_path, json.dumps(fit.to_dict(), indent=2) + "\n")
    write_text(md_path, fit_table(fit).to_markdown())
    return json_path, md_path


def fit_dir(path: Path, model: str = ALL_MODELS) -> OpenCVFit:
    """Measure the render folder ``path``, fit the models and write the results into it."""
    models = resolve_models(model)
    commit.check_writable(Path(path), "fit")
    commit.check_names_free(Path(path), commit.FIT_FILES, "fit")
    with commit.locked(Path(path)):
        fit = fit_analysis(analyze_folder(Path(path)), models)
        with commit.writing(Path(path), (), "fit", lock=False) as stage:  # both files or neither
            write_fit(fit, stage)
    return fit
