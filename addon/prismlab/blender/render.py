"""Render the before/after exposures of a scene into ``before.exr``, ``after.exr`` and ``scene.json``.

"before" has no prism and no camera tipping; "after" is the scene as written.
The folder is committed whole (``prismlab.folders.writing``): both exposures
are rendered and written into a locked staging folder beside it, which then
replaces it in one step, without the outputs of an earlier analysis; a killed
render leaves the folder as it was.
The EXR files are single-part scanline, channels R, G, B of 32-bit float,
linear scene radiance (hole interior = backlight strength, plate = 0), row 0
at the top; their headers carry ``prismlab:*`` string attributes with the
facts of ``scene.json``.  Pixel coordinates follow OpenCV.

With ``[render] regions = true`` each exposure is rendered as one Cycles
border render per target window (``target_windows``: where the exact trace
puts the target's image, plus a margin); the windows are pasted into a frame
of zeros of the full size, saved as the exposure's EXR.  Inside every window
the pixels are bit-identical to a full-frame render with the same seed
(Cycles seeds each pixel by its position in the frame); outside them they are 0.
"""
from __future__ import annotations

import contextlib
import dataclasses
import json
import re
import sys
import time
from pathlib import Path
from typing import Any

import bpy
import numpy as np

from .. import __version__
from .. import folders
from ..cycles_settings import render_settings
from ..files import quiet_fd, write_text
from ..frames import blender_border, blender_rows
from ..geometry import target_windows
from ..optics import trace
from ..render_folder import header_strings, scene_record
from ..run import check_out_dir, default_out_dir, process_cpu_seconds, resolve_scene
from ..spec import EXPOSURE_FILES, SCENE_FILE, InputError, Scene
from . import exr
from .scene import build

# Adaptive sampling inside the windows (``adaptive_windows``): a pixel stops only when its noise estimate
# is ~0, i.e. when its samples agree.
ADAPTIVE_THRESHOLD = 1e-7
ADAPTIVE_WINDOWS = "windows: noise threshold 1e-7, min samples 4 (checked every 16)"


def render_exposures(
    scene_path: str | Path,
    out_dir: Path | None = None,
    force: bool = False,
    samples: int | None = None,
    resolution: tuple[int, int] | None = None,
    seed: int | None = None,
    verbose: bool = False,
    regions: bool | None = None,
    adaptive_windows: bool = False,
) -> Path:
    """``prismlab render``: render a scene file into a fresh Blender session; returns the output folder.

    ``adaptive_windows`` (region renders only; not bit-identical to the full
    frame, see ``_render_windows``): Cycles' adaptive sampling inside the windows."""
    scene = resolve_scene(scene_path, samples, resolution, seed, regions)
    if adaptive_windows and not scene.render_regions:
        raise InputError("--adaptive-windows: needs region rendering (not --full-frame, [render] regions = false "
                         "or a Fresnel prism)")
    out = Path(out_dir) if out_dir is not None else default_out_dir(scene_path)
    check_out_dir(out, force)
    with _quiet_stdout(not verbose):
        bpy.ops.wm.read_factory_settings(use_empty=True)
    return _render(scene, out, str(scene_path), bpy.context.scene, verbose, adaptive_windows)


def render_scene(
    scene: Scene,
    out_dir: Path,
    force: bool = False,
    scene_file: str = "",
    bpy_scene: bpy.types.Scene | None = None,
    verbose: bool = False,
) -> Path:
    """Render a validated scene in the current Blender session (the add-on's operator)."""
    trace.check_scene(scene)
    out = Path(out_dir)
    check_out_dir(out, force)
    return _render(scene, out, scene_file, bpy_scene or bpy.context.scene, verbose)


def _render(scene: Scene, out: Path, scene_file: str, bpy_scene: bpy.types.Scene, verbose: bool,
            adaptive_windows: bool = False) -> Path:
    # the mode made explicit ([render] regions unset: regions wherever exact), so scene.json records it
    scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, regions=scene.render_regions))
    record = scene_record(scene, scene_file, None, {"prismlab": __version__, "blender": bpy.app.version_string}, {})
    with folders.writing(out, folders.render_drop(out), "render") as stage:
        tmp = folders.scratch(stage)
        raw = {exposure: Path(tmp) / name for exposure, name in EXPOSURE_FILES.items()}
        windows = {exposure: target_windows(scene, exposure) for exposure in EXPOSURE_FILES} if scene.render.regions else None
        for exposure, name in EXPOSURE_FILES.items():
            built = build(scene, exposure, bpy_scene)
            record["render"] = render_settings(
                scene, built.hole_segments, {e: len(w) for e, w in windows.items()} if windows else None)
            bpy_scene.render.filepath = str(raw[exposure])
            if windows and adaptive_windows:
                record["render"]["adaptive_sampling"] = ADAPTIVE_WINDOWS
            if windows:
                seconds, cpu = _render_windows(exposure, windows[exposure], bpy_scene, Path(tmp), verbose,
                                               adaptive_windows)
            else:
                seconds, cpu = _render_still(exposure, verbose)
            record["exposures"][exposure] = {"file": name, "seconds": round(seconds, 3), "cpu_seconds": round(cpu, 3)}
        for exposure, name in EXPOSURE_FILES.items():
            exr.stamp(raw[exposure], stage / name, header_strings(record, exposure))
        write_text(stage / SCENE_FILE, json.dumps(record, indent=2) + "\n")
    return out


class _Progress:
    """One progress line on stderr (percent of samples, elapsed seconds), redrawn in place on a terminal."""

    _SAMPLE = re.compile(r"Sample (\d+)/(\d+)")

    def __init__(self, name: str, verbose: bool, parts: int = 1):
        self.name = name
        self.verbose = verbose
        self.parts = parts  # Cycles renders making up the exposure (windows of a region render)
        self.part = 0
        self.start = time.perf_counter()
        self.cpu_start = process_cpu_seconds()
        self.fraction = 0.0
        self.live = sys.stderr.isatty()

    def __call__(self, stats: str, *_: Any) -> None:
        if self.verbose:
            print(stats, file=sys.stderr)
        match = self._SAMPLE.search(stats)
        if match and int(match.group(2)):
            self.fraction = (self.part + int(match.group(1)) / int(match.group(2))) / self.parts
            if self.live and not self.verbose:
                sys.stderr.write(f"\r{self.line()}")
                sys.stderr.flush()

    def line(self) -> str:
        return f"{self.name}: {100 * self.fraction:3.0f}% {time.perf_counter() - self.start:7.1f} s"

    def finish(self) -> tuple[float, float]:
        """(wall seconds, CPU seconds) since the start."""
        seconds = time.perf_counter() - self.start
        cpu = process_cpu_seconds() - self.cpu_start
        self.fraction = 1.0
        sys.stderr.write(("\r" if self.live and not self.verbose else "") + self.line() + "\n")
        sys.stderr.flush()
        return seconds, cpu


def _render_still(exposure: str, verbose: bool) -> tuple[float, float]:
    """Render the current scene to its ``render.filepath``; (wall seconds, CPU seconds) taken."""
    progress = _Progress(exposure, verbose)
    _cycles(progress, verbose)
    return progress.finish()


def _cycles(progress: _Progress, verbose: bool) -> None:
    """One Cycles render of the current scene to its ``render.filepath``, reporting to ``progress``."""
    bpy.app.handlers.render_stats.append(progress)
    try:
        with _quiet_stdout(not verbose):
            bpy.ops.render.render(write_still=True)
    finally:
        bpy.app.handlers.render_stats.remove(progress)


def _render_windows(exposure: str, windows: list[tuple[int, int, int, int]], bpy_scene: bpy.types.Scene,
                    scratch: Path, verbose: bool, adaptive: bool = False) -> tuple[float, float]:
    """Render ``windows`` of the current scene, one cropped border render each, pasted into a frame of
    zeros saved to ``render.filepath``; (wall seconds, CPU seconds) of it all.

    ``adaptive``: Cycles' adaptive sampling with a threshold of ~0, so that a pixel
    whose samples all agree (fully lit or dark) stops after 16 samples.  A partial
    pixel stops early only when its even and odd samples' sums happen to agree and
    its 3 x 3 neighbours have stopped too; such pixels differ from the full frame
    (fig6 at 384 samples: about 60 of 2500 partial pixels per exposure, by <= 0.006
    of the backlight; docs/bench.md measures the centroids' change).

    Each window's border: ``frames.blender_border`` (fractions of the frame, y up).
    """
    r = bpy_scene.render
    w, h = r.resolution_x, r.resolution_y
    path = r.filepath
    frame = np.zeros((h, w, 4), np.float32)
    frame[..., 3] = 1.0
    progress = _Progress(exposure, verbose, len(windows))
    r.use_border = r.use_crop_to_border = True
    # Keep Cycles' session and scene (BVH) from one window to the next: the scene does not change.
    r.use_persistent_data = True
    c = bpy_scene.cycles
    if adaptive:
        c.use_adaptive_sampling = True
        c.adaptive_threshold, c.adaptive_min_samples = ADAPTIVE_THRESHOLD, 4
    try:
        for k, (x0, y0, x1, y1) in enumerate(windows):
            progress.part = k
            r.border_min_x, r.border_max_x, r.border_min_y, r.border_max_y = blender_border((x0, y0, x1, y1), w, h)
            r.filepath = str(scratch / f"{exposure}-window.exr")
            _cycles(progress, verbose)
            frame[y0:y1 + 1, x0:x1 + 1] = _load_pixels(r.filepath, x1 - x0 + 1, y1 - y0 + 1)
        image = bpy.data.images.new("prismlab.frame", w, h, alpha=False, float_buffer=True)
        try:
            image.pixels.foreach_set(blender_rows(frame).ravel())
            with _quiet_stdout(not verbose):
                image.save_render(path, scene=bpy_scene)
        finally:
            bpy.data.images.remove(image)
    finally:
        r.use_border = r.use_crop_to_border = r.use_persistent_data = c.use_adaptive_sampling = False
        r.filepath = path
    return progress.finish()


def _load_pixels(path: str, width: int, height: int) -> np.ndarray:
    """RGBA float32 pixels (height, width, 4) of an EXR Blender wrote, row 0 at the top."""
    image = bpy.data.images.load(path, check_existing=False)
    try:
        if tuple(image.size) != (width, height) or not image.is_float:
            raise RuntimeError(f"{path}: Blender rendered a window of {tuple(image.size)} px, "
                               f"expected {(width, height)} in float")
        pixels = np.empty(width * height * 4, np.float32)
        image.pixels.foreach_get(pixels)
    finally:
        bpy.data.images.remove(image)
    return blender_rows(pixels.reshape(height, width, 4))


def _quiet_stdout(quiet: bool) -> contextlib.AbstractContextManager[None]:
    """Send file descriptor 1 (Blender's and Cycles' own log) to /dev/null while ``quiet``."""
    return quiet_fd(1) if quiet else contextlib.nullcontext()
