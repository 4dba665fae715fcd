"""The checks of a scene before any render: the scene with the command line's overrides, checked."""
from __future__ import annotations

import dataclasses
from pathlib import Path

from ..scene.errors import InputError, SpecError
from ..scene.model import Scene
from ..scene.reader import load, with_changes
from . import trace


def resolve_scene(
    scene_path: str | Path,
    samples: int | None = None,
    resolution: tuple[int, int] | None = None,
    seed: int | None = None,
    regions: bool | None = None,
) -> Scene:
    """Load a scene file, apply the command-line overrides and check its geometry.

    ``resolution`` replaces ``camera.resolution_px``; the sensor keeps its
    width, so the pixel pitch becomes sensor_mm / W, pixels stay square and the
    sensor's height follows the aspect ratio (H x the pitch); targets whose images
    then fall outside the frame are not photographed (``fit_frame``).
    ``regions`` replaces ``render.regions`` (None keeps the file's; unset there: regions
    wherever exact, ``Scene.render_regions``).
    """
    if samples is not None and (isinstance(samples, bool) or not isinstance(samples, int) or samples < 1):
        raise InputError(f"--samples: must be a whole number >= 1, got {samples!r}")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise InputError(f"--seed: must be a whole number >= 0, got {seed!r}")
    if resolution is not None and (
        len(resolution) != 2 or any(isinstance(v, bool) or not isinstance(v, int) or v < 8 for v in resolution)
    ):
        raise InputError(f"--resolution: must be two whole numbers W H, each >= 8, got {list(resolution)!r}")
    changes: dict[str, object] = {}
    if resolution is not None:
        changes["camera.resolution_px"] = list(resolution)
    if samples is not None:
        changes["render.samples"] = samples
    if seed is not None:
        changes["render.seed"] = seed
    if regions is not None:
        changes["render.regions"] = bool(regions)
    scene = with_changes(load(scene_path), changes)
    if resolution is not None:
        scene = fit_frame(scene, "--resolution")
    trace.check_scene(scene)
    return scene


MIN_PHOTOGRAPHED = 3
"""Targets a frame must hold, the centre among them, for anything to be measured (the analyzer finds the
pattern from its central image and the rows through it)."""


def fit_frame(scene: Scene, what: str = "the frame") -> Scene:
    """``scene`` with every target whose image falls outside its frame (in either exposure) not photographed
    (``camera.outside_frame``); refused, naming ``what`` (the option that set the frame), only when the
    centre or all but ``MIN_PHOTOGRAPHED - 1`` targets would be lost."""
    layout = dataclasses.replace(scene, camera=dataclasses.replace(scene.camera, outside_frame=()))
    outside = trace.targets_outside_frame(layout)
    kept = len(layout.targets()) - len(outside)
    if "0" in outside or kept < MIN_PHOTOGRAPHED:
        w, h = scene.camera.resolution_px
        lost = "the central target falls outside it" if "0" in outside else f"only {kept} of its targets fall inside it"
        raise SpecError(scene.source, "", f"{what} {w} {h}: nothing measurable remains in a {w} x {h} px frame "
                        f"({lost}; at least {MIN_PHOTOGRAPHED} and the centre are needed)")
    return dataclasses.replace(layout, camera=dataclasses.replace(layout.camera, outside_frame=outside))


def outside_note(scene: Scene) -> str | None:
    """The note a command prints once when a frame leaves targets out; None when it leaves none."""
    labels = scene.camera.outside_frame
    if not labels:
        return None
    w, h = scene.camera.resolution_px
    return (f"note: {len(labels)} target{'s' if len(labels) != 1 else ''} fall outside the {w} x {h} px frame and "
            f"{'are' if len(labels) != 1 else 'is'} not photographed: {', '.join(labels)}")
