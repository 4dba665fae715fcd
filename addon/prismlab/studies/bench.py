"""``prismlab bench``: accuracy of the Cycles exposures per CPU-second.

For each scene file and sample count the two exposures are rendered into a
temporary folder by the blender layer (``render_exposures``), measured by the
analysis layer (``analyze_folder``: centroid error against the exact trace's
centroid truth) and timed: CPU seconds of this process (``getrusage``
user + sys; Cycles renders on threads inside it) and wall seconds of each
exposure's Cycles render, as the blender layer records them in ``scene.json``.
Repeats use seeds ``[render] seed + repeat``; every figure is a median over
the repeats, and the ratios compare runs of one bench run.  With ``regions``
every configuration is rendered twice, full frame and as a region render
(``[render] regions``), so that one run compares the two.
Definitions: ``DEFINITIONS`` below and ``docs/bench.md``.
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import platform
import statistics
import tempfile
import time
from collections import Counter
from dataclasses import asdict
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Sequence

from .. import __version__
from ..outputs.atomic import write_text
from ..outputs.commit import check_out_dir
from ..optics.checks import resolve_scene
from ..scene.frames import PIXEL_CONVENTION
from ..scene.errors import InputError
from ..outputs.tables import Table
from ..render_folder import EXPOSURES
from .runs import Run, measure_render

FORMAT = "prismlab-bench/1"
TARGET_RMS_PX = 0.01

DEFINITIONS = {
    "cpu_s": "CPU seconds (user + sys, all threads) of the process during this exposure's Cycles render, "
             "as the blender layer records it in scene.json (exposures.<name>.cpu_seconds)",
    "wall_s": "wall-clock seconds of the same render (scene.json exposures.<name>.seconds)",
    "rms_px": "RMS over the measured targets of |measured centroid - centroid truth| (px)",
    "worst_px": "largest |measured centroid - centroid truth| (px)",
    "targets": "targets measured in the exposure",
    "pixels": "W x H",
    "cpu_s_per_target": "cpu_s / targets",
    "cpu_s_per_megapixel": "cpu_s / (pixels / 1e6)",
    "precision_per_cpu_s": "1 / (RMS² · CPU-s) = 1 / (rms_px² · cpu_s), px⁻² s⁻¹; "
                           "constant under pure Monte Carlo noise (RMS² ∝ 1/samples ∝ 1/cost)",
    "precision_vs_fewest_samples": "precision_per_cpu_s / the same at the fewest samples of this scene and exposure in this run",
    "samples_for_0.01px": "samples · (rms_px / 0.01)², an extrapolation assuming RMS ∝ samples^-1/2",
    "cpu_s_for_0.01px": "cpu_s · (rms_px / 0.01)², the same extrapolation with CPU-s ∝ samples",
    "cpu_over_wall": "cpu_s / wall_s: cores kept busy (2 = both cores of a 2-core machine)",
    "after_over_before_cpu": "cpu_s of the after exposure / cpu_s of the before exposure, same render",
    "cpu_vs_full": "cpu_s of a region render / cpu_s of the full-frame render of the same scene, samples and "
                   "exposure in this run (null without that counterpart)",
    "rms_exponent": "k of RMS ∝ samples^k, least squares in log-log over this run's sample counts",
    "cpu_exponent": "k of CPU-s ∝ samples^k, the same fit",
}


def _fit_exponent(xs: Sequence[float], ys: Sequence[float]) -> float | None:
    """Slope of log y against log x (least squares); None with fewer than two distinct x."""
    if len(set(xs)) < 2:
        return None
    lx, ly = [math.log(x) for x in xs], [math.log(y) for y in ys]
    mx, my = statistics.fmean(lx), statistics.fmean(ly)
    return sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sum((a - mx) ** 2 for a in lx)


def summarize(runs: Sequence[Run]) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Rows (one per scene, sample count and mode: medians over repeats and figures of merit) and scaling fits."""
    groups: dict[tuple[str, int, bool], list[Run]] = {}
    for run in runs:
        groups.setdefault((run.scene, run.samples, run.regions), []).append(run)
    rows = []
    for (scene, samples, regions), group in groups.items():
        row: dict[str, Any] = {
            "scene": scene, "samples": samples, "regions": regions, "windows": group[0].windows,
            "repeats": len(group), "seeds": [r.seed for r in group],
            "resolution": list(group[0].resolution), "pixels": group[0].pixels,
            "cpu_s": statistics.median(r.cpu_s for r in group),
            "wall_s": statistics.median(r.wall_s for r in group),
            "exposures": {},
        }
        for exposure in EXPOSURES:
            ex = [r.exposures[exposure] for r in group]
            cpu = statistics.median(e.cpu_s for e in ex)
            wall = statistics.median(e.wall_s for e in ex)
            rms = statistics.median(e.rms_px for e in ex)
            targets = min(e.targets for e in ex)
            scale = (rms / TARGET_RMS_PX) ** 2
            row["exposures"][exposure] = {
                "cpu_s": cpu, "wall_s": wall, "rms_px": rms,
                "worst_px": statistics.median(e.worst_px for e in ex), "targets": targets,
                "cpu_s_per_target": cpu / targets,
                "cpu_s_per_megapixel": cpu / (row["pixels"] / 1e6),
                "precision_per_cpu_s": 1.0 / (rms**2 * cpu),
                "samples_for_0.01px": samples * scale,
                "cpu_s_for_0.01px": cpu * scale,
                "cpu_over_wall": cpu / wall,
            }
        row["after_over_before_cpu"] = row["exposures"]["after"]["cpu_s"] / row["exposures"]["before"]["cpu_s"]
        rows.append(row)
    full = {(r["scene"], r["samples"]): r for r in rows if not r["regions"]}
    for r in rows:
        base = full.get((r["scene"], r["samples"])) if r["regions"] else None
        for exposure in EXPOSURES:
            r["exposures"][exposure]["cpu_vs_full"] = (
                r["exposures"][exposure]["cpu_s"] / base["exposures"][exposure]["cpu_s"] if base else None)
    scaling = []
    for scene, regions in dict.fromkeys((r["scene"], r["regions"]) for r in rows):
        mine = sorted((r for r in rows if r["scene"] == scene and r["regions"] == regions), key=lambda r: r["samples"])
        for exposure in EXPOSURES:
            base = mine[0]["exposures"][exposure]["precision_per_cpu_s"]
            for r in mine:
                r["exposures"][exposure]["precision_vs_fewest_samples"] = r["exposures"][exposure]["precision_per_cpu_s"] / base
            samples = [r["samples"] for r in mine]
            scaling.append({
                "scene": scene, "regions": regions, "exposure": exposure,
                "rms_exponent": _fit_exponent(samples, [r["exposures"][exposure]["rms_px"] for r in mine]),
                "cpu_exponent": _fit_exponent(samples, [r["exposures"][exposure]["cpu_s"] for r in mine]),
            })
    return rows, scaling


EXPOSURE_COLUMNS = (
    ("CPU s", "cpu_s"), ("wall s", "wall_s"), ("CPU/wall", "cpu_over_wall"),
    ("RMS px", "rms_px"), ("worst px", "worst_px"),
    ("CPU s / target", "cpu_s_per_target"), ("CPU s / MP", "cpu_s_per_megapixel"),
    ("1/(RMS²·CPU s)", "precision_per_cpu_s"), ("vs fewest samples", "precision_vs_fewest_samples"),
    ("samples for 0.01 px", "samples_for_0.01px"), ("CPU s for 0.01 px", "cpu_s_for_0.01px"),
    ("CPU s vs full", "cpu_vs_full"),
)
EXPOSURE_DIGITS = {
    "CPU s": 2, "wall s": 2, "CPU/wall": 2, "RMS px": 4, "worst px": 4, "CPU s / target": 4,
    "CPU s / MP": 3, "1/(RMS²·CPU s)": 1, "vs fewest samples": 2, "samples for 0.01 px": 0, "CPU s for 0.01 px": 1,
    "CPU s vs full": 3,
}


def exposure_table(rows: Sequence[dict[str, Any]], exposure: str) -> Table:
    """One row per scene and sample count for one exposure: medians and figures of merit."""
    out = []
    for r in rows:
        e = r["exposures"][exposure]
        out.append((Path(r["scene"]).name, _mode(r), r["samples"], r["pixels"], e["targets"],
                    *(e[key] for _, key in EXPOSURE_COLUMNS)))
    columns = ("scene", "mode", "samples", "pixels", "targets", *(name for name, _ in EXPOSURE_COLUMNS))
    return Table(columns, tuple(out), title=f"{exposure} exposure", digits=EXPOSURE_DIGITS)


def _mode(row: dict[str, Any]) -> str:
    """'full', or 'regions (before windows / after windows)'."""
    if not row["regions"]:
        return "full"
    return f"regions ({row['windows']['before']} / {row['windows']['after']} windows)"


def ratio_table(rows: Sequence[dict[str, Any]]) -> Table:
    """Per render: CPU s of both exposures and the cost of the prism (after / before)."""
    return Table(
        ("scene", "mode", "samples", "CPU s, whole render", "wall s, whole render", "after / before CPU s"),
        tuple((Path(r["scene"]).name, _mode(r), r["samples"], r["cpu_s"], r["wall_s"], r["after_over_before_cpu"])
              for r in rows),
        title="whole render", digits={"CPU s, whole render": 2, "wall s, whole render": 2, "after / before CPU s": 2},
    )


def scaling_table(scaling: Sequence[dict[str, Any]]) -> Table:
    """Fitted exponents of RMS and CPU-s against samples (pure Monte Carlo: -0.5 and 1)."""
    return Table(
        ("scene", "mode", "exposure", "RMS ∝ samples^k", "CPU s ∝ samples^k"),
        tuple((Path(s["scene"]).name, "regions" if s["regions"] else "full", s["exposure"], s["rms_exponent"],
               s["cpu_exponent"]) for s in scaling),
        title="scaling over this run's sample counts (log-log least squares)",
        digits={"RMS ∝ samples^k": 2, "CPU s ∝ samples^k": 2},
    )


PEER_NOTES = (
    "prismlab: region rendering at the samples given, the windows sampled adaptively and every edge pixel that "
    "stopped early rendered again with all samples (bit-identical to the full frame inside the windows); "
    "prismlab_plain: the same with every window pixel at all samples (0 pixels differing from prismlab); "
    "prismlab_adaptive: adaptive sampling only, which stops the pixels whose "
    "samples agree (not bit-identical: see the centroid change against prismlab, same seed); floor: Cycles over the full frame at 1 sample per pixel; "
    "postwarp_*: prismlab's own before exposure warped into the after view through the exact trace's mapping "
    "with cv2.remap (linear, Lanczos4), or averaged over 4 x 4 INTER_LINEAR points per pixel (area).",
    "CPU s and wall s: both exposures (a post-warp: the before render, tracing the map, the remap). "
    "RMS px: the larger of the two exposures' RMS; worst px: the largest error of either, against centroid truth.",
)


def peers_table(peers: Sequence[dict[str, Any]]) -> Table:
    """One row per peer: seconds of both exposures and errors per exposure."""
    rows = []
    base = next((p["cpu_s"] for p in peers if p["name"] == "floor"), None)
    for p in peers:
        b, a = p["exposures"]["before"], p["exposures"]["after"]
        change = p.get("centroid_change_max_px")
        differing = p.get("pixels_differing")
        rows.append((p["name"], p["cpu_s"], p["cpu_s"] / base if base else None, p["wall_s"], p["rms_px"],
                     p["worst_px"], b["rms_px"], a["rms_px"], b["cpu_s"], a["cpu_s"], p.get("map_cpu_s"),
                     max((v for v in change.values() if v is not None), default=None) if change else None,
                     sum(differing.values()) if differing else None))
    return Table(
        ("peer", "CPU s", "CPU s vs floor", "wall s", "RMS px", "worst px", "before RMS px", "after RMS px",
         "before CPU s", "after CPU s", "of which map CPU s", "centroid change vs prismlab, max px",
         "pixels differing from prismlab"),
        tuple(rows), title="peers: the same scene rendered or warped by each method, this run",
        digits={"CPU s": 2, "CPU s vs floor": 2, "wall s": 2, "RMS px": 4, "worst px": 4, "before RMS px": 4,
                "after RMS px": 4, "before CPU s": 2, "after CPU s": 2, "of which map CPU s": 2,
                "centroid change vs prismlab, max px": 5},
        notes=PEER_NOTES,
    )


def machine_facts() -> dict[str, Any]:
    """Cores, CPU model, platform and load: the machine the seconds were measured on."""
    model = ""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    return {
        "cores": os.cpu_count(),
        "usable_cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "cpu_model": model,
        "platform": platform.platform(),
        "python": platform.python_version(),
    }


def bench_markdown(data: dict[str, Any]) -> str:
    """bench.md: facts, the definitions, and the tables (the fitted exponents with two sample counts or more)."""
    m = data["machine"]
    lines = [
        "# prismlab bench",
        "",
        f"{data['date']}; prismlab {data['versions']['prismlab']}, Blender {data['versions']['blender']}; "
        f"{m['cores']} cores ({m['usable_cores']} usable) {m['cpu_model']}; {m['platform']}; "
        f"load average (1 min) {data['load_average_1min']['start']:.2f} at the start, "
        f"{data['load_average_1min']['end']:.2f} at the end; {data['seconds']:.0f} s in all.",
        "",
        f"Medians over {data['settings']['repeats']} repeat(s) (seeds [render] seed + repeat). Errors are "
        "measured centroids against the exact trace's centroid truth. Figures of merit:",
        "",
    ]
    lines += [f"- `{name}`: {text}" for name, text in DEFINITIONS.items()]
    lines.append("")
    tables = [exposure_table(data["rows"], e) for e in EXPOSURES]
    tables.append(ratio_table(data["rows"]))
    if any(s["rms_exponent"] is not None for s in data["scaling"]):
        tables.append(scaling_table(data["scaling"]))
    if data.get("peers"):
        tables.append(peers_table(data["peers"]))
    return "\n".join(lines) + "\n" + "\n".join(t.to_markdown() for t in tables)


def run_bench(scenes: Sequence[str], samples: Sequence[int], resolution: tuple[int, int] | None,
              repeats: int, out_dir: Path, force: bool, regions: bool = False, peers: bool = False,
              progress: Callable[[str], None] = lambda line: None) -> str:
    """``prismlab bench``: render, measure and time every scene at every sample count (with ``regions``:
    both full frame and as a region render; with ``peers``: prismlab against the floor and the post-warp,
    ``prismlab.studies.peers``); write bench.json, bench.md and return bench.md's text; a line to ``progress``
    after every render."""
    # a scene file is the same under two names (a.toml, ./a.toml)
    for name, values, key in (("scene", scenes, lambda v: Path(v).resolve()), ("--samples", samples, int)):
        counts = Counter(map(key, values))
        doubled = sorted({str(v) for v in values if counts[key(v)] > 1})
        if doubled:
            raise InputError(f"{name}: given more than once: {', '.join(doubled)}")
    if repeats < 1:
        raise InputError(f"--repeats: must be >= 1, got {repeats}")
    if peers and (len(scenes) != 1 or len(samples) != 1 or repeats != 1 or regions):
        raise InputError("--peers: takes one scene and one sample count, without --repeats or --regions")
    out = Path(out_dir)
    check_out_dir(out, force)
    base_seed = {}
    for scene in scenes:
        for n in samples:
            base_seed[scene] = resolve_scene(scene, n, resolution).render.seed

    started = time.perf_counter()
    load_start = os.getloadavg()[0]
    date = datetime.now(timezone.utc).isoformat(timespec="seconds")
    modes: tuple[bool | None, ...] = (False, True) if regions else (None,)
    total = repeats * len(scenes) * len(samples) * len(modes)
    runs: list[Run] = []
    peer_rows = None
    with tempfile.TemporaryDirectory(prefix="prismlab-bench-") as tmp:
        if peers:
            from .peers import measure_peers

            runs, peer_rows = measure_peers(scenes[0], samples[0], base_seed[scenes[0]], resolution, Path(tmp))
            for p in peer_rows:
                progress(f"bench peer {p['name']}: {p['cpu_s']:.2f} CPU s, RMS {p['rms_px']:.4f} px, "
                         f"worst {p['worst_px']:.4f} px")
        for repeat in range(0 if peers else repeats):
            for scene in scenes:
                for n, mode in ((n, mode) for n in sorted(samples) for mode in modes):
                    seed = base_seed[scene] + repeat
                    run = measure_render(scene, n, seed, repeat, resolution, Path(tmp) / f"render-{len(runs)}", mode)
                    runs.append(run)
                    b, a = run.exposures["before"], run.exposures["after"]
                    progress(f"bench {len(runs)}/{total}: {scene} {n} samples seed {seed}"
                             f"{', regions' if run.regions else ''}: "
                             f"before {b.cpu_s:.2f} CPU s, RMS {b.rms_px:.4f} px; "
                             f"after {a.cpu_s:.2f} CPU s, RMS {a.rms_px:.4f} px")
    rows, scaling = summarize(runs)
    data = {
        "format": FORMAT,
        "pixel_convention": PIXEL_CONVENTION,
        "date": date,
        "versions": {"prismlab": __version__, "blender": runs[0].blender},
        "machine": machine_facts(),
        "cycles_threads": sorted({r.threads for r in runs}),
        "load_average_1min": {"start": load_start, "end": os.getloadavg()[0]},
        "seconds": time.perf_counter() - started,
        "settings": {"scenes": list(scenes), "samples": sorted(samples),
                     "resolution": list(resolution) if resolution else None, "repeats": repeats,
                     "regions_compared": regions,
                     "target_rms_px": TARGET_RMS_PX},
        "definitions": DEFINITIONS,
        "rows": rows,
        "scaling": scaling,
        "runs": [asdict(r) for r in runs],
    }
    if peer_rows is not None:
        data["peers"] = peer_rows
        data["settings"]["peers"] = True
    markdown = bench_markdown(data)
    write_text(out / "bench.json", json.dumps(data, indent=2, ensure_ascii=False) + "\n")
    write_text(out / "bench.md", markdown)
    return markdown
