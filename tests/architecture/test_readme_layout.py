"""README's Layout section matches the tree: every package and top-level module of ``addon/prismlab/`` is
listed, and every ``name.py`` it lists exists where it says."""
from __future__ import annotations

import re

import prismlab
from conftest import ROOT
from pathlib import Path

PACKAGE = Path(prismlab.__file__).parent


def _layout_lines() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text[text.index("## Layout"):]
    block = re.search(r"```\naddon/prismlab/\n(.*?)```", section, re.S)
    assert block, "README's Layout section has no addon/prismlab/ tree"
    return block[1].splitlines()


def _entries() -> dict[str, str]:
    """First column -> the rest of its line (continuation lines joined to the entry above)."""
    entries: dict[str, str] = {}
    last = None
    for line in _layout_lines():
        m = re.match(r"  (\S+)\s+(.*)", line)
        if m:
            last = m[1]
            entries[last] = m[2]
        elif last and line.strip():
            entries[last] += " " + line.strip()
    return entries


def test_every_package_and_top_level_module_is_listed():
    entries = _entries()
    packages = {str(p.parent.relative_to(PACKAGE)) for p in PACKAGE.rglob("__init__.py") if p.parent != PACKAGE}
    listed_packages = {e.rstrip("/") for e in entries if e.endswith("/")}
    listed_packages |= {f"{e.rstrip('/')}/{sub}" for e, rest in entries.items() if e.endswith("/")
                        for sub in re.findall(r"(\w+)/ \(", rest)}
    assert packages - listed_packages == set()
    modules = {p.name for p in PACKAGE.glob("*.py")} - {"__init__.py", "__main__.py"}
    assert modules - set(entries) == set()


def test_every_listed_module_exists():
    missing = []
    for entry, rest in _entries().items():
        if entry.endswith(".py"):
            if not (PACKAGE / entry).is_file():
                missing.append(entry)
            continue
        for name in re.findall(r"\b(\w+\.py)\b", rest):
            if not (PACKAGE / entry / name).is_file():
                missing.append(f"{entry}{name}")
    assert missing == []
