"""The error types of bad input and the one-line messages they print (no prismlab imports: every layer,
``outputs`` included, raises them)."""
from __future__ import annotations

import re
import unicodedata

MAX_SHOWN_CHARS = 200  # longer values and key names are shortened in messages


class InputError(ValueError):
    """Bad user input (scene file, arguments, images): the CLI prints it and exits 2."""


class SpecError(InputError):
    """Bad scene input: names the file and the key (``table.key``)."""

    def __init__(self, source: str, key: str, message: str):
        key, message = shorten(key, 64), shorten(message)
        self.source = source
        self.key = key
        self.message = message
        where = f"{printable(str(source))}: " if source else ""
        super().__init__(f"{where}{key}: {message}" if key else f"{where}{message}")


def shorten(text: str, limit: int = MAX_SHOWN_CHARS) -> str:
    """``text`` fit for a one-line message on a terminal: runs of more than 24 digits cut, line breaks as
    spaces, control and format characters escaped (``printable``), text beyond ``limit`` cut."""
    text = re.sub(r"\d{25,}", lambda m: f"{m.group()[:12]}...({len(m.group())} digits)", str(text))
    text = printable(" ".join(text.splitlines()))
    return text if len(text) <= limit else text[: limit - 3] + "..."


_UNSAFE = re.compile(r"[\x00-\x1f\x7f-\x9f\u200b-\u200f\u202a-\u202e\u2066-\u2069\ufeff\ud800-\udfff]")


def printable(text: str, keep: str = "") -> str:
    """``text`` with every control or format character (ESC, NUL, DEL, C1, bidirectional overrides, lone
    surrogates) shown escaped (``\\x1b``, ``\\u202e``), except those in ``keep`` (``"\\n"`` for a table):
    nothing a user wrote can move the cursor or clear the screen."""
    def escape(m: re.Match) -> str:
        c = m.group()
        if c in keep:
            return c
        return f"\\x{ord(c):02x}" if ord(c) < 0x100 else f"\\u{ord(c):04x}"

    if _UNSAFE.search(text) is None and text.isascii():
        return text
    text = _UNSAFE.sub(escape, text)
    return "".join(f"\\u{ord(c):04x}" if unicodedata.category(c) in ("Cc", "Cf", "Cs") and c not in keep else c
                   for c in text)
