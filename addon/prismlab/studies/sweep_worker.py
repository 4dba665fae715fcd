"""The worker side of ``prismlab sweep``: one item rendered, measured and renamed whole into the sweep folder.

``render_item`` is the Dask task (``sweep``'s client submits it): it imports the renderer lazily (a worker
process imports bpy once), renders the item into ``DIR/.staging/``, writes its truth, sensor images and
``item.json`` (its seconds by stage, ``STAGES``) and renames the folder into ``DIR/items/<id>/``.
docs/sweeps.md has the format.
"""
from __future__ import annotations

import contextlib
import copy
import dataclasses
import io
import json
import os
import shutil
import sys
import time
import uuid
from pathlib import Path
from typing import Any

from .. import render_folder
from ..imaging.sensor import Sensor
from ..outputs.atomic import write_bytes, write_text
from ..outputs.clock import Stages, process_cpu_seconds
from ..scene import model, reader
from .items import ITEM_FORMAT, ITEM_JSON, ITEM_SCENE, TRUTH_CSV, files_record, truth_csv
from .sweep_folder import ITEMS_DIR, STAGING_DIR

__all__ = ["STAGES", "render_item", "write_sensor_images"]


STAGES = ("scheduler", "setup", "scene_build", "cycles", "windows", "truth", "sensor", "analysis_exr",
          "analysis_png", "writing")
"""An item's stages, as ``item.json``'s ``stages`` and the manifest's ``cpu_s_<stage>``, ``wall_s_<stage>`` record
them (docs/sweeps.md): ``scheduler`` the worker process's CPU between its previous item and this one (Dask's
own work: receiving the task, heartbeats; for a worker's first item, its start-up), then, in the item's
task: ``setup`` (importing the renderer, the item's scene file), ``scene_build`` (the render's Blender
session, scene build, exact render plan, stamping the EXRs), ``cycles`` (inside Cycles' renders),
``windows`` (a region render's windows read back, the re-render selection, the frame pasted and saved),
``truth`` (truth.csv), ``sensor`` (the PNGs), ``analysis_exr``, ``analysis_png``, ``writing`` (scene.json,
item.json, the files' digests, the rename)."""
_WORKER_CLOCK: dict[str, tuple[float, float] | None] = {"last_end": None}  # (wall, CPU) when its last item ended


def render_item(task: dict[str, Any]) -> dict[str, Any]:
    """The Dask task: render one item into a staging folder and rename it into ``items/<id>/``.

    Imports the renderer here (a worker process imports bpy once, at its first item).
    """
    clock = Stages()
    last = _WORKER_CLOCK["last_end"]
    between = (None if last is None else clock.start_wall - last[0], clock.start_cpu - (last[1] if last else 0.0))
    out = Path(task["out"])
    item_id = task["id"]
    final = out / ITEMS_DIR / item_id
    if (final / ITEM_JSON).is_file():
        return {"id": item_id, "status": "done", "skipped": True}
    if "bpy" not in sys.modules:  # a client that imported bpy passed Blender's script folders on in sys.path
        sys.path[:] = [p for p in sys.path if not _blender_scripts_dir(p)]
    from ..blender.render import render_fresh  # lazy: only workers import bpy

    threads = task.get("cycles_threads") or _worker_threads(task.get("workers_per_host") or {})
    tag = f"{item_id}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    staging = out / STAGING_DIR / tag  # the renderer makes it; nothing else is in it before
    scene_file = out / STAGING_DIR / f"{tag}.toml"
    try:
        scene_dict = copy.deepcopy(task["scene"])
        scene_dict["render"]["threads"] = threads
        toml = reader.dumps_toml(reader.from_dict(scene_dict, str(scene_file)))
        # the scene render_exposures would read back from that file; its geometry was checked (check_scene)
        # before the sweep began (load_sweep), so it is rendered as it is, not traced and checked again
        run_scene = reader.loads(toml, str(scene_file))
        clock.lap("setup")
        with contextlib.redirect_stderr(io.StringIO()):
            render_fresh(run_scene, staging, scene_file=str(scene_file), reuse_session=True)
        clock.lap("scene_build")
        record = json.loads((staging / render_folder.SCENE_FILE).read_text(encoding="utf-8"))
        _split_render(clock, record["exposures"].values())
        write_text(staging / ITEM_SCENE, toml)
        scene = reader.from_dict(task["scene"], f"{ITEMS_DIR}/{item_id}/{render_folder.SCENE_FILE}")
        clock.lap("writing")
        write_text(staging / TRUTH_CSV, truth_csv(scene))
        clock.lap("truth")
        sensor = Sensor(**{k: v for k, v in task["sensor"].items() if k in Sensor.__dataclass_fields__}) \
            if task["sensor"] else None
        rendered = _read_render(staging)  # the EXRs read once, for the sensor and the analysis
        clock.lap("analysis_exr")
        if sensor is not None:
            write_sensor_images(staging, scene, sensor, task["seed"], task["index"],
                                None if isinstance(rendered, str) else rendered)
        clock.lap("sensor")
        record["scene_file"] = f"{ITEMS_DIR}/{item_id}/{ITEM_SCENE}"
        record["sensor"] = task["sensor"]
        record["sweep_item"] = {"id": item_id, "index": task["index"], "varied": task["varied"],
                                "digest": task["digest"]}
        write_text(staging / render_folder.SCENE_FILE, json.dumps(record, indent=2) + "\n")
        clock.lap("writing")
        analysis = {"exr": _analysis_errors(staging, "exr", rendered if isinstance(rendered, str)
                                            else dataclasses.replace(rendered, record=record))}
        clock.lap("analysis_exr")
        if sensor is not None and task.get("png_analysis"):
            analysis["png"] = _analysis_errors(staging, "png")
        clock.lap("analysis_png")
        result = _item_result(task, record, threads, analysis, staging, clock, between)
        final.parent.mkdir(parents=True, exist_ok=True)
        try:
            os.rename(staging, final)  # the item is complete only now
        except OSError:
            if (final / ITEM_JSON).is_file():
                return {"id": item_id, "status": "done", "skipped": True}
            raise
        return result
    finally:
        shutil.rmtree(staging, ignore_errors=True)
        scene_file.unlink(missing_ok=True)
        _WORKER_CLOCK["last_end"] = (time.perf_counter(), process_cpu_seconds())


def _split_render(clock: Stages, exposures: Any) -> None:
    """Of the render's stage (``scene_build``), move what its exposures spent inside Cycles into ``cycles`` and
    the rest of the exposures' own seconds (windows read back, pasted, the frame saved) into ``windows``."""
    exposures = list(exposures)
    cycles = [sum(e.get(f"cycles_{k}", 0.0) for e in exposures) for k in ("seconds", "cpu_seconds")]
    own = [sum(e[k] for e in exposures) for k in ("seconds", "cpu_seconds")]
    clock.split("scene_build", "cycles", *cycles)
    clock.split("scene_build", "windows", own[0] - cycles[0], own[1] - cycles[1])


def _item_result(task: dict[str, Any], record: dict[str, Any], threads: int, analysis: dict[str, Any],
                 staging: Path, clock: Stages, between: tuple[float | None, float]) -> dict[str, Any]:
    """``item.json``'s record, written last into ``staging``: the seconds by stage (``STAGES``) cover the task
    from its start to the file digests; ``item.json``'s own write and the rename are not in them."""
    import resource

    result = {
        "format": ITEM_FORMAT,
        "id": task["id"],
        "index": task["index"],
        "digest": task["digest"],
        "varied": task["varied"],
        "render_seed": task["scene"]["render"]["seed"],
        "sensor": task["sensor"],
        "status": "done",
        "cycles_threads": threads,
        "worker_pid": os.getpid(),
        "worker_max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "blender": record["versions"]["blender"],  # as the renderer recorded it in scene.json
        "analysis": analysis,
        "files": files_record(staging),
    }
    clock.lap("writing")
    laps = clock.as_dict()
    result.update({
        "seconds": clock.elapsed()[0],
        "cpu_seconds_worker_process": clock.elapsed()[1],
        "render_cpu_seconds": sum(e["cpu_seconds"] for e in record["exposures"].values()),
        "cycles_cpu_seconds": sum(e.get("cycles_cpu_seconds", 0.0) for e in record["exposures"].values()),
        "stages": {"scheduler": {"wall_s": None if between[0] is None else round(between[0], 4),
                                 "cpu_s": round(between[1], 4)},
                   **{name: laps.get(name, {"wall_s": 0.0, "cpu_s": 0.0}) for name in STAGES[1:]}},
    })
    write_text(staging / ITEM_JSON, json.dumps(result, indent=2) + "\n")
    return result


def _blender_scripts_dir(path: str) -> bool:
    """A ``scripts`` folder of Blender's (inside the bpy wheel or ~/.config/blender), which ``import bpy``
    appends to sys.path; before bpy is imported its ``scripts/modules/bpy`` would shadow the real one."""
    parts = Path(path).parts
    return "scripts" in parts and any(p in ("bpy", "blender") for p in parts[:parts.index("scripts")])


def _worker_threads(workers_per_host: dict[str, int]) -> int:
    """Cycles threads: this host's cores shared among the sweep's workers on it."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    try:
        from distributed import get_worker
        host = get_worker().address.split("://")[-1].rsplit(":", 1)[0]
        share = workers_per_host.get(host, 1)
    except (ImportError, ValueError):
        share = 1
    return max(1, cores // max(1, share))


def write_sensor_images(folder: Path, scene: model.Scene, sensor: Sensor, seed: int, index: int,
                        rendered: Any = None) -> None:
    """``before.png``, ``after.png``: the sensor model applied to the EXRs of ``folder`` (or of ``rendered``,
    the folder as ``analysis.inputs.load_render_folder`` read it)."""
    from ..analysis.inputs import read_exposure
    from ..imaging.sensor import exposure_rng, expose, png_bytes

    for k, (exposure, name) in enumerate(render_folder.EXPOSURE_FILES.items()):
        image = (getattr(rendered, exposure) if rendered is not None else read_exposure(folder / name, exposure)).image
        dn = expose(image, scene.render.backlight_strength, sensor, scene.camera.pixel_pitch_mm,
                    exposure_rng(seed, index, k))
        write_bytes(folder / f"{exposure}.png", png_bytes(dn))


def _read_render(folder: Path) -> Any:
    """The render folder as the analysis reads it (``analysis.inputs.load_render_folder``), or why it cannot."""
    from ..analysis.inputs import load_render_folder

    try:
        return load_render_folder(folder, images="exr")
    except Exception as exc:  # recorded as the EXR analysis' failure (``_analysis_errors``)
        return f"exr analysis: {exc}"


def _analysis_errors(folder: Path, images: str, rendered: Any = None) -> dict[str, Any]:
    """The analyzer's error against the centroid truth (or why it failed): the positions and their errors only
    (``measure.analyze``'s ``uncertainty=False``), of the scene checked before the sweep began; ``rendered``:
    the folder already read (``_read_render``: the folder, or why it could not be read)."""
    from ..analysis.inputs import load_render_folder
    from ..analysis.measure import analyze
    from ..analysis.quality import RMS_LIMIT_PX, measurement_warnings

    if isinstance(rendered, str):
        return {"error": rendered}
    try:
        analysis = analyze(rendered if rendered is not None else load_render_folder(folder, images=images),
                           uncertainty=False, scene_checked=True)
    except Exception as exc:  # the analyzer's verdict is recorded; the item's images and truth stand
        return {"error": f"{images} analysis: {exc}"}
    b, a = analysis.error("before"), analysis.error("after")
    # the sensor's noise moves centroids by more than the EXR's limit: a PNG warns only of missing targets
    limit = RMS_LIMIT_PX if images == "exr" else float("inf")
    return {"rms_before_px": b.rms_px, "rms_after_px": a.rms_px, "worst_px": max(b.worst_px, a.worst_px),
            "found_before": b.count, "found_after": a.count, "targets": len(analysis.targets),
            "warnings": measurement_warnings(analysis, limit)}
