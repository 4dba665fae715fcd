"""One Cycles render of the current scene (``_cycles``), its progress reports as ``Step``s (``_Progress``) and the
process's clock of its time inside Cycles (``cycles_seconds``): shared by the exposures (``render``), their
region windows (``windows``) and the captures (``captures``)."""
from __future__ import annotations

import contextlib
import re
import time
from typing import Any

import bpy

from ..outputs.atomic import quiet_fd
from ..outputs.clock import process_cpu_seconds
from ..outputs.progress import Callback, Step, silent


class _Progress:
    """Cycles' render reports (its ``render_stats`` handler) as ``Step``s of ``render <exposure>`` to
    ``callback``: samples of a full frame, windows (fractions of one as its samples go) of a region render."""

    _SAMPLE = re.compile(r"Sample (\d+)/(\d+)")

    def __init__(self, name: str, verbose: bool, parts: int = 0, callback: Callback = silent):
        self.name = f"render {name}"
        self.verbose = verbose
        self.parts = parts  # Cycles renders making up the exposure (windows of a region render); 0: one frame
        self.part = 0
        self.callback = callback
        self.samples = 1  # of a full frame, as Cycles last reported them
        self.start = time.perf_counter()
        self.cpu_start = process_cpu_seconds()
        callback(Step(self.name, 0, parts or 1, "windows" if parts else "samples"))  # started

    def __call__(self, stats: str, *_: Any) -> None:
        if self.verbose:
            self.callback(str(stats))
        match = self._SAMPLE.search(stats)
        if match and int(match.group(2)):
            done, total = int(match.group(1)), int(match.group(2))
            if self.parts:
                self.callback(Step(self.name, round(self.part + done / total, 2), self.parts, "windows"))
            else:
                self.samples = total
                self.callback(Step(self.name, done, total, "samples"))

    def part_done(self) -> None:
        """The ``Step`` of a region render's window ``part`` rendered (windows report no samples unless
        ``verbose``: Cycles calls its handler ~70 times per window, 0.5-1 CPU ms)."""
        self.callback(Step(self.name, self.part + 1, self.parts, "windows"))

    def finish(self) -> tuple[float, float]:
        """(wall seconds, CPU seconds) since the start; the last ``Step`` (all done)."""
        seconds = time.perf_counter() - self.start
        cpu = process_cpu_seconds() - self.cpu_start
        total = self.parts or self.samples
        self.callback(Step(self.name, total, total, "windows" if self.parts else "samples"))
        return seconds, cpu



def _render_still(exposure: str, verbose: bool, progress: Callback = silent) -> tuple[float, float]:
    """Render the current scene to its ``render.filepath``; (wall seconds, CPU seconds) taken."""
    meter = _Progress(exposure, verbose, 0, progress)
    _cycles(meter, verbose)
    return meter.finish()


_CYCLES_CLOCK = [0.0, 0.0]  # wall, CPU seconds this process has spent inside Cycles renders (``_cycles``)


def cycles_seconds() -> tuple[float, float]:
    """(wall, CPU) seconds this process has spent inside Cycles' renders (``bpy.ops.render.render``), so far:
    what a render's seconds are beside its scene build, windows and saving (scene.json's ``cycles_*``)."""
    return _CYCLES_CLOCK[0], _CYCLES_CLOCK[1]


def _cycles(progress: _Progress, verbose: bool) -> None:
    """One Cycles render of the current scene to its ``render.filepath``, reporting to ``progress`` (Cycles'
    sample reports of a full frame; of a window only when ``verbose``, else ``_Progress.part_done`` after it)."""
    stats = verbose or not progress.parts
    if stats:
        bpy.app.handlers.render_stats.append(progress)
    wall, cpu = time.perf_counter(), process_cpu_seconds()
    try:
        with _quiet_stdout(not verbose):
            bpy.ops.render.render(write_still=True)
    finally:
        _CYCLES_CLOCK[0] += time.perf_counter() - wall
        _CYCLES_CLOCK[1] += process_cpu_seconds() - cpu
        if stats:
            bpy.app.handlers.render_stats.remove(progress)
    if progress.parts:
        progress.part_done()


def _quiet_stdout(quiet: bool) -> contextlib.AbstractContextManager[None]:
    """Send file descriptor 1 (Blender's and Cycles' own log) to /dev/null while ``quiet``."""
    return quiet_fd(1) if quiet else contextlib.nullcontext()
