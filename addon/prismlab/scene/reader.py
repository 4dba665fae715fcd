"""A scene file's sections, checked against ``prismlab.scene.model``'s limits (``load``, ``loads``, ``from_dict``;
``with_changes``), and the TOML writer (``dumps_toml``).

Every file is first read by the one bounded reader, ``prismlab.scene.bounded`` (its names are importable from
here too: ``reader.load_json``, ``reader.DETECTIONS``); a section's kind is found in ``prismlab.scene.parts``.
Every refusal is one ``SpecError`` naming the file and key.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable, Mapping

from .errors import SpecError, shorten
from . import parts
from .bounded import (DETECTIONS, EXR_HEADER, ITEM_RECORD, SCENE_FILE, SCENE_RECORD, SWEEP_FILE, SWEEP_RECORD,  # noqa: F401
                      TRUTH_TABLE, Bounds, load_json, load_toml, parse_json, parse_toml, read_bytes)
from .bounded_csv import CsvChunk, PlainCells, csv_chunks, csv_rows, plain_floats  # noqa: F401
from .model import (BACKLIGHT_RANGE, MAX_AZIMUTH_DEG, MAX_HOLE_SEGMENTS, MAX_LENGTH_MM, MAX_OPTICS, MAX_PIXELS,
                    MAX_REDUCTION, MAX_RESOLUTION_PX, MAX_SAMPLES, MAX_SEED, MAX_THREADS, PAPER_FIGURES, Camera, Render,
                    Scene)
from .parts import KIND_KEY, OPTICS_SECTION, TARGET_SECTION, OpticPart
from .presets import source_name


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_whole_number(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


class SectionReader:
    """Reads one section (TOML table) of a scene file: typed values, ``section.key`` named on error, unknown keys
    refused by ``finish`` (not ``tables.Table``, which holds an output table).  Every part kind's
    ``from_section`` reads its section with one (``prismlab.scene.parts``)."""

    def __init__(self, source: str, name: str, data: Any):
        self.source = source
        self.name = name
        if not isinstance(data, dict):
            raise SpecError(source, name, "must be a table")
        self.data = data
        self.used: set[str] = set()

    def key(self, key: str) -> str:
        return f"{self.name}.{key}" if self.name else key

    def error(self, key: str, message: str) -> SpecError:
        return SpecError(self.source, self.key(key), message)

    def has(self, key: str) -> bool:
        return key in self.data

    def _get(self, key: str, required: bool) -> tuple[bool, Any]:
        """(present, value) of ``key``; a missing required key is an error."""
        self.used.add(key)
        if key not in self.data:
            if required:
                raise self.error(key, "is missing")
            return False, None
        return True, self.data[key]

    def _typed(self, key: str, default: Any, required: bool, accepts: Callable[[Any], bool], kind: str) -> Any:
        """The value of ``key`` if ``accepts`` it (else "must be ``kind``"), ``default`` if absent."""
        present, value = self._get(key, required)
        if not present:
            return default
        if not accepts(value):
            raise self.error(key, f"must be {kind}, got {value!r}")
        return value

    def number(self, key: str, default: float | None = None, *, required: bool = False) -> float | None:
        value = self._typed(key, None, required, _is_number, "a number")
        if value is None:  # absent (TOML has no null; a None present is refused as not a number)
            return default
        try:
            value = float(value)
        except OverflowError:
            raise self.error(key, f"is out of range, got {value!r}") from None
        if not math.isfinite(value):
            raise self.error(key, f"must be finite, got {value!r}")
        return float(value)

    def integer(self, key: str, default: int | None = None, *, required: bool = False) -> int | None:
        return self._typed(key, default, required, _is_whole_number, "a whole number")

    def boolean(self, key: str, default: bool) -> bool:
        return self._typed(key, default, False, lambda value: isinstance(value, bool), "true or false")

    def string(self, key: str, default: str) -> str:
        return self._typed(key, default, False, lambda value: isinstance(value, str), "a string")

    def raw(self, key: str, default: Any = None, *, required: bool = False) -> Any:
        present, value = self._get(key, required)
        return value if present else default

    def finish(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise self.error(unknown[0], "unknown key")


def positive(t: SectionReader, key: str, value: float | None) -> None:
    if value is not None and not value > 0:
        raise t.error(key, f"must be > 0, got {value:g}")


def at_most(t: SectionReader, key: str, value: float | None, limit: float, unit: str = "") -> None:
    if value is not None and value > limit:
        shown = str(value) if isinstance(value, int) else f"{value:g}"
        bound = str(limit) if isinstance(limit, int) else f"{limit:g}"
        raise t.error(key, f"must be <= {bound}{unit}, got {shown}")


def azimuth(t: SectionReader, key: str, default: float | None) -> float:
    """An azimuth in degrees within one turn either way (``MAX_AZIMUTH_DEG``); required without a default."""
    value = t.number(key, default, required=default is None)
    if not -MAX_AZIMUTH_DEG <= value <= MAX_AZIMUTH_DEG:
        raise t.error(key, f"must be in [-{MAX_AZIMUTH_DEG:g}, {MAX_AZIMUTH_DEG:g}] degrees, got {value:g}")
    return value


def _parse_camera(t: SectionReader, with_plate: bool, at_infinity: str = "") -> Camera:
    f = t.number("focal_length_mm", required=True)
    positive(t, "focal_length_mm", f)
    sensor = t.number("sensor_mm", required=True)
    positive(t, "sensor_mm", sensor)
    res = t.raw("resolution_px", required=True)
    if (
        not isinstance(res, list)
        or len(res) != 2
        or any(isinstance(v, bool) or not isinstance(v, int) or v < 8 for v in res)
    ):
        raise t.error("resolution_px", f"must be [W, H], two whole numbers >= 8, got {res!r}")
    if max(res) > MAX_RESOLUTION_PX or res[0] * res[1] > MAX_PIXELS:
        raise t.error("resolution_px", f"must be at most {MAX_RESOLUTION_PX} px a side and {MAX_PIXELS} px "
                      f"in all, got {res!r}")
    at_most(t, "focal_length_mm", f, MAX_LENGTH_MM, " mm")
    at_most(t, "sensor_mm", sensor, MAX_LENGTH_MM, " mm")
    if with_plate:
        reduction = t.number("reduction", required=True)
        positive(t, "reduction", reduction)
        at_most(t, "reduction", reduction, MAX_REDUCTION)
    else:
        if t.has("reduction"):
            t.used.add("reduction")
            raise t.error("reduction", f"must be absent with [{at_infinity}] (targets at infinity)")
        reduction = None
    tip = t.number("tip_deg", 0.0)
    if not 0.0 <= tip < 45.0:
        raise t.error("tip_deg", f"must be in [0, 45), got {tip:g}")
    tip_azimuth = azimuth(t, "tip_azimuth_deg", 0.0)
    outside = t.raw("outside_frame", [])
    if not isinstance(outside, list) or any(not isinstance(v, str) for v in outside) or len(set(outside)) != len(outside):
        raise t.error("outside_frame", f"must be a list of target labels, each once, got {shorten(repr(outside))}")
    t.finish()
    return Camera(f, sensor, (res[0], res[1]), reduction, tip, tip_azimuth % 360.0, tuple(outside))


def _parse_render(t: SectionReader) -> Render:
    d = Render()
    samples = t.integer("samples", d.samples)
    if samples < 1:
        raise t.error("samples", f"must be >= 1, got {samples}")
    at_most(t, "samples", samples, MAX_SAMPLES)
    seed = t.integer("seed", d.seed)
    if seed < 0:
        raise t.error("seed", f"must be >= 0, got {seed}")
    at_most(t, "seed", seed, MAX_SEED)
    threads = t.integer("threads", d.threads)
    if threads < 0:
        raise t.error("threads", f"must be >= 0 (0 = all cores), got {threads}")
    at_most(t, "threads", threads, MAX_THREADS)
    strength = t.number("backlight_strength", d.backlight_strength)
    positive(t, "backlight_strength", strength)
    if not BACKLIGHT_RANGE[0] <= strength <= BACKLIGHT_RANGE[1]:
        raise t.error("backlight_strength", f"must be in [{BACKLIGHT_RANGE[0]:g}, {BACKLIGHT_RANGE[1]:g}], "
                      f"got {strength:g}")
    segments = t.integer("hole_segments", d.hole_segments)
    if segments != 0 and (segments < 16 or segments % 4):
        raise t.error("hole_segments", f"must be 0 (automatic) or a multiple of 4 >= 16, got {segments}")
    at_most(t, "hole_segments", segments, MAX_HOLE_SEGMENTS)
    regions = t.boolean("regions", d.regions)  # type: ignore[arg-type]  (None: automatic)
    t.finish()
    return Render(samples, seed, threads, strength, segments, regions)


def _parse_paper(t: SectionReader, has_plate: bool, target_section: str) -> str:
    figure = t.string("figure", "")
    t.finish()
    if not t.has("figure"):
        raise t.error("figure", "is missing")
    if figure not in PAPER_FIGURES:
        raise t.error("figure", f"must be one of {', '.join(map(repr, PAPER_FIGURES))}, got {shorten(repr(figure))}")
    if not has_plate:
        raise t.error("figure", f"the paper's {figure} photographs the plate; this scene has [{target_section}]")
    return figure


def _target_section(top: SectionReader, source: str) -> tuple[SectionReader, type]:
    """The one target's section and kind: a kind's own section ([plate]) or [target] with its ``kind``."""
    names = (*parts.own_sections(parts.TARGET), TARGET_SECTION)
    given = [name for name in top.data if name in names]  # in the file's order: the second one is named
    if len(given) != 1:
        shown = [f"[{name}]" for name in names]
        raise SpecError(source, given[1] if len(given) > 1 else TARGET_SECTION,
                        f"give exactly one of {', '.join(shown[:-1])} and {shown[-1]}")
    t = SectionReader(source, given[0], top.raw(given[0]))
    if given[0] != TARGET_SECTION and not parts.shared_section(given[0]):
        return t, parts.section_kind(given[0])
    return t, _kind_of(t, parts.TARGET, given[0] if given[0] != TARGET_SECTION else None)


def _kind_of(t: SectionReader, role: str, shared: str | None = None) -> type:
    """The registered kind a ``[target]`` or ``[[optics]]`` table (or a ``shared`` section, ``[board]``) names
    with its ``kind`` key."""
    name = t.raw(KIND_KEY, required=True)
    cls = parts.kind(role, name) if isinstance(name, str) else None
    if cls is None or (shared is not None and cls.SECTION != shared):
        known = ", ".join(map(repr, parts.kinds(role, shared)))
        raise t.error(KIND_KEY, f"unknown {role} kind {shorten(repr(name))}; the registered kinds"
                      f"{f' of [{shared}]' if shared else ''} are {known}")
    return cls


def _optics(top: SectionReader, source: str) -> tuple[OpticPart, ...]:
    """The optics from the lens outward: one in its own section ([prism]), or the [[optics]] tables in order."""
    own = [name for name in parts.own_sections(parts.OPTIC) if top.has(name)]
    listed = top.raw(OPTICS_SECTION, [])
    if len(own) > 1 or (own and top.has(OPTICS_SECTION)):
        raise SpecError(source, own[-1] if len(own) > 1 else OPTICS_SECTION,
                        f"give the optics either as one section of its own ([{own[0]}]) or as [[optics]] tables, "
                        "each with its kind, in order from the lens")
    if own:
        return (parts.section_kind(own[0]).from_section(SectionReader(source, own[0], top.raw(own[0]))),)
    if not isinstance(listed, list) or not all(isinstance(item, dict) for item in listed):
        raise SpecError(source, OPTICS_SECTION, "must be [[optics]] tables, one per optic, each with its kind")
    if len(listed) > MAX_OPTICS:
        raise SpecError(source, OPTICS_SECTION, f"must have at most {MAX_OPTICS} optics, got {len(listed)}")
    optics = []
    for i, item in enumerate(listed):
        t = SectionReader(source, f"{OPTICS_SECTION}[{i}]", item)
        optics.append(_kind_of(t, parts.OPTIC).from_section(t))
    return tuple(optics)


KNOWN_PARTS = ("camera", "target", "optics", "render")
"""What ``from_dict`` may be given already read (``known``): a ``Scene``'s attributes of those names."""


def from_dict(data: Mapping[str, Any], source: str = "", known: Mapping[str, Any] | None = None) -> Scene:
    """Validate a parsed scene file (or ``Scene.to_dict()``) into a ``Scene``: its camera, its target and
    optics (each kind's ``from_section``, ``prismlab.scene.parts``), its render settings.  ``known``: any of
    ``KNOWN_PARTS`` read before from the very same sections (a sweep's items sharing them), taken as they are."""
    known = known or {}
    top = SectionReader(source, "", dict(data))
    title = top.string("title", "")
    target_t, target_kind = _target_section(top, source)
    at_infinity = target_t.name if target_kind.AT_INFINITY else ""
    camera_t = top.raw("camera", required=True)
    camera = known["camera"] if "camera" in known else _parse_camera(
        SectionReader(source, "camera", camera_t), not target_kind.AT_INFINITY, at_infinity)
    companions = {name: top.raw(name, required=True) for name in target_kind.COMPANIONS}
    target = known["target"] if "target" in known else target_kind.from_section(
        target_t, **{name: SectionReader(source, name, section) for name, section in companions.items()})
    if "optics" in known:
        for name in (OPTICS_SECTION, *parts.own_sections(parts.OPTIC)):
            top.raw(name)
        optics = known["optics"]
    else:
        optics = _optics(top, source)
    render_t = top.raw("render", {})
    render = known["render"] if "render" in known else _parse_render(SectionReader(source, "render", render_t))
    paper = (_parse_paper(SectionReader(source, "paper", top.raw("paper")), target.KIND == "plate", target_t.name)
             if top.has("paper") else "")
    top.finish()
    scene = Scene(camera, target, optics, render, title, source, paper)
    if camera.outside_frame:
        labels = {t.label for t in scene.layout_targets()}
        unknown = [label for label in camera.outside_frame if label not in labels]
        if unknown:
            raise SpecError(source, "camera.outside_frame", f"no open target {shorten(repr(unknown[0]))} in the layout")
    return scene


def loads(text: str, source: str = "") -> Scene:
    """A scene from TOML text (``load`` without the file; the same bounds and checks)."""
    return from_dict(parse_toml(text, source, SCENE_FILE), source)


MAX_CHANGE_PARTS = 4  # "plate.keep_every.I" has three


def with_changes(scene: Scene, changes: Mapping[str, Any]) -> Scene:
    """A new scene: ``scene`` with ``changes`` made and validated as a scene file is.

    Keys are dotted as in the file (``"camera.resolution_px"``, ``"render.samples"``, ``"title"``); a value
    of None removes the key or table (``"prism": None``); tuples become TOML arrays.  ``SpecError`` names
    the key."""
    data = scene.to_dict()
    for key, value in changes.items():
        parts = str(key).split(".")
        if len(parts) > MAX_CHANGE_PARTS or not all(parts):
            raise SpecError(scene.source, shorten(str(key), 64), f"not a key of a scene file "
                            f"(at most {MAX_CHANGE_PARTS} dotted parts, none empty)")
        node = data
        for i, part in enumerate(parts[:-1]):
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise SpecError(scene.source, ".".join(parts[: i + 1]), "is a value, not a table")
        if value is None:
            node.pop(parts[-1], None)
        else:
            node[parts[-1]] = _as_toml(value)
    return from_dict(data, scene.source)


def _as_toml(value: Any) -> Any:
    """``value`` as ``tomllib`` would give it: tuples as lists, inside tables too."""
    if isinstance(value, (list, tuple)):
        return [_as_toml(v) for v in value]
    if isinstance(value, Mapping):
        return {k: _as_toml(v) for k, v in value.items()}
    return value


def load(path: str | Path) -> Scene:
    """Read and validate a scene file (through the bounded reader, ``SCENE_FILE``); raises ``SpecError``
    naming the file (a preset by its name: ``presets.source_name``) and key."""
    return from_dict(load_toml(path, SCENE_FILE), source_name(path))


def dumps_toml(scene: Scene) -> str:
    """Write a scene back as a TOML scene file (round-trips through ``load``)."""
    lines: list[str] = []
    data = scene.to_dict()
    if "title" in data:
        lines.append(f"title = {_toml_value(data.pop('title'))}")
        lines.append("")
    for table, values in data.items():
        for one in values if isinstance(values, list) else [values]:  # a list: an array of tables ([[optics]])
            lines.append(f"[[{table}]]" if isinstance(values, list) else f"[{table}]")
            for key, value in one.items():
                lines.append(f"{key} = {_toml_value(value)}")
            lines.append("")
    return "\n".join(lines)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(float(value))  # np.float64 too (numpy >= 2's repr names the type)
    if isinstance(value, int):
        return repr(int(value))
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"cannot write {value!r} as TOML")
