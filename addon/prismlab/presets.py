"""The preset scene files shipped inside the package (``prismlab/scenes/*.toml``); ``scenes/`` in the repo links here."""
from __future__ import annotations

from pathlib import Path

PRESETS_DIR = Path(__file__).resolve().parent / "scenes"
"""The folder of the preset scene files, package data of ``prismlab``."""


def preset_path(stem: str) -> Path:
    """The path of preset ``stem`` (``fig6`` -> ``.../prismlab/scenes/fig6.toml``)."""
    return PRESETS_DIR / f"{stem}.toml"
