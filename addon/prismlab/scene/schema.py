"""JSON Schema (draft-07) of the scene file, generated from the dataclasses of its sections.

Only keywords that draft 4 reads the same way are used, so that every editor's TOML support (taplo, which
Even Better TOML runs, reads draft 4) checks a file as ``jsonschema`` does.

``type_schema`` and ``section_schema`` turn a frozen dataclass into a TOML table's schema; ``scene_schema``
composes the scene file's (``studies.schemas`` adds the sweep file's and ships both: ``prismlab schema``).
The schema knows types, required keys, choices and unknown keys; ranges and the geometry stay the
reader's (``scene.reader``) and the trace's (``optics.checks``) to check.
"""
from __future__ import annotations

import collections.abc
import dataclasses
import json
import types
import typing
from typing import Any

from . import model, parts

DRAFT = "http://json-schema.org/draft-07/schema#"

_SIMPLE = {float: {"type": "number"}, int: {"type": "integer"}, bool: {"type": "boolean"}, str: {"type": "string"}}


def type_schema(tp: Any) -> dict[str, Any]:
    """The JSON Schema of a field's annotation: numbers, whole numbers, booleans, strings, choices
    (``Literal``), fixed and open tuples as arrays, mappings and dataclasses as tables; ``X | None`` as X
    (TOML has no null: None is a key left out)."""
    if tp in _SIMPLE:
        return dict(_SIMPLE[tp])
    if dataclasses.is_dataclass(tp):
        return section_schema(tp)
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Literal:
        return {"enum": list(args)}
    if origin in (dict, collections.abc.Mapping) or tp is dict:
        return {"type": "object", **({"additionalProperties": type_schema(args[1])} if args else {})}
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
    return (doc or "").strip().splitlines()[0].replace("``", "") if doc and doc.strip() else ""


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


def part_sections(role: str) -> dict[str, dict[str, Any]]:
    """Each registered kind of ``role`` (``scene.parts``) by its name: its section's schema
    (``kind_schema``), so a kind registered later appears without a change here."""
    return {name: kind_schema(parts.kind(role, name)) for name in parts.kinds(role)}


def kind_schema(cls: type) -> dict[str, Any]:
    """A part kind's section: its own ``section_schema()`` if it defines one, else one key per field (less
    the fields its ``COMPANIONS`` sections hold)."""
    own = getattr(cls, "section_schema", None)
    return own() if own is not None else section_schema(cls, {name: None for name in cls.COMPANIONS})


def companion_schemas(cls: type) -> dict[str, dict[str, Any]]:
    """The sections a kind reads beside its own (``COMPANIONS``: a board's ``[captures]``): its
    ``companion_schema(name)`` if it defines one, else the schema of its field of that name."""
    own = getattr(cls, "companion_schema", None)
    hints = typing.get_type_hints(cls) if own is None else {}
    return {name: own(name) if own is not None else type_schema(hints[name]) for name in cls.COMPANIONS}


def _named(kind: str, section: dict[str, Any]) -> dict[str, Any]:
    """A ``[target]``, ``[[optics]]`` or shared (``[board]``) table: ``section`` with its ``kind`` key first
    and required."""
    out = dict(section)
    out["properties"] = {parts.KIND_KEY: {"type": "string", "enum": [kind]}, **section["properties"]}
    out["required"] = [parts.KIND_KEY, *section.get("required", [])]
    return out


def _own_section(role: str, section: str) -> dict[str, Any]:
    """A section of its own: its kind's, or for a shared one (``[board]``) any of its kinds naming itself."""
    if parts.shared_section(section):
        return {"description": f"[{section}]: its kind and that kind's keys",
                "oneOf": [_named(k, kind_schema(parts.kind(role, k))) for k in parts.kinds(role, section)]}
    return kind_schema(parts.section_kind(section))


def _companions() -> dict[str, dict[str, Any]]:
    """Every companion section of the registered kinds (the first kind's form of it where kinds share one)."""
    out: dict[str, dict[str, Any]] = {}
    for role in parts.ROLES:
        for name in parts.kinds(role):
            for section, form in companion_schemas(parts.kind(role, name)).items():
                out.setdefault(section, form)
    return out


def scene_sections() -> dict[str, dict[str, Any]]:
    """Each table of a scene file as it is written (``docs/scene-format.md``): the camera, every registered
    kind's own section (``[plate]``, ``[collimators]``, ``[board]``, ``[prism]``) and those it reads beside it
    (``[captures]``), ``[target]`` naming any target kind, ``[[optics]]`` naming optic kinds, the render
    settings and the paper's figure."""
    kinds = {role: part_sections(role) for role in parts.ROLES}
    own = {section: _own_section(role, section)
           for role in (parts.TARGET, parts.OPTIC) for section in parts.own_sections(role)}
    return {
        "camera": section_schema(model.Camera, {
            "resolution_px": {"type": "array", "items": {"type": "integer", "minimum": 8}, "minItems": 2,
                              "maxItems": 2, "description": "[W, H]"},
            "reduction": {"type": "number",
                          "description": "object distance / image distance; required unless the target lies at "
                                         "infinity (collimators, boards)"},
        }),
        **own,
        **_companions(),
        parts.TARGET_SECTION: {"description": "the one target, of any registered kind",
                               "oneOf": [_named(k, v) for k, v in kinds[parts.TARGET].items()]},
        parts.OPTICS_SECTION: {"type": "array", "description": "the optics, from the lens outward",
                               "items": {"oneOf": [_named(k, v) for k, v in kinds[parts.OPTIC].items()]},
                               "maxItems": model.MAX_OPTICS},
        "render": section_schema(model.Render),
        "paper": {"type": "object", "description": "the paper's figure this scene re-creates",
                  "properties": {"figure": {"type": "string", "enum": list(model.PAPER_FIGURES)}},
                  "required": ["figure"], "additionalProperties": False},
    }


def _target_forms() -> list[tuple[str, ...]]:
    """The ways a file gives its one target: each own target section with the companions its kinds read
    (``("board", "captures")``), and ``[target]``."""
    forms = []
    for section in parts.own_sections(parts.TARGET):
        names = parts.kinds(parts.TARGET, section)
        companions = sorted({c for k in names for c in parts.kind(parts.TARGET, k).COMPANIONS})
        forms.append((section, *companions))
    return [*forms, (parts.TARGET_SECTION,)]


def scene_schema() -> dict[str, Any]:
    """The scene file's JSON Schema (``scene_sections``): exactly one target (a kind's own section with its
    companions, or ``[target]``), the optics in one section of their own or as ``[[optics]]``, not both."""
    sections = scene_sections()
    targets = _target_forms()
    firsts = [form[0] for form in targets]
    optics = (*parts.own_sections(parts.OPTIC), parts.OPTICS_SECTION)
    both = [{"required": [a, b]} for i, a in enumerate(optics) for b in optics[i + 1:]]

    def only(form: tuple[str, ...]) -> dict[str, Any]:
        return {"required": list(form), "not": {"anyOf": [{"required": [f]} for f in firsts if f != form[0]]}}

    return {
        "$schema": DRAFT,
        "title": "prismlab scene file",
        "description": "A scene of Washer's 1957 experiment (prismlab docs scene-format); mm and degrees.",
        "type": "object",
        "properties": {"title": {"type": "string"}, **sections},
        "required": ["camera"],
        "oneOf": [only(form) for form in targets],
        **({"not": {"anyOf": both}} if both else {}),
        "additionalProperties": False,
    }
