"""``prismlab bench --peers``: prismlab against the alternatives, on one scene, in one run.

* ``prismlab``: the scene rendered as prismlab renders it (region rendering,
  ``[render] regions``, windows sampled "exact": adaptive, the edge pixels that
  stopped early rendered again) at the chosen samples;
* ``prismlab_plain``: the same with every window pixel at all samples
  (``window_sampling="plain"``), and ``prismlab_adaptive``: adaptive sampling
  only (``"adaptive"``, not bit-identical), each measured against ``prismlab``
  (pixels that differ, centroids' change);
* ``floor``: Cycles over the full frame at 1 sample per pixel, the least a
  renderer that traces every pixel can spend;
* ``postwarp_linear``, ``postwarp_lanczos4``, ``postwarp_area``: prismlab's own
  before exposure warped into the after view through the exact trace's mapping
  (``prismlab.imaging.postwarp``), as tools that render once and warp do.

Every image is measured by the analyzer (``prismlab.analysis.measure``) against
the exact trace's centroid truth.  A peer's ``cpu_s`` is the CPU seconds of
both exposures: for the post-warp peers, the before render plus tracing the
map plus the remap (each warp pays for the map; ``map_cpu_s`` says how much).
"""
from __future__ import annotations

import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..imaging import postwarp
from ..analysis.inputs import Exposure, load_render_folder
from ..analysis.measure import analyze
from ..scene.errors import InputError
from ..render_folder import EXPOSURES
from .runs import ExposureRun, Run, measure_render

PEERS = ("prismlab", "prismlab_plain", "prismlab_adaptive", "floor", "postwarp_linear", "postwarp_lanczos4", "postwarp_area")
FLOOR_SAMPLES = 1


def _exposure(cpu_s: float, wall_s: float, rms_px: float, worst_px: float, targets: int) -> dict[str, Any]:
    return {"cpu_s": cpu_s, "wall_s": wall_s, "rms_px": rms_px, "worst_px": worst_px, "targets": targets}


def _peer(name: str, exposures: dict[str, dict[str, Any]], **extra: Any) -> dict[str, Any]:
    """A peer row: seconds summed over both exposures, the larger RMS and the worst error of the two."""
    return {
        "name": name,
        "cpu_s": sum(e["cpu_s"] for e in exposures.values()),
        "wall_s": sum(e["wall_s"] for e in exposures.values()),
        "rms_px": max(e["rms_px"] for e in exposures.values()),
        "worst_px": max(e["worst_px"] for e in exposures.values()),
        "exposures": exposures,
        **extra,
    }


def _from_run(name: str, run: Run, **extra: Any) -> dict[str, Any]:
    return _peer(name, {e: _exposure(x.cpu_s, x.wall_s, x.rms_px, x.worst_px, x.targets)
                        for e, x in run.exposures.items()}, samples=run.samples, regions=run.regions, **extra)


def _region_run(scene_file: str, samples: int, seed: int, resolution: tuple[int, int] | None, out: Path,
                window_sampling: str):
    """A region render of the scene, measured: (bench run, its folder, its analysis)."""
    from ..blender.render import render_exposures  # bpy only when rendering

    folder = render_exposures(scene_file, out_dir=out, samples=samples, resolution=resolution, seed=seed,
                              regions=True, window_sampling=window_sampling)
    try:
        rendered = load_render_folder(folder)
        analysis = analyze(rendered)
    except InputError as exc:
        raise InputError(f"{scene_file} at {samples} samples, seed {seed}: the render cannot be measured: {exc}") from None
    record, scene = rendered.record, rendered.scene
    width, height = scene.camera.resolution_px
    exposures = {}
    for e in EXPOSURES:
        err = analysis.error(e)
        exposures[e] = ExposureRun(record["exposures"][e]["cpu_seconds"], record["exposures"][e]["seconds"],
                                   err.rms_px, err.worst_px, err.worst_label, err.count)
    run = Run(scene_file, samples, seed, 0, (width, height), width * height,
              sum(x.cpu_s for x in exposures.values()), sum(x.wall_s for x in exposures.values()), exposures,
              record["versions"]["blender"], scene.render.threads, True, record["render"]["windows"])
    return run, rendered, analysis


def _change(exact, other) -> dict[str, Any]:
    """How a render differs from the exact region render of the same seed: pixels, and measured centroids (px)."""
    out: dict[str, Any] = {"pixels_differing": {}, "centroid_change_rms_px": {}, "centroid_change_max_px": {}}
    for e in EXPOSURES:
        out["pixels_differing"][e] = int(np.count_nonzero(getattr(exact.folder, e).image != getattr(other.folder, e).image))
        a = {m.target.label: getattr(m, e) for m in exact.targets}
        b = {m.target.label: getattr(m, e) for m in other.targets}
        shifts = np.array([np.hypot(a[k][0] - b[k][0], a[k][1] - b[k][1]) for k in a if a[k] and b.get(k)])
        out["centroid_change_rms_px"][e] = float(np.sqrt(np.mean(shifts**2))) if len(shifts) else None
        out["centroid_change_max_px"][e] = float(shifts.max()) if len(shifts) else None
    return out


def measure_peers(scene_file: str, samples: int, seed: int, resolution: tuple[int, int] | None,
                  work: Path) -> tuple[list[Run], list[dict[str, Any]]]:
    """Render and measure every peer of ``scene_file``; (the two renders as bench runs, the peer rows)."""
    floor = measure_render(scene_file, FLOOR_SAMPLES, seed, 0, resolution, work / "floor", regions=False)
    prismlab, rendered, own = _region_run(scene_file, samples, seed, resolution, work / "prismlab", "exact")
    rows = [_from_run("prismlab", prismlab, rerendered={e: rendered.record["exposures"][e].get("rerendered")
                                                        for e in EXPOSURES})]
    for name, sampling in (("prismlab_plain", "plain"), ("prismlab_adaptive", "adaptive")):
        other, other_folder, other_own = _region_run(scene_file, samples, seed, resolution, work / name, sampling)
        rows.append(_from_run(name, other, **_change(own, other_own)))
        shutil.rmtree(other_folder.path)
    rows.append(_from_run("floor", floor))
    folder, scene, record = rendered.path, rendered.scene, rendered.record

    before = rendered.before
    own_before = rows[0]["exposures"]["before"]
    t0, c0 = time.perf_counter(), time.process_time()
    maps = postwarp.exact_maps(scene)
    map_wall, map_cpu = time.perf_counter() - t0, time.process_time() - c0
    for method in ("linear", "lanczos4", "area"):
        t0, c0 = time.perf_counter(), time.process_time()
        if method == "area":
            image, area_map_cpu, remap_cpu = postwarp.area_warp(scene, before.image)
            wall = time.perf_counter() - t0
            warp_cpu = area_map_cpu
        else:
            image = postwarp.remap(before.image, maps, method)
            wall, remap_cpu = time.perf_counter() - t0 + map_wall, time.process_time() - c0
            warp_cpu = map_cpu
        after = Exposure("after", folder / f"postwarp_{method}", image.astype(np.float64), {})
        try:
            measured = analyze(type(rendered)(rendered.path, scene, record, before, after)).error("after")
        except InputError as exc:
            raise InputError(f"{scene_file}: the {method} post-warp cannot be measured: {exc}") from None
        rows.append(_peer(
            f"postwarp_{method}",
            {"before": dict(own_before),
             "after": _exposure(warp_cpu + remap_cpu, wall, measured.rms_px, measured.worst_px, measured.count)},
            samples=samples, map_cpu_s=warp_cpu, remap_cpu_s=remap_cpu,
            supersampling=postwarp.SUPERSAMPLING if method == "area" else 1,
        ))
    shutil.rmtree(folder)
    return [floor, prismlab], rows
