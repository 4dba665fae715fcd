"""The refusal below Blender 4.2 and the script's exit statuses, with a fake ``bpy`` (no Blender needed).

A fake ``bpy`` package reporting an old ``bpy.app.version`` and a ``numpy`` that
fails on import shadow the real ones, so these tests show that the version is
checked before numpy (which Debian's Blender 3.4.1 lacks) is ever imported.
"""
from __future__ import annotations

import os
import subprocess
import sys
import types
from pathlib import Path

import pytest

from conftest import ROOT
import prismlab
from prismlab.blender import compat


def _fake_modules(folder: Path, version: tuple[int, int, int]) -> Path:
    (folder / "bpy").mkdir(parents=True)
    (folder / "bpy" / "__init__.py").write_text(
        f"class app:\n    version = {version!r}\n    version_string = {'.'.join(map(str, version))!r}\n")
    (folder / "numpy").mkdir()
    (folder / "numpy" / "__init__.py").write_text("raise ImportError('numpy imported before the version check')\n")
    return folder


def _script(tmp_path: Path, version: tuple[int, int, int], *args: str) -> subprocess.CompletedProcess:
    fake = _fake_modules(tmp_path / "fake", version)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(fake), str(ROOT / "addon")]))
    return subprocess.run([sys.executable, str(ROOT / "scripts" / "render.py"), *args], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path, env=env)


@pytest.mark.parametrize("version, problem", [
    ((3, 4, 1), "prismlab needs Blender 4.2 or newer (this is 3.4.1)"),
    ((4, 1, 1), "prismlab needs Blender 4.2 or newer (this is 4.1.1)"),
    ((4, 2, 0), None), ((4, 5, 17), None), ((5, 0, 1), None),
])
def test_versions_below_4_2_are_refused(version, problem):
    assert compat.version_problem(version) == problem


def test_render_script_refuses_blender_3_4_before_importing_numpy(tmp_path):
    done = _script(tmp_path, (3, 4, 1), "--", "fig6", "--out", str(tmp_path / "out"))
    assert done.returncode == 2
    assert done.stderr.strip() == "prismlab needs Blender 4.2 or newer (this is 3.4.1)"
    assert done.stdout == "" and not (tmp_path / "out").exists()


def test_render_script_exits_non_zero_on_an_unexpected_failure(tmp_path):
    # a supported version, but a "bpy" without the API: the render fails deep inside, not as bad input
    done = _script(tmp_path, (4, 2, 23), "fig6", "--out", str(tmp_path / "out"))
    assert done.returncode == 1
    assert "Traceback" in done.stderr and "numpy imported before the version check" in done.stderr


def test_render_script_usage_errors_exit_2(tmp_path):
    done = _script(tmp_path, (5, 0, 1), "--samples", "0", "fig6")
    assert done.returncode == 2 and "--samples" in done.stderr


def test_the_addon_refuses_blender_older_than_4_2(monkeypatch):
    monkeypatch.setitem(sys.modules, "bpy", types.SimpleNamespace(app=types.SimpleNamespace(version=(3, 4, 1))))
    monkeypatch.delitem(sys.modules, "prismlab.blender.ui", raising=False)
    with pytest.raises(compat.BlenderVersionError) as info:
        prismlab.register()
    assert str(info.value) == "prismlab needs Blender 4.2 or newer (this is 3.4.1)"
    assert "prismlab.blender.ui" not in sys.modules  # refused before the panel (and numpy) was imported
