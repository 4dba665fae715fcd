"""The sweep benchmark: ``prismlab sweep`` with 1 and 2 local workers in one run, its cost by stage (docs/bench.md).

    python scripts/sweep_throughput.py sweeps/throughput.toml --out renders/sweeps/throughput [--workers 1 2]
        [--threads N] [--compiled]

Renders the sweep afresh once per worker count (into OUT/workers-N/), each in a fresh Python process of its own
(as a ``prismlab sweep`` run: its start-up and imports in the wall and CPU seconds), then a standalone ``prismlab render`` of
its first item's scene file (its own process, Blender's start-up included); prints Markdown tables and writes
OUT/throughput.json:

* per worker count: items, wall seconds, the seconds to the first item done, items per hour (of the whole run,
  and after each worker's first item: from the workers-th completion to the last, start-up excluded), CPU seconds per item of the whole process tree
  (the process's imports, client, scheduler, nannies, workers: cluster start included), the median item's CPU in its task, the median
  Cycles CPU, their ratios (item / Cycles, item / the standalone render), the largest worker's peak memory,
  the load average before and after;
* per worker count: the median CPU seconds of each stage (the manifest's ``cpu_s_<stage>``, docs/sweeps.md).

``--threads N``: Cycles threads in every worker (``prismlab sweep --threads``; default: the cores over the
workers, so 2 for 1 worker and 1 each for 2 on 2 cores).  ``--compiled``: prismlab's modules compiled first, as
``pip install`` does (in an environment with ``PYTHONDONTWRITEBYTECODE=1`` and an editable install every process
compiles them afresh: ≈ 1.2 CPU s each for the client, every worker and the standalone render).

CPU seconds barely move with the machine's load; wall seconds and items per hour do: read them with the load.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

from prismlab.outputs.progress import Step
from prismlab.studies.sweep import run_sweep
from prismlab.studies.sweep_worker import STAGES
from prismlab.studies.items import ITEM_JSON, ITEM_SCENE
from prismlab.studies.sweep_folder import ITEMS_DIR, MANIFEST


def _remove_sweep(out: Path) -> None:
    """Remove ``out`` before a fresh run, only if it is missing, empty or a sweep's folder (it holds items/)."""
    if out.exists() and any(out.iterdir()) and not (out / ITEMS_DIR).is_dir():
        raise SystemExit(f"{out}: not a sweep's folder; not removing it (give an empty or new --out)")
    shutil.rmtree(out, ignore_errors=True)


def _cpu(who: int) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def measure(sweep: Path, out: Path, workers: int, png_analysis: bool, threads: int | None = None) -> dict:
    """One fresh sweep on ``workers`` local workers: its rate and its costs."""
    _remove_sweep(out)
    load = os.getloadavg()
    finished: list[float] = []  # when each item's completion reached the client

    def progress(line) -> None:
        if isinstance(line, Step) and line.task == "sweep":
            finished.append(time.perf_counter())
        print(line, file=sys.stderr, flush=True)

    start, own, children = time.perf_counter(), _cpu(resource.RUSAGE_SELF), _cpu(resource.RUSAGE_CHILDREN)
    run = run_sweep(sweep, out, workers=workers, progress=progress, png_analysis=png_analysis, threads=threads)
    wall = time.perf_counter() - start
    client_cpu = _cpu(resource.RUSAGE_SELF) - own  # the client and the scheduler (LocalCluster runs it here)
    workers_cpu = _cpu(resource.RUSAGE_CHILDREN) - children  # nannies and workers, reaped when the cluster closed
    items = [json.loads(p.read_text()) for p in sorted((out / ITEMS_DIR).glob(f"*/{ITEM_JSON}"))]
    frame = pd.read_csv(out / MANIFEST, dtype={"id": str})
    n = len(run.rendered)
    return {
        "workers": workers,
        "items": n,
        "failed": len(run.failed),
        "wall_s": wall,
        "items_per_hour": 3600.0 * n / wall,
        # start-up excluded: the items after each worker's first, from the workers-th completion to the last
        "steady_items_per_hour": (3600.0 * (n - workers) / (finished[-1] - finished[workers - 1])
                                  if n > workers and len(finished) >= n else None),
        "first_item_s": finished[0] - start if finished else None,
        "tree_cpu_s": client_cpu + workers_cpu,
        "client_scheduler_cpu_s": client_cpu,
        "workers_cpu_s": workers_cpu,
        "tree_cpu_s_per_item": (client_cpu + workers_cpu) / n,
        "median_item_wall_s": statistics.median(i["seconds"] for i in items),
        "median_item_cpu_s": float(frame["cpu_s"].median()),
        "median_cycles_cpu_s": float(frame["cpu_s_cycles"].median()),
        "median_item_over_cycles": float((frame["cpu_s"] / frame["cpu_s_cycles"]).median()),
        "stages_median_cpu_s": {s: float(frame[f"cpu_s_{s}"].median()) for s in STAGES},
        "stages_median_wall_s": {s: float(frame[f"wall_s_{s}"].median()) for s in STAGES},
        "max_worker_rss_mb": max(i["worker_max_rss_mb"] for i in items),
        "cycles_threads": sorted({i["cycles_threads"] for i in items}),
        "load_before": load,
        "load_after": os.getloadavg(),
        "finished": finished,
        "process_cpu_s": _cpu(resource.RUSAGE_SELF),  # this process's whole CPU, its imports included
    }


def fresh(sweep: str, out: Path, workers: int, png_analysis: bool, threads: int | None) -> dict:
    """``measure`` in a Python process of its own; the wall seconds, the first item's and the CPU seconds of the
    whole process tree from that process's start (its imports, the client, the scheduler, nannies and workers)."""
    load = os.getloadavg()
    cmd = [sys.executable, __file__, sweep, "--out", str(out), "--one", str(workers)]
    cmd += (["--threads", str(threads)] if threads else []) + (["--png-analysis"] if png_analysis else [])
    start, children = time.perf_counter(), _cpu(resource.RUSAGE_CHILDREN)
    done = subprocess.run(cmd, check=True, stdout=subprocess.PIPE, text=True)
    wall, tree = time.perf_counter() - start, _cpu(resource.RUSAGE_CHILDREN) - children
    row = json.loads(done.stdout.strip().splitlines()[-1])
    n = row["items"]
    row.update({"in_sweep_wall_s": row["wall_s"], "wall_s": wall, "items_per_hour": 3600.0 * n / wall,
                "first_item_s": row["finished"][0] - start if row["finished"] else None,  # perf_counter: monotonic
                "tree_cpu_s": tree, "client_scheduler_cpu_s": row["process_cpu_s"],
                "workers_cpu_s": tree - row["process_cpu_s"], "tree_cpu_s_per_item": tree / n, "load_before": load})
    return row


def standalone(scene_toml: Path, out: Path) -> dict:
    """``prismlab render`` of one item's scene file in a process of its own: its CPU seconds (the whole process,
    Blender's start-up included) and wall seconds."""
    load = os.getloadavg()
    start, children = time.perf_counter(), _cpu(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-m", "prismlab", "render", str(scene_toml), "--out", str(out), "--force"],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return {"scene": str(scene_toml), "cpu_s": _cpu(resource.RUSAGE_CHILDREN) - children,
            "wall_s": time.perf_counter() - start, "load_before": load, "load_after": os.getloadavg()}


def tables(rows: list[dict], alone: dict | None) -> str:
    lines = ["| workers | items | wall s | first item s | items/hour | items/hour after each worker's first | "
             "tree CPU s / item (of it client + scheduler) | "
             "median item CPU s | median Cycles CPU s | item / Cycles | item / standalone render | "
             "peak worker RSS MB | load before → after |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        vs = f"{r['median_item_cpu_s'] / alone['cpu_s']:.2f}" if alone else "—"
        steady = f"{r['steady_items_per_hour']:.0f}" if r.get("steady_items_per_hour") else "—"
        first = f"{r['first_item_s']:.1f}" if r.get("first_item_s") is not None else "—"
        lines.append(f"| {r['workers']} | {r['items']} | {r['wall_s']:.0f} | {first} | {r['items_per_hour']:.0f} | {steady} | "
                     f"{r['tree_cpu_s_per_item']:.2f} ({r['client_scheduler_cpu_s'] / r['items']:.2f}) | "
                     f"{r['median_item_cpu_s']:.2f} | {r['median_cycles_cpu_s']:.2f} | "
                     f"{r['median_item_over_cycles']:.2f} | {vs} | {r['max_worker_rss_mb']:.0f} | "
                     f"{r['load_before'][0]:.1f} → {r['load_after'][0]:.1f} |")
    if alone:
        lines += ["", f"standalone `prismlab render` of item 0000: {alone['cpu_s']:.2f} CPU s, {alone['wall_s']:.1f} s "
                  f"wall, load {alone['load_before'][0]:.1f} → {alone['load_after'][0]:.1f}"]
    lines += ["", "| workers | " + " | ".join(STAGES) + " |", "|---:" * (len(STAGES) + 1) + "|"]
    for r in rows:
        lines.append(f"| {r['workers']} | " + " | ".join(f"{r['stages_median_cpu_s'][s]:.2f}" for s in STAGES) + " |")
    if len(rows) == 2 and rows[0]["items_per_hour"]:
        lines += ["", f"{rows[1]['workers']} workers / {rows[0]['workers']}: "
                  f"{rows[1]['items_per_hour'] / rows[0]['items_per_hour']:.2f} × the items per hour"]
        if rows[0].get("steady_items_per_hour") and rows[1].get("steady_items_per_hour"):
            lines[-1] += (f"; {rows[1]['steady_items_per_hour'] / rows[0]['steady_items_per_hour']:.2f} × after each "
                          "worker's first item")
        busy = rows[0]["median_item_cpu_s"] / rows[0]["median_item_wall_s"]
        lines += ["", f"one worker keeps {busy:.2f} cores busy in its items (median item CPU / wall: its Cycles "
                  f"threads {rows[0]['cycles_threads']}); {rows[1]['workers']} workers at the same CPU per item can give "
                  f"at most {rows[1]['workers'] / busy:.2f} × its items per hour"]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep")
    parser.add_argument("--out", default="renders/sweeps/throughput")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--png-analysis", action="store_true", help="as prismlab sweep --png-analysis")
    parser.add_argument("--no-standalone", action="store_true", help="skip the standalone render")
    parser.add_argument("--threads", type=int, help="Cycles threads in every worker (default: cores / workers)")
    parser.add_argument("--compiled", action="store_true", help="compile prismlab's modules first (as pip install)")
    parser.add_argument("--one", type=int, help=argparse.SUPPRESS)  # one worker count, in this process: a JSON row
    args = parser.parse_args()
    out = Path(args.out)
    if args.one:
        print(json.dumps(measure(Path(args.sweep), out, args.one, args.png_analysis, args.threads)))
        return 0
    if args.compiled:
        import compileall

        import prismlab

        compileall.compile_dir(Path(prismlab.__file__).parent, quiet=1)
    rows = [fresh(args.sweep, out / f"workers-{n}", n, args.png_analysis, args.threads) for n in args.workers]
    alone = None if args.no_standalone else standalone(
        out / f"workers-{args.workers[0]}" / ITEMS_DIR / "0000" / ITEM_SCENE, out / "standalone")
    text = tables(rows, alone)
    print(f"{args.sweep} on {os.cpu_count()} cores, Cycles threads {args.threads or 'cores / workers'}"
          f"{', modules compiled' if args.compiled else ''}\n\n{text}")
    (out / "throughput.json").write_text(json.dumps({"rows": rows, "standalone": alone, "threads": args.threads,
                                                     "compiled": args.compiled}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
