"""The Python API (``prismlab.api``, docs/api.md): the worked example runs, ``import prismlab`` stays cheap and
bpy-free, ``with_changes`` validates like a scene file, ``truth`` is the exact trace's, and the CLI's output is
the API's."""
from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from conftest import DOCS
import prismlab
from prismlab import cli
from prismlab.optics import trace


def _examples() -> list[str]:
    return re.findall(r"```python\n(.*?)```", (DOCS / "api.md").read_text(encoding="utf-8"), re.S)


def test_the_docs_have_the_two_examples():
    assert len(_examples()) == 2


def test_the_worked_example_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    exec(compile(_examples()[0], "docs/api.md (first example)", "exec"), {})
    out = capsys.readouterr().out
    assert "the prism moves the central image by 10.67 px" in out
    assert re.search(r"49 targets, RMS 0\.0\d{3} px", out)
    assert "camera.focal_length_mm: must be > 0, got -1" in out


@pytest.mark.blender
def test_the_blender_example_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    exec(compile(_examples()[1], "docs/api.md (second example)", "exec"), {})
    out = capsys.readouterr().out
    assert re.search(r"after: 49 targets, RMS \d\.\d{4} px", out)
    record = json.loads((tmp_path / "renders" / "fig6-small" / "scene.json").read_text(encoding="utf-8"))
    assert record["scene"]["camera"]["resolution_px"] == [400, 400] and record["scene"]["render"]["samples"] == 16
    assert record["scene_file"] == "preset fig6"  # the Scene's source: a preset named by its name
    assert (tmp_path / "renders" / "fig6-small" / "table1.md").is_file()


def test_import_prismlab_imports_neither_numpy_nor_bpy_until_used():
    code = ("import sys, prismlab; before = sorted(m for m in ('numpy', 'bpy', 'prismlab.api') if m in sys.modules); "
            "prismlab.load_scene('fig6'); print(before, 'prismlab.api' in sys.modules, 'bpy' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert done.stdout.split() == ["[]", "True", "False"]
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        prismlab.nothing  # noqa: B018


def test_with_changes_is_a_validated_copy():
    scene = prismlab.load_scene("fig6")
    changed = prismlab.with_changes(scene, {"camera.resolution_px": (640, 640)}, **{"render.seed": 7})
    assert changed.camera.resolution_px == (640, 640) and changed.render.seed == 7
    assert scene.camera.resolution_px == (2000, 2000) and scene.render.seed == 0
    assert changed.camera.sensor_mm == scene.camera.sensor_mm and changed.source == scene.source
    assert prismlab.with_changes(scene, prism=None).prism is None
    assert dict(prismlab.with_changes(scene, **{"plate.keep_every.I": 2}).plate.keep_every)["I"] == 2
    assert dict(scene.plate.keep_every).get("I", 1) == 1


@pytest.mark.parametrize("changes, message", [
    ({"camera.resolution_px": (640,)}, "camera.resolution_px"),
    ({"camera.nonsense": 1}, "camera.nonsense: unknown key"),
    ({"camera.resolution_px.x": 1}, "camera.resolution_px: is a value, not a table"),
    ({"a.b.c.d.e": 1}, "at most 4 dotted parts"),
    ({"render.samples": 0}, "render.samples"),
    ({"camera.sensor_mm": 20.0}, "falls outside the frame"),  # the exact trace's check, as load_scene's
])
def test_with_changes_refuses_what_a_scene_file_would(changes, message):
    with pytest.raises(prismlab.SpecError, match=re.escape(message)):
        prismlab.with_changes(prismlab.load_scene("fig6"), changes)


def test_truth_is_the_exact_traces():
    scene = prismlab.with_changes(prismlab.load_scene("fig9"), **{"camera.resolution_px": (300, 300)})
    rows = trace.truth(scene)
    got = prismlab.truth(scene)
    assert got.labels == tuple(r.target.label for r in rows)
    for e in ("before", "after"):
        assert np.array_equal(got.point_px[e], np.array([getattr(r, f"point_{e}") for r in rows]))
        assert np.array_equal(got.centroid_px[e], np.array([getattr(r, f"centroid_{e}") for r in rows]))
    assert not np.allclose(got.centroid_px["before"], got.centroid_px["after"])  # fig9 has a prism


def test_the_cli_prints_the_apis_truth(capsys):
    assert cli.main(["truth", "tipping", "--format", "csv"]) == 0
    assert capsys.readouterr().out == prismlab.truth_table(prismlab.load_scene("tipping")).format("csv")


def test_a_scene_needs_an_output_folder_to_render():
    with pytest.raises(prismlab.InputError, match="needs an output folder"):
        prismlab.render(prismlab.load_scene("fig6"))
