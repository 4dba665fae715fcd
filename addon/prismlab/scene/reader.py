"""Reading every input file, and the scene file's sections.

The one bounded reader (``Bounds``; ``load_toml``, ``load_json``, ``parse_json``, ``csv_chunks``) reads scene and
sweep files (TOML), a render folder's ``scene.json`` and EXR header strings and a sweep's records (JSON),
detections and truth tables (CSV).  Before anything is parsed: a regular file (opened without blocking: a FIFO
or a device is refused, never waited on), at most ``max_bytes``, UTF-8 without NUL, at most ``max_lines``
lines of at most ``max_line_chars`` characters, nesting at most ``max_depth`` deep and no dotted key of more
than ``max_key_parts`` parts (tomllib's cost grows quadratically with them: 50 000 parts took 14.7 GB).
After parsing: no NUL in any key or string.  Every refusal is one ``SpecError`` naming the file (and the
key), one terminal-safe line (docs/reliability.md).  Then a scene file's sections are checked against
``prismlab.scene.model``'s limits (``load``, ``from_dict``); ``dumps_toml`` writes one back.
"""
from __future__ import annotations

import csv
import json
import math
import os
import re
import stat
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping

from .errors import SpecError, shorten
from . import parts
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
    if given[0] != TARGET_SECTION:
        return t, parts.section_kind(given[0])
    return t, _kind_of(t, parts.TARGET)


def _kind_of(t: SectionReader, role: str) -> type:
    """The registered kind a ``[target]`` or ``[[optics]]`` table names with its ``kind`` key."""
    name = t.raw(KIND_KEY, required=True)
    cls = parts.kind(role, name) if isinstance(name, str) else None
    if cls is None:
        known = ", ".join(map(repr, parts.kinds(role)))
        raise t.error(KIND_KEY, f"unknown {role} kind {shorten(repr(name))}; the registered kinds are {known}")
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


def from_dict(data: Mapping[str, Any], source: str = "") -> Scene:
    """Validate a parsed scene file (or ``Scene.to_dict()``) into a ``Scene``: its camera, its target and
    optics (each kind's ``from_section``, ``prismlab.scene.parts``), its render settings."""
    top = SectionReader(source, "", dict(data))
    title = top.string("title", "")
    target_t, target_kind = _target_section(top, source)
    at_infinity = target_t.name if target_kind.AT_INFINITY else ""
    camera = _parse_camera(SectionReader(source, "camera", top.raw("camera", required=True)),
                           not target_kind.AT_INFINITY, at_infinity)
    target = target_kind.from_section(target_t)
    optics = _optics(top, source)
    render = _parse_render(SectionReader(source, "render", top.raw("render", {})))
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
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"cannot write {value!r} as TOML")


# --------------------------------------------------------------------------- the one bounded reader of every input file


@dataclass(frozen=True)
class Bounds:
    """What one kind of input file may hold, checked before it is parsed."""

    what: str
    max_bytes: int
    max_lines: int
    max_line_chars: int
    max_depth: int = 32
    max_key_parts: int = 16


# A scene file is a few kB (the largest preset 1.2 kB); a sweep file's grid may list 1000 values per key.  At
# these sizes the parse of any text within the bounds takes < 1 s (docs/reliability.md).  TOML and JSON lines
# may be as long as the file (a long key name is shortened in the message, not refused); CSV lines are short.
SCENE_FILE = Bounds("scene file", 64 << 10, 2_000, 64 << 10)
SWEEP_FILE = Bounds("sweep file", 128 << 10, 10_000, 128 << 10)
SCENE_RECORD = Bounds("scene record", 8 << 20, 200_000, 8 << 20)
EXR_HEADER = Bounds("EXR header string", 8 << 20, 200_000, 8 << 20)
SWEEP_RECORD = Bounds("sweep record", 64 << 20, 4_000_000, 64 << 20)
ITEM_RECORD = Bounds("item record", 1 << 20, 20_000, 1 << 20)
DETECTIONS = Bounds("detections file", 32 << 20, 2_000_000, 1_000)
TRUTH_TABLE = Bounds("truth table", 4 << 20, 20_000, 1_000)


def _error(source: Any, message: str, key: str = "") -> SpecError:
    return SpecError(str(source), key, message)


# --------------------------------------------------------------------------- bytes and text


def read_bytes(path: str | Path, bounds: Bounds) -> bytes:
    """The bytes of a regular file of at most ``bounds.max_bytes``."""
    fd = _open_regular(path, bounds)
    try:
        with os.fdopen(os.dup(fd), "rb") as fh:
            data = fh.read(bounds.max_bytes + 1)
    except OSError as exc:
        raise _error(path, f"cannot read the {bounds.what} ({exc.strerror})") from None
    finally:
        os.close(fd)
    if len(data) > bounds.max_bytes:
        raise _error(path, f"the {bounds.what} has more than {bounds.max_bytes} bytes")
    return data


def _open_regular(path: str | Path, bounds: Bounds) -> int:
    """A descriptor of ``path`` if it is a regular file within the size bound."""
    try:
        fd = os.open(str(path), os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise _error(path, f"cannot read the {bounds.what} ({exc.strerror})") from None
    try:
        info = os.fstat(fd)
    except OSError as exc:
        os.close(fd)
        raise _error(path, f"cannot read the {bounds.what} ({exc.strerror})") from None
    if not stat.S_ISREG(info.st_mode):
        os.close(fd)
        raise _error(path, f"cannot read the {bounds.what}: not a regular file")
    if info.st_size > bounds.max_bytes:
        os.close(fd)
        raise _error(path, f"the {bounds.what} has {info.st_size} bytes; at most {bounds.max_bytes} are read")
    return fd


def decode(data: bytes, source: Any, bounds: Bounds) -> str:
    """``data`` as text: UTF-8, no NUL, within the line bounds."""
    try:
        text = data.decode("utf-8-sig")  # a leading byte-order mark (some editors write one) is not text
    except UnicodeDecodeError as exc:
        raise _error(source, f"not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
    check_text(text, source, bounds)
    return text


def check_text(text: str, source: Any, bounds: Bounds) -> None:
    """No NUL, at most ``max_lines`` lines of at most ``max_line_chars`` characters."""
    if len(text) > bounds.max_bytes:
        raise _error(source, f"the {bounds.what} has more than {bounds.max_bytes} characters")
    if "\x00" in text:
        line = text.count("\n", 0, text.index("\x00")) + 1
        raise _error(source, f"a NUL character on line {line}; the {bounds.what} must be text")
    lines = text.count("\n") + 1
    if lines > bounds.max_lines:
        raise _error(source, f"the {bounds.what} has {lines} lines; at most {bounds.max_lines}")
    if len(text) > bounds.max_line_chars:
        longest = max(map(len, text.split("\n")))
        if longest > bounds.max_line_chars:
            raise _error(source, f"the {bounds.what} has a line of {longest} characters; "
                         f"at most {bounds.max_line_chars}")


# --------------------------------------------------------------------------- structure before parsing

_TOML_STRINGS = re.compile(
    r'"""(?:[^"\\]|\\.|"(?!""))*"{0,2}(?:"""|\Z)|\'\'\'.*?(?:\'\'\'|\Z)'  # multi-line strings
    r'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|\#[^\n]*', re.S)                    # strings, comments
_JSON_STRINGS = re.compile(r'"(?:[^"\\]|\\.)*"', re.S)
_OPENERS = str.maketrans("[{]}", "(())")
_NOT_BRACKET = re.compile(r"[^()]+")
_PART = r"(?<![A-Za-z0-9_-])[A-Za-z0-9_-]++"  # a whole bare word, never backtracked into: linear time
_DOT = r"[ \t]*\.[ \t]*"


def check_structure(text: str, source: Any, bounds: Bounds, syntax: str) -> None:
    """Nesting at most ``max_depth`` deep and (TOML) every dotted key of at most ``max_key_parts`` parts,
    from the text with its strings and comments blanked (each string one part ``s``): C-speed passes only."""
    if syntax == "toml":
        bare = _TOML_STRINGS.sub(lambda m: "" if m.group().startswith("#") else "s", text)
        long_key = re.search(f"{_PART}(?:{_DOT}{_PART}){{{bounds.max_key_parts}}}", bare)
        if long_key:
            run = re.compile(f"{_PART}(?:{_DOT}{_PART})*+").match(bare, long_key.start()).group()
            raise _error(source, f"a dotted key of {run.count('.') + 1} parts on line "
                         f"{bare.count(chr(10), 0, long_key.start()) + 1}; at most {bounds.max_key_parts}")
    else:
        bare = _JSON_STRINGS.sub("s", text)
    brackets = _NOT_BRACKET.sub("", bare.translate(_OPENERS))
    depth = 0
    while "()" in brackets and depth <= bounds.max_depth:  # each pass removes the innermost pairs
        brackets = brackets.replace("()", "")
        depth += 1
    if depth + brackets.count("(") > bounds.max_depth:  # unclosed openers nest as deep as they go
        raise _error(source, f"not a usable {bounds.what} (nested too deeply: more than {bounds.max_depth} levels)")


def _check_strings(value: Any, source: Any, where: str = "") -> None:
    """No NUL in any key or string of a parsed file (escaped as \\u0000 in the text)."""
    stack = [(where, value)]
    while stack:
        where, value = stack.pop()
        if isinstance(value, str):
            if "\x00" in value:
                raise _error(source, "a NUL character in a string; not allowed", where)
        elif isinstance(value, dict):
            for k, v in value.items():
                name = f"{where}.{k}" if where else str(k)
                if "\x00" in str(k):
                    raise _error(source, "a NUL character in a key name; not allowed", name)
                stack.append((name, v))
        elif isinstance(value, list):
            stack.extend((where, v) for v in value)


# --------------------------------------------------------------------------- TOML and JSON


def parse_toml(text: str, source: Any, bounds: Bounds) -> dict[str, Any]:
    """A TOML text, bounded, parsed, its strings checked."""
    check_text(text, source, bounds)
    check_structure(text, source, bounds, "toml")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _error(source, f"not valid TOML ({exc})") from None
    except RecursionError:
        raise _error(source, "not a usable TOML file (nested too deeply)") from None
    except (ValueError, MemoryError) as exc:  # e.g. an integer literal beyond Python's digit limit
        raise _error(source, f"not a usable TOML file ({shorten(str(exc))})") from None
    _check_strings(data, source)
    return data


def load_toml(path: str | Path, bounds: Bounds) -> dict[str, Any]:
    """Read and parse a TOML file within ``bounds``."""
    return parse_toml(decode(read_bytes(path, bounds), path, bounds), path, bounds)


def parse_json(text: str, source: Any, bounds: Bounds) -> Any:
    """A JSON text, bounded, parsed, its strings checked."""
    check_text(text, source, bounds)
    check_structure(text, source, bounds, "json")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise _error(source, f"not valid JSON ({exc})") from None
    except RecursionError:
        raise _error(source, f"not a usable {bounds.what} (nested too deeply)") from None
    except (ValueError, MemoryError) as exc:  # e.g. an integer beyond Python's digit limit
        raise _error(source, f"not a usable {bounds.what} ({shorten(str(exc))})") from None
    _check_strings(data, source)
    return data


def load_json(path: str | Path, bounds: Bounds) -> Any:
    """Read and parse a JSON file within ``bounds``."""
    return parse_json(decode(read_bytes(path, bounds), path, bounds), path, bounds)


# --------------------------------------------------------------------------- CSV


CSV_CHUNK_BYTES = 1 << 20


def csv_chunks(path: str | Path, bounds: Bounds) -> Iterator[tuple[list[int], list[list[str]]]]:
    """(line numbers, rows) of a CSV file, about 1 MiB of lines at a time, blank lines and ``#`` comments
    left out: each chunk is bounded (lines, their length, UTF-8, NUL) before it is parsed, in C-speed passes,
    so memory stays small and time linear whatever the file."""
    fd = _open_regular(path, bounds)
    with os.fdopen(fd, "rb") as fh:
        number, rest, first = 0, b"", True
        while True:
            try:
                block = fh.read(CSV_CHUNK_BYTES)
            except OSError as exc:
                raise _error(path, f"cannot read the {bounds.what} ({exc.strerror})") from None
            data = rest + block
            cut = data.rfind(b"\n") + 1 if block else len(data)
            if block and cut == 0 and len(data) > 4 * bounds.max_line_chars:
                raise _error(path, f"line {number + 1} is longer than {bounds.max_line_chars} characters")
            piece, rest = data[:cut], data[cut:]
            if not piece:
                if not block:
                    return
                continue
            if first:
                piece, first = piece.removeprefix(b"\xef\xbb\xbf"), False  # a byte-order mark is not text
            lines = _csv_lines(piece, number, path, bounds)
            yield _csv_parse(lines, number, path)
            number += len(lines)


def _csv_parse(lines: list[str], number: int, path: Any) -> tuple[list[int], list[list[str]]]:
    """(line numbers, rows) of a chunk's lines, blank lines and comments left out; without quotes and comments
    (the common case) the rows are the lines split at commas, as ``csv`` would split them, only faster."""
    joined = "\n".join(lines)
    if '"' not in joined and "#" not in joined and "\n\n" not in joined and "\r" not in joined \
            and (not lines or lines[0] and lines[-1]) and not joined.isspace():
        return list(range(number + 1, number + len(lines) + 1)), [line.split(",") for line in lines]
    keep = [k for k, line in enumerate(lines) if line and not line.startswith("#") and not line.isspace()]
    try:
        rows = list(csv.reader([lines[k] for k in keep], strict=True))
    except csv.Error as exc:
        raise _error(path, f"not a CSV table ({exc})") from None
    if len(rows) != len(keep):  # a quoted field across lines
        raise _error(path, f"a quoted field spans lines after line {number + 1}; not a table of rows")
    return [number + k + 1 for k in keep], rows


def _csv_lines(piece: bytes, number: int, path: Any, bounds: Bounds) -> list[str]:
    """The lines of a chunk of whole lines that starts after line ``number``, each within the bounds."""
    newline, nul = b"\n", b"\x00"
    if nul in piece:
        line = number + piece.count(newline, 0, piece.index(nul)) + 1
        raise _error(path, f"line {line}: a NUL character; the {bounds.what} must be text")
    try:
        text = piece.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = number + piece.count(newline, 0, exc.start) + 1
        raise _error(path, f"line {line}: not UTF-8 text ({exc.reason})") from None
    lines = text.replace("\r\n", "\n").split("\n")
    if lines[-1] == "":
        lines.pop()
    if number + len(lines) > bounds.max_lines:
        raise _error(path, f"the {bounds.what} has more than {bounds.max_lines} lines")
    if max(map(len, lines), default=0) > bounds.max_line_chars:
        k = next(k for k, line in enumerate(lines) if len(line) > bounds.max_line_chars)
        raise _error(path, f"line {number + k + 1} is longer than {bounds.max_line_chars} characters")
    return lines


def csv_rows(path: str | Path, bounds: Bounds) -> Iterator[tuple[int, list[str]]]:
    """(line number, cells) of every row of a CSV file that is not blank or a ``#`` comment (``csv_chunks``)."""
    for numbers, rows in csv_chunks(path, bounds):
        yield from zip(numbers, rows)
