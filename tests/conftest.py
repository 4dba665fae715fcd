"""Shared test set-up: the ``blender`` marker and the preset folder.

``pytest -m "not blender"`` runs the pure tests; there ``bpy`` is blocked
(``sys.modules["bpy"] = None``) so a test that needs Blender but lacks the
marker fails instead of silently importing it, and modules marked whole
(``pytestmark = pytest.mark.blender``) are not even imported.
"""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

from prismlab.presets import PRESETS_DIR

ROOT = Path(__file__).resolve().parents[1]


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "blender: needs the bpy module (Blender); deselect with -m 'not blender'")
    if _pure_only(config):
        sys.modules["bpy"] = None  # type: ignore[assignment]


def _pure_only(config: pytest.Config) -> bool:
    return "not blender" in (config.getoption("markexpr") or "")


def pytest_ignore_collect(collection_path: Path, config: pytest.Config) -> bool | None:
    if _pure_only(config) and collection_path.suffix == ".py" and collection_path.name.startswith("test_"):
        if "pytestmark = pytest.mark.blender" in collection_path.read_text(encoding="utf-8"):
            return True
    return None


@pytest.fixture(scope="session")
def scenes_dir() -> Path:
    """The preset scene files (package data; ``scenes/`` in the repository links here)."""
    return PRESETS_DIR
