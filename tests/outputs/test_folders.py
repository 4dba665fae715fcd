"""Folder-level atomicity and locking (prismlab.outputs.commit), without Blender.

A writer killed at every line of the commit leaves the complete old folder or
the complete new one; the next writer removes its scratch; a second writer is
refused with one line naming the folder.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from folder_writer import NEW, OLD, make_old, write_new
from prismlab import cli
from prismlab.outputs import commit
from prismlab.scene.errors import InputError

WRITER = str(Path(__file__).with_name("folder_writer.py"))


def _contents(folder: Path) -> dict[str, bytes] | None:
    if not folder.is_dir():
        return None
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def _scratch_beside(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.parent.iterdir() if p.name.startswith(f".{folder.name}."))


def test_a_render_commit_replaces_the_render_and_drops_the_old_analysis(tmp_path):
    folder = tmp_path / "out"
    make_old(folder)
    write_new(folder)
    assert _contents(folder) == NEW
    assert _scratch_beside(folder) == []
    # Into a folder that does not exist yet, and one that is empty.
    render_only = {k: v for k, v in NEW.items() if k in commit.RENDER_FILES}
    write_new(tmp_path / "fresh")
    assert _contents(tmp_path / "fresh") == render_only
    (tmp_path / "empty").mkdir()
    write_new(tmp_path / "empty")
    assert _contents(tmp_path / "empty") == render_only


def test_an_exception_in_the_writer_leaves_the_folder_as_it_was(tmp_path):
    folder = tmp_path / "out"
    make_old(folder)
    with pytest.raises(KeyboardInterrupt):
        with commit.writing(folder, commit.render_drop(folder)) as stage:
            (stage / "before.exr").write_bytes(b"half")
            raise KeyboardInterrupt
    assert _contents(folder) == OLD
    assert _scratch_beside(folder) == []


@pytest.mark.parametrize("exchange", ["renameat2", "two renames"])
def test_a_writer_killed_at_any_line_leaves_the_old_or_the_new_folder(tmp_path, monkeypatch, exchange):
    if exchange == "two renames":
        monkeypatch.setattr(commit, "_exchange", lambda a, b: False)
    elif not commit._exchange(tmp_path, tmp_path):  # swapping a path with itself is a no-op
        pytest.skip("renameat2(RENAME_EXCHANGE) is not available here")
    # The writers are forked from a small process (folder_writer.py): one folder out<n> per line killed.
    run = subprocess.run([sys.executable, WRITER, str(tmp_path), exchange], capture_output=True, text=True,
                         check=True)
    statuses = json.loads(run.stdout)
    outcomes = {"old": 0, "new": 0, "missing": 0}
    for n, status in enumerate(statuses, start=1):
        folder = tmp_path / f"out{n}"
        got = _contents(folder)
        if n == len(statuses):
            assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0 and got == NEW
            break
        assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL, (n, status)
        if got is None:
            # Only the two-rename fallback has an instant without the folder; the next writer restores it.
            assert exchange == "two renames", n
            outcomes["missing"] += 1
        else:
            assert got in (OLD, NEW), (n, got)
            outcomes["old" if got == OLD else "new"] += 1
        # The next writer (here: taking the lock) repairs and removes every scratch folder.
        with commit.locked(folder):
            commit.recover(folder)
        assert _contents(folder) in (OLD, NEW)
        assert _scratch_beside(folder) == []
    assert outcomes["old"] > 5 and outcomes["new"] >= 1, outcomes
    if exchange == "renameat2":
        assert outcomes["missing"] == 0


def test_a_second_writer_is_refused_with_one_line_naming_the_folder(tmp_path):
    folder = tmp_path / "out"
    make_old(folder)
    with commit.locked(folder):
        with pytest.raises(InputError, match=f"{folder}: another prismlab process is writing this folder"):
            write_new(folder)
        with pytest.raises(InputError, match="another prismlab process"):
            with commit.locked(folder):
                pass
    assert _contents(folder) == OLD
    write_new(folder)  # the lock is released with its holder
    assert _contents(folder) == NEW
    assert not commit.lock_path(folder).exists()


def test_cli_analyze_and_fit_refuse_a_locked_folder(tmp_path, capsys):
    folder = tmp_path / "out"
    make_old(folder)
    with commit.locked(folder):
        for command in (["analyze", str(folder)], ["fit", str(folder)]):
            assert cli.main(command) == 2
            err = capsys.readouterr().err
            assert err.count("\n") == 1 and f"{folder}: another prismlab process is writing" in err, err
    assert _contents(folder) == OLD


def test_a_lock_held_by_a_killed_process_is_free(tmp_path):
    folder = tmp_path / "out"
    make_old(folder)

    def hold_and_die(folder):
        with commit.locked(folder):
            os.kill(os.getpid(), signal.SIGKILL)

    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        hold_and_die(folder)
        os._exit(1)
    os.waitpid(pid, 0)
    write_new(folder)
    assert _contents(folder) == NEW


def test_analyze_refuses_a_file_in_the_way_and_writes_nothing(tmp_path, capsys):
    folder = tmp_path / "out"
    make_old(folder)
    (folder / "summary.json").unlink()
    (folder / "summary.json").mkdir()
    (folder / "summary.json" / "mine.txt").write_text("keep")
    for command, name in ((["analyze", str(folder)], "summary.json"),):
        assert cli.main(command) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"{folder / name}: in the way" in err, err
    assert (folder / "summary.json" / "mine.txt").read_text() == "keep"
    assert _scratch_beside(folder) == []


def _immutable(path: Path, on: bool) -> bool:
    return os.system(f"chattr {'+' if on else '-'}i '{path}' 2>/dev/null") == 0


def test_a_read_only_folder_is_refused_in_one_line(tmp_path, capsys):
    folder = tmp_path / "out"
    make_old(folder)
    if os.geteuid() != 0:
        folder.chmod(0o555)
        undo = lambda: folder.chmod(0o755)  # noqa: E731
    elif _immutable(folder, True):  # root writes through permissions, not through the immutable flag
        undo = lambda: _immutable(folder, False)  # noqa: E731
    else:
        pytest.skip("running as root without chattr: no folder is read-only")
    try:
        with pytest.raises(InputError, match=f"{folder}: "):
            write_new(folder)
        assert _contents(folder) == OLD
        assert _scratch_beside(folder) == []
    finally:
        undo()


def test_a_symlinked_folder_is_replaced_at_its_target(tmp_path):
    real = tmp_path / "real"
    make_old(real)
    (tmp_path / "link").symlink_to(real)
    write_new(tmp_path / "link")
    assert (tmp_path / "link").is_symlink() and _contents(real) == NEW


def test_the_working_folder_itself_can_be_rewritten(tmp_path, monkeypatch):
    folder = tmp_path / "out"
    make_old(folder)
    monkeypatch.chdir(folder)
    write_new(Path("."))
    assert _contents(folder) == NEW and _scratch_beside(folder) == []
    assert Path(os.getcwd()) == folder and Path("scene.json").read_bytes() == b"new scene"
