"""``prismlab report`` commits its folder as one set: a failure or a SIGKILL before the commit leaves the previous
report byte-identical (the user's files in it too), the next run leaves no scratch, and the paths the photographs
record are relative to the report's folder (no staging path leaks into them).  Blender-free: the photographs and
the document are stand-ins that write and record as the real ones do (the real run: ``test_report.py``)."""
from __future__ import annotations

import json
import os
import signal
from pathlib import Path
from types import SimpleNamespace

import pytest

from prismlab.outputs import commit
from prismlab.outputs.atomic import write_text
from prismlab.report import paper, photos, plan
from prismlab.scene import reader
from prismlab.scene.errors import InputError


def _tree(folder: Path) -> dict[str, bytes | None]:
    """Every entry below ``folder`` (None for a folder) and its bytes."""
    return {str(p.relative_to(folder)): None if p.is_dir() else p.read_bytes() for p in sorted(folder.rglob("*"))}


def _stand_ins(monkeypatch, tag: str, fail_at: str = "", kill_at: str = "", fail_document: bool = False) -> None:
    def photograph(scene_path, out_dir, force, samples=None, resolution=None, pngs=True, method="centroid",
                   before_from=None):
        if out_dir.name == kill_at:
            os.kill(os.getpid(), signal.SIGKILL)
        if out_dir.name == fail_at:
            raise InputError(f"{out_dir}: the render failed")
        with commit.writing(out_dir, commit.render_drop(out_dir), "render") as stage:
            record = {"scene_file": str(scene_path), "reused_from": None if before_from is None else str(before_from),
                      "tag": tag}
            write_text(stage / "scene.json", json.dumps(record))
            write_text(stage / "summary.json", json.dumps({"folder": str(out_dir)}))
        return SimpleNamespace(analysis=SimpleNamespace(scene=reader.load(scene_path)), folder=Path(out_dir))

    def document(run, report, total, start, cpu):
        write_text(run.out / "summary.csv", f"{tag}\n")
        if fail_document:
            raise InputError("a section failed")
        write_text(run.out / "report.md", f"# {tag}: {', '.join(run.results)}\n")
        return run.out / "report.md"

    monkeypatch.setattr(photos, "photograph", photograph)
    monkeypatch.setattr(paper, "write_report", document)


def _first_report(tmp_path: Path, monkeypatch) -> Path:
    out = tmp_path / "report"
    _stand_ins(monkeypatch, "old")
    assert paper.build_report(out, quick=True) == out / "report.md"
    (out / "NOTES.txt").write_text("mine")
    (out / "curve2" / "mine.txt").write_text("mine too")
    return out


def _no_scratch(out: Path) -> None:
    assert [p.name for p in out.parent.iterdir() if p.name != out.name] == []
    assert not [p for p in out.rglob("*") if ".prismlab" in p.name]


def test_a_report_records_paths_relative_to_its_folder(tmp_path, monkeypatch):
    out = _first_report(tmp_path, monkeypatch)
    assert (out / "report.md").read_text() == f"# old: {', '.join(s.name for s in plan.SHOTS)}\n"
    curve3 = json.loads((out / "curve3" / "scene.json").read_text())
    assert curve3["scene_file"] == "scenes/curve3.toml" and curve3["reused_from"] == "curve2"
    assert json.loads((out / "curve3" / "summary.json").read_text()) == {"folder": "curve3"}
    assert (out / "scenes" / "curve3.toml").is_file()
    assert json.loads((out / "fig6" / "scene.json").read_text())["scene_file"].endswith("presets/fig6.toml")
    _no_scratch(out)


@pytest.mark.parametrize("failure", [{"fail_at": "tipping"}, {"fail_document": True}])
def test_a_failing_report_leaves_the_previous_one_whole(tmp_path, monkeypatch, failure):
    out = _first_report(tmp_path, monkeypatch)
    before = _tree(out)
    _stand_ins(monkeypatch, "new", **failure)
    with pytest.raises(InputError):
        paper.build_report(out, force=True, quick=True)
    assert _tree(out) == before
    _no_scratch(out)


def test_a_killed_report_leaves_the_previous_one_whole_and_the_next_one_commits(tmp_path, monkeypatch):
    out = _first_report(tmp_path, monkeypatch)
    before = _tree(out)
    _stand_ins(monkeypatch, "new", kill_at="curve4")
    pid = os.fork()
    if pid == 0:  # the child: killed by its own photograph of curve 4
        try:
            paper.build_report(out, force=True, quick=True)
        finally:
            os._exit(3)
    _, status = os.waitpid(pid, 0)
    assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL
    assert _tree(out) == before
    assert any(".prismlab-new." in p.name for p in tmp_path.iterdir())  # the kill's staging folder, left
    _stand_ins(monkeypatch, "new")
    paper.build_report(out, force=True, quick=True)
    _no_scratch(out)
    after = _tree(out)
    assert after["report.md"].startswith(b"# new") and after["NOTES.txt"] == b"mine"
    assert after["curve2/mine.txt"] == b"mine too"  # the user's file inside a photograph's folder stays
    assert json.loads(after["curve2/scene.json"])["tag"] == "new"
    assert set(after) == set(before)


def test_a_second_report_into_the_same_folder_is_refused_while_one_runs(tmp_path, monkeypatch):
    out = _first_report(tmp_path, monkeypatch)
    before = _tree(out)
    with commit.locked(out):
        with pytest.raises(InputError, match="another prismlab process is writing this folder"):
            paper.build_report(out, force=True, quick=True)
    assert _tree(out) == before
