"""Render the captures of a board scene (its target moves: ``TargetPart.MOVES``): ``captures/NNN.exr``, the
exact truth ``captures/NNN.csv`` and ``captures.json`` (``prismlab.render_folder``), the folder committed whole.

Each capture is the ``after`` exposure of the scene's camera and optics (``scene.build``: black world,
Cycles' metrology settings) with the board placed at the capture's pose by its kind's builder
(``scene.place_target``, ``builders.board``: white faces emitting ``backlight_strength``, black ones 0).
With region rendering (the default wherever exact, ``Scene.render_regions``) only the pixels where the
result depends on the samples are rendered: those an edge of the board's exact image comes near
(``optics.capture_regions.edge_pixels``) and those whose rays cross a seam between the optics' triangles
(``render_plan.seam_pixels``), in few windows (``render_plan.pixel_windows``); every other pixel sees one
radiance in every sample and is filled with it: 0 off the board and on black, and on white the value
Cycles gives a white pixel, read from a window rendered wholly inside white.  Bit-identical to the full
frame (``tests/blender/test_blender_captures.py``).  The truth comes from the exact trace, never from Blender.
"""
from __future__ import annotations

import json
from pathlib import Path

import bpy
import numpy as np

from .. import __version__
from ..optics.capture_regions import edge_pixels, white_pixels
from ..optics.captures import capture_truth, poses
from ..optics.render_plan import pixel_windows, plan_render, seam_pixels
from ..outputs import commit as folders
from ..outputs.atomic import write_text
from ..outputs.commit import check_out_dir
from ..render_folder import CAPTURES_FILE, captures_record, image_name, truth_csv, truth_name
from ..scene.model import Scene
from .settings import render_settings
from . import compat, exr
from ..outputs.progress import Callback, silent
from .cycles import _Progress, _quiet_stdout, _render_still
from .frame_writer import _save_frame
from .windows import WINDOW_COST_PIXEL_SAMPLES, _render_window, _window_files
from .scene import build, place_target, seams_mm as _seams_mm

CAPTURE_FILES = (CAPTURES_FILE, "captures")


def render_captures(scene: Scene, out: Path, force: bool = False, scene_file: str = "",
                    verbose: bool = False, progress: Callback = silent) -> Path:
    """``prismlab render`` of a checked scene whose target moves (a board): every capture, its truth and
    ``captures.json``, into ``out``; region-rendered where ``scene.render_regions``; ``progress`` gets each
    capture's steps (``render capture 3/12``)."""
    check_out_dir(out, force)
    with _quiet_stdout(not verbose):
        bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy_scene = bpy.context.scene
    board, shots, regions = scene.target, poses(scene), scene.render_regions
    truth = capture_truth(scene)
    worst = max(float(miss.max()) for _, _, miss in truth)
    labels = board.labels()
    drop = folders.render_drop(out)
    with folders.writing(out, lambda name: drop(name) or name in CAPTURE_FILES, "render") as stage:
        tmp = folders.scratch(stage)
        (stage / "captures").mkdir()
        plan = plan_render(scene, "plain")
        built = build(scene, "after", bpy_scene, plan)
        far_m = max(float(np.abs(p.tvec_mm[2])) for p in shots) * 1e-3
        built.camera.data.clip_end = max(built.camera.data.clip_end, 4.0 * far_m)
        settings = render_settings(scene, 0, None)
        settings["regions"] = regions
        settings["window_sampling"] = "plain, the rest filled with its one radiance" if regions else None
        w, h = scene.camera.resolution_px
        seams_mm = _seams_mm(scene, built) if regions else {}
        seams = seam_pixels(scene, seams_mm, [(0, 0, w - 1, h - 1)])  # the camera and optics stay: one mask for all
        settings["targets"] = (f"{board.kind} board: white squares emitting, black ones not"
                               f"{', region-rendered' if regions else ', full frame'}")
        per_capture = []
        for k, pose in enumerate(shots):
            place_target(scene, built, pose)
            raw = Path(tmp) / f"{k:03d}.exr"
            bpy_scene.render.filepath = str(raw)
            name = f"capture {k + 1}/{len(shots)}"
            if regions:
                seconds, cpu, windows = _render_regions(name, scene, plan, pose, bpy_scene, Path(tmp), seams, verbose,
                                                        progress)
            else:
                (seconds, cpu), windows = _render_still(name, verbose, progress), None
            exr.stamp(raw, stage / image_name(k), {"prismlab:format": "prismlab-captures/1",
                                                  "prismlab:capture": str(k),
                                                  "prismlab:scene_file": scene_file,
                                                  "prismlab:version": __version__})
            points, px, miss = truth[k]
            write_text(stage / truth_name(k), truth_csv(labels, points, px))
            per_capture.append({"image": image_name(k), "truth": truth_name(k), "rvec": list(pose.rvec),
                                "tvec_mm": list(pose.tvec_mm), "forward_check_worst_px": float(miss.max()),
                                "windows": windows,
                                "seconds": round(seconds, 3), "cpu_seconds": round(cpu, 3)})
        record = captures_record(scene, shots, scene_file, settings,
                                 {"prismlab": __version__, "blender": bpy.app.version_string}, per_capture, worst)
        write_text(stage / CAPTURES_FILE, json.dumps(record, indent=2) + "\n")
    return out


def _render_regions(name: str, scene: Scene, plan, pose, bpy_scene, scratch: Path, seams: np.ndarray, verbose: bool,
                    callback: Callback = silent):
    """Render one capture's edge and ``seams`` pixels in windows, fill the rest; save the frame to
    ``render.filepath``.  (wall s, CPU s, {"windows", "window_pixels", "edge_pixels"})."""
    w, h = scene.camera.resolution_px
    edges = edge_pixels(scene, scene.target, pose) | seams
    white = white_pixels(scene, scene.target, pose) & ~edges
    samples = bpy_scene.cycles.samples
    windows = pixel_windows(edges, WINDOW_COST_PIXEL_SAMPLES / samples)
    probe = _white_probe(white)
    frame_plan = plan.exposures["after"]  # the frame's borders (a board scene has no windows of its own)
    r = bpy_scene.render
    path = r.filepath
    frame = np.zeros((h, w, 4), np.float32)
    frame[..., 3] = 1.0
    progress = _Progress(name, verbose, len(windows) + 1, callback)
    r.use_border = r.use_crop_to_border = True
    r.use_persistent_data = True
    image_format = compat.image_format(r.image_settings)
    layer = next(v for v in bpy_scene.view_layers if v.use)
    compat.multilayer_exr(r.image_settings)
    try:
        with _window_files(scratch) as files:  # in memory where there is a tmpfs, as the main render's windows
            for k, window in enumerate([probe, *windows] if probe else windows):
                progress.part = k
                pixels, _ = _render_window(frame_plan, window, r, files / "window.exr", progress, verbose, layer.name,
                                           None)
                x0, y0, x1, y1 = window
                if k == 0 and probe:
                    level = pixels[..., :3]
                    if not (level == level[0, 0]).all():
                        raise RuntimeError(f"{name}: the pixels wholly inside a white square differ: {np.unique(level)}")
                    frame[white] = pixels[0, 0]
                else:
                    frame[y0:y1 + 1, x0:x1 + 1] = np.where(edges[y0:y1 + 1, x0:x1 + 1, None], pixels,
                                                           frame[y0:y1 + 1, x0:x1 + 1])
            compat.set_image_format(r.image_settings, image_format)
            _save_frame(frame, path, bpy_scene, verbose)
    finally:
        r.use_border = r.use_crop_to_border = r.use_persistent_data = False
        compat.set_image_format(r.image_settings, image_format)
        r.filepath = path
    seconds, cpu = progress.finish()
    return seconds, cpu, {"windows": len(windows), "window_pixels": sum(
        (x1 - x0 + 1) * (y1 - y0 + 1) for x0, y0, x1, y1 in windows), "edge_pixels": int(edges.sum())}


def _white_probe(white: np.ndarray, side: int = 4) -> tuple[int, int, int, int] | None:
    """A ``side`` x ``side`` window of pixels all white off the edges (None when there is no white)."""
    if not white.any():
        return None
    h, w = white.shape
    c = np.cumsum(np.cumsum(np.pad(white, ((1, 0), (1, 0))).astype(np.int64), 0), 1)
    full = c[side:, side:] - c[:-side, side:] - c[side:, :-side] + c[:-side, :-side]
    ys, xs = np.nonzero(full == side * side)
    if not len(ys):
        y, x = np.argwhere(white)[0]
        return (int(x), int(y), int(x), int(y))
    k = len(ys) // 2
    return (int(xs[k]), int(ys[k]), int(xs[k]) + side - 1, int(ys[k]) + side - 1)


__all__ = ["render_captures"]
