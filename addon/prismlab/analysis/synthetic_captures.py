"""A captures folder without Blender: each capture painted with the exact area coverage of the board's exact
image (``synthetic.paint_polygon`` of every square's traced outline), beside the same truth and
``captures.json`` a render writes.  For tests, and for trying a detector without rendering."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import __version__
from ..optics.captures import BoardScene, board_points_px, capture_truth
from ..outputs.atomic import write_text
from ..render_folder import CAPTURES_FILE, captures_record, image_name, truth_csv, truth_name
from .synthetic import paint_polygon, write_exr

EDGE_POINTS = 16  # traced points along each edge of a square's outline


def _outline(bs: BoardScene, pose, x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    f = np.arange(EDGE_POINTS) / EDGE_POINTS
    sides = [np.column_stack([x0 + f * (x1 - x0), np.full_like(f, y0)]),
             np.column_stack([np.full_like(f, x1), y0 + f * (y1 - y0)]),
             np.column_stack([x1 - f * (x1 - x0), np.full_like(f, y1)]),
             np.column_stack([np.full_like(f, x0), y1 - f * (y1 - y0)])]
    return board_points_px(bs.scene, np.concatenate(sides), pose)


def paint_capture(bs: BoardScene, pose, level: float = 1.0) -> np.ndarray:
    """One capture (H, W): the board (margin included) white at ``level``, its black squares 0."""
    w, h = bs.scene.camera.resolution_px
    image = np.zeros((h, w))
    board = bs.board
    paint_polygon(image, _outline(bs, pose, *board.extent_mm()), level)
    s = board.square_mm
    for j in range(board.rows + 1):
        for i in range(board.cols + 1):
            if (i + j) % 2 == 0:
                paint_polygon(image, _outline(bs, pose, (i - 1) * s, (j - 1) * s, i * s, j * s), -level)
    return np.clip(image, 0.0, level)


def write_captures_folder(folder: Path, bs: BoardScene, scene_file: str = "") -> Path:
    """Write ``captures/NNN.exr`` (painted), ``captures/NNN.csv`` and ``captures.json`` into ``folder``."""
    folder = Path(folder)
    (folder / "captures").mkdir(parents=True, exist_ok=True)
    truth = capture_truth(bs)
    labels = bs.board.labels()
    per = []
    for k, (pose, (points, px, miss)) in enumerate(zip(bs.poses, truth)):
        write_exr(folder / image_name(k), paint_capture(bs, pose).astype(np.float32))
        write_text(folder / truth_name(k), truth_csv(labels, points, px))
        per.append({"image": image_name(k), "truth": truth_name(k), "rvec": list(pose.rvec),
                    "tvec_mm": list(pose.tvec_mm), "forward_check_worst_px": float(miss.max())})
    record = captures_record(bs, scene_file, {"synthetic": "exact area coverage of the traced outlines"},
                             {"prismlab": __version__, "blender": ""}, per,
                             max(float(m.max()) for _, _, m in truth))
    write_text(folder / CAPTURES_FILE, json.dumps(record, indent=2) + "\n")
    return folder
