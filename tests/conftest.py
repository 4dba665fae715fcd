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
    if _loadfile(config):
        # xdist would hand out the files with the most tests first; ours go in file_costs.txt's order
        config.option.loadscopereorder = False


def _loadfile(config: pytest.Config) -> bool:
    return getattr(config.option, "dist", "no") == "loadfile"


FILE_COSTS = Path(__file__).with_name("file_costs.txt")


def file_costs(path: Path = FILE_COSTS) -> dict[str, float]:
    """Seconds per test file (``tests/...py``, as in node ids) from ``file_costs.txt``
    (``scripts/file_costs.py``); {} without the file."""
    costs = {}
    if path.is_file():
        for line in path.read_text(encoding="utf-8").splitlines():
            if line.strip() and not line.startswith("#"):
                seconds, name = line.split(None, 1)
                costs[name.strip()] = float(seconds)
    return costs


def costliest_files_first(items: list, costs: dict[str, float]) -> list:
    """``items`` with whole files reordered by their cost, the costliest first (longest-processing-time
    first: the workers end together, no large file is the tail); a file's tests keep their order, files
    without a cost go last in their collected order."""
    def file_of(item) -> str:
        return item.nodeid.split("::")[0]

    collected: dict[str, int] = {}
    for item in items:
        collected.setdefault(file_of(item), len(collected))
    return sorted(items, key=lambda item: (file_of(item) not in costs, -costs.get(file_of(item), 0.0),
                                           collected[file_of(item)]))


def pytest_collection_modifyitems(config: pytest.Config, items: list) -> None:
    # In each xdist worker (its own option.dist reads "no"), the same order in all (xdist checks that their
    # collections agree): the order the controller hands the files out in.
    if hasattr(config, "workerinput"):
        items[:] = costliest_files_first(items, file_costs())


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
