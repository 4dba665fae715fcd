"""The captures folder's contract, written and read by one definition (docs/calibration.md).

    captures.json        format prismlab-captures/1: camera_matrix (the pinhole's nominal K), resolution_px,
                         the resolved scene (board, prism, camera, render; the captures as explicit poses),
                         per capture its image, its truth file and the board pose (rvec, tvec_mm in OpenCV's
                         camera frame: x right, y down, z forward), the truth's check, the versions
    captures/NNN.exr     capture NNN: linear float RGB, white squares = the board's emission, black = 0
    captures/NNN.csv     its exact truth: id, X_mm, Y_mm, Z_mm (board frame), x_px, y_px (OpenCV pixels)

``prismlab.blender.captures`` writes it; ``prismlab.analysis.calibrate`` reads it (the images to detect, the
truth only to score).  Pixel coordinates follow OpenCV (``PIXEL_CONVENTION``).
"""
from __future__ import annotations

import csv
import io
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from .frames import PIXEL_CONVENTION
from .optics.captures import BoardScene, board_points_px, board_scene_from_dict, forward_miss_px
from .spec import InputError, shorten

CAPTURES_FORMAT = "prismlab-captures/1"
CAPTURES_FILE = "captures.json"
CAPTURES_DIR = "captures"
TRUTH_COLUMNS = ("id", "X_mm", "Y_mm", "Z_mm", "x_px", "y_px")
MAX_CAPTURES_JSON_BYTES = 1 << 24
MAX_TRUTH_CSV_BYTES = 1 << 22


def image_name(k: int) -> str:
    return f"{CAPTURES_DIR}/{k:03d}.exr"


def truth_name(k: int) -> str:
    return f"{CAPTURES_DIR}/{k:03d}.csv"


def scene_dict(bs: BoardScene) -> dict[str, Any]:
    """The resolved board scene file, every default filled in, the captures as explicit poses: re-read by
    ``board_scene_from_dict`` it gives the same scene and poses."""
    out = bs.scene.to_dict()
    out["board"] = {k: v for k, v in asdict(bs.board).items()}
    out["captures"] = {"in_frame": bs.captures.in_frame, "margin_px": bs.captures.margin_px,
                       "poses": [{"rvec": list(p.rvec), "tvec_mm": list(p.tvec_mm)} for p in bs.poses]}
    return out


def capture_truth(bs: BoardScene) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per capture: (object points (N, 3) mm, exact image (N, 2) px, forward-trace miss (N,) px)."""
    points = bs.board.object_points()
    out = []
    for pose in bs.poses:
        px = board_points_px(bs.scene, points, pose)
        out.append((points, px, forward_miss_px(bs.scene, px, points, pose)))
    return out


def truth_csv(labels: list[str], points: np.ndarray, px: np.ndarray) -> str:
    """One capture's truth as CSV text (full float precision)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(TRUTH_COLUMNS)
    for label, p, q in zip(labels, points, px):
        w.writerow([label, repr(float(p[0])), repr(float(p[1])), repr(float(p[2])), repr(float(q[0])),
                    repr(float(q[1]))])
    return buf.getvalue()


def captures_record(bs: BoardScene, scene_file: str, render: dict[str, Any] | None, versions: dict[str, str],
                    per_capture: list[dict[str, Any]], worst_miss_px: float) -> dict[str, Any]:
    """The ``captures.json`` of a render of ``bs``."""
    return {
        "format": CAPTURES_FORMAT,
        "pixel_convention": PIXEL_CONVENTION,
        "scene_file": scene_file,
        "camera_matrix": [list(row) for row in bs.scene.camera_matrix],
        "resolution_px": list(bs.scene.camera.resolution_px),
        "board": {"kind": bs.board.kind, "object_points": "(col * square_mm, row * square_mm, 0), row-major"},
        "scene": scene_dict(bs),
        "truth": {"method": "Newton on the exact forward trace to 1e-9 px",
                  "forward_check_worst_px": worst_miss_px},
        "render": render,
        "versions": versions,
        "captures": per_capture,
    }


def read_captures(folder: Path) -> tuple[BoardScene, dict[str, Any]]:
    """Read ``captures.json`` of ``folder`` and rebuild its board scene and poses."""
    from .spec import read_regular_file

    path = Path(folder) / CAPTURES_FILE
    if not path.is_file():
        raise InputError(f"{path}: missing (not a captures folder: render a scene with [board] first)")
    try:
        data = json.loads(read_regular_file(path, MAX_CAPTURES_JSON_BYTES, "captures record").decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise InputError(f"{path}: not valid JSON ({shorten(str(exc))})") from None
    if not isinstance(data, dict) or data.get("format") != CAPTURES_FORMAT:
        raise InputError(f"{path}: format is not {CAPTURES_FORMAT!r}")
    if not isinstance(data.get("scene"), dict) or not isinstance(data.get("captures"), list):
        raise InputError(f"{path}: has no 'scene' object or 'captures' list")
    bs = board_scene_from_dict(data["scene"], source=str(path))
    if len(data["captures"]) != len(bs.poses):
        raise InputError(f"{path}: {len(data['captures'])} captures listed, {len(bs.poses)} poses")
    return bs, data


def read_truth(path: Path) -> tuple[list[str], np.ndarray, np.ndarray]:
    """(ids, object points (N, 3) mm, exact image (N, 2) px) of one capture's truth CSV."""
    from .spec import read_regular_file

    text = read_regular_file(path, MAX_TRUTH_CSV_BYTES, "truth file").decode("utf-8", "replace")
    rows = list(csv.reader(io.StringIO(text)))
    if not rows or tuple(rows[0]) != TRUTH_COLUMNS:
        raise InputError(f"{path}: expected the columns {', '.join(TRUTH_COLUMNS)}")
    try:
        ids = [r[0] for r in rows[1:]]
        values = np.array([[float(v) for v in r[1:]] for r in rows[1:]], float).reshape(-1, 5)
    except (ValueError, IndexError):
        raise InputError(f"{path}: a row is not id and five numbers") from None
    return ids, values[:, :3], values[:, 3:]
