"""The whole calibration of a captures folder, nothing written: detect every capture, calibrate each model,
score it against the truth (``prismlab calibrate``'s values; ``analysis.calibrate`` writes them); and a
``.cameramodel`` scored the same way (``--import-model``)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..optics.captures import poses
from ..optics.checks import check_scene
from ..optics.opencv_prism import fitted_coefficients, predicted_coefficients
from ..render_folder import read_captures_record, read_truth
from ..scene.errors import InputError
from ..scene.model import Scene
from ..scene.reader import from_dict
from .board_detection import detect, found_rows, read_detections
from .inputs import read_exposure
from .mrcal_io import read_cameramodel
from .opencv_calibration import Calibration, calibrate
from .true_error import TrueError, board_depths_mm, true_error

DETECTORS = ("edges", "opencv", "truth")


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
