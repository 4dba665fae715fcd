"""The one bounded reader of every input file: scene and sweep files (TOML), a render folder's ``scene.json``
and EXR header strings and a sweep's records (JSON), detections and truth tables (CSV: ``bounded_csv``).

Before anything is parsed: a regular file (opened without blocking: a FIFO or a device is refused, never waited
on), at most ``max_bytes``, UTF-8 without NUL, at most ``max_lines`` lines of at most ``max_line_chars``
characters, nesting at most ``max_depth`` deep and no dotted key of more than ``max_key_parts`` parts
(tomllib's cost grows quadratically with them: 50 000 parts took 14.7 GB).  After parsing: no NUL in any key or
string.  Every refusal is one ``SpecError`` naming the file (and the key), one terminal-safe line
(docs/reliability.md).  A scene file's sections are then read by ``prismlab.scene.reader``.
"""
from __future__ import annotations

import json
import os
import re
import stat
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import SpecError, shorten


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


def refusal(source: Any, message: str, key: str = "") -> SpecError:
    """The one-line refusal of an input file (``source``), naming its ``key`` if any."""
    return SpecError(str(source), key, message)


# --------------------------------------------------------------------------- bytes and text


def read_bytes(path: str | Path, bounds: Bounds) -> bytes:
    """The bytes of a regular file of at most ``bounds.max_bytes``."""
    fd = open_regular(path, bounds)
    try:
        with os.fdopen(os.dup(fd), "rb") as fh:
            data = fh.read(bounds.max_bytes + 1)
    except OSError as exc:
        raise refusal(path, f"cannot read the {bounds.what} ({exc.strerror})") from None
    finally:
        os.close(fd)
    if len(data) > bounds.max_bytes:
        raise refusal(path, f"the {bounds.what} has more than {bounds.max_bytes} bytes")
    return data


def open_regular(path: str | Path, bounds: Bounds) -> int:
    """A descriptor of ``path`` if it is a regular file within the size bound."""
    try:
        fd = os.open(str(path), os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise refusal(path, f"cannot read the {bounds.what} ({exc.strerror})") from None
    try:
        info = os.fstat(fd)
    except OSError as exc:
        os.close(fd)
        raise refusal(path, f"cannot read the {bounds.what} ({exc.strerror})") from None
    if not stat.S_ISREG(info.st_mode):
        os.close(fd)
        raise refusal(path, f"cannot read the {bounds.what}: not a regular file")
    if info.st_size > bounds.max_bytes:
        os.close(fd)
        raise refusal(path, f"the {bounds.what} has {info.st_size} bytes; at most {bounds.max_bytes} are read")
    return fd


def decode(data: bytes, source: Any, bounds: Bounds) -> str:
    """``data`` as text: UTF-8, no NUL, within the line bounds."""
    try:
        text = data.decode("utf-8-sig")  # a leading byte-order mark (some editors write one) is not text
    except UnicodeDecodeError as exc:
        raise refusal(source, f"not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
    check_text(text, source, bounds)
    return text


def check_text(text: str, source: Any, bounds: Bounds) -> None:
    """No NUL, at most ``max_lines`` lines of at most ``max_line_chars`` characters."""
    if len(text) > bounds.max_bytes:
        raise refusal(source, f"the {bounds.what} has more than {bounds.max_bytes} characters")
    if "\x00" in text:
        line = text.count("\n", 0, text.index("\x00")) + 1
        raise refusal(source, f"a NUL character on line {line}; the {bounds.what} must be text")
    lines = text.count("\n") + 1
    if lines > bounds.max_lines:
        raise refusal(source, f"the {bounds.what} has {lines} lines; at most {bounds.max_lines}")
    if len(text) > bounds.max_line_chars:
        longest = max(map(len, text.split("\n")))
        if longest > bounds.max_line_chars:
            raise refusal(source, f"the {bounds.what} has a line of {longest} characters; "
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
            raise refusal(source, f"a dotted key of {run.count('.') + 1} parts on line "
                         f"{bare.count(chr(10), 0, long_key.start()) + 1}; at most {bounds.max_key_parts}")
    else:
        bare = _JSON_STRINGS.sub("s", text)
    brackets = _NOT_BRACKET.sub("", bare.translate(_OPENERS))
    depth = 0
    while "()" in brackets and depth <= bounds.max_depth:  # each pass removes the innermost pairs
        brackets = brackets.replace("()", "")
        depth += 1
    if depth + brackets.count("(") > bounds.max_depth:  # unclosed openers nest as deep as they go
        raise refusal(source, f"not a usable {bounds.what} (nested too deeply: more than {bounds.max_depth} levels)")


def _check_strings(value: Any, source: Any, where: str = "") -> None:
    """No NUL in any key or string of a parsed file (escaped as \\u0000 in the text)."""
    stack = [(where, value)]
    while stack:
        where, value = stack.pop()
        if isinstance(value, str):
            if "\x00" in value:
                raise refusal(source, "a NUL character in a string; not allowed", where)
        elif isinstance(value, dict):
            for k, v in value.items():
                name = f"{where}.{k}" if where else str(k)
                if "\x00" in str(k):
                    raise refusal(source, "a NUL character in a key name; not allowed", name)
                stack.append((name, v))
        elif isinstance(value, list):
            stack.extend((where, v) for v in value)


# --------------------------------------------------------------------------- TOML and JSON


def _parse(text: str, source: Any, bounds: Bounds, syntax: str) -> Any:
    """A TOML or JSON text, bounded, parsed, its strings checked; the parser's own failures as refusals."""
    check_text(text, source, bounds)
    check_structure(text, source, bounds, syntax)
    toml = syntax == "toml"
    what = "TOML file" if toml else bounds.what
    try:
        data = tomllib.loads(text) if toml else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise refusal(source, f"not valid {'TOML' if toml else 'JSON'} ({exc})") from None
    except RecursionError:
        raise refusal(source, f"not a usable {what} (nested too deeply)") from None
    except (ValueError, MemoryError) as exc:  # e.g. an integer literal beyond Python's digit limit
        raise refusal(source, f"not a usable {what} ({shorten(str(exc))})") from None
    _check_strings(data, source)
    return data


def parse_toml(text: str, source: Any, bounds: Bounds) -> dict[str, Any]:
    """A TOML text, bounded, parsed, its strings checked."""
    return _parse(text, source, bounds, "toml")


def load_toml(path: str | Path, bounds: Bounds) -> dict[str, Any]:
    """Read and parse a TOML file within ``bounds``."""
    return parse_toml(decode(read_bytes(path, bounds), path, bounds), path, bounds)


def parse_json(text: str, source: Any, bounds: Bounds) -> Any:
    """A JSON text, bounded, parsed, its strings checked."""
    return _parse(text, source, bounds, "json")


def load_json(path: str | Path, bounds: Bounds) -> Any:
    """Read and parse a JSON file within ``bounds``."""
    return parse_json(decode(read_bytes(path, bounds), path, bounds), path, bounds)
