"""Where each OpenCV model stops fitting: the calibration preset's captures through prisms of several powers,
each calibrated with every model from the exact corners (the ideal detector, so that only the model's error
remains), scored by the true projection error (docs/calibration.md, "The sweep").

Nothing is rendered or painted: the detections are the exact corners (``optics.captures.capture_truth``),
so the detector is not what is measured here, only the models.  ``scripts/calibration_sweep.py`` runs it.
"""
from __future__ import annotations

import dataclasses
import io
from pathlib import Path

from ..analysis import opencv_calibration, true_error
from ..optics.captures import capture_truth
from ..optics.checks import load_scene
from ..optics import derived
from ..scene.model import Scene
from ..outputs.tables import Table
from ..optics.wedge import apex_from_power

POWERS = (0.0, 0.5, 1.0, 2.0, 3.0, 5.0)
MODELS = ("pinhole", "radial", "radial_tangential", "thin_prism", "rational", "tilted")


def with_power(base: Scene, power: float) -> Scene:
    """The same camera, board and capture ranges through a prism of ``power`` prism dioptres (none at 0); its
    poses (``captures.poses``) are drawn again so that the board stays in the frame."""
    import math

    if power == 0.0:
        scene = dataclasses.replace(base, optics=())
    else:
        prism = base.prism
        apex = math.degrees(apex_from_power(power, prism.refractive_index))
        prism = dataclasses.replace(prism, apex_deg=apex, power_prism_dioptres=power)
        scene = dataclasses.replace(base, optics=(prism,))
        # the glass as thin as the preset's, or just thick enough to cover the field at its apex edge
        edge = derived.prism_aperture_radius_mm(scene) * math.tan(math.radians(apex))
        scene = dataclasses.replace(scene, optics=(dataclasses.replace(
            prism, axial_thickness_mm=max(prism.axial_thickness_mm, edge + 0.5)),))
    return scene


def run_sweep(scene_file, powers=POWERS, models=MODELS) -> Table:
    """One row per (power, model): the reprojection RMS and the true error (covered, whole frame)."""
    import cv2
    import numpy as np

    base = load_scene(scene_file)
    rows = []
    for power in powers:
        scene = with_power(base, power)
        truth = [px for _, px, _ in capture_truth(scene)]
        size = tuple(scene.camera.resolution_px)
        depths = true_error.board_depths_mm(scene)
        hull = cv2.convexHull(np.concatenate(truth).astype(np.float32)).reshape(-1, 2)
        cals = [opencv_calibration.calibrate(m, scene.target.object_points(), truth, size) for m in models]
        for cal, te in ((c, true_error.true_error(scene, c, depths[1], hull, depths_mm=depths)) for c in cals):
            near, far = te.by_distance[0], te.by_distance[-1]
            rows.append((power, cal.model, cal.rms_px, te.covered_rms_px, te.covered_worst_px, te.rms_px,
                         near[1], far[1]))
    return Table(("prism (prism dioptres)", "model", "reprojection RMS (px)", "true RMS, covered (px)",
                  "true worst, covered (px)", "true RMS, frame (px)", "true RMS at 0.5 x distance (px)",
                  "true RMS at 10 x distance (px)"), tuple(rows),
                 title=f"OpenCV's models against prisms of increasing power ({Path(scene_file).name}, exact corners)",
                 places=4, digits={"prism (prism dioptres)": 1})


def sweep_png(table: Table) -> bytes:
    """The true error (covered) and the reprojection RMS against the prism's power, one line per model."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    powers, models = table.column("prism (prism dioptres)"), table.column("model")
    true, reproj = table.column("true RMS, covered (px)"), table.column("reprojection RMS (px)")
    for name in dict.fromkeys(models):
        idx = [i for i, m in enumerate(models) if m == name]
        line, = ax.plot([powers[i] for i in idx], [true[i] for i in idx], "o-", label=f"{name}: true error")
        ax.plot([powers[i] for i in idx], [reproj[i] for i in idx], "x:", color=line.get_color())
    ax.set_yscale("log")
    ax.set_xlabel("prism power (prism dioptres)")
    ax.set_ylabel("px (RMS)")
    ax.set_title("true projection error (o, solid) and reprojection RMS (x, dotted)", fontsize=10)
    ax.legend(fontsize=7, ncol=2)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()
