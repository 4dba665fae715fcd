"""``scripts/render.py`` as a subprocess (the ``blender -b -P`` entry point, run with the bpy wheel)
and ``scripts/build_extension.py``."""
from __future__ import annotations

import json
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from conftest import ROOT
import prismlab

pytestmark = pytest.mark.blender


SMALL = """
title = "script scene"
[collimators]
angles_deg = [0, 10]
diameter_arcmin = 60.0
[camera]
focal_length_mm = 50.0
sensor_mm = 24.0
resolution_px = [64, 64]
[render]
samples = 2
"""


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=300, cwd=ROOT)


def test_render_script_writes_the_folder(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(SMALL)
    out = tmp_path / "out"
    done = _run("scripts/render.py", str(scene), "--out", str(out), "--samples", "3", "--resolution", "80", "60")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == str(out)
    progress = [line for line in done.stderr.splitlines() if line.strip()]  # a line per 10 % (not a terminal)
    assert sorted({line.split(":")[0] for line in progress}) == ["render after", "render before"]
    assert [line.split(":")[0] for line in progress if " 100% " in line] == ["render before", "render after"]
    data = json.loads((out / "scene.json").read_text())
    assert data["scene"]["camera"]["resolution_px"] == [80, 60] and data["render"]["samples"] == 3
    assert sorted(p.name for p in out.iterdir()) == ["after.exr", "before.exr", "scene.json"]


def test_render_script_accepts_blender_style_arguments_and_refuses_bad_input(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(SMALL.replace("diameter_arcmin = 60.0", "diameter_arcmin = -1.0"))
    done = _run("scripts/render.py", "--", str(scene), "--out", str(tmp_path / "out"))
    assert done.returncode == 2
    assert done.stderr.strip() == f"prismlab: error: {scene}: collimators.diameter_arcmin: must be > 0, got -1"
    assert not (tmp_path / "out").exists()


def test_build_extension_writes_an_installable_zip(tmp_path):
    done = _run("scripts/build_extension.py", "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    archive = Path(done.stdout.strip())
    assert archive == tmp_path / f"prismlab-{prismlab.__version__}.zip"
    with zipfile.ZipFile(archive) as zf:
        names = zf.namelist()
        manifest = tomllib.loads(zf.read("blender_manifest.toml").decode())
    assert {"__init__.py", "blender/ui/__init__.py", "blender/ui/panel.py", "blender/scene.py", "blender/render.py",
            "scene/model.py", "scene/presets/fig6.toml", "optics/trace.py"} <= set(names)
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)
    assert manifest["id"] == "prismlab" and manifest["type"] == "add-on"
    assert manifest["version"] == prismlab.__version__
    assert tuple(int(v) for v in manifest["blender_version_min"].split(".")) >= (4, 2, 0)
    assert "network" not in manifest.get("permissions", {})
