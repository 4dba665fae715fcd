"""The files the package ships besides the presets (``scene.presets``): the documentation pages
(``prismlab docs``) and the example sweep files (``prismlab sweeps``), package data ``prismlab/docs/*.md``
and ``prismlab/sweeps/*.toml`` (in the repository ``addon/prismlab/docs`` and ``addon/prismlab/sweeps``
link to ``docs/`` and ``sweeps/``); and the one copy of shipped files into a user's folder."""
from __future__ import annotations

import re
import tomllib
from pathlib import Path

from ..outputs.atomic import write_text
from .errors import InputError

PACKAGE_DIR = Path(__file__).resolve().parents[1]
DOCS_DIR = PACKAGE_DIR / "docs"
SWEEPS_DIR = PACKAGE_DIR / "sweeps"


def doc_topics() -> list[str]:
    """The documentation pages' names (``sweeps`` for ``docs/sweeps.md``), sorted."""
    return sorted(p.stem for p in DOCS_DIR.glob("*.md"))


def doc_title(topic: str) -> str:
    """A page's first heading, without the ``#``."""
    for line in doc_path(topic).read_text(encoding="utf-8").splitlines():
        if line.startswith("# "):
            return line[2:].strip()
    return ""


def doc_path(topic: str) -> Path:
    """The page ``topic`` (a name, with or without ``.md``); unknown names are refused with the list."""
    name = re.sub(r"\.md$", "", str(topic))
    path = DOCS_DIR / f"{name}.md"
    if "/" in name or "\\" in name or not path.is_file():
        raise InputError(f"{topic}: no such documentation page (pages: {', '.join(doc_topics())})")
    return path


def sweep_names() -> list[str]:
    """The example sweep files' names (file stems), sorted."""
    return sorted(p.stem for p in SWEEPS_DIR.glob("*.toml"))


def sweep_title(name: str) -> str:
    """The ``title`` of example sweep ``name`` ('' if it has none)."""
    return str(tomllib.loads((SWEEPS_DIR / f"{name}.toml").read_text(encoding="utf-8")).get("title", ""))


def copy_files(sources: list[Path], out_dir: Path, force: bool, what: str) -> list[Path]:
    """Write ``sources`` into ``out_dir`` under their names; refuses, writing nothing, when one of the
    files exists and not ``force``.  The paths written."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"{out_dir}: the output path exists and is not a folder")
    targets = [(src, out_dir / src.name) for src in sources]
    existing = [str(dst) for _, dst in targets if dst.exists()]
    if existing and not force:
        raise InputError(f"{existing[0]}: the file exists; use --force to overwrite the {what} in {out_dir}")
    for src, dst in targets:
        write_text(dst, src.read_text(encoding="utf-8"))
    return [dst for _, dst in targets]


def copy_sweeps(out_dir: Path, force: bool = False) -> list[Path]:
    """Write every example sweep file into ``out_dir`` (for editing).  Their ``base`` names a preset, so
    they run from there as they are."""
    return copy_files([SWEEPS_DIR / f"{name}.toml" for name in sweep_names()], out_dir, force, "example sweeps")
