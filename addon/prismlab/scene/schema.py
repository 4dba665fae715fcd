"""JSON Schema (draft-07) of the scene file, generated from the dataclasses of its sections.

Only keywords that draft 4 reads the same way are used, so that every editor's TOML support (taplo, which
Even Better TOML runs, reads draft 4) checks a file as ``jsonschema`` does.

``type_schema`` and ``section_schema`` turn a frozen dataclass into a TOML table's schema; ``scene_schema``
composes the scene file's (``studies.schemas`` adds the sweep file's and ships both: ``prismlab schema``).
The schema knows types, required keys, choices and unknown keys; ranges and the geometry stay the
reader's (``scene.reader``) and the trace's (``optics.checks``) to check.
"""
from __future__ import annotations

import dataclasses
import json
import types
import typing
from typing import Any

from . import model

DRAFT = "http://json-schema.org/draft-07/schema#"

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


def scene_sections() -> dict[str, dict[str, Any]]:
    """Each table of a scene file as it is written (``docs/scene-format.md``)."""
    semis = {"type": "string", "enum": list(model.SEMIDIAGONALS)}
    return {
        "camera": section_schema(model.Camera, {
            "resolution_px": {"type": "array", "items": {"type": "integer", "minimum": 8}, "minItems": 2,
                              "maxItems": 2, "description": "[W, H]"},
            "reduction": {"type": "number",
                          "description": "object distance / image distance; required with [plate], absent with "
                                         "[collimators]"},
        }),
        "plate": section_schema(model.Plate, {
            "keep_every": {"type": "object", "description": "on these semi-diagonals only holes whose number is "
                           "a multiple stay open",
                           "properties": {s: {"type": "integer", "minimum": 1} for s in model.SEMIDIAGONALS},
                           "additionalProperties": False},
        }),
        "collimators": section_schema(model.Collimators, {
            "angles_deg": {"type": "array", "items": {"type": "number"}, "minItems": 1},
            "semidiagonals": {"type": "array", "items": semis, "minItems": 1, "uniqueItems": True},
        }),
        "prism": section_schema(model.Prism, {
            "apex_deg": {"type": "number", "description": "or power_prism_dioptres: exactly one of the two"},
            "power_prism_dioptres": {"type": "number", "description": "100 tan(deviation) of the axial ray; "
                                     "or apex_deg: exactly one of the two"},
        }, required=("refractive_index", "base_azimuth_deg", "distance_mm", "axial_thickness_mm")),
        "render": section_schema(model.Render),
        "paper": {"type": "object", "description": "the paper's figure this scene re-creates",
                  "properties": {"figure": {"type": "string", "enum": list(model.PAPER_FIGURES)}},
                  "required": ["figure"], "additionalProperties": False},
    }


def scene_schema(more: dict[str, dict[str, Any]] | None = None, kinds: tuple[tuple[str, ...], ...] = ()
                 ) -> dict[str, Any]:
    """The scene file's JSON Schema: ``scene_sections`` and ``more`` (sections parsed by higher layers: a
    board's); exactly one kind of target, ``[plate]``, ``[collimators]`` or the sections of one of ``kinds``."""
    sections = {**scene_sections(), **(more or {})}
    prism = sections["prism"]
    prism["oneOf"] = [{"required": ["power_prism_dioptres"], "not": {"required": ["apex_deg"]}},
                      {"required": ["apex_deg"], "not": {"required": ["power_prism_dioptres"]}}]
    targets = (("plate",), ("collimators",), *kinds)
    firsts = [kind[0] for kind in targets]

    def only(kind: tuple[str, ...]) -> dict[str, Any]:
        return {"required": list(kind), "not": {"anyOf": [{"required": [f]} for f in firsts if f != kind[0]]}}

    return {
        "$schema": DRAFT,
        "title": "prismlab scene file",
        "description": "A scene of Washer's 1957 experiment (prismlab docs scene-format); mm and degrees.",
        "type": "object",
        "properties": {"title": {"type": "string"}, **sections},
        "required": ["camera"],
        "oneOf": [only(kind) for kind in targets],
        "additionalProperties": False,
    }
