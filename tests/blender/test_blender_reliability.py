"""Issue 10's Blender reproducers: a SIGKILLed ``render --force`` keeps the previous render whole and
analyzable, a second writer is refused in one line, ``--force`` drops the previous analysis, and no scratch
outlives the next run."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

pytest.importorskip("bpy")  # prismlab.blender.render imports it; collected without Blender too: -m "not blender" then deselects it by its marker

import small_scenes
from prismlab import cli
from prismlab.outputs import commit
from prismlab.analysis import inputs
from prismlab.blender import render

pytestmark = pytest.mark.blender

SCENE = 'title = "reliability"\n' + small_scenes.PLATE + "[render]\nsamples = 4\nseed = 1\n"


def _prismlab(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "prismlab", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def _scratch(tmp: Path, name: str) -> list[Path]:
    return [p for p in tmp.iterdir() if p.name.startswith(f".{name}.")]


def _temp_scratch() -> set[str]:
    return {p.name for p in Path(tempfile.gettempdir()).glob("prismlab-render-*")}


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """A scene file and a complete, analyzed render of it."""
    tmp = tmp_path_factory.mktemp("reliability")
    path = tmp / "plate.toml"
    path.write_text(SCENE)
    out = tmp / "out"
    assert cli.main(["render", str(path), "--out", str(out)]) == 0
    return path, out


def _kill_when(proc: subprocess.Popen, landed, timeout_s: float = 300.0) -> bool:
    """SIGKILL ``proc`` the moment ``landed()`` is true; False if it exited first."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if landed():
            proc.kill()
            proc.wait()
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.002)
    proc.kill()
    raise AssertionError("the render neither landed a file nor finished")


def _copy_of(folder, out):
    """A copy of the render ``folder`` at ``out``, and its snapshot."""
    out.mkdir()
    for p in folder.iterdir():
        (out / p.name).write_bytes(p.read_bytes())
    return out, _snapshot(out)


def test_a_render_killed_as_its_first_file_lands_leaves_the_previous_render_analyzable(rendered, tmp_path):
    path, first = rendered
    out, old = _copy_of(first, tmp_path / "out")
    temp_before = _temp_scratch()

    def first_file_landed() -> bool:  # any file of the new render, in its staging folder or in place
        staged = [f for d in _scratch(tmp_path, "out") for f in d.rglob("*") if f.is_file()]
        return bool(staged) or _snapshot(out) != old

    proc = _prismlab("render", str(path), "--out", str(out), "--force", "--seed", "2", "--samples", "2")
    assert _kill_when(proc, first_file_landed)
    assert proc.returncode == -signal.SIGKILL
    assert _snapshot(out) == old  # the whole previous render, untouched
    assert _temp_scratch() <= temp_before  # nothing left in the temp folder
    assert cli.main(["analyze", str(out)]) == 0
    analyzed = _snapshot(out)
    assert {*old, "summary.json", "table1.md"} <= set(analyzed)

    # Killed again as the new scene.json lands in the staging folder, just before the commit:
    # the folder is then the complete old (analyzed) one, or, if the commit won the race, the complete new one.
    def scene_json_staged() -> bool:
        return any((d / "scene.json").exists() for d in _scratch(tmp_path, "out"))

    proc = _prismlab("render", str(path), "--out", str(out), "--force", "--seed", "3", "--samples", "2")
    if _kill_when(proc, scene_json_staged):
        now = _snapshot(out)
        if now != analyzed:
            assert sorted(now) == sorted(commit.RENDER_FILES)
            assert json.loads(now["scene.json"])["scene"]["render"]["seed"] == 3
    inputs.load_render_folder(out)  # either way a consistent render folder

    # The next run removes what the killed ones left beside the folder, and drops the old analysis.
    assert render.render_exposures(path, out_dir=out, force=True, samples=1, seed=4) == out
    assert _scratch(tmp_path, "out") == []
    assert sorted(_snapshot(out)) == sorted(commit.RENDER_FILES)
    assert json.loads((out / "scene.json").read_text())["scene"]["render"]["seed"] == 4


def test_a_second_writer_is_refused_with_one_line_naming_the_folder(rendered, tmp_path, capfd):
    path, first = rendered
    out, old = _copy_of(first, tmp_path / "out")
    lock = commit.lock_path(out)
    # A long render holds the lock; it is killed once the second writers have been refused.
    proc = _prismlab("render", str(path), "--out", str(out), "--force", "--samples", "100000")
    try:
        deadline = time.monotonic() + 300
        while not lock.exists():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.01)
        capfd.readouterr()
        for argv in (["render", str(path), "--out", str(out), "--force", "--samples", "1"], ["analyze", str(out)]):
            assert cli.main(argv) == 2
            err = capfd.readouterr().err
            assert err == f"prismlab: error: {out}: another prismlab process is writing this folder; " \
                          "try again when it has finished\n", err
        assert proc.poll() is None  # the first writer was still at work all along
    finally:
        proc.kill()
        proc.wait()
    assert _snapshot(out) == old
    inputs.load_render_folder(out)


def test_render_force_into_an_analyzed_folder_drops_the_old_analysis(rendered, tmp_path):
    path, first = rendered
    out = tmp_path / "out"
    render.render_exposures(path, out_dir=out, samples=1, resolution=(60, 50))
    (out / "summary.json").write_text(json.dumps({"outputs": ["summary.json", "table1.md", "new_figure.png"]}))
    for name in ("table1.md", "distortion.png", "opencv_fit.json", "new_figure.png", "notes.txt"):
        (out / name).write_text("old")
    render.render_exposures(path, out_dir=out, force=True, samples=1, resolution=(60, 50))
    # the user's files stay, a name summary.json lists among them: --force removes only prismlab's own files
    assert sorted(p.name for p in out.iterdir()) == sorted([*commit.RENDER_FILES, "new_figure.png", "notes.txt"])
    assert _scratch(tmp_path, "out") == []
