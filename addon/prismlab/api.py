"""The Python API: what a notebook needs, and what the command line calls (docs/api.md).

    import prismlab
    scene = prismlab.load_scene("fig6")
    small = prismlab.with_changes(scene, **{"camera.resolution_px": (400, 400), "render.samples": 16})
    truth = prismlab.truth(small)          # numpy arrays, OpenCV pixels
    folder = prismlab.render(small, "renders/fig6-small", force=True)     # needs bpy
    analysis = prismlab.analyze(folder)

Everything returns values (dataclasses, numpy arrays, paths); nothing prints.  Bad input raises
``prismlab.InputError`` (``SpecError`` for a scene's key) with a one-line message.  Pixel coordinates
follow OpenCV (``prismlab.scene.frames.PIXEL_CONVENTION``).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .analysis.measure import DEFAULT_METHOD, Analysis, analyze_folder
from .analysis.truth import truth_table
from .optics import checks, trace
from .optics.checks import fit_frame
from .optics.checks import load_scene as _load_checked
from .outputs.progress import Callback, silent
from .outputs.commit import default_out_dir
from .render_folder import EXPOSURES
from .scene import reader
from .scene.errors import InputError, SpecError
from .scene.model import Scene, Target
from .scene.presets import preset_names, scene_path

__all__ = ["Analysis", "InputError", "Scene", "SpecError", "Truth", "analyze", "load_scene",
           "preset_names", "render", "truth", "truth_table", "with_changes", "write_analysis"]


def load_scene(path_or_preset: str | Path) -> Scene:
    """A scene file, or a preset by name (``"fig6"``; ``preset_names()`` lists them), read, validated and
    checked against the exact trace (targets in the frame, the prism covering the field)."""
    return _load_checked(scene_path(path_or_preset))


def with_changes(scene: Scene, changes: Mapping[str, Any] | None = None, /, **keys: Any) -> Scene:
    """A new scene with the given keys changed, validated and checked as ``load_scene`` does.

    Keys are dotted as in the scene file: ``with_changes(scene, {"camera.resolution_px": (800, 600)})`` or
    ``with_changes(scene, **{"render.samples": 64})``; a value of None removes a key or a table
    (``"prism": None``).  The scene given is unchanged (scenes are frozen)."""
    changed = reader.with_changes(scene, {**(changes or {}), **keys})
    checks.check_scene(changed)
    return changed


@dataclass(frozen=True)
class Truth:
    """The exact image of every target in both exposures, OpenCV pixels; row i of each array is
    ``targets[i]`` (labels ``"0"``, ``"I-1"``, ...)."""

    targets: tuple[Target, ...]
    point_px: dict[str, np.ndarray]  # exposure -> (N, 2): the image of the target's centre
    centroid_px: dict[str, np.ndarray]  # exposure -> (N, 2): the centroid of the target's image

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(t.label for t in self.targets)


def truth(scene: Scene) -> Truth:
    """The exact trace's truth of ``scene`` (``optics.trace.truth``) as arrays."""
    rows = trace.truth(scene)
    return Truth(tuple(r.target for r in rows),
                 {e: np.array([getattr(r, f"point_{e}") for r in rows], dtype=float).reshape(-1, 2) for e in EXPOSURES},
                 {e: np.array([getattr(r, f"centroid_{e}") for r in rows], dtype=float).reshape(-1, 2)
                  for e in EXPOSURES})


def render(scene: Scene | str | Path, out: str | Path | None = None, *, force: bool = False,
           samples: int | None = None, resolution: tuple[int, int] | None = None, seed: int | None = None,
           regions: bool | None = None, adaptive_windows: bool = False, verbose: bool = False,
           progress: Callback = silent) -> Path:
    """Render both exposures of ``scene`` (a Scene, a scene file or a preset's name) with Cycles into the
    render folder ``out`` (a file's default: ``renders/<stem>/``) -- a board scene's captures into its captures
    folder (docs/calibration.md); returns the folder.  The keyword arguments override the scene's ``[render]``
    and ``[camera] resolution_px`` (a typed frame: the targets outside it not photographed, ``fit_frame``);
    ``progress`` is called back with the render's steps and notes (``outputs.progress``).  Needs ``bpy``."""
    if isinstance(scene, Scene) and out is None:
        raise InputError("render: a Scene needs an output folder (out)")
    if not isinstance(scene, Scene):
        path = scene_path(scene)
        scene = checks.resolve_scene(path, samples, resolution, seed, regions)
        out, scene_file = Path(out) if out is not None else default_out_dir(path), str(path)
    else:
        changes = {"camera.resolution_px": resolution, "render.samples": samples, "render.seed": seed,
                   "render.regions": regions}
        scene = reader.with_changes(scene, {k: v for k, v in changes.items() if v is not None})
        if resolution is not None:
            scene = fit_frame(scene, "resolution")  # checked there: the targets outside the frame not photographed
        else:
            checks.check_scene(scene)
        out, scene_file = Path(out), scene.source
    note = checks.outside_note(scene)
    if note:
        progress(note)
    if scene.target.MOVES:  # a board: photographed from its captures' poses, each an image of its own
        if adaptive_windows:
            raise InputError("--adaptive-windows: not for a board's captures")
        from .blender.captures import render_captures  # bpy only when rendering

        return render_captures(scene, out, force, scene_file, verbose, progress)
    from .blender import render as blender_render  # bpy only when rendering

    return blender_render.render_fresh(scene, out, force, scene_file, verbose, adaptive_windows, progress=progress)


def analyze(folder: str | Path, *, method: str = DEFAULT_METHOD, images: str = "exr") -> Analysis:
    """Measure a render folder from its pixels alone, beside the exact truth; writes nothing.

    ``method``: "centroid" or "fit"; ``images``: "exr" (the renders) or "png" (a sweep's sensor images).
    ``Analysis.error("after").rms_px``, ``Analysis.targets`` (each target's measured and exact positions)."""
    return analyze_folder(Path(folder), images, method=method)


def write_analysis(folder: str | Path, *, method: str = DEFAULT_METHOD, images: str = "exr", strict: bool = False,
                   threshold_px: float = 0.02, figures: bool = True):
    """``prismlab analyze``: measure a render folder and write its tables, summary.json and figures into it
    (committed whole); returns the results and the warnings as values (``report.analysis_report.AnalysisResult``)."""
    from .report.analysis_report import analyze_results  # matplotlib only when writing figures

    return analyze_results(Path(folder), strict=strict, threshold_px=threshold_px, images=images,
                           figures_png=figures, method=method)
