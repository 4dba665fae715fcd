"""``prismlab sweep``: a sweep file -> validated items -> renders with their truth, on Dask distributed.

Orchestration above ``blender`` and ``analysis``: the client never imports ``bpy``; each Dask task
imports the renderer lazily (a worker process imports bpy once) and renders one item.  An item is
rendered into ``DIR/.staging/`` and renamed whole into ``DIR/items/<id>/`` (its ``item.json`` written
last before the rename), so an item folder exists only when complete.  docs/sweeps.md has the format.
"""
from __future__ import annotations

import contextlib
import copy
import csv
import fcntl
import hashlib
import io
import itertools
import json
import math
import os
import platform
import shutil
import sys
import time
import tomllib
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from .. import __version__
from ..analysis.truth import truth_table
from ..outputs.atomic import write_bytes, write_text
from ..optics import trace
from ..optics.checks import fit_frame
from ..scene.presets import preset_path
from ..imaging.sensor import Sensor, parse_sensor
from ..scene.frames import PIXEL_CONVENTION
from ..scene.errors import InputError
from ..scene import model, reader
from .. import render_folder
from ..outputs.progress import Callback, Step, silent

SWEEP_FORMAT = "prismlab-sweep/1"
ITEM_FORMAT = "prismlab-sweep-item/1"
SWEEP_JSON = "sweep.json"
MANIFEST = "manifest.csv"
ITEMS_DIR = "items"
STAGING_DIR = ".staging"
LOCK_FILE = ".lock"
ITEM_JSON = "item.json"
TRUTH_CSV = "truth.csv"
ITEM_SCENE = "scene.toml"
MAX_ITEMS = 10000
MAX_VALUES = 1000           # per grid key
MAX_PIXELS = 64_000_000     # per exposure: bounded before work starts
TOP_KEYS = ("base", "seed", "samples", "resolution_px", "regions", "title", "grid", "random", "sensor")
TABLES = ("camera", "plate", "collimators", "prism", "render", "sensor")


@dataclass(frozen=True)
class Item:
    """One image pair of a sweep: its varied values and the resolved scene and sensor."""

    index: int
    id: str
    varied: dict[str, Any]
    scene: dict[str, Any]
    sensor: dict[str, Any] | None
    digest: str

    def to_dict(self) -> dict[str, Any]:
        return {"index": self.index, "id": self.id, "varied": self.varied, "digest": self.digest,
                "render_seed": self.scene["render"]["seed"]}


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file with every item resolved."""

    path: Path
    base: str
    base_path: Path
    seed: int
    overrides: dict[str, Any]
    grid: dict[str, list[Any]]
    random_count: int
    random: dict[str, list[float]]
    sensor: dict[str, Any] | None
    items: tuple[Item, ...]
    title: str = ""
    digest: str = field(default="")

    @property
    def varied_keys(self) -> tuple[str, ...]:
        return (*self.grid, *self.random)

    def to_dict(self) -> dict[str, Any]:
        return {
            "sweep_file": str(self.path),
            "title": self.title,
            "base": self.base,
            "base_file": str(self.base_path),
            "seed": self.seed,
            "overrides": self.overrides,
            "grid": self.grid,
            "random": {"count": self.random_count, **self.random},
            "sensor": self.sensor,
            "varied_keys": list(self.varied_keys),
            "digest": self.digest,
            "items": [item.to_dict() for item in self.items],
        }


# --------------------------------------------------------------------------- the sweep file


def _digest(data: Any) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _base_path(sweep_path: Path, base: str) -> Path:
    """A preset name (``fig6``) or a scene file path relative to the sweep file."""
    if "/" not in base and not base.endswith(".toml"):
        path = preset_path(base)
        if not path.is_file():
            raise InputError(f"{sweep_path}: base: no preset named {base!r}")
        return path
    return (sweep_path.parent / base).resolve()


def _check_key(sweep_path: Path, where: str, key: Any) -> tuple[str, str]:
    if not isinstance(key, str) or key.count(".") != 1 or key.split(".")[0] not in TABLES:
        raise InputError(f"{sweep_path}: {where}.{key}: a varied key must be 'table.key' with table one of "
                         f"{', '.join(TABLES)}")
    table, name = key.split(".")
    return table, name


def load_sweep(path: str | Path) -> Sweep:
    """Read a sweep file and resolve and validate every item (scene file checks and the exact trace's
    geometry checks); raises ``InputError`` naming the file, the item and the key."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"{path}: cannot read the sweep file ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not a UTF-8 text file ({exc.reason})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None
    for key in data:
        if key not in TOP_KEYS:
            raise InputError(f"{path}: {key}: unknown key (expected {', '.join(TOP_KEYS)})")
    base = data.get("base")
    if not isinstance(base, str) or not base:
        raise InputError(f"{path}: base: must name a preset or a scene file, got {base!r}")
    base_path = _base_path(path, base)
    base_scene = reader.load(base_path)
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**31:
        raise InputError(f"{path}: seed: must be a whole number in [0, 2^31), got {seed!r}")
    title = data.get("title", "")
    if not isinstance(title, str):
        raise InputError(f"{path}: title: must be a string, got {title!r}")

    overrides: dict[str, Any] = {}
    if "samples" in data:
        s = data["samples"]
        if isinstance(s, bool) or not isinstance(s, int) or not 1 <= s <= 65536:
            raise InputError(f"{path}: samples: must be a whole number in [1, 65536], got {s!r}")
        overrides["samples"] = s
    if "resolution_px" in data:
        r = data["resolution_px"]
        if (not isinstance(r, list) or len(r) != 2
                or any(isinstance(v, bool) or not isinstance(v, int) or v < 8 for v in r)):
            raise InputError(f"{path}: resolution_px: must be two whole numbers [W, H], each >= 8, got {r!r}")
        overrides["resolution_px"] = r
    if "regions" in data:
        if not isinstance(data["regions"], bool):
            raise InputError(f"{path}: regions: must be true or false, got {data['regions']!r}")
        overrides["regions"] = data["regions"]

    grid = data.get("grid", {})
    if not isinstance(grid, dict):
        raise InputError(f"{path}: grid: must be a table")
    for key, values in grid.items():
        _check_key(path, "grid", key)
        if not isinstance(values, list) or not values or len(values) > MAX_VALUES:
            raise InputError(f"{path}: grid.{key}: must be a list of 1 to {MAX_VALUES} values")
    if not isinstance(data.get("random", {}), dict):
        raise InputError(f"{path}: random: must be a table")
    rand = dict(data.get("random", {}))
    count = rand.pop("count", 1 if not rand else None)
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= MAX_ITEMS:
        raise InputError(f"{path}: random.count: must be a whole number in [1, {MAX_ITEMS}], got {count!r}")
    for key, bounds in rand.items():
        _check_key(path, "random", key)
        if key in grid:
            raise InputError(f"{path}: random.{key}: is also in [grid]")
        if (not isinstance(bounds, list) or len(bounds) != 2
                or any(isinstance(b, bool) or not isinstance(b, (int, float)) or not math.isfinite(b) for b in bounds)
                or bounds[0] > bounds[1]):
            raise InputError(f"{path}: random.{key}: must be [low, high], two finite numbers, low <= high, got {bounds!r}")
    sensor_table = data.get("sensor")
    if sensor_table is not None and not isinstance(sensor_table, dict):
        raise InputError(f"{path}: sensor: must be a table")
    if any(k.startswith("sensor.") for k in (*grid, *rand)) and sensor_table is None:
        sensor_table = {}

    total = math.prod(len(v) for v in grid.values()) * count
    if total > MAX_ITEMS:
        raise InputError(f"{path}: grid: {total} items; at most {MAX_ITEMS}")

    base_dict = base_scene.to_dict()
    base_dict.pop("paper", None)  # an item varies the scene: it is not the paper's figure
    if "resolution_px" in overrides:
        base_dict["camera"]["resolution_px"] = list(overrides["resolution_px"])
    if "samples" in overrides:
        base_dict["render"]["samples"] = overrides["samples"]
    if "regions" in overrides:
        base_dict["render"]["regions"] = overrides["regions"]

    width = max(4, len(str(total - 1)))
    draws = np.random.default_rng([seed, 0x5EED])
    items = []
    points = list(itertools.product(*grid.values())) if grid else [()]
    for point in points:
        for _ in range(count):
            index = len(items)
            varied = dict(zip(grid, point))
            for key, (lo, hi) in rand.items():
                varied[key] = float(lo + (hi - lo) * draws.random())
            items.append(_resolve_item(path, index, f"{index:0{width}d}", seed, base_dict, sensor_table, varied,
                                       base_scene.camera.resolution_px))
    sweep = Sweep(path, base, base_path, seed, overrides, dict(grid), count, rand,
                  None if sensor_table is None else dict(sensor_table), tuple(items), title)
    digest = _digest({"base": sweep.base, "seed": seed, "items": [(i.id, i.digest) for i in items]})
    return Sweep(**{**sweep.__dict__, "digest": digest})


def render_seed(seed: int, index: int) -> int:
    """Each item's Cycles seed, drawn from the sweep's seed and the item's index."""
    return int(np.random.default_rng([seed, index, 0xC7C1E5]).integers(0, 2**31 - 1))


def _resolve_item(path: Path, index: int, item_id: str, seed: int, base: dict[str, Any],
                  sensor_table: dict[str, Any] | None, varied: dict[str, Any],
                  base_frame: tuple[int, int] | None = None) -> Item:
    """One item, validated; in a frame other than the base scene's (``base_frame``) the targets that fall
    outside it are not photographed (``optics.checks.fit_frame``)."""
    where = f"{path}: item {item_id}"
    data = copy.deepcopy(base)
    data["render"]["seed"] = render_seed(seed, index)
    sensor_values = dict(sensor_table or {})
    for key, value in varied.items():
        table, name = key.split(".")
        if table == "sensor":
            sensor_values[name] = value
            continue
        if table not in data:
            raise InputError(f"{where}: {key}: the base scene has no [{table}] table")
        if name == "resolution_px" and table == "camera":
            value = list(value) if isinstance(value, list) else value
        data[table][name] = value
        if table == "prism" and name == "apex_deg":
            data[table].pop("power_prism_dioptres", None)
        if table == "prism" and name == "power_prism_dioptres":
            data[table].pop("apex_deg", None)
    scene = reader.from_dict(data, where)
    w, h = scene.camera.resolution_px
    if w * h > MAX_PIXELS:
        raise InputError(f"{where}: camera.resolution_px: {w}x{h} px; at most {MAX_PIXELS} pixels per exposure")
    if base_frame is not None and list(scene.camera.resolution_px) != list(base_frame):  # a frame the sweep chose: what falls outside is left out
        scene = fit_frame(scene, "resolution_px")
    trace.check_scene(scene)
    sensor = None
    if sensor_table is not None:
        sensor = parse_sensor(sensor_values, f"{where}: ").to_dict()
    resolved = scene.to_dict()
    return Item(index, item_id, varied, resolved, sensor, _digest({"scene": resolved, "sensor": sensor}))


# --------------------------------------------------------------------------- one item, on a worker


def render_item(task: dict[str, Any]) -> dict[str, Any]:
    """The Dask task: render one item into a staging folder and rename it into ``items/<id>/``.

    Imports the renderer here (a worker process imports bpy once, at its first item).
    """
    start, cpu0 = time.perf_counter(), time.process_time()
    out = Path(task["out"])
    item_id = task["id"]
    final = out / ITEMS_DIR / item_id
    if (final / ITEM_JSON).is_file():
        return {"id": item_id, "status": "done", "skipped": True}
    if "bpy" not in sys.modules:  # a client that imported bpy passed Blender's script folders on in sys.path
        sys.path[:] = [p for p in sys.path if not _blender_scripts_dir(p)]
    from ..blender.render import render_exposures  # lazy: only workers import bpy

    threads = _worker_threads(task.get("workers_per_host") or {})
    tag = f"{item_id}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    staging = out / STAGING_DIR / tag  # the renderer makes it; nothing else is in it before
    scene_file = out / STAGING_DIR / f"{tag}.toml"
    try:
        scene_dict = copy.deepcopy(task["scene"])
        scene_dict["render"]["threads"] = threads
        toml = reader.dumps_toml(reader.from_dict(scene_dict, str(scene_file)))
        write_text(scene_file, toml)
        with contextlib.redirect_stderr(io.StringIO()):
            render_exposures(scene_file, out_dir=staging)
        write_text(staging / ITEM_SCENE, toml)
        scene = reader.from_dict(task["scene"], f"{ITEMS_DIR}/{item_id}/{render_folder.SCENE_FILE}")
        write_text(staging / TRUTH_CSV, truth_csv(scene))
        sensor = Sensor(**{k: v for k, v in task["sensor"].items() if k in Sensor.__dataclass_fields__}) \
            if task["sensor"] else None
        if sensor is not None:
            write_sensor_images(staging, scene, sensor, task["seed"], task["index"])
        record = json.loads((staging / render_folder.SCENE_FILE).read_text(encoding="utf-8"))
        record["scene_file"] = f"{ITEMS_DIR}/{item_id}/{ITEM_SCENE}"
        record["sensor"] = task["sensor"]
        record["sweep_item"] = {"id": item_id, "index": task["index"], "varied": task["varied"],
                                "digest": task["digest"]}
        write_text(staging / render_folder.SCENE_FILE, json.dumps(record, indent=2) + "\n")
        analysis = {"exr": _analysis_errors(staging, "exr")}
        if sensor is not None:
            analysis["png"] = _analysis_errors(staging, "png")
        import resource
        result = {
            "format": ITEM_FORMAT,
            "id": item_id,
            "index": task["index"],
            "digest": task["digest"],
            "varied": task["varied"],
            "render_seed": task["scene"]["render"]["seed"],
            "sensor": task["sensor"],
            "status": "done",
            "seconds": time.perf_counter() - start,
            "cpu_seconds_worker_process": time.process_time() - cpu0,
            "render_cpu_seconds": sum(e["cpu_seconds"] for e in record["exposures"].values()),
            "cycles_threads": threads,
            "worker_pid": os.getpid(),
            "worker_max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            "blender": record["versions"]["blender"],  # as the renderer recorded it in scene.json
            "analysis": analysis,
        }
        write_text(staging / ITEM_JSON, json.dumps(result, indent=2) + "\n")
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


def truth_csv(scene: model.Scene) -> str:
    """``truth.csv``: the exact trace's point and centroid truth of every target, both exposures; a plain
    CSV (its header first: pandas and spreadsheets read it as it is), OpenCV px as ``sweep.json`` states."""
    return truth_table(scene).to_csv()


def read_truth_csv(path: Path) -> list[dict[str, Any]]:
    """Rows of a ``truth.csv``, numbers as floats (a ``#`` line of an older sweep's file skipped)."""
    lines = [line for line in path.read_text(encoding="utf-8").splitlines() if not line.startswith("#")]
    rows = []
    for row in csv.DictReader(lines):
        rows.append({k: (v if k in ("label", "semidiagonal") else float(v)) for k, v in row.items()})
    return rows


def write_sensor_images(folder: Path, scene: model.Scene, sensor: Sensor, seed: int, index: int) -> None:
    """``before.png``, ``after.png``: the sensor model applied to the EXRs of ``folder``."""
    from ..analysis.inputs import read_exposure
    from ..imaging.sensor import exposure_rng, expose, png_bytes

    for k, (exposure, name) in enumerate(render_folder.EXPOSURE_FILES.items()):
        image = read_exposure(folder / name, exposure).image
        dn = expose(image, scene.render.backlight_strength, sensor, scene.camera.pixel_pitch_mm,
                    exposure_rng(seed, index, k))
        write_bytes(folder / f"{exposure}.png", png_bytes(dn))


def _analysis_errors(folder: Path, images: str) -> dict[str, Any]:
    """The analyzer's error against the centroid truth (or why it failed)."""
    from ..analysis.inputs import load_render_folder
    from ..analysis.measure import analyze

    try:
        analysis = analyze(load_render_folder(folder, images=images))
    except Exception as exc:  # the analyzer's verdict is recorded; the item's images and truth stand
        return {"error": f"{images} analysis: {exc}"}
    b, a = analysis.error("before"), analysis.error("after")
    return {"rms_before_px": b.rms_px, "rms_after_px": a.rms_px, "worst_px": max(b.worst_px, a.worst_px),
            "found_before": b.count, "found_after": a.count, "targets": len(analysis.targets)}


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


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    fh = open(out / LOCK_FILE, "a+")
    try:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError(f"{out}: another prismlab sweep is running on this folder") from None
        yield
    finally:
        fh.close()


def done_items(out: Path, sweep: Sweep) -> set[str]:
    """Items whose folder is complete and was made from the same resolved item."""
    done = set()
    for item in sweep.items:
        path = out / ITEMS_DIR / item.id / ITEM_JSON
        try:
            if json.loads(path.read_text(encoding="utf-8")).get("digest") == item.digest:
                done.add(item.id)
        except (OSError, json.JSONDecodeError):
            pass
    return done


def check_out(out: Path, sweep: Sweep, force: bool) -> None:
    """Refuse a file, a non-empty folder that is not a sweep's, or another sweep's folder without ``force``."""
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: the output path exists and is not a folder")
    if not out.is_dir() or force:
        return
    previous = out / SWEEP_JSON
    if previous.is_file():
        try:
            old = json.loads(previous.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            old = {}
        if old.get("sweep", {}).get("digest") != sweep.digest:
            raise InputError(f"{previous}: {out} holds another sweep ({old.get('sweep', {}).get('sweep_file', '?')}); "
                             "use --force to replace its items")
    elif any(p.name != LOCK_FILE for p in out.iterdir()):
        raise InputError(f"{out}: the output folder is not empty and holds no sweep; use --force to write into it")


DASHBOARD_ADDRESS = "127.0.0.1:8787"

MANIFEST_TAIL = ("render_seed", "rms_before_px", "rms_after_px", "worst_px",
                 "png_rms_before_px", "png_rms_after_px", "png_worst_px", "error")


def manifest_csv(out: Path, sweep: Sweep, failed: dict[str, str]) -> str:
    """``manifest.csv``: one row per item, read from the item folders."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(("id", "status", "seconds", *sweep.varied_keys, *MANIFEST_TAIL))
    for item in sweep.items:
        info: dict[str, Any] = {}
        try:
            info = json.loads((out / ITEMS_DIR / item.id / ITEM_JSON).read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            pass
        if info.get("digest") != item.digest:
            info = {}
        status = "done" if info else ("failed" if item.id in failed else "pending")
        a = info.get("analysis", {})
        exr, png = a.get("exr", {}), a.get("png", {})
        error = failed.get(item.id, "") or exr.get("error", "") or png.get("error", "")

        def cell(v: Any) -> str:
            return "" if v is None else (repr(v) if isinstance(v, float) else str(v))

        writer.writerow((item.id, status, cell(round(info["seconds"], 3)) if info else "",
                         *(cell(item.varied[k]) for k in sweep.varied_keys),
                         item.scene["render"]["seed"],
                         cell(exr.get("rms_before_px")), cell(exr.get("rms_after_px")), cell(exr.get("worst_px")),
                         cell(png.get("rms_before_px")), cell(png.get("rms_after_px")), cell(png.get("worst_px")),
                         error.splitlines()[0] if error else ""))
    return buf.getvalue()


def _client(workers: int | None, scheduler: str | None):
    """A Dask client: a local cluster of ``workers`` processes, one thread each, or an existing scheduler."""
    import logging

    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"--scheduler: cannot reach {scheduler} ({exc})") from None
    # the dashboard on this machine only (port 8787, or a free one when that is taken); it needs bokeh
    cluster = LocalCluster(n_workers=workers or 1, threads_per_worker=1, processes=True,
                           dashboard_address=DASHBOARD_ADDRESS, silence_logs=logging.ERROR)
    return Client(cluster)


def dashboard_link(client) -> str | None:
    """The address of the Dask dashboard of ``client``'s scheduler; None when it serves none (no bokeh there)."""
    try:
        return client.dashboard_link or None
    except (KeyError, AttributeError):
        return None


def run_sweep(sweep_path: str | Path, out_dir: str | Path, workers: int | None = None,
              scheduler: str | None = None, force: bool = False,
              progress: Callback = silent) -> SweepRun:
    """``prismlab sweep``: validate every item, then render what is missing on the Dask cluster.

    ``progress`` is called back with lines (the items to render, the dashboard's address) and a ``Step``
    of ``sweep`` per item finished."""
    if workers is not None and scheduler:
        raise InputError("--workers and --scheduler: give one of them")
    if workers is not None and not 1 <= workers <= 256:
        raise InputError(f"--workers: must be in [1, 256], got {workers}")
    sweep = load_sweep(sweep_path)
    out = Path(out_dir)
    check_out(out, sweep, force)
    out.mkdir(parents=True, exist_ok=True)
    with _locked(out):
        shutil.rmtree(out / STAGING_DIR, ignore_errors=True)  # items in flight when a run was killed
        done = done_items(out, sweep)
        if (out / ITEMS_DIR).is_dir():  # with --force: items of another sweep or of another resolved item
            for folder in (out / ITEMS_DIR).iterdir():
                if folder.name not in done:
                    trash = out / STAGING_DIR / f"old-{folder.name}-{uuid.uuid4().hex[:8]}"
                    trash.parent.mkdir(parents=True, exist_ok=True)
                    os.rename(folder, trash)
            shutil.rmtree(out / STAGING_DIR, ignore_errors=True)
        record = {"format": SWEEP_FORMAT, "pixel_convention": PIXEL_CONVENTION, "sweep": sweep.to_dict(),
                  "versions": _versions(), "machine": _machine(),
                  "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
        write_text(out / SWEEP_JSON, json.dumps(record, indent=2) + "\n")
        failed: dict[str, str] = {}
        write_text(out / MANIFEST, manifest_csv(out, sweep, failed))
        todo = [item for item in sweep.items if item.id not in done]
        rendered: list[str] = []
        start = time.perf_counter()
        say = progress
        say(f"sweep: {len(done)}/{len(sweep.items)} done, {len(todo)} to render")
        if todo:
            _render_all(out, sweep, todo, workers, scheduler, done, rendered, failed, start, say)
        write_text(out / MANIFEST, manifest_csv(out, sweep, failed))
        return SweepRun(out, len(sweep.items), len(sweep.items) - len(todo), rendered, failed,
                        time.perf_counter() - start)


def _render_all(out: Path, sweep: Sweep, todo: list[Item], workers: int | None, scheduler: str | None,
                done: set[str], rendered: list[str], failed: dict[str, str], start: float,
                say: Callback) -> None:
    from distributed import as_completed

    client = _client(workers, scheduler)
    try:
        link = dashboard_link(client)
        say(f"dashboard: {link}" if link else "dashboard: none (the scheduler serves none: bokeh is not installed there)")
        per_host: dict[str, int] = {}
        for info in client.scheduler_info()["workers"].values():
            per_host[info["host"]] = per_host.get(info["host"], 0) + 1
        futures = {}
        for item in todo:
            task = {"out": str(out.resolve()), "id": item.id, "index": item.index, "digest": item.digest,
                    "varied": item.varied, "scene": item.scene, "sensor": item.sensor, "seed": sweep.seed,
                    "workers_per_host": per_host}
            fut = client.submit(render_item, task, key=f"prismlab-item-{item.id}-{item.digest[:12]}",
                                pure=False)
            futures[fut] = item.id
        for fut in as_completed(list(futures)):
            item_id = futures[fut]
            try:
                result = fut.result()
                if not result.get("skipped"):
                    rendered.append(item_id)
                done.add(item_id)
            except Exception as exc:  # a failed item is reported, the others go on
                failed[item_id] = f"{type(exc).__name__}: {exc}"
            write_text(out / MANIFEST, manifest_csv(out, sweep, failed))
            hours = (time.perf_counter() - start) / 3600.0
            rate = len(rendered) / hours if hours > 0 else 0.0
            say(Step("sweep", len(done), len(sweep.items), "done", f"{len(failed)} failed, {rate:.1f} items/h"))
    finally:
        cluster = getattr(client, "cluster", None)
        client.close()
        if cluster is not None:
            cluster.close()
