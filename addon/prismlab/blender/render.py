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
rendered again with all samples ("exact", ``windows._render_windows``; docs/rendering.md).
The loop over the exposures is here; one Cycles render is ``cycles``, the windows ``windows``,
the frame writer ``frame_writer``.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

import bpy

from .. import __version__
from ..optics import checks
from ..outputs import commit
from ..outputs.atomic import write_text
from ..outputs.commit import check_out_dir, default_out_dir
from ..outputs.progress import Callback, silent
from ..optics.render_plan import WINDOW_SAMPLING  # noqa: F401  (the choices of window_sampling)
from ..optics.render_plan import RenderPlan, plan_render
from ..render_folder import header_strings, scene_record
from ..render_folder import EXPOSURE_FILES, SCENE_FILE
from ..scene import parts
from ..scene.errors import InputError
from ..scene.model import TIPPING_KEYS, Scene
from . import exr
from .cycles import _quiet_stdout, _render_still, cycles_seconds
from .scene import build, seams_mm
from .settings import render_settings
from .windows import ADAPTIVE_WINDOWS, _render_windows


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
    bit-identical to the full frame, see ``windows._render_windows``);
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
    for key in TIPPING_KEYS:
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

