"""The render folder's contract, written and read by one definition: ``before.exr``, ``after.exr`` and
``scene.json`` (docs/rendering.md).

``scene.json`` (format ``prismlab-scene/1``) holds the resolved scene under ``scene``, the exact trace's
derived quantities, the render settings, the versions and each exposure's file and times; each EXR header
carries the same facts as ``prismlab:*`` strings.  Pixel coordinates follow OpenCV (``PIXEL_CONVENTION``).
``prismlab.blender.render`` and ``prismlab.analysis.synthetic`` write it; ``prismlab.analysis.inputs`` reads it.
"""
from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Any

from .scene import reader
from .scene.errors import InputError
from .scene.frames import PIXEL_CONVENTION
from .scene.model import Scene
from .scene.reader import Bounds, csv_rows, from_dict

__all__ = ["EXPOSURES", "EXPOSURE_FILES", "PIXEL_CONVENTION", "SAME_IN_BOTH", "SCENE_FILE", "SCENE_FORMAT",
           "header_strings", "read_scene_record", "scene_record"]

SCENE_FORMAT = "prismlab-scene/1"
SCENE_FILE = "scene.json"
EXPOSURE_FILES = {"before": "before.exr", "after": "after.exr"}
EXPOSURES = tuple(EXPOSURE_FILES)  # ("before", "after"): without and with the prism (and the camera's tip)
# Header strings the renderer writes identically into both exposures of one render.
SAME_IN_BOTH = ("prismlab:scene_file", "prismlab:seed", "prismlab:samples", "prismlab:version")


def scene_record(scene: Scene, scene_file: str, derived: dict[str, Any], render: dict[str, Any] | None,
                 versions: dict[str, str], exposures: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The ``scene.json`` of a render of ``scene`` (``derived``: the exact trace's
    ``optics.derived.derived_quantities(scene)``; ``render``: its settings; ``exposures``: exposure -> file and times)."""
    return {
        "format": SCENE_FORMAT,
        "pixel_convention": PIXEL_CONVENTION,
        "scene_file": scene_file,
        "scene": scene.to_dict(),
        "derived": derived,
        "render": render,
        "versions": versions,
        "exposures": exposures,
    }


def header_strings(record: dict[str, Any], exposure: str) -> dict[str, str]:
    """The ``prismlab:*`` string attributes of an exposure's EXR header: the facts of ``record``."""
    scene = record["scene"]
    return {
        "prismlab:format": record["format"],
        "prismlab:pixel_convention": record["pixel_convention"],
        "prismlab:exposure": exposure,
        "prismlab:title": scene.get("title", ""),
        "prismlab:scene_file": record["scene_file"],
        "prismlab:seed": str(scene["render"]["seed"]),
        "prismlab:samples": str(scene["render"]["samples"]),
        "prismlab:seconds": f"{record['exposures'][exposure]['seconds']:.3f}",
        "prismlab:cpu_seconds": f"{record['exposures'][exposure]['cpu_seconds']:.3f}",
        "prismlab:version": record["versions"]["prismlab"],
        "prismlab:blender": record["versions"]["blender"],
        "prismlab:scene": json.dumps(scene, separators=(",", ":")),
        "prismlab:derived": json.dumps(record["derived"], separators=(",", ":")),
        "prismlab:render": json.dumps(record["render"], separators=(",", ":")),
    }


def read_scene_record(path: Path) -> tuple[Scene, dict[str, Any]]:
    """Read ``scene.json`` and rebuild its scene with ``scene.reader.from_dict``."""
    if not os.path.lexists(path):
        raise InputError(f"{path}: missing")
    data = reader.load_json(path, reader.SCENE_RECORD)
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a JSON object")
    if data.get("format") != SCENE_FORMAT:
        raise InputError(f"{path}: format is {data.get('format')!r}; expected {SCENE_FORMAT!r}")
    if not isinstance(data.get("scene"), dict):
        raise InputError(f"{path}: has no 'scene' object")
    scene = from_dict(data["scene"], source=str(path))
    return scene, data


# --------------------------------------------------------------------------- the captures folder of a board scene
# (docs/calibration.md)
#
#     captures.json        format prismlab-captures/1: camera_matrix (the pinhole's nominal K), resolution_px, the
#                          resolved scene (board, prism, camera, render; the captures as explicit poses), per capture
#                          its image, its truth file and the board pose (rvec, tvec_mm in OpenCV's camera frame: x
#                          right, y down, z forward), the truth's check, the versions
#     captures/NNN.exr     capture NNN: linear float RGB, white squares = the board's emission, black = 0
#     captures/NNN.csv     its exact truth: id, X_mm, Y_mm, Z_mm (board frame), x_px, y_px (OpenCV pixels)
#
# ``prismlab.blender.captures`` writes it; ``prismlab.analysis.calibrate`` reads it (the images to detect, the truth
# only to score).

CAPTURES_FORMAT = "prismlab-captures/1"
CAPTURES_FILE = "captures.json"
CAPTURES_DIR = "captures"
TRUTH_COLUMNS = ("id", "X_mm", "Y_mm", "Z_mm", "x_px", "y_px")
CAPTURES_RECORD = Bounds("captures record", 16 << 20, 400_000, 16 << 20)


def image_name(k: int) -> str:
    return f"{CAPTURES_DIR}/{k:03d}.exr"


def truth_name(k: int) -> str:
    return f"{CAPTURES_DIR}/{k:03d}.csv"


def scene_dict(scene, poses) -> dict[str, Any]:
    """The resolved board scene file, every default filled in, the captures as explicit ``poses``: re-read by
    the scene reader it gives the same scene and poses."""
    out = scene.to_dict()
    captures = scene.target.captures
    out["captures"] = {"in_frame": captures.in_frame, "margin_px": captures.margin_px,
                       "poses": [{"rvec": list(p.rvec), "tvec_mm": list(p.tvec_mm)} for p in poses]}
    return out


def truth_csv(labels: list[str], points, px) -> str:
    """One capture's truth as CSV text (full float precision)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(TRUTH_COLUMNS)
    for label, p, q in zip(labels, points, px):
        w.writerow([label, repr(float(p[0])), repr(float(p[1])), repr(float(p[2])), repr(float(q[0])),
                    repr(float(q[1]))])
    return buf.getvalue()


def captures_record(scene, poses, scene_file: str, render: dict[str, Any] | None, versions: dict[str, str],
                    per_capture: list[dict[str, Any]], worst_miss_px: float) -> dict[str, Any]:
    """The ``captures.json`` of a render of a board ``scene`` in its ``poses``."""
    return {
        "format": CAPTURES_FORMAT,
        "pixel_convention": PIXEL_CONVENTION,
        "scene_file": scene_file,
        "camera_matrix": [list(row) for row in scene.camera_matrix],
        "resolution_px": list(scene.camera.resolution_px),
        "board": {"kind": scene.target.KIND, "object_points": scene.target.OBJECT_POINTS},
        "scene": scene_dict(scene, poses),
        "truth": {"method": "Newton on the exact forward trace to 1e-9 px",
                  "forward_check_worst_px": worst_miss_px},
        "render": render,
        "versions": versions,
        "captures": per_capture,
    }


def read_truth(path: Path):
    """(ids, object points (N, 3) mm, exact image (N, 2) px) of one capture's truth CSV (the bounded reader)."""
    import numpy as np

    rows = list(csv_rows(path, reader.TRUTH_TABLE))
    if not rows or tuple(rows[0][1]) != TRUTH_COLUMNS:
        raise InputError(f"{path}: expected the columns {', '.join(TRUTH_COLUMNS)}")
    try:
        ids = [r[0] for _, r in rows[1:]]
        values = np.array([[float(v) for v in r[1:6]] for _, r in rows[1:]], float).reshape(-1, 5)
    except (ValueError, IndexError):
        raise InputError(f"{path}: a row is not an id and five numbers") from None
    return ids, values[:, :3], values[:, 3:]


def read_captures_record(folder: Path) -> dict[str, Any]:
    """``captures.json`` of ``folder``, checked to be a captures record (the scene is rebuilt by the reader)."""
    path = Path(folder) / CAPTURES_FILE
    if not os.path.lexists(path):
        raise InputError(f"{path}: missing (not a captures folder: render a scene with [board] first)")
    data = reader.load_json(path, CAPTURES_RECORD)
    if not isinstance(data, dict) or data.get("format") != CAPTURES_FORMAT:
        raise InputError(f"{path}: format is not {CAPTURES_FORMAT!r}")
    if not isinstance(data.get("scene"), dict) or not isinstance(data.get("captures"), list):
        raise InputError(f"{path}: has no 'scene' object or 'captures' list")
    return data
