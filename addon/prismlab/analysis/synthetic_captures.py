"""A captures folder without Blender: each capture painted with the exact area coverage of the board's exact
image (``synthetic.paint_polygons`` of every square's traced outline, all at once), beside the same truth and
``captures.json`` a render writes.  For tests, and for trying a detector without rendering."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import __version__
from ..optics.capture_regions import white_regions_px
from ..optics.captures import board_points_px, capture_truth, poses
from ..outputs.atomic import write_text
from ..scene.model import Scene
from ..render_folder import CAPTURES_FILE, captures_record, image_name, truth_csv, truth_name
from .synthetic import paint_polygons, write_exr

EDGE_POINTS = 16  # traced points along each edge of a square's outline


def paint_capture(scene: Scene, pose, level: float = 1.0) -> np.ndarray:
    """One capture (H, W): the board (margin included) white at ``level``, its black squares 0."""
    w, h = scene.camera.resolution_px
    image = np.zeros((h, w))
    outlines = scene.target.feature_outlines_mm()
    if outlines is not None:  # white discs on black
        traced = board_points_px(scene, np.concatenate(outlines), pose)
        rings = np.split(traced, np.cumsum([len(r) for r in outlines])[:-1])
        paint_polygons(image, rings, [level] * len(rings))
        return np.clip(image, 0.0, level)
    outline, black = white_regions_px(scene, scene.target, pose, EDGE_POINTS)
    paint_polygons(image, [outline, *black], [level] + [-level] * len(black))
    return np.clip(image, 0.0, level)


def write_captures_folder(folder: Path, scene: Scene, scene_file: str = "") -> Path:
    """Write ``captures/NNN.exr`` (painted), ``captures/NNN.csv`` and ``captures.json`` into ``folder``."""
    folder = Path(folder)
    (folder / "captures").mkdir(parents=True, exist_ok=True)
    truth = capture_truth(scene)
    labels = scene.target.labels()
    per = []
    for k, (pose, (points, px, miss)) in enumerate(zip(poses(scene), truth)):
        write_exr(folder / image_name(k), paint_capture(scene, pose).astype(np.float32))
        write_text(folder / truth_name(k), truth_csv(labels, points, px))
        per.append({"image": image_name(k), "truth": truth_name(k), "rvec": list(pose.rvec),
                    "tvec_mm": list(pose.tvec_mm), "forward_check_worst_px": float(miss.max())})
    record = captures_record(scene, poses(scene), scene_file, {"synthetic": "exact area coverage of the traced outlines"},
                             {"prismlab": __version__, "blender": ""}, per,
                             max(float(m.max()) for _, _, m in truth))
    write_text(folder / CAPTURES_FILE, json.dumps(record, indent=2) + "\n")
    return folder
