"""The JSON Schemas of the scene file and the sweep file, shipped in ``prismlab/schemas/`` for editors
(taplo, Even Better TOML: docs/scene-format.md) and printed by ``prismlab schema scene|sweep``.

The scene file's comes from ``scene.schema``; the sweep file's from the same sections (its varied keys) and
the sensor's dataclass.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable

from ..imaging.sensor import PSFS, Sensor
from ..scene import schema as base
from ..scene.schema import DRAFT, scene_sections, section_schema
from . import sweep_file as sweep

SCHEMAS_DIR = Path(__file__).resolve().parents[1] / "schemas"
"""The shipped schemas, package data (``scene.schema.json``, ``sweep.schema.json``)."""


def _varied_keys(sections: dict[str, dict[str, Any]], form: Callable[[dict[str, Any]], dict[str, Any]]
                 ) -> dict[str, Any]:
    """``"table.key"`` of every key a sweep may vary, each with ``form(the key's schema)``: not those a worker
    sets (``sweep_file.SET_BY_WORKER``) nor the frame's own record of what it leaves out."""
    fixed = {*sweep.SET_BY_WORKER, "camera.outside_frame"}
    return {f"{table}.{key}": form(prop) for table, section in sections.items()
            for key, prop in section["properties"].items() if f"{table}.{key}" not in fixed}


def sweep_schema() -> dict[str, Any]:
    """The sweep file's JSON Schema (docs/sweeps.md)."""
    sections = {name: s for name, s in scene_sections().items() if name in sweep.TABLES}
    sections["sensor"] = section_schema(Sensor, {"psf": {"type": "string", "enum": list(PSFS)}})
    camera = sections["camera"]["properties"]
    grid = _varied_keys(sections, lambda p: {"type": "array", "items": p, "minItems": 1,
                                             "maxItems": sweep.MAX_VALUES})
    numeric = {k: v for k, v in _varied_keys(sections, lambda p: p).items() if v.get("type") in ("number", "integer")}
    random = {k: {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2,
                  "description": "[low, high]"} for k in numeric}
    return {
        "$schema": DRAFT,
        "title": "prismlab sweep file",
        "description": "A parameter sweep over a scene (prismlab docs sweeps).",
        "type": "object",
        "properties": {
            "title": {"type": "string"},
            "base": {"type": "string", "description": "a preset's name, or a scene file relative to this file"},
            "seed": {"type": "integer", "minimum": 0},
            "samples": {"type": "integer", "minimum": 1},
            "resolution_px": camera["resolution_px"],
            "regions": {"type": "boolean"},
            "grid": {"type": "object", "description": "Cartesian product of the values, by the scene's dotted keys",
                     "properties": grid, "additionalProperties": False},
            "random": {"type": "object", "description": "count uniform draws in [low, high] for each grid point",
                       "properties": {"count": {"type": "integer", "minimum": 1}, **random},
                       "additionalProperties": False},
            "sensor": sections["sensor"],
        },
        "required": ["base"],
        "additionalProperties": False,
    }


def scene_schema() -> dict[str, Any]:
    """The scene file's JSON Schema, from every registered part kind (``scene.schema``)."""
    return base.scene_schema()


SCHEMAS: dict[str, Callable[[], dict[str, Any]]] = {"scene": scene_schema, "sweep": sweep_schema}


def schema_text(name: str) -> str:
    """The schema ``name`` ("scene", "sweep") as the shipped file holds it."""
    return json.dumps(SCHEMAS[name](), indent=2, ensure_ascii=False) + "\n"


def shipped_schema_path(name: str) -> Path:
    return SCHEMAS_DIR / f"{name}.schema.json"
