"""What a render run decides before and after Blender, without Blender: the scene with the command line's
overrides, the output folder's checks, the CPU clock."""
from __future__ import annotations

import os
import resource
from pathlib import Path

from . import spec
from .optics import trace
from .spec import InputError, Scene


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
    scene = spec.load(scene_path)
    data = scene.to_dict()
    if resolution is not None:
        data["camera"]["resolution_px"] = list(resolution)
    if samples is not None:
        data["render"]["samples"] = samples
    if seed is not None:
        data["render"]["seed"] = seed
    if regions is not None:
        data["render"]["regions"] = bool(regions)
    scene = spec.from_dict(data, scene.source)
    trace.check_scene(scene)
    return scene


def default_out_dir(scene_path: str | Path) -> Path:
    """``renders/<scene file stem>/`` below the working directory."""
    return Path("renders") / Path(scene_path).stem


def check_out_dir(out_dir: Path, force: bool) -> None:
    """Refuse an output path that is a file or cannot be created or written, or a non-empty folder
    without ``force``."""
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"{out_dir}: the output path exists and is not a folder")
    if out_dir.is_dir() and any(out_dir.iterdir()) and not force:
        raise InputError(f"{out_dir}: the output folder is not empty; use --force to write into it")
    existing = next(p for p in (out_dir, *out_dir.parents) if p.exists())
    if not existing.is_dir():
        raise InputError(f"{out_dir}: cannot create the output folder: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"{out_dir}: cannot write the output folder: {existing} is not writable")


def process_cpu_seconds() -> float:
    """User + system CPU seconds of this process, all threads (Cycles renders on threads inside it)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime
