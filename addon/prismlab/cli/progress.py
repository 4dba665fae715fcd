"""The progress of a long command shown on stderr: what the library calls back (``outputs.progress``)."""
from __future__ import annotations

import shutil
import sys
import time
from typing import Any

from ..outputs.progress import Step
from ..scene.errors import printable


class _Progress:
    """What the library calls back (``progress.Step``s and lines), shown on stderr: a tqdm bar per task on a
    terminal, elsewhere (a log, CI) a line per 10 % of each task; nothing with ``--quiet``."""

    def __init__(self, quiet: bool = False, stream: Any = None):
        self.stream = stream or sys.stderr
        self.quiet = quiet
        self.live = self.stream.isatty() and self._tqdm() is not None  # tqdm imported only for a terminal
        self.bars: dict[str, Any] = {}
        self.tenths: dict[str, int] = {}
        self.started: dict[str, float] = {}
        self.finished: set[str] = set()  # tasks whose last step was all done: a repeat of it is not shown

    @staticmethod
    def _tqdm() -> Any:
        try:  # not in a Blender binary's own Python (scripts/render.py): lines instead
            from tqdm import tqdm
        except ImportError:
            return None
        return tqdm

    def __call__(self, event: Step | str) -> None:
        if self.quiet:
            return
        if not isinstance(event, Step):
            line = printable(str(event), keep="\t")  # a note may quote a scene file's labels
            if self.bars:
                self._tqdm().write(line, file=self.stream)
            else:
                print(line, file=self.stream, flush=True)
            return
        if event.fraction >= 1.0 and event.task in self.finished:
            return
        self.finished.discard(event.task)
        self.started.setdefault(event.task, time.perf_counter())
        (self._bar if self.live else self._line)(event)
        if event.fraction >= 1.0:
            self.started.pop(event.task, None)
            self.tenths.pop(event.task, None)
            self.finished.add(event.task)

    def _bar(self, step: Step) -> None:
        bar = self.bars.get(step.task)
        if bar is None:
            width = shutil.get_terminal_size((100, 24)).columns  # 0 on a pseudo-terminal of no size
            bar = self.bars[step.task] = self._tqdm()(total=step.total, desc=step.task, unit=step.unit or "it",
                                                      file=self.stream, ncols=width if width >= 40 else 100,
                                                      leave=True)
        bar.total = step.total
        bar.n = int(step.done) if float(step.total).is_integer() else step.done  # whole windows, items
        if step.each:  # each step's own line above the bar
            bar.write(printable(step.note, keep="\t"), file=self.stream)
        else:
            bar.set_postfix_str(step.note, refresh=False)
        bar.refresh()
        if step.fraction >= 1.0:
            bar.close()
            del self.bars[step.task]

    def _line(self, step: Step) -> None:
        if step.each:
            print(printable(step.note, keep="\t"), file=self.stream, flush=True)
            return
        tenth = int(10 * step.fraction + 1e-9)
        if tenth <= self.tenths.get(step.task, 0):
            return
        self.tenths[step.task] = tenth
        seconds = time.perf_counter() - self.started[step.task]
        done = f"{step.done:g}" if float(step.done).is_integer() else str(int(step.done))  # whole windows done
        print(f"{step.task}: {10 * tenth:3d}% ({done}/{step.total:g}{' ' + step.unit if step.unit else ''}, "
              f"{seconds:.1f} s){', ' + step.note if step.note else ''}", file=self.stream, flush=True)

    def close(self) -> None:
        for bar in self.bars.values():
            bar.close()
        self.bars.clear()
