"""A region render of one exposure: one Cycles border render per target window, pasted into a frame of zeros
saved as the exposure's EXR (``_render_windows``); for "exact" sampling the edge pixels that stopped early
rendered again with all samples (docs/rendering.md).  Window files go to a folder in memory where there is one."""
from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path

import bpy
import numpy as np

from ..optics.render_plan import ExposurePlan, pixel_windows
from ..outputs.progress import Callback, silent
from . import compat, exr
from .cycles import _cycles, _Progress
from .frame_writer import _save_frame

# Adaptive sampling inside the windows: a pixel stops only when its noise estimate is ~0, i.e. when its
# samples agree.
ADAPTIVE_THRESHOLD = 1e-7
ADAPTIVE_MIN_SAMPLES = 4
ADAPTIVE_WINDOWS = "windows: noise threshold 1e-7, min samples 4 (checked every 16)"  # as recorded in scene.json
# What one more re-render window costs (a Cycles border render's fixed part), in pixel-samples: fig6 at
# 384 samples, 0.007 CPU s per window against 0.6-1.7 us per pixel-sample (docs/bench.md).
WINDOW_COST_PIXEL_SAMPLES = 6000


def _render_windows(plan: ExposurePlan, sampling: str, bpy_scene: bpy.types.Scene, scratch: Path, verbose: bool,
                    seams=dict, callback: Callback = silent) -> tuple[float, float, dict[str, int] | None]:
    """Render the plan's windows of the current scene, one cropped border render each, pasted into a frame
    of zeros saved to ``render.filepath``; (wall seconds, CPU seconds) of it all, and for "exact" sampling
    what was re-rendered (``stopped_early``: window pixels that took fewer samples; ``pixels``: those
    rendered again, in ``windows`` of ``window_pixels`` in all; None otherwise).

    ``sampling`` (WINDOW_SAMPLING): "plain", every pixel with all samples.
    "adaptive": Cycles' adaptive sampling with a threshold of ~0, so that a
    pixel whose samples all agree (fully lit or dark) stops after 16 samples.
    A partial pixel stops early only when its even and odd samples' sums
    happen to agree and its 3 x 3 neighbours have stopped too; such pixels
    differ from the full frame (fig6 at 384 samples: about 60 of 2500 partial
    pixels per exposure, by <= 0.006 of the backlight; docs/bench.md).
    "exact": adaptive, with each window's per-pixel sample count (Cycles'
    debug pass, from a multilayer EXR), then every edge pixel that stopped
    early rendered again without adaptive sampling, grouped into few small
    windows (``render_plan.pixel_windows``): the pixels an exact outline comes
    near (``ExposurePlan.edge_pixels``) and those whose rays cross a seam
    between the triangles of an optic's faces (``seams()``: the seams of the
    built optics, ``ExposurePlan.seam_pixels``).  The other pixels see one
    radiance in every sample (the backlight or the black plate);
    ``_stopped_early`` says which of those that stopped early are kept.
    Bit-identical to "plain".

    Each window's border: ``ExposurePlan.border`` (fractions of the frame, y up).
    """
    r = bpy_scene.render
    w, h = plan.size_px
    path = r.filepath
    frame = np.zeros((h, w, 3), np.float32)  # R, G, B
    windows = list(plan.windows)
    progress = _Progress(plan.exposure, verbose, len(windows), callback)
    samples = bpy_scene.cycles.samples
    exact = sampling == "exact"
    rerendered = None
    with _window_settings(bpy_scene, sampling) as (layer, image_format), _window_files(scratch) as files:
        counts = _render_all(plan, windows, frame, bpy_scene, files / f"{plan.exposure}-window.exr", progress,
                             verbose, layer, samples if exact else None)
        if exact:
            rerendered = _render_again(plan, frame, counts, bpy_scene, files / f"{plan.exposure}-again.exr",
                                       progress, verbose, layer, samples, seams)
        compat.set_image_format(r.image_settings, image_format)
        _save_frame(frame, path, bpy_scene, verbose)
    return (*progress.finish(), rerendered)


# Where the windows' files go: a folder in memory (tmpfs) where there is one; Blender writes and prismlab
# reads ~190 of them per fig6 render, 1 CPU ms less each than on disk (ext4).
MEMORY_FOLDERS = ("/dev/shm",)


WINDOW_FOLDER = "prismlab-windows-"
"""A window folder's name: this prefix, the writing process's id, "-" and a random part."""


@contextlib.contextmanager
def _window_files(scratch: Path):
    """A fresh folder for the windows' files, removed after: in memory (MEMORY_FOLDERS) if there is one this
    process may write, else in ``scratch``.  Folders left there by killed processes are removed first."""
    where = next((d for d in MEMORY_FOLDERS if os.path.isdir(d) and os.access(d, os.W_OK | os.X_OK)), scratch)
    remove_orphans(Path(where))
    with tempfile.TemporaryDirectory(prefix=f"{WINDOW_FOLDER}{os.getpid()}-", dir=where) as folder:
        yield Path(folder)


def remove_orphans(where: Path) -> list[Path]:
    """Remove this user's window folders in ``where`` whose process is gone (killed during a render: its
    ``TemporaryDirectory`` was never cleaned up); returns them."""
    removed = []
    for folder in where.glob(f"{WINDOW_FOLDER}*-*"):
        pid = folder.name[len(WINDOW_FOLDER):].split("-", 1)[0]
        try:
            if not pid.isdigit() or folder.stat().st_uid != os.getuid():
                continue
            os.kill(int(pid), 0)
        except ProcessLookupError:
            shutil.rmtree(folder, ignore_errors=True)
            removed.append(folder)
        except OSError:  # a live process of another user (PermissionError), or the folder already gone
            continue
    return removed


@contextlib.contextmanager
def _window_settings(bpy_scene: bpy.types.Scene, sampling: str):
    """Border renders into uncompressed multilayer EXRs (the sample count pass on for "exact"), Cycles'
    session kept between windows, adaptive sampling unless "plain"; yields the view layer's name and the
    exposure's own image format, and restores every setting (and ``render.filepath``) after."""
    r, c = bpy_scene.render, bpy_scene.cycles
    path = r.filepath
    r.use_border = r.use_crop_to_border = True
    # Keep Cycles' session and scene (BVH) from one window to the next: the scene does not change.
    r.use_persistent_data = True
    if sampling != "plain":
        c.use_adaptive_sampling = True
        c.adaptive_threshold, c.adaptive_min_samples = ADAPTIVE_THRESHOLD, ADAPTIVE_MIN_SAMPLES
    # Each window goes to an uncompressed multilayer EXR read in pure Python: loading it as a Blender image
    # would change bpy.data between windows and make Cycles sync the whole scene again for the next one
    # (0.05-0.2 CPU s per window with a plate of 10^5 faces, persistent data or not).
    image_format = compat.image_format(r.image_settings)
    layer = next(v for v in bpy_scene.view_layers if v.use)
    compat.multilayer_exr(r.image_settings)
    if sampling == "exact":
        layer.cycles.pass_debug_sample_count = True
    try:
        yield layer.name, image_format
    finally:
        r.use_border = r.use_crop_to_border = r.use_persistent_data = c.use_adaptive_sampling = False
        if sampling == "exact":
            layer.cycles.pass_debug_sample_count = False
        compat.set_image_format(r.image_settings, image_format)
        r.filepath = path


def _render_all(plan: ExposurePlan, windows: list, frame: np.ndarray, bpy_scene: bpy.types.Scene, scratch: Path,
                progress: _Progress, verbose: bool, layer: str, samples: int | None) -> np.ndarray | None:
    """Render ``windows`` one by one into ``frame``; with ``samples``, each pixel's samples (H, W)."""
    counts = np.zeros(frame.shape[:2], np.int64) if samples is not None else None
    for k, window in enumerate(windows):
        progress.part = k
        pixels, n = _render_window(plan, window, bpy_scene.render, scratch, progress, verbose, layer, samples)
        x0, y0, x1, y1 = window
        if counts is not None:
            counts[y0:y1 + 1, x0:x1 + 1] = n
        frame[y0:y1 + 1, x0:x1 + 1] = pixels[..., :3]
    return counts


def _render_again(plan: ExposurePlan, frame: np.ndarray, counts: np.ndarray, bpy_scene: bpy.types.Scene,
                  scratch: Path, progress: _Progress, verbose: bool, layer: str, samples: int,
                  seams) -> dict[str, int]:
    """"exact": render again, with all samples, the pixels of an adaptive render that must be
    (``_stopped_early``); what was re-rendered."""
    windows = list(plan.windows)
    # only windows where some pixel stopped early can need their seams (none at <= 16 samples)
    stopped = [(x0, y0, x1, y1) for x0, y0, x1, y1 in windows if (counts[y0:y1 + 1, x0:x1 + 1] < samples).any()]
    edges = plan.edge_pixels.copy() if stopped else np.zeros(counts.shape, bool)
    if stopped:
        edges |= plan.seam_pixels(seams(), stopped)
    redo = _stopped_early(frame, counts, edges, windows, samples)
    again = pixel_windows(redo, WINDOW_COST_PIXEL_SAMPLES / samples)
    bpy_scene.cycles.use_adaptive_sampling = False
    progress.parts = len(windows) + len(again)
    for k, window in enumerate(again):
        progress.part = len(windows) + k
        pixels, n = _render_window(plan, window, bpy_scene.render, scratch, progress, verbose, layer, samples)
        if not (n == samples).all():
            raise RuntimeError(f"{plan.exposure}: a re-rendered window {window} has pixels of fewer than "
                               f"{samples} samples")
        x0, y0, x1, y1 = window
        frame[y0:y1 + 1, x0:x1 + 1] = pixels[..., :3]
    inside = np.zeros(counts.shape, bool)
    for x0, y0, x1, y1 in windows:
        inside[y0:y1 + 1, x0:x1 + 1] = True
    return {"stopped_early": int((inside & (counts < samples)).sum()), "pixels": int(redo.sum()),
            "windows": len(again), "window_pixels": sum((x1 - x0 + 1) * (y1 - y0 + 1) for x0, y0, x1, y1 in again)}



def _render_window(plan: ExposurePlan, window: tuple[int, int, int, int], r: bpy.types.RenderSettings,
                   scratch: Path, progress: _Progress, verbose: bool, layer: str, samples: int | None):
    """One border render of ``window`` (inclusive, OpenCV) to ``scratch``, an uncompressed multilayer EXR of
    view layer ``layer``: its RGBA pixels (height, width, 4), row 0 at the top, and with ``samples`` (the
    sample count pass on) each pixel's samples (height, width), else None."""
    x0, y0, x1, y1 = window
    r.border_min_x, r.border_max_x, r.border_min_y, r.border_max_y = plan.border(window)
    r.filepath = str(scratch)
    _cycles(progress, verbose)
    return _load_window(r.filepath, layer, x1 - x0 + 1, y1 - y0 + 1, samples)


def _load_window(path: str, layer: str, width: int, height: int,
                 samples: int | None) -> tuple[np.ndarray, np.ndarray | None]:
    """RGBA float32 pixels (height, width, 4) of an uncompressed multilayer EXR Blender wrote and, with
    ``samples``, each pixel's samples (height, width) from its sample count pass (the count over them)."""
    chans = exr.read_uncompressed(path)
    rgba = np.stack([chans[f"{layer}.Combined.{c}"] for c in "RGBA"], axis=-1)
    if rgba.shape != (height, width, 4):
        raise RuntimeError(f"{path}: Blender rendered a window of {rgba.shape[1::-1]} px, expected {(width, height)}")
    if samples is None:
        return rgba, None
    fraction = chans[f"{layer}.Debug Sample Count.X"].astype(np.float64)
    counts = np.rint(fraction * samples).astype(np.int64)
    if np.abs(counts - fraction * samples).max() > 1e-3 or counts.min() < 1 or counts.max() > samples:
        raise RuntimeError(f"{path}: the sample count pass is not a sample count over {samples}")
    return rgba, counts


def _stopped_early(frame: np.ndarray, counts: np.ndarray, edges: np.ndarray,
                   windows: list[tuple[int, int, int, int]], samples: int) -> np.ndarray:
    """(H, W) bool: the pixels of an adaptive window render that must be rendered again with all samples
    to equal a plain one (``_render_windows``, "exact").

    Every edge pixel that stopped early (``edges``: outlines and prism seams,
    where Cycles' float32 ray-triangle tests let about 1e-3 of a pixel's rays
    through unrefracted: fig6 after, 5 lit pixels of the central hole at 382-383
    of 384 along the first face's diameter).  A pixel off the edges sees one
    radiance in every sample: those that stopped early at 0 are kept (0 whatever
    the samples); lit ones are kept only if the most common lit value L is also
    that of a lit pixel with all samples (else every lit one that stopped early
    is rendered again); and every pixel that stopped early is rendered again in
    any window holding a pixel off the edges that is neither 0 nor L (evidence
    of a leak the edges missed).
    """
    boxes = [(slice(y0, y1 + 1), slice(x0, x1 + 1)) for x0, y0, x1, y1 in windows]
    redo = np.zeros(counts.shape, bool)
    stopped, lit, grey = [], [], []
    for box in boxes:
        rgb = frame[box][..., :3]
        stopped.append(counts[box] < samples)
        lit.append(~edges[box] & (rgb != 0).any(axis=-1))
        grey.append((rgb == rgb[..., :1]).all(axis=-1))
        redo[box] |= stopped[-1] & edges[box]
    values = np.concatenate([frame[box][..., 0][m & g] for box, m, g in zip(boxes, lit, grey)])
    if not len(values):
        return redo
    found, seen = np.unique(values, return_counts=True)
    level = found[np.argmax(seen)]
    at_level = [m & g & (frame[box][..., 0] == level) for box, m, g in zip(boxes, lit, grey)]
    confirmed = any((a & ~s).any() for a, s in zip(at_level, stopped))
    for box, s, m, a in zip(boxes, stopped, lit, at_level):
        if not confirmed:
            redo[box] |= s & m
        elif (m & ~a).any():
            redo[box] |= s
    return redo
