"""The preset scene files shipped inside the package (``prismlab/scene/presets/*.toml``); ``scenes/`` in the repo links here.

Every command that takes a scene file also takes a preset's name (``fig6``):
``scene_path`` is the one resolver.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

from .errors import InputError

PRESETS_DIR = Path(__file__).resolve().parent / "presets"
"""The folder of the preset scene files, package data of ``prismlab``."""


def preset_path(stem: str) -> Path:
    """The path of preset ``stem`` (``fig6`` -> ``.../prismlab/scene/presets/fig6.toml``)."""
    return PRESETS_DIR / f"{stem}.toml"


def preset_names(boards: bool | None = None) -> list[str]:
    """The presets' names (file stems), sorted; ``boards`` True: only those photographing a calibration board
    (a ``[board]`` section, rendered as captures), False: only the others (the paper's plate and collimators)."""
    names = sorted(p.stem for p in PRESETS_DIR.glob("*.toml"))
    if boards is None:
        return names
    return [n for n in names if ("board" in tomllib.loads(preset_path(n).read_text(encoding="utf-8"))) == boards]


def preset_title(name: str) -> str:
    """The ``title`` of preset ``name`` ('' if it has none)."""
    data = tomllib.loads(preset_path(name).read_text(encoding="utf-8"))
    return str(data.get("title", ""))


def source_name(path: str | Path) -> str:
    """How messages name a scene file: a preset by its name (``preset fig6``), any other file by its path."""
    path = Path(path)
    try:
        if path.suffix == ".toml" and path.resolve().parent == PRESETS_DIR.resolve():
            return f"preset {path.stem}"
    except OSError:
        pass
    return str(path)


def scene_path(name_or_file: str | Path) -> Path:
    """The scene file a command argument names: an existing file as given, else a preset's name
    (``fig6``, no folder, no ``.toml``) as its preset, else the path as given (reading it then fails
    with the file named).  An unknown bare name is refused with the presets listed."""
    path = Path(name_or_file)
    text = str(name_or_file)
    if path.is_file():
        return path
    bare = text and "/" not in text and "\\" not in text and path.suffix != ".toml"
    if bare:
        if preset_path(text).is_file():
            return preset_path(text)
        raise InputError(f"{text}: no such scene file or preset (presets: {', '.join(preset_names())})")
    return path


def copy_presets(out_dir: Path, force: bool = False) -> list[Path]:
    """Write every preset into ``out_dir`` (for editing); refuses, writing nothing, when one of the
    files exists and not ``force``.  The paths written."""
    from .shipped import copy_files

    return copy_files([preset_path(name) for name in preset_names()], out_dir, force, "presets")
