"""The error types of bad input and the one-line messages they print (no prismlab imports: every layer,
``outputs`` included, raises them)."""
from __future__ import annotations

import re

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
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{key}: {message}" if key else f"{where}{message}")


def shorten(text: str, limit: int = MAX_SHOWN_CHARS) -> str:
    """``text`` fit for a one-line message: runs of more than 24 digits and text beyond ``limit`` cut."""
    text = re.sub(r"\d{25,}", lambda m: f"{m.group()[:12]}...({len(m.group())} digits)", str(text))
    text = " ".join(text.splitlines())
    return text if len(text) <= limit else text[: limit - 3] + "..."
