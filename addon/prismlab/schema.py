"""JSON Schemas (draft-07) of the scene file and the sweep file, generated from the dataclasses.

``prismlab schema scene|sweep`` prints them; the package ships them (``prismlab/schemas/*.json``) for
editors (taplo, Even Better TOML: docs/scene-format.md). The schema knows types, required keys, choices
and unknown keys; ranges and the geometry stay the reader's (``spec``) and the trace's to check.
"""
from __future__ import annotations

import dataclasses
import json
import types
import typing
from pathlib import Path
from typing import Any, Callable

DRAFT = "http://json-schema.org/draft-07/schema#"
SCHEMAS_DIR = Path(__file__).resolve().parent / "schemas"
"""The shipped schemas, package data (``scene.schema.json``, ``sweep.schema.json``)."""

_SIMPLE = {float: {"type": "number"}, int: {"type": "integer"}, bool: {"type": "boolean"}, str: {"type": "string"}}


def type_schema(tp: Any) -> dict[str, Any]:
    """The JSON Schema of a field's annotation: numbers, whole numbers, booleans, strings, fixed and
    open tuples as arrays; ``X | None`` as X (TOML has no null: None is a key left out)."""
    if tp in _SIMPLE:
        return dict(_SIMPLE[tp])
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        kept = [a for a in args if a is not type(None)]
        if len(kept) == 1:
            return type_schema(kept[0])
        return {"anyOf": [type_schema(a) for a in kept]}
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return {"type": "array", "items": type_schema(args[0])}
        return {"type": "array", "items": [type_schema(a) for a in args], "minItems": len(args),
                "maxItems": len(args), "additionalItems": False}
    raise TypeError(f"no JSON Schema for the annotation {tp!r}")


def _first_line(doc: str | None) -> str:
    return (doc or "").strip().splitlines()[0] if doc and doc.strip() else ""


def section_schema(cls: type, forms: dict[str, dict[str, Any] | None] | None = None,
                   required: tuple[str, ...] | None = None, skip: tuple[str, ...] = ()) -> dict[str, Any]:
    """One TOML table from a frozen dataclass: a property per field (its annotation's schema, or
    ``forms[field]`` where the file writes it otherwise; a ``None`` form drops the field), required =
    the fields without a default (or ``required``), no other keys."""
    forms = forms or {}
    hints = typing.get_type_hints(cls)
    props: dict[str, Any] = {}
    needed = []
    for f in dataclasses.fields(cls):
        if f.name in skip or (f.name in forms and forms[f.name] is None):
            continue
        props[f.name] = dict(forms[f.name]) if f.name in forms else type_schema(hints[f.name])
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            needed.append(f.name)
    out: dict[str, Any] = {"type": "object"}
    if _first_line(cls.__doc__):
        out["description"] = _first_line(cls.__doc__)
    out["properties"] = props
    names = list(required) if required is not None else needed
    if names:
        out["required"] = names
    out["additionalProperties"] = False
    return out


# --------------------------------------------------------------------------- the scene file


def _scene_sections() -> dict[str, dict[str, Any]]:
    """Each table of a scene file as it is written (``docs/scene-format.md``)."""
    from . import spec

    semis = {"type": "string", "enum": list(spec.SEMIDIAGONALS)}
    return {
        "camera": section_schema(spec.Camera, {
            "resolution_px": {"type": "array", "items": {"type": "integer", "minimum": 8}, "minItems": 2,
                              "maxItems": 2, "description": "[W, H]"},
            "reduction": {"type": "number", "exclusiveMinimum": 0,
                          "description": "object distance / image distance; required with [plate], absent with "
                                         "[collimators]"},
        }),
        "plate": section_schema(spec.Plate, {
            "keep_every": {"type": "object", "description": "on these semi-diagonals only holes whose number is "
                           "a multiple stay open", "propertyNames": semis,
                           "additionalProperties": {"type": "integer", "minimum": 1}},
        }),
        "collimators": section_schema(spec.Collimators, {
            "angles_deg": {"type": "array", "items": {"type": "number"}, "minItems": 1},
            "semidiagonals": {"type": "array", "items": semis, "minItems": 1, "uniqueItems": True},
        }),
        "prism": section_schema(spec.Prism, {
            "apex_deg": {"type": "number", "description": "or power_prism_dioptres: exactly one of the two"},
            "power_prism_dioptres": {"type": "number", "description": "100 tan(deviation) of the axial ray; "
                                     "or apex_deg: exactly one of the two"},
        }, required=("refractive_index", "base_azimuth_deg", "distance_mm", "axial_thickness_mm")),
        "render": section_schema(spec.Render),
        "paper": {"type": "object", "description": "the paper's figure this scene re-creates",
                  "properties": {"figure": {"type": "string", "enum": list(spec.PAPER_FIGURES)}},
                  "required": ["figure"], "additionalProperties": False},
    }


def scene_schema() -> dict[str, Any]:
    """The scene file's JSON Schema."""
    sections = _scene_sections()
    prism = sections["prism"]
    prism["oneOf"] = [{"required": ["power_prism_dioptres"], "not": {"required": ["apex_deg"]}},
                      {"required": ["apex_deg"], "not": {"required": ["power_prism_dioptres"]}}]
    return {
        "$schema": DRAFT,
        "title": "prismlab scene file",
        "description": "A scene of Washer's 1957 experiment (prismlab docs scene-format); mm and degrees.",
        "type": "object",
        "properties": {"title": {"type": "string"}, **sections},
        "required": ["camera"],
        "oneOf": [{"required": ["plate"], "not": {"required": ["collimators"]}},
                  {"required": ["collimators"], "not": {"required": ["plate"]}}],
        "additionalProperties": False,
    }


# --------------------------------------------------------------------------- the sweep file


def _varied_keys(sections: dict[str, dict[str, Any]], form: Callable[[dict[str, Any]], dict[str, Any]]
                 ) -> dict[str, Any]:
    """``"table.key"`` of every key a sweep may vary, each with ``form(the key's schema)``."""
    return {f"{table}.{key}": form(prop) for table, section in sections.items()
            for key, prop in section["properties"].items()}


def sweep_schema() -> dict[str, Any]:
    """The sweep file's JSON Schema (docs/sweeps.md)."""
    from . import sweep
    from .sensor import PSFS, Sensor

    sections = {name: s for name, s in _scene_sections().items() if name in sweep.TABLES}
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


SCHEMAS: dict[str, Callable[[], dict[str, Any]]] = {"scene": scene_schema, "sweep": sweep_schema}


def schema_text(name: str) -> str:
    """The schema ``name`` ("scene", "sweep") as the shipped file holds it."""
    return json.dumps(SCHEMAS[name](), indent=2, ensure_ascii=False) + "\n"


def shipped_schema_path(name: str) -> Path:
    return SCHEMAS_DIR / f"{name}.schema.json"
