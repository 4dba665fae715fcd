"""The folder tests' writer, and the killer that SIGKILLs it at the n-th line of ``outputs/commit.py``.

Run as a script (``python folder_writer.py DIR EXCHANGE``) it kills a writer at every line in turn, each
in ``DIR/out<n>`` holding the old folder, and prints the wait statuses as JSON. It imports only
``prismlab.outputs.commit``, so each fork copies a small process (forking the test session itself cost
~0.1 s a line); the test then inspects and repairs every folder.
"""
from __future__ import annotations

import json
import os
import signal
import sys
from pathlib import Path

from prismlab.outputs import commit

OLD = {"before.exr": b"old before", "after.exr": b"old after", "scene.json": b"old scene",
       "summary.json": b"old summary", "table1.md": b"old table", "notes.txt": b"the user's notes"}
NEW = {"before.exr": b"new before", "after.exr": b"new after", "scene.json": b"new scene",
       "notes.txt": b"the user's notes"}


def make_old(folder: Path) -> None:
    folder.mkdir()
    for name, data in OLD.items():
        (folder / name).write_bytes(data)


def write_new(folder: Path) -> None:
    """A render's commit: the three new files; the old analysis dropped, the user's notes kept."""
    with commit.writing(folder, commit.render_drop(folder), "render") as stage:
        scratch = commit.scratch(stage)
        (scratch / "raw.exr").write_bytes(b"scratch")
        for name in commit.RENDER_FILES:
            (stage / name).write_bytes(NEW[name])


def kill_at_line(n: int, target, *args) -> int:
    """Fork; the child runs ``target(*args)`` and SIGKILLs itself at the n-th line executed inside
    prismlab/outputs/commit.py.  Returns the child's wait status."""
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        count = [0]

        def tracer(frame, event, arg):
            if frame.f_code.co_filename != commit.__file__:
                return None
            if event == "line":
                count[0] += 1
                if count[0] >= n:
                    os.kill(os.getpid(), signal.SIGKILL)
            return tracer

        sys.settrace(tracer)
        try:
            target(*args)
        finally:
            sys.settrace(None)
        os._exit(0)
    _, status = os.waitpid(pid, 0)
    return status


def kill_at_every_line(base: Path, exchange: str, limit: int = 10_000) -> list[int]:
    """Wait statuses of writers killed at line 1, 2, ... of the commit, in ``base/out<n>``, until one
    finishes (its status last). ``exchange="two renames"`` disables renameat2 (the fallback)."""
    if exchange == "two renames":
        commit._exchange = lambda a, b: False
    statuses = []
    for n in range(1, limit + 1):
        folder = base / f"out{n}"
        make_old(folder)
        statuses.append(kill_at_line(n, write_new, folder))
        if os.WIFEXITED(statuses[-1]):
            break
    return statuses


if __name__ == "__main__":
    print(json.dumps(kill_at_every_line(Path(sys.argv[1]), sys.argv[2])))
