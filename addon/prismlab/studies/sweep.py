"""``prismlab sweep``: a sweep file -> validated items -> renders with their truth, on Dask distributed.

Orchestration above ``blender`` and ``analysis``: the client never imports ``bpy``; each Dask task
(``sweep_worker.render_item``) imports the renderer lazily (a worker process imports bpy once) and renders
one item.  An item is rendered into ``DIR/.staging/`` and renamed whole into ``DIR/items/<id>/`` (its
``item.json`` written last before the rename), so an item folder exists only when complete.  docs/sweeps.md
has the format.
"""
from __future__ import annotations

import csv
import io
import json
import os
import platform
import shutil
import socket
import time
import uuid
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..outputs import commit
from ..outputs.atomic import write_text
from ..outputs.progress import Callback, Step, silent
from ..scene import reader
from ..scene.errors import InputError, shorten
from ..scene.frames import PIXEL_CONVENTION
from .items import ITEM_JSON, TRUTH_CSV, damaged_file, read_truth_csv, truth_csv
from .sweep_file import Item, Sweep, load_sweep
from .sweep_folder import ITEMS_DIR, LOCK_FILE, MANIFEST, STAGING_DIR, SWEEP_FORMAT, SWEEP_JSON
from .sweep_worker import STAGES, render_item

__all__ = ["ITEM_JSON", "ITEMS_DIR", "MANIFEST", "SWEEP_JSON", "TRUTH_CSV", "check_out", "done_items", "load_sweep",
           "manifest_csv", "read_truth_csv", "render_item", "run_sweep", "truth_csv"]

SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss")
SCHEDULER_TIMEOUT_S = 3.0


# --------------------------------------------------------------------------- the client


@dataclass
class SweepRun:
    """What ``run_sweep`` did."""

    out: Path
    total: int
    already_done: int
    rendered: list[str]
    failed: dict[str, str]
    seconds: float
    warned: int = 0  # done items whose own analysis warned (status warn in the manifest)


def _machine() -> dict[str, Any]:
    import psutil

    return {"platform": platform.platform(), "python": platform.python_version(), "cpu_count": os.cpu_count(),
            "memory_gb": round(psutil.virtual_memory().total / 2**30, 1),
            "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None}


def _versions() -> dict[str, str]:
    import cv2
    import dask
    import distributed

    from importlib.metadata import PackageNotFoundError, version

    try:
        bpy_version = version("bpy")  # the wheel's version, without importing it into the client
    except PackageNotFoundError:
        bpy_version = None
    return {"prismlab": __version__, "dask": dask.__version__, "distributed": distributed.__version__,
            "numpy": np.__version__, "opencv": cv2.__version__, "bpy": bpy_version}


def _item_info(out: Path, item: Item) -> dict[str, Any]:
    """The item's ``item.json`` if it is of this resolved item, else {}."""
    try:
        info = reader.load_json(out / ITEMS_DIR / item.id / ITEM_JSON, reader.ITEM_RECORD)
    except InputError:
        return {}
    return info if isinstance(info, dict) and info.get("digest") == item.digest else {}


def done_items(out: Path, sweep: Sweep) -> set[str]:
    """Items whose folder is complete, made from the same resolved item and undamaged (every file recorded in
    its item.json present, of its size; truth.csv, scene.json, scene.toml of their digest): the others are
    rendered (again)."""
    done = set()
    for item in sweep.items:
        info = _item_info(out, item)
        if info and damaged_file(out / ITEMS_DIR / item.id, info) is None:
            done.add(item.id)
    return done


def enclosing_sweep(out: Path) -> Path | None:
    """The sweep folder that ``out`` lies inside (a folder above it holding a ``sweep.json``), or None."""
    for parent in Path(os.path.abspath(out)).parents:
        if (parent / SWEEP_JSON).is_file():
            return parent
    return None


def check_out(out: Path, sweep: Sweep, force: bool) -> None:
    """Refuse a file, a folder inside another sweep's folder, a non-empty folder that is not a sweep's, or
    another sweep's folder without ``force``."""
    if os.path.lexists(out) and not out.is_dir():
        raise InputError(f"{out}: the output path exists and is not a folder")
    outer = enclosing_sweep(out)
    if outer is not None:
        raise InputError(f"{out}: inside the sweep folder {outer}; give an --out outside every sweep folder")
    if not out.is_dir() or force:
        return
    previous = out / SWEEP_JSON
    if previous.is_file():
        try:
            old = reader.load_json(previous, reader.SWEEP_RECORD)
        except InputError:
            old = {}
        old = old.get("sweep") if isinstance(old, dict) and isinstance(old.get("sweep"), dict) else {}
        if old.get("digest") != sweep.digest:
            raise InputError(f"{previous}: {out} holds another sweep "
                             f"({shorten(str(old.get('sweep_file', '?')), 80)}); use --force to replace its items")
    elif any(p.name != LOCK_FILE for p in out.iterdir()):
        raise InputError(f"{out}: the output folder is not empty and holds no sweep; use --force to write into it")


MANIFEST_TAIL = ("render_seed", "labelled_rms_before_px", "labelled_rms_after_px", "labelled_worst_px",
                 "png_labelled_rms_before_px", "png_labelled_rms_after_px", "png_labelled_worst_px",
                 "warning", "error")
"""The analyzer's own error: its labelled targets against their centroid truth (``score``'s ``rms_px`` is
another number: detections matched to the truth nearest first, docs/sweeps.md)."""
COST_COLUMNS = ("cpu_s", *(f"cpu_s_{s}" for s in STAGES), *(f"wall_s_{s}" for s in STAGES))
"""The item's CPU seconds in its task (``cpu_s``: every stage but ``scheduler``) and each stage's (``STAGES``)."""


def cost_cells(info: dict[str, Any]) -> list[Any]:
    """The manifest's ``COST_COLUMNS`` of an item's ``item.json`` (None where it records none)."""
    stages = info.get("stages") or {}
    cells = [info.get("cpu_seconds_worker_process")]
    for kind in ("cpu_s", "wall_s"):
        cells += [(stages.get(name) or {}).get(kind) for name in STAGES]
    return cells


def item_warnings(info: dict[str, Any]) -> list[str]:
    """The warnings of an item's own analysis (``item.json``): the EXRs' (missing or unmatched targets, RMS
    above ``analysis.quality.RMS_LIMIT_PX``), the sensor images' missing targets, or an analysis that failed."""
    from ..analysis.quality import RMS_LIMIT_PX

    out = []
    for kind, analysis in sorted(info.get("analysis", {}).items()):
        if not isinstance(analysis, dict):
            continue
        if "error" in analysis:
            out.append(str(analysis["error"]))
        elif "warnings" in analysis:
            out += [f"{kind}: {w}" for w in analysis["warnings"]]
        else:  # recorded before the warnings were
            found = min(analysis.get("found_before", 0), analysis.get("found_after", 0))
            if found < analysis.get("targets", 0):
                out.append(f"{kind}: {analysis.get('targets', 0) - found} targets not found or not matched")
            rms = max(analysis.get("rms_before_px") or 0.0, analysis.get("rms_after_px") or 0.0)
            if kind == "exr" and rms > RMS_LIMIT_PX:
                out.append(f"{kind}: RMS error against the centroid truth {rms:.4f} px exceeds {RMS_LIMIT_PX:g} px")
    return out


def manifest(out: Path, sweep: Sweep, failed: dict[str, str],
             infos: dict[str, dict[str, Any]] | None = None) -> tuple[str, Counter]:
    """``manifest.csv`` (one row per item, read from the item folders, or from ``infos``: each item's
    ``_item_info`` as the client last read it) and the count of each status: done, warn (its own analysis
    warned), failed, pending."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(("id", "status", "seconds", *sweep.varied_keys, *MANIFEST_TAIL, *COST_COLUMNS))
    statuses: Counter = Counter()

    def cell(v: Any) -> str:
        return "" if v is None else (repr(float(v)) if isinstance(v, float) else str(v))

    for item in sweep.items:
        info = _item_info(out, item) if infos is None else infos.get(item.id, {})
        warnings = item_warnings(info) if info else []
        status = ("warn" if warnings else "done") if info else ("failed" if item.id in failed else "pending")
        statuses[status] += 1
        a = info.get("analysis", {})
        exr, png = a.get("exr", {}), a.get("png", {})
        error = failed.get(item.id, "") or exr.get("error", "") or png.get("error", "")
        writer.writerow((item.id, status, cell(round(info["seconds"], 3)) if info else "",
                         *(cell(item.varied[k]) for k in sweep.varied_keys),
                         item.scene["render"]["seed"],
                         cell(exr.get("rms_before_px")), cell(exr.get("rms_after_px")), cell(exr.get("worst_px")),
                         cell(png.get("rms_before_px")), cell(png.get("rms_after_px")), cell(png.get("worst_px")),
                         shorten(warnings[0]) if warnings else "", shorten(error.splitlines()[0]) if error else "",
                         *(cell(None if v is None else round(v, 4)) for v in cost_cells(info))))
    return buf.getvalue(), statuses


def manifest_csv(out: Path, sweep: Sweep, failed: dict[str, str],
                 infos: dict[str, dict[str, Any]] | None = None) -> str:
    """``manifest.csv``'s text (``manifest``)."""
    return manifest(out, sweep, failed, infos)[0]


def check_scheduler(address: str) -> str:
    """A Dask scheduler's address, checked before anything is written: a scheme Dask connects across hosts
    with (tcp, tls, ws, wss; none: tcp), a host and port, and something accepting connections there within
    ``SCHEDULER_TIMEOUT_S``."""
    shown = shorten(repr(address), 80)
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme not in SCHEDULER_SCHEMES:
        raise InputError(f"--scheduler: {shown}: the scheme must be one of {', '.join(SCHEDULER_SCHEMES)}")
    host, _, port = rest.rstrip("/").rpartition(":")
    host = host.strip("[]")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise InputError(f"--scheduler: {shown}: expected {scheme}://HOST:PORT (for example tcp://127.0.0.1:8786)")
    try:
        socket.create_connection((host, int(port)), timeout=SCHEDULER_TIMEOUT_S).close()
    except OSError as exc:
        raise InputError(f"--scheduler: cannot reach {shown} within {SCHEDULER_TIMEOUT_S:g} s "
                         f"({exc.strerror or type(exc).__name__})") from None
    return f"{scheme}://{rest}"


def _client(workers: int | None, scheduler: str | None):
    """A Dask client: a local cluster of ``workers`` processes, one thread each, or an existing scheduler."""
    import logging

    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"--scheduler: cannot reach {scheduler} ({exc})") from None
    import dask

    # the dashboard on this machine only (port 8787, or a free one when that is taken); it needs bokeh.
    # Its nannies start their workers without Dask's MALLOC_TRIM_THRESHOLD_ and profiler (LOCAL_CLUSTER_CONFIG).
    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        cluster = LocalCluster(n_workers=workers or 1, threads_per_worker=1, processes=True,
                               dashboard_address=DASHBOARD_ADDRESS, silence_logs=logging.ERROR)
    return Client(cluster)


LOCAL_CLUSTER_CONFIG = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                        "distributed.admin.tick.interval": "1s",
                        "distributed.worker.profile.enabled": False}
"""The local cluster's settings.  The event loops' health check once a second instead of every 20 ms (a wake-up
of the scheduler's, the nannies' and the workers' loops 50 times a second each, on the cores that render).
No statistical profiler in the workers: Dask's samples the task thread's stack every 10 ms on the worker's event
loop, up to ~0.2 CPU s per CPU s of an item's sensor and analysis work (docs/bench.md, scripts/dask_profiler_cost.py;
the dashboard's Profile page is then empty: scripts/profile_item.py profiles an item).
Dask's nanny sets MALLOC_TRIM_THRESHOLD_=65536 in its worker's environment; setting it turns glibc's dynamic
mmap threshold off, so every array of more than 128 KiB (a 1000 x 1000 frame: 8 MB) is mapped and faulted in
afresh: an item's stages outside Cycles cost ~1.4 x their CPU in such a worker (profile_item with and without it,
docs/bench.md).  A worker's memory here is flat (bpy, one item's frames), so nothing needs trimming."""


DASHBOARD_ADDRESS = "127.0.0.1:8787"
MANIFEST_EVERY_ITEM = 1000
MANIFEST_INTERVAL_S = 10.0
"""The manifest is rewritten after every item of a sweep of at most ``MANIFEST_EVERY_ITEM`` items; of a larger
one at most every ``MANIFEST_INTERVAL_S`` (and after the last): 10 000 rows rewritten after each of 10 000
items would be 45 GB written."""


def dashboard_link(client: Any) -> str | None:
    """The address of the Dask dashboard of ``client``'s scheduler; None when it serves none (no bokeh there)."""
    try:
        return client.dashboard_link or None
    except (KeyError, AttributeError):
        return None


def run_sweep(sweep_path: str | Path, out_dir: str | Path, workers: int | None = None,
              scheduler: str | None = None, force: bool = False,
              progress: Callback = silent, png_analysis: bool = False, threads: int | None = None) -> SweepRun:
    """``prismlab sweep``: validate every item, then render what is missing on the Dask cluster.  Every check
    (arguments, the sweep file and every item, the output folder, the scheduler's address) comes before
    anything is written.  ``progress`` is called back with lines (the items to render, the dashboard's
    address) and a ``Step`` of ``sweep`` per item finished.  ``png_analysis``: each item's sensor images are
    analyzed too (the manifest's ``png_*`` columns; otherwise empty: ``prismlab analyze --images png`` or
    ``prismlab score`` measure them when asked).  ``threads``: Cycles' threads in each worker (None: each host's
    cores over the sweep's workers on it); the images do not depend on it."""
    if workers is not None and scheduler:
        raise InputError("--workers and --scheduler: give one of them")
    if workers is not None and not 1 <= workers <= 256:
        raise InputError(f"--workers: must be in [1, 256], got {workers}")
    if threads is not None and not 1 <= threads <= 256:
        raise InputError(f"--threads: must be in [1, 256], got {threads}")
    sweep = load_sweep(sweep_path)
    out = Path(out_dir)
    check_out(out, sweep, force)
    if scheduler is not None:
        scheduler = check_scheduler(scheduler)
    with commit.locked(out, create_parent=True):  # the lock score and other sweeps take too
        done = done_items(out, sweep) if out.is_dir() else set()
        todo = [item for item in sweep.items if item.id not in done]
        # the cluster before the first write: a scheduler that does not answer as one leaves nothing behind
        client = _client(workers, scheduler) if todo else None
        try:
            commit.recover(commit.canonical(out))
            out.mkdir(parents=True, exist_ok=True)
            _prepare(out, sweep, done)
            failed: dict[str, str] = {}
            write_text(out / MANIFEST, manifest_csv(out, sweep, failed))
            rendered: list[str] = []
            start = time.perf_counter()
            say = progress
            say(f"sweep: {len(done)}/{len(sweep.items)} done, {len(todo)} to render")
            if todo:
                _render_all(out, sweep, todo, client, done, rendered, failed, start, say, png_analysis, threads)
        finally:
            if client is not None:
                cluster = getattr(client, "cluster", None)
                client.close()
                if cluster is not None:
                    cluster.close()
        text, statuses = manifest(out, sweep, failed)
        write_text(out / MANIFEST, text)
        return SweepRun(out, len(sweep.items), len(sweep.items) - len(todo), rendered, failed,
                        time.perf_counter() - start, statuses["warn"])


def _prepare(out: Path, sweep: Sweep, done: set[str]) -> None:
    """Clear what a killed run left, move aside the items not ``done`` (of another sweep, of another resolved
    item, or damaged) and write ``sweep.json``."""
    shutil.rmtree(out / STAGING_DIR, ignore_errors=True)  # items in flight when a run was killed
    if (out / ITEMS_DIR).is_dir():  # items of another sweep (--force), of another resolved item, or damaged
        for folder in (out / ITEMS_DIR).iterdir():  # an item's name is its number: anything else is not ours
            if folder.name not in done and folder.name.isdigit() and folder.is_dir() and not folder.is_symlink():
                trash = out / STAGING_DIR / f"old-{folder.name}-{uuid.uuid4().hex[:8]}"
                trash.parent.mkdir(parents=True, exist_ok=True)
                os.rename(folder, trash)
        shutil.rmtree(out / STAGING_DIR, ignore_errors=True)
    (out / LOCK_FILE).unlink(missing_ok=True)  # an earlier version's lock inside the folder
    record = {"format": SWEEP_FORMAT, "pixel_convention": PIXEL_CONVENTION, "sweep": sweep.to_dict(),
              "versions": _versions(), "machine": _machine(),
              "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    write_text(out / SWEEP_JSON, json.dumps(record, indent=2) + "\n")


def _geometries(items: list[Item]) -> dict[str, list[Item]]:
    """The items by geometry (their scenes but the seed), in the order of each geometry's first item."""
    groups: dict[str, list[Item]] = {}
    for item in items:
        scene = {**item.scene, "render": {k: v for k, v in item.scene["render"].items() if k != "seed"}}
        groups.setdefault(json.dumps(scene, sort_keys=True, default=repr), []).append(item)
    return groups


def by_geometry(items: list[Item]) -> list[Item]:
    """``items`` with those of one geometry together (the order of each geometry's first item, then item order)."""
    return [item for group in _geometries(items).values() for item in group]


def geometry_homes(items: list[Item], workers: list[str]) -> dict[str, list[str]]:
    """{item id: [the worker preferred for it]}: the items of one geometry (their scenes but the seed) kept on one
    worker, which traces it and builds its target once (``render_item``'s kept session and plans); geometries
    given to the least loaded worker, largest first, split into shares of at most ``ceil(items / workers)``.
    A preference only (``allow_other_workers``): Dask still moves items to idle workers (work stealing)."""
    if len(workers) < 2:
        return {}
    groups = _geometries(items)
    share = -(-len(items) // len(workers))
    chunks = [group[k:k + share] for group in groups.values() for k in range(0, len(group), share)]
    load = {w: 0 for w in workers}
    home = {}
    for chunk in sorted(chunks, key=len, reverse=True):
        worker = min(workers, key=lambda w: load[w])  # the first of the least loaded, in address order
        load[worker] += len(chunk)
        home.update({item.id: [worker] for item in chunk})
    return home


def item_task(out: Path, sweep: Sweep, item: Item, workers_per_host: dict[str, int] | None = None,
              png_analysis: bool = False, cycles_threads: int | None = None) -> dict[str, Any]:
    """``render_item``'s task for ``item`` of ``sweep`` into the sweep folder ``out`` (``png_analysis``: the
    analyzer on the sensor's PNGs too, as on the EXRs; ``cycles_threads``: Cycles' threads in the worker, None:
    its host's cores over the sweep's workers there)."""
    return {"out": str(out.resolve()), "id": item.id, "index": item.index, "digest": item.digest,
            "varied": item.varied, "scene": item.scene, "sensor": item.sensor, "seed": sweep.seed,
            "workers_per_host": workers_per_host or {}, "png_analysis": png_analysis,
            "cycles_threads": cycles_threads}


def _render_all(out: Path, sweep: Sweep, todo: list[Item], client: Any, done: set[str], rendered: list[str],
                failed: dict[str, str], start: float, say: Callback, png_analysis: bool = False,
                threads: int | None = None) -> None:
    from distributed import as_completed

    link = dashboard_link(client)
    say(f"dashboard: {link}" if link else "dashboard: none (the scheduler serves none: bokeh is not installed there)")

    per_host: dict[str, int] = {}
    workers = client.scheduler_info()["workers"]
    for info in workers.values():
        per_host[info["host"]] = per_host.get(info["host"], 0) + 1
    futures = {}
    home = geometry_homes(todo, sorted(workers))
    for item in by_geometry(todo):  # a worker's items of one geometry one after another: its kept plans hit
        task = item_task(out, sweep, item, per_host, png_analysis, threads)
        fut = client.submit(render_item, task, key=f"prismlab-item-{item.id}-{item.digest[:12]}",
                            pure=False, workers=home.get(item.id), allow_other_workers=item.id in home)
        futures[fut] = item.id
    by_id = {item.id: item for item in sweep.items}
    infos = {i: _item_info(out, by_id[i]) for i in done}  # each item.json read once, as its item completes
    warned = sum(bool(item_warnings(info)) for info in infos.values() if info)
    written = time.perf_counter()
    for k, fut in enumerate(as_completed(list(futures)), 1):
        item_id = futures[fut]
        try:
            result = fut.result()
            if not result.get("skipped"):
                rendered.append(item_id)
            done.add(item_id)
            infos[item_id] = _item_info(out, by_id[item_id])
            warned += bool(infos[item_id] and item_warnings(infos[item_id]))
        except Exception as exc:  # a failed item is reported, the others go on
            failed[item_id] = f"{type(exc).__name__}: {exc}"
        if len(sweep.items) <= MANIFEST_EVERY_ITEM or k == len(futures) or \
                time.perf_counter() - written >= MANIFEST_INTERVAL_S:
            write_text(out / MANIFEST, manifest_csv(out, sweep, failed, infos))
            written = time.perf_counter()
        hours = (time.perf_counter() - start) / 3600.0
        rate = len(rendered) / hours if hours > 0 else 0.0
        say(Step("sweep", len(done), len(sweep.items), "done",
                 f"{warned} warn, {len(failed)} failed, {rate:.1f} items/h"))
