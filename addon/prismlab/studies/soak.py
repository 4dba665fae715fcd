"""``prismlab soak``: N renders of one scene in one process; resident memory after each, and whether the
pixels repeat bit for bit.

Each render goes through ``render_exposures`` into one scratch folder
(``--force`` each time, so every render also exercises the folder commit).
RSS is the process's resident set (``/proc/self/status`` VmRSS) after the
render; ``growth_mb_per_render`` is the least-squares slope of RSS over the
renders after the first (which loads Blender's caches).  ``soak.json`` and
``soak.md`` go into the output folder.  Docs: ``docs/reliability.md``.
"""
from __future__ import annotations

import hashlib
import json
import os
import resource
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

from .. import __version__
from ..outputs import commit
from ..analysis.inputs import read_exposure
from ..outputs.atomic import write_text
from ..outputs.commit import check_out_dir
from ..outputs.clock import process_cpu_seconds
from ..optics.checks import resolve_scene
from ..render_folder import EXPOSURE_FILES
from ..scene.errors import InputError
from ..outputs.tables import Table

FORMAT = "prismlab-soak/1"
MAX_RENDERS = 10000


def rss_mb() -> float:
    """Resident set size of this process now, MB (falls back to the peak where /proc is absent)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _pixels_digest(folder: Path) -> str:
    h = hashlib.sha256()
    for name, file in EXPOSURE_FILES.items():
        h.update(read_exposure(folder / file, name).image.tobytes())
    return h.hexdigest()


def _slope(xs: list[float], ys: list[float]) -> float | None:
    if len(xs) < 2:
        return None
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx else None


def run_soak(scene: str, renders: int, samples: int | None, resolution: tuple[int, int] | None,
             out_dir: Path, force: bool, progress: Callable[[str], None] = lambda line: None) -> str:
    """Render ``scene`` ``renders`` times in this process; write soak.json and soak.md into ``out_dir`` and
    return soak.md's text; a line to ``progress`` after every render."""
    from ..blender.render import render_exposures  # bpy only when rendering

    if not 2 <= renders <= MAX_RENDERS:
        raise InputError(f"--renders: must be in [2, {MAX_RENDERS}], got {renders}")
    resolved = resolve_scene(scene, samples, resolution)
    out = Path(out_dir)
    check_out_dir(out, force)
    commit.check_writable(out, "soak")
    rows = []
    start_rss = rss_mb()
    load_start = os.getloadavg()[0]
    date = datetime.now(timezone.utc).isoformat(timespec="seconds")
    with tempfile.TemporaryDirectory(prefix="prismlab-soak-") as tmp:
        folder = Path(tmp) / "render"
        for i in range(renders):
            cpu0, t0 = process_cpu_seconds(), time.perf_counter()
            render_exposures(scene, out_dir=folder, force=True, samples=samples, resolution=resolution)
            cpu, wall = process_cpu_seconds() - cpu0, time.perf_counter() - t0
            rows.append({"render": i + 1, "rss_mb": rss_mb(), "cpu_s": cpu, "wall_s": wall,
                         "pixels_sha256": _pixels_digest(folder)})
            progress(f"soak {i + 1}/{renders}: RSS {rows[-1]['rss_mb']:.1f} MB, {cpu:.2f} CPU s")
    later = rows[1:]
    growth = _slope([r["render"] for r in later], [r["rss_mb"] for r in later])
    data = {
        "format": FORMAT,
        "date": date,
        "prismlab_version": __version__,
        "scene": scene,
        "samples": resolved.render.samples,
        "resolution": list(resolved.camera.resolution_px),
        "renders": renders,
        "rss_mb_before_first_render": start_rss,
        "rss_mb_after_first_render": rows[0]["rss_mb"],
        "rss_mb_after_last_render": rows[-1]["rss_mb"],
        "growth_mb_per_render": growth,
        "bit_identical": len({r["pixels_sha256"] for r in rows}) == 1,
        "load_average_1min": {"start": load_start, "end": os.getloadavg()[0]},
        "rows": rows,
    }
    markdown = soak_markdown(data)
    with commit.writing(out, (), "soak") as stage:
        write_text(stage / "soak.json", json.dumps(data, indent=2) + "\n")
        write_text(stage / "soak.md", markdown)
    return markdown


def soak_markdown(data: dict) -> str:
    table = Table(
        ("render", "rss_mb", "cpu_s", "wall_s"),
        tuple((r["render"], r["rss_mb"], r["cpu_s"], r["wall_s"]) for r in data["rows"]),
        title=f"Soak: {data['renders']} renders of {data['scene']} in one process",
        digits={"rss_mb": 1, "cpu_s": 2, "wall_s": 2},
        notes=(f"RSS before the first render {data['rss_mb_before_first_render']:.1f} MB; "
               f"growth after the first render: {_fmt(data['growth_mb_per_render'])} MB per render "
               "(least-squares slope over renders 2..N).",
               f"Pixels bit-identical across renders: {'yes' if data['bit_identical'] else 'NO'}; "
               f"{data['resolution'][0]}x{data['resolution'][1]} px, {data['samples']} samples; "
               f"load average {data['load_average_1min']['start']:.1f} -> {data['load_average_1min']['end']:.1f}."),
    )
    return table.to_markdown()


def _fmt(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.3f}"
