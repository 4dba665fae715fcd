"""The render folder's contract, written and read by one definition: ``before.exr``, ``after.exr`` and
``scene.json`` (docs/rendering.md).

``scene.json`` (format ``prismlab-scene/1``) holds the resolved scene under ``scene``, the exact trace's
derived quantities, the render settings, the versions and each exposure's file and times; each EXR header
carries the same facts as ``prismlab:*`` strings.  Pixel coordinates follow OpenCV (``PIXEL_CONVENTION``).
``prismlab.blender.render`` and ``prismlab.analysis.synthetic`` write it; ``prismlab.analysis.inputs`` reads it.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from .scene import reader
from .scene.errors import InputError
from .scene.frames import PIXEL_CONVENTION
from .scene.model import Scene
from .scene.reader import from_dict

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
    ``trace.derived_quantities(scene)``; ``render``: its settings; ``exposures``: exposure -> file and times)."""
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
