"""Throughput of ``prismlab sweep`` with 1 and 2 local workers, measured in one run (docs/sweeps.md).

    python scripts/sweep_throughput.py sweeps/noise_blur.toml --out renders/sweeps/throughput

Renders the sweep afresh once per worker count (into OUT/workers-N/), then prints a Markdown table:
items, wall seconds, items per hour, the CPU seconds per item (all of it, and Cycles'), the largest worker's peak
memory, and the machine's load average before and after.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import time
from pathlib import Path

from prismlab.studies.sweep import run_sweep
from prismlab.studies.items import ITEM_JSON
from prismlab.studies.sweep_folder import ITEMS_DIR


def measure(sweep: Path, out: Path, workers: int) -> dict:
    shutil.rmtree(out, ignore_errors=True)
    load = os.getloadavg()
    start = time.perf_counter()
    run = run_sweep(sweep, out, workers=workers, progress=lambda line: print(line, file=sys.stderr, flush=True))
    wall = time.perf_counter() - start
    items = [json.loads(p.read_text()) for p in sorted((out / ITEMS_DIR).glob(f"*/{ITEM_JSON}"))]
    return {
        "workers": workers,
        "items": len(run.rendered),
        "failed": len(run.failed),
        "wall_s": wall,
        "items_per_hour": 3600.0 * len(run.rendered) / wall,
        "median_item_s": statistics.median(i["seconds"] for i in items),
        "median_render_cpu_s": statistics.median(i["render_cpu_seconds"] for i in items),
        "median_worker_cpu_s": statistics.median(i["cpu_seconds_worker_process"] for i in items),
        "max_worker_rss_mb": max(i["worker_max_rss_mb"] for i in items),
        "load_before": load,
        "load_after": os.getloadavg(),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep")
    parser.add_argument("--out", default="renders/sweeps/throughput")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    rows = [measure(Path(args.sweep), Path(args.out) / f"workers-{n}", n) for n in args.workers]
    print(f"{args.sweep} on {os.cpu_count()} cores")
    print("| workers | items | wall s | items/hour | median item s | median item CPU s (Cycles) | peak worker RSS MB | load before → after |")
    print("|---:|---:|---:|---:|---:|---:|---:|---|")
    for r in rows:
        print(f"| {r['workers']} | {r['items']} | {r['wall_s']:.0f} | {r['items_per_hour']:.0f} | {r['median_item_s']:.1f} | "
              f"{r['median_worker_cpu_s']:.1f} ({r['median_render_cpu_s']:.1f}) | {r['max_worker_rss_mb']:.0f} | "
              f"{r['load_before'][0]:.1f} → {r['load_after'][0]:.1f} |")
    (Path(args.out) / "throughput.json").write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
