"""Presets by name (``prismlab scenes``, ``scene_path``), the presets in the extension zip, and the one version."""
from __future__ import annotations

import importlib.metadata
import re
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from conftest import ROOT
import prismlab
from prismlab import cli
from prismlab.scene import presets
from prismlab.scene.presets import PRESETS_DIR, scene_path
from prismlab.scene.errors import InputError
from prismlab.scene import reader

NAMES = ["aerial_150mm", "bench", "calib_charuco", "calib_chessboard", "calib_circles", "decentered_lens", "fig6",
         "fig9", "lens_tipping", "tipping"]
BOARDS = ["calib_charuco", "calib_chessboard", "calib_circles"]  # their target moves: rendered as captures (optics.captures)


def test_the_presets_are_the_package_data_and_the_repo_links_there():
    assert presets.preset_names() == NAMES
    assert presets.preset_names(boards=True) == BOARDS
    assert presets.preset_names(boards=False) == [n for n in NAMES if n not in BOARDS]
    assert (ROOT / "scenes").resolve() == PRESETS_DIR
    assert all(reader.load(presets.preset_path(n)).title == presets.preset_title(n) for n in NAMES)
    assert [n for n in NAMES if reader.load(presets.preset_path(n)).target.MOVES] == BOARDS


def test_scene_path_takes_a_file_or_a_preset_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert scene_path("fig6") == PRESETS_DIR / "fig6.toml"
    (tmp_path / "fig6").write_text("title = 'a file named like a preset wins'\n")
    assert scene_path("fig6") == Path("fig6")
    assert scene_path("mine.toml") == Path("mine.toml")  # a path: reading it names the file
    assert scene_path("sub/fig9") == Path("sub/fig9")
    with pytest.raises(InputError, match=r"^fig7: no such scene file or preset \(presets: aerial_150mm, bench, "):
        scene_path("fig7")


def test_scenes_lists_every_preset_with_its_title(capsys):
    assert cli.main(["scenes"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == NAMES
    for line, name in zip(lines, NAMES):
        assert line.endswith(presets.preset_title(name))


def test_scenes_copy_writes_editable_files_and_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / "mine"
    assert cli.main(["scenes", "--copy", str(out)]) == 0
    assert capsys.readouterr().out.split() == [str(out / f"{n}.toml") for n in NAMES]
    for name in NAMES:
        assert (out / f"{name}.toml").read_text() == presets.preset_path(name).read_text()
    other = tmp_path / "other"
    other.mkdir()
    (other / "fig6.toml").write_text("edited\n")
    assert cli.main(["scenes", "--copy", str(other)]) == 2
    assert capsys.readouterr().err == f"prismlab: error: {other / 'fig6.toml'}: the file exists; use --force " \
        f"to overwrite the presets in {other}\n"
    assert [p.name for p in other.iterdir()] == ["fig6.toml"] and (other / "fig6.toml").read_text() == "edited\n"
    assert cli.main(["scenes", "--copy", str(other), "--force"]) == 0
    assert (other / "fig6.toml").read_text() == presets.preset_path("fig6").read_text()


def test_truth_takes_a_preset_name_from_any_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["truth", "aerial_150mm", "--format", "csv"]) == 0
    by_name = capsys.readouterr().out
    assert cli.main(["truth", str(PRESETS_DIR / "aerial_150mm.toml"), "--format", "csv"]) == 0
    assert capsys.readouterr().out == by_name and by_name.count("\n") > 10
    assert cli.main(["truth", "fig7"]) == 2
    assert capsys.readouterr().err.startswith("prismlab: error: fig7: no such scene file or preset")


def test_model_table3_and_the_bench_default_work_from_another_folder(tmp_path):
    # the same as after a plain `pip install`: nothing is looked up relative to the working folder
    done = subprocess.run([sys.executable, "-m", "prismlab", "model", "table3", "--format", "csv"],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("\n") > 5
    assert cli.build_parser().parse_args(["bench"]).scene == ["fig6"]


def test_the_extension_zip_holds_every_preset(tmp_path):
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "build_extension.py"), "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    with zipfile.ZipFile(done.stdout.strip()) as zf:
        for name in NAMES:
            assert zf.read(f"scene/presets/{name}.toml") == presets.preset_path(name).read_bytes()


def test_one_version_in_the_package_the_manifest_and_pyproject(capsys):
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in pyproject["project"] and pyproject["project"]["dynamic"] == ["version"]
    assert pyproject["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "prismlab.__version__"}
    manifest = tomllib.loads((Path(prismlab.__file__).parent / "blender_manifest.toml").read_text())
    assert manifest["version"] == prismlab.__version__
    assert re.fullmatch(r"\d+\.\d+\.\d+", prismlab.__version__)
    assert importlib.metadata.version("prismlab") == prismlab.__version__  # the installed distribution's
    with pytest.raises(SystemExit) as info:
        cli.main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out == f"prismlab {prismlab.__version__}\n"
