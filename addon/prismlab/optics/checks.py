"""The checks of a scene before any render: the scene with the command line's overrides, checked."""
from __future__ import annotations

from pathlib import Path

from ..scene.errors import InputError
from ..scene.model import Scene
from ..scene.reader import from_dict, load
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
    width, so the pixel pitch becomes sensor_mm / W and pixels stay square.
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
    scene = load(scene_path)
    data = scene.to_dict()
    if resolution is not None:
        data["camera"]["resolution_px"] = list(resolution)
    if samples is not None:
        data["render"]["samples"] = samples
    if seed is not None:
        data["render"]["seed"] = seed
    if regions is not None:
        data["render"]["regions"] = bool(regions)
    scene = from_dict(data, scene.source)
    trace.check_scene(scene)
    return scene
