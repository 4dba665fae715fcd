"""One render of a scene, timed and measured: the unit the bench and its peers (``bench``, ``peers``) are
built from.  Times are the CPU seconds of this process (``outputs.clock``) and the wall seconds of each
exposure's Cycles render as ``scene.json`` records them; errors are against the exact trace's centroids."""
from __future__ import annotations

import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from ..analysis.measure import analyze_folder
from ..outputs.clock import process_cpu_seconds
from ..render_folder import EXPOSURES
from ..scene.errors import InputError


@dataclass(frozen=True)
class ExposureRun:
    """One exposure of one render: seconds and the centroid error against truth."""

    cpu_s: float
    wall_s: float
    rms_px: float
    worst_px: float
    worst_label: str
    targets: int


@dataclass(frozen=True)
class Run:
    """One render of a scene at one sample count and seed, measured."""

    scene: str
    samples: int
    seed: int
    repeat: int
    resolution: tuple[int, int]
    pixels: int
    cpu_s: float
    wall_s: float
    exposures: dict[str, ExposureRun]
    blender: str
    threads: int
    regions: bool
    windows: dict[str, int] | None


def measure_render(scene_file: str, samples: int, seed: int, repeat: int,
                   resolution: tuple[int, int] | None, work: Path, regions: bool | None = None) -> Run:
    """Render both exposures of one scene into ``work``, time and analyze them, then delete ``work``.

    ``regions`` overrides ``[render] regions`` (None: as the scene file says)."""
    start = (process_cpu_seconds(), time.perf_counter())
    from ..blender.render import render_exposures  # bpy only when rendering

    out = render_exposures(scene_file, out_dir=work, samples=samples, resolution=resolution, seed=seed,
                           regions=regions)
    end = (process_cpu_seconds(), time.perf_counter())
    try:
        analysis = analyze_folder(out)
    except InputError as exc:
        raise InputError(f"{scene_file} at {samples} samples, seed {seed}: the render cannot be measured: {exc}") from None
    exposures = {}
    for exposure in EXPOSURES:
        err = analysis.error(exposure)
        timing = analysis.folder.record["exposures"][exposure]
        exposures[exposure] = ExposureRun(
            cpu_s=timing["cpu_seconds"], wall_s=timing["seconds"],
            rms_px=err.rms_px, worst_px=err.worst_px, worst_label=err.worst_label, targets=err.count,
        )
    scene = analysis.scene
    width, height = scene.camera.resolution_px
    record = analysis.folder.record
    run = Run(scene_file, samples, seed, repeat, (width, height), width * height,
              end[0] - start[0], end[1] - start[1], exposures,
              record["versions"]["blender"], scene.render.threads,
              record["render"]["regions"], record["render"]["windows"])
    shutil.rmtree(work)
    return run
