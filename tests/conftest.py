"""Shared test set-up: the ``blender`` marker, the repository's folders, a fresh Blender session.

``pytest -m "not blender"`` runs the pure tests; there ``bpy`` is blocked
(``sys.modules["bpy"] = None``) so a test that needs Blender but lacks the
marker fails instead of silently importing it.  Tests are deselected by their
marker (registered in pyproject.toml); a module that needs ``bpy`` to be
imported at all starts with ``pytest.importorskip("bpy")``.

The folders are constants (``from conftest import SCENES``) because module-level
code and ``parametrize`` need them before any fixture runs.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

# The tests' linear algebra is small: a second OpenBLAS thread only spins between calls (about 15 CPU s
# of the pure run on 2 cores). One thread, unless the caller chose otherwise; set before numpy loads.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from prismlab.scene.presets import PRESETS_DIR

ROOT = Path(__file__).resolve().parents[1]
"""The repository's root (scripts/, docs/, pyproject.toml)."""
SCENES = PRESETS_DIR
"""The preset scene files (package data; ``scenes/`` in the repository links here)."""
DOCS = ROOT / "docs"


def pytest_configure(config: pytest.Config) -> None:
    if _pure_only(config):
        sys.modules["bpy"] = None  # type: ignore[assignment]


def _pure_only(config: pytest.Config) -> bool:
    return "not blender" in (config.getoption("markexpr") or "")


@pytest.fixture()
def fresh_blender():
    """Blender reset to its factory settings with an empty scene before the test (MolecularNodes does the
    same): no object, mesh, material or registered add-on state leaks in from an earlier test.
    Returns the scene (``bpy.context.scene``)."""
    import bpy  # only the tests that ask for this fixture need Blender

    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


@pytest.fixture(scope="session")
def quick_report(tmp_path_factory) -> Path:
    """``prismlab report --quick`` run once per session (Blender): report.md's path; what the command wrote to
    stderr (its progress lines) is kept beside the folder in ``stderr.txt``."""
    import contextlib
    import io

    from prismlab import cli

    base = tmp_path_factory.mktemp("quick")
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert cli.main(["report", "--out", str(base / "report"), "--force", "--quick"]) == 0
    (base / "stderr.txt").write_text(err.getvalue(), encoding="utf-8")
    return base / "report" / "report.md"


@pytest.fixture(scope="session")
def small_captures(tmp_path_factory) -> Path:
    """The small chessboard scene's eight captures through its prism (``board_scenes.small``), painted with
    exact area coverage once per session (the calibration and mrcal tests); a test that writes into a captures
    folder copies this one first."""
    from board_scenes import board_scene, small
    from prismlab.analysis.synthetic_captures import write_captures_folder

    return write_captures_folder(tmp_path_factory.mktemp("small_captures"), board_scene(small()))
