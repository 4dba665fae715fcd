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
from pathlib import Path

import cv2
import numpy as np

from ..outputs import commit as folders
from ..outputs.atomic import write_bytes, write_text
from ..outputs.tables import Table
from ..scene.frames import PIXEL_CONVENTION
from ..scene.errors import InputError
from .board_detection import DETECTION_COLUMNS, found_rows
from .calibration_run import DETECTORS, CalibrationRun, detection_summary, run_calibration
from .mrcal_io import CORNERS_VNL, LENSMODELS, MRCAL_COMMAND, corners_vnl, mrcal_command
from .opencv_calibration import MODEL_FREE, opencv_dist, resolve_calibration_models
from .opencv_fit import COEFFICIENTS
from .true_error import GRID_STEP_PX

CALIBRATION_FORMAT = "prismlab-calibration/1"
CALIBRATION_JSON, CALIBRATION_YML, CALIBRATION_MD = "calibration.json", "calibration.yml", "calibration.md"
DETECTIONS_CSV = "detections.csv"
HEATMAP_PNG = "true_error.png"
DETECTIONS_PNG = "detections.png"
COEFFICIENTS_PNG = "coefficients.png"
CALIBRATE_FILES = (CALIBRATION_JSON, CALIBRATION_YML, CALIBRATION_MD, DETECTIONS_CSV, HEATMAP_PNG, DETECTIONS_PNG,
                   COEFFICIENTS_PNG, CORNERS_VNL, MRCAL_COMMAND)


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
