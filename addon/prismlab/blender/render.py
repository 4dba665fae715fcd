"""Render the before/after exposures of a scene into ``before.exr``, ``after.exr`` and ``scene.json``.

"before" has no prism and no camera tipping; "after" is the scene as written.
The folder is committed whole (``prismlab.outputs.commit.writing``): both exposures
are rendered and written into a locked staging folder beside it, which then
replaces it in one step, without the outputs of an earlier analysis; a killed
render leaves the folder as it was.
The EXR files are single-part scanline, channels R, G, B of 32-bit float,
linear scene radiance (hole interior = backlight strength, plate = 0), row 0
at the top; their headers carry ``prismlab:*`` string attributes with the
facts of ``scene.json``.  Pixel coordinates follow OpenCV.

With ``[render] regions = true`` each exposure is rendered as one Cycles
border render per target window (``target_windows``: where the exact trace
puts the target's image); the windows are pasted into a frame of zeros of the
full size, saved as the exposure's EXR.  Inside every window the pixels are
bit-identical to a full-frame render with the same seed (Cycles seeds each
pixel by its position in the frame); outside them they are 0.  For a plate the
windows are sampled adaptively and every edge pixel that stopped early is
rendered again with all samples ("exact", ``_render_windows``; docs/rendering.md).
"""
from __future__ import annotations

import contextlib
import json
import os
import re
import tempfile
import time
from pathlib import Path
from typing import Any

import bpy
import numpy as np

from .. import __version__
from ..optics import checks
from ..outputs import commit
from ..outputs.atomic import quiet_fd, write_text
from ..outputs.clock import process_cpu_seconds
from ..outputs.commit import check_out_dir, default_out_dir
from ..outputs.progress import Callback, Step, silent
from ..optics.render_plan import WINDOW_SAMPLING  # noqa: F401  (the choices of window_sampling)
from ..optics.render_plan import ExposurePlan, RenderPlan, pixel_windows, plan_render
from ..render_folder import header_strings, scene_record
from ..render_folder import EXPOSURE_FILES, SCENE_FILE
from ..scene import parts
from ..scene.errors import InputError
from ..scene.model import Scene
from . import compat, exr
from .scene import build, seams_mm
from .settings import render_settings

# Adaptive sampling inside the windows: a pixel stops only when its noise estimate is ~0, i.e. when its
# samples agree.
ADAPTIVE_THRESHOLD = 1e-7
ADAPTIVE_MIN_SAMPLES = 4
ADAPTIVE_WINDOWS = "windows: noise threshold 1e-7, min samples 4 (checked every 16)"  # as recorded in scene.json
# What one more re-render window costs (a Cycles border render's fixed part), in pixel-samples: fig6 at
# 384 samples, 0.007 CPU s per window against 0.6-1.7 us per pixel-sample (docs/bench.md).
WINDOW_COST_PIXEL_SAMPLES = 6000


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
    window_sampling: str = "exact",
    progress: Callback = silent,
    before_from: Path | None = None,
) -> Path:
    """``prismlab render``: render a scene file into a fresh Blender session; returns the output folder.
    ``progress`` is called back with a ``Step`` per Cycles sample report (``render before``, ``render after``)
    and the note naming the targets a typed frame leaves out.

    (It prints nothing itself: ``prismlab report``, which reports its own steps, passes no callback.)

    ``window_sampling`` (region renders only; WINDOW_SAMPLING): "exact" (the
    default; "plain" for collimator targets), "plain" or "adaptive" (not
    bit-identical to the full frame, see ``_render_windows``);
    ``adaptive_windows=True`` is "adaptive"; scene.json records which.  ``before_from``: a render folder
    whose before exposure is this scene's (``same_before``: the same camera, targets and render settings;
    prism and tipping belong to the after exposure only): its pixels are taken, not rendered again."""
    scene = checks.resolve_scene(scene_path, samples, resolution, seed, regions)
    note = checks.outside_note(scene)
    if note:
        progress(note)
    out = Path(out_dir) if out_dir is not None else default_out_dir(scene_path)
    return render_fresh(scene, out, force, str(scene_path), verbose, adaptive_windows, window_sampling, progress,
                        before_from)


def render_fresh(scene: Scene, out_dir: Path, force: bool = False, scene_file: str = "", verbose: bool = False,
                 adaptive_windows: bool = False, window_sampling: str = "exact", progress: Callback = silent,
                 before_from: Path | None = None, reuse_session: bool = False) -> Path:
    """Render a checked scene (``optics.checks``) into a fresh Blender session (factory settings, an empty
    scene); ``scene_file`` is what scene.json records as its file.

    ``reuse_session`` (a sweep's worker, rendering item after item): when the session is the one the last
    ``render_fresh`` of this process left (``_SESSION``), it is not reset; the build keeps the target's objects
    where they are the same (``scene.build``'s ``keep``) and replaces the rest, so the render equals a fresh
    session's, pixel for pixel."""
    if scene.target.MOVES:
        raise InputError(f"{scene_file or scene.source}: its {scene.target.KIND} moves; its captures are rendered "
                         "by prismlab render (prismlab.api.render), not as before and after exposures")
    plan = plan_render(scene, "adaptive" if adaptive_windows else window_sampling)
    out = Path(out_dir)
    check_out_dir(out, force)
    if not (reuse_session and _session_is_ours()):
        with _quiet_stdout(not verbose):
            bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.context.scene[_SESSION] = _SESSION_TOKEN
    return _render(plan, out, scene_file, bpy.context.scene, verbose, progress, before_from, keep=True)


_SESSION = "prismlab_session"  # the scene's custom property marking a session ``render_fresh`` made
_SESSION_TOKEN = f"{os.getpid()}-{time.time_ns()}"  # this process's (a file loaded since has another)


def _session_is_ours() -> bool:
    """Whether Blender's current scene is the session this process's ``render_fresh`` reset last."""
    return len(bpy.data.scenes) == 1 and bpy.context.scene.get(_SESSION) == _SESSION_TOKEN


def _before_defining(scene_dict: dict) -> dict:
    """What a scene's before exposure depends on: all but its title, its optics (``[prism]``, ``[[optics]]``: the
    before exposure photographs none) and camera tipping."""
    data = json.loads(json.dumps(scene_dict))
    for key in ("title", "paper", parts.OPTICS_SECTION, *parts.own_sections(parts.OPTIC)):
        data.pop(key, None)
    for key in ("tip_deg", "tip_azimuth_deg"):
        data.get("camera", {}).pop(key, None)
    return data


def same_before(scene: Scene, folder: Path, window_sampling: str | None) -> bool:
    """True when ``folder`` is a render whose before exposure is ``scene``'s, pixel for pixel."""
    try:
        record = json.loads((Path(folder) / SCENE_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    mine = scene_record(scene, "", {}, None, {}, {})["scene"]
    return (record.get("versions", {}).get("blender") == bpy.app.version_string
            and (record.get("render") or {}).get("window_sampling") == window_sampling
            and _before_defining(record.get("scene", {})) == _before_defining(mine)
            and (Path(folder) / EXPOSURE_FILES["before"]).is_file())


def render_scene(
    scene: Scene,
    out_dir: Path,
    force: bool = False,
    scene_file: str = "",
    bpy_scene: bpy.types.Scene | None = None,
    verbose: bool = False,
) -> Path:
    """Render a validated scene in the current Blender session (the add-on's operator)."""
    checks.check_scene(scene)
    out = Path(out_dir)
    check_out_dir(out, force)
    return _render(plan_render(scene), out, scene_file, bpy_scene or bpy.context.scene, verbose)


def _render(plan: RenderPlan, out: Path, scene_file: str, bpy_scene: bpy.types.Scene, verbose: bool,
            progress: Callback = silent, before_from: Path | None = None, keep: bool = False) -> Path:
    """Render the plan's exposures into ``out`` (committed whole); returns it.  ``keep``: the builds keep
    the target's objects from one exposure (and render) to the next (``scene.build``)."""
    scene, sampling = plan.scene, plan.window_sampling
    record = scene_record(scene, scene_file, plan.derived, None,
                          {"prismlab": __version__, "blender": bpy.app.version_string}, {})
    with commit.writing(out, commit.render_drop(out), "render") as stage:
        tmp = commit.scratch(stage)
        raw = {exposure: Path(tmp) / name for exposure, name in EXPOSURE_FILES.items()}
        if before_from is not None and not same_before(scene, before_from, sampling):
            raise ValueError(f"{before_from}: its before exposure is not this scene's")
        for exposure, name in EXPOSURE_FILES.items():
            if exposure == "before" and before_from is not None:
                raw[exposure].write_bytes((Path(before_from) / name).read_bytes())
                record["exposures"][exposure] = {"file": name, "seconds": 0.0, "cpu_seconds": 0.0,
                                                 "reused_from": str(before_from)}
                continue
            built = build(scene, exposure, bpy_scene, plan, keep)
            record["render"] = render_settings(scene, built.hole_segments, plan.window_counts)
            bpy_scene.render.filepath = str(raw[exposure])
            # how the windows were sampled (WINDOW_SAMPLING; null for a full-frame render); adaptive_sampling
            # stays false for "exact", whose pixels are those of a render without it
            record["render"]["window_sampling"] = sampling
            if sampling == "adaptive":
                record["render"]["adaptive_sampling"] = ADAPTIVE_WINDOWS
            cycles_before = cycles_seconds()
            if sampling is not None:
                seconds, cpu, rerendered = _render_windows(plan.exposures[exposure], sampling, bpy_scene, Path(tmp),
                                                           verbose, lambda built=built: seams_mm(scene, built),
                                                           progress)
            else:
                (seconds, cpu), rerendered = _render_still(exposure, verbose, progress), None
            cycles = [b - a for a, b in zip(cycles_before, cycles_seconds())]
            record["exposures"][exposure] = {"file": name, "seconds": round(seconds, 3), "cpu_seconds": round(cpu, 3),
                                             "cycles_seconds": round(cycles[0], 3),
                                             "cycles_cpu_seconds": round(cycles[1], 3)}
            if rerendered is not None:
                record["exposures"][exposure]["rerendered"] = rerendered
        for exposure, name in EXPOSURE_FILES.items():
            exr.stamp(raw[exposure], stage / name, header_strings(record, exposure))
        write_text(stage / SCENE_FILE, json.dumps(record, indent=2) + "\n")
    return out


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


@contextlib.contextmanager
def _window_files(scratch: Path):
    """A fresh folder for the windows' files, removed after: in memory (MEMORY_FOLDERS) if there is one this
    process may write, else in ``scratch``."""
    where = next((d for d in MEMORY_FOLDERS if os.path.isdir(d) and os.access(d, os.W_OK | os.X_OK)), scratch)
    with tempfile.TemporaryDirectory(prefix="prismlab-windows-", dir=where) as folder:
        yield Path(folder)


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


def _save_frame(frame: np.ndarray, path: str, bpy_scene: bpy.types.Scene, verbose: bool) -> None:
    """Save ``frame`` (H, W, 3 or 4: R, G, B and an alpha left out) float32, OpenCV rows, to ``path`` as the
    scene's image format (single-part scanline EXR, R G B float32, ZIP) has it, with ``exr.write_rgb``:
    0.03-0.1 CPU s for fig6's 4-MP frame where Blender's ``Image.save_render`` took 0.3-0.55 s and pasting
    into a Blender image 0.06 s."""
    exr.write_rgb(path, frame[..., :3], _blender_exr_attributes(bpy_scene, verbose))


_EXR_ATTRIBUTES: dict[str, list[tuple[str, str, bytes]]] = {}


def _blender_exr_attributes(bpy_scene: bpy.types.Scene, verbose: bool) -> list[tuple[str, str, bytes]]:
    """The attributes (name, type, value) beyond the required ones that this Blender writes into an image of
    the scene's format and ``exr.stamp`` keeps (``exr.KEEP``; 5.0: ``colorInteropID``), learnt once per
    process from a 1 x 1 image saved by ``Image.save_render``, so that a region render's header is the
    full frame's on every supported Blender."""
    key = bpy.app.version_string
    if key not in _EXR_ATTRIBUTES:
        probe = Path(bpy_scene.render.filepath).with_name("prismlab-probe.exr")
        image = bpy.data.images.new("prismlab.probe", 1, 1, alpha=False, float_buffer=True)
        try:
            with _quiet_stdout(not verbose):
                image.save_render(str(probe), scene=bpy_scene)
            _, attrs, _ = exr.read_header(probe.read_bytes())
        finally:
            bpy.data.images.remove(image)
            probe.unlink(missing_ok=True)
        found = {name: value for name, _, value in attrs}
        if exr.channels(found["channels"]) != [("B", exr.FLOAT), ("G", exr.FLOAT), ("R", exr.FLOAT)] \
                or found["compression"] != bytes([exr.ZIP]):
            raise RuntimeError(f"the scene's image format is not the EXR a region render writes (R, G, B float32, "
                               f"ZIP): {compat.image_format(bpy_scene.render.image_settings)}")
        _EXR_ATTRIBUTES[key] = [a for a in attrs if a[0] in exr.KEEP]
    return _EXR_ATTRIBUTES[key]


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


def _quiet_stdout(quiet: bool) -> contextlib.AbstractContextManager[None]:
    """Send file descriptor 1 (Blender's and Cycles' own log) to /dev/null while ``quiet``."""
    return quiet_fd(1) if quiet else contextlib.nullcontext()
