"""A real Blender binary on the PATH (Debian 12's ``blender`` is 3.4.1): ``scripts/render.py`` refuses a
Blender older than 4.2 in one line with exit status 2, and fails with a non-zero status otherwise.

Skipped without a ``blender`` binary; ``make compat`` runs it when there is one (not ``-m "not blender"``).
"""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from conftest import ROOT

BLENDER = shutil.which("blender")

# a Blender test (deselected by -m "not blender"), though it imports no bpy: make compat runs it once
pytestmark = [pytest.mark.blender, pytest.mark.skipif(BLENDER is None, reason="no blender binary on the PATH")]


def _blender(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([BLENDER, "-b", "--factory-startup", *args], capture_output=True, text=True,
                          timeout=300, cwd=tmp_path)


def _version(tmp_path: Path) -> tuple[int, int, int]:
    done = subprocess.run([BLENDER, "--version"], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    return tuple(int(v) for v in re.search(r"Blender (\d+)\.(\d+)\.(\d+)", done.stdout).groups())


def test_render_script_under_the_binary_refuses_an_old_blender_or_renders(tmp_path):
    version = _version(tmp_path)
    out = tmp_path / "out"
    for flags in (["--python-exit-code", "2"], []):  # the documented command line, and without the flag
        done = _blender(tmp_path, *flags, "-P", str(ROOT / "scripts" / "render.py"), "--", "fig6",
                        "--out", str(out), "--samples", "1", "--resolution", "64", "64")
        if version < (4, 2, 0):
            assert done.returncode == 2, done.stderr
            assert done.stderr.strip().splitlines()[-1] == \
                "prismlab needs Blender 4.2 or newer (this is {}.{}.{})".format(*version)
            assert "Traceback" not in done.stderr and not out.exists()
        else:  # a supported binary (its Python needs numpy, OpenEXR and OpenCV beside it)
            assert done.returncode in (0, 1), done.stderr
            assert (done.returncode == 0) == (out / "scene.json").is_file()


def test_python_exit_code_makes_an_uncaught_error_fail(tmp_path):
    script = tmp_path / "fails.py"
    script.write_text("raise RuntimeError('an uncaught error')\n")
    assert _blender(tmp_path, "--python-exit-code", "2", "-P", str(script)).returncode == 2
    assert _blender(tmp_path, "-P", str(script)).returncode == 0  # why the flag is documented
