"""What Dask's statistical profiler costs a sweep item: items rendered in a one-worker local cluster, with the
worker's profiler on (Dask's default: the task thread's stack sampled every 10 ms) and off (``prismlab sweep``'s
local cluster, ``studies.sweep.LOCAL_CLUSTER_CONFIG``), alternately; prints each item's CPU seconds by stage.

    python scripts/dask_profiler_cost.py sweeps/throughput.toml --out /tmp/profiler --items 4 [--rounds 2]

The worker's first item (its bpy import, its session's start) is left out of the medians.  CPU seconds barely
move with the machine's load: read them, not the wall seconds.
"""
from __future__ import annotations

import argparse
import logging
import os
import shutil
import statistics
import sys
from pathlib import Path

import dask
from distributed import Client, LocalCluster

from prismlab.studies.sweep import LOCAL_CLUSTER_CONFIG, item_task, load_sweep
from prismlab.studies.sweep_folder import ITEMS_DIR, STAGING_DIR
from prismlab.studies.sweep_worker import STAGES, render_item


def _remove_sweep(out: Path) -> None:
    """Remove ``out`` before a fresh run, only if it is missing, empty or a sweep's folder (it holds items/)."""
    if out.exists() and any(out.iterdir()) and not (out / ITEMS_DIR).is_dir():
        raise SystemExit(f"{out}: not a sweep's folder; not removing it (give an empty or new --out)")
    shutil.rmtree(out, ignore_errors=True)


def measured_item(task: dict) -> dict:
    """``render_item`` and the CPU seconds of the task's own thread beside the whole process's (``others``: the
    worker's event loop, its profiler, Cycles' threads)."""
    import time

    start = time.thread_time()
    result = render_item(task)
    return {**result, "task_thread_cpu_s": time.thread_time() - start}


def run(sweep, out: Path, items: int, profiler: bool) -> list[dict]:
    """The first ``items`` items of ``sweep`` rendered afresh into ``out`` on one local worker."""
    _remove_sweep(out)
    (out / STAGING_DIR).mkdir(parents=True)
    (out / ITEMS_DIR).mkdir()
    with dask.config.set({**LOCAL_CLUSTER_CONFIG, "distributed.worker.profile.enabled": profiler}):
        cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
    try:
        with Client(cluster) as client:
            return [client.submit(measured_item, item_task(out, sweep, item), pure=False).result()
                    for item in sweep.items[:items]]
    finally:
        cluster.close()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep")
    parser.add_argument("--out", required=True, help="a scratch folder (replaced)")
    parser.add_argument("--items", type=int, default=4, help="how many of the sweep's first items (≥ 2)")
    parser.add_argument("--rounds", type=int, default=2, help="profiler on, then off, this many times")
    args = parser.parse_args()
    sweep = load_sweep(args.sweep)
    print(f"load average {os.getloadavg()[0]:.1f}; median CPU s of items 2..{args.items} by stage")
    print("| profiler | item CPU s | task thread CPU s | " + " | ".join(STAGES[1:]) + " |")
    print("|---" * (len(STAGES) + 2) + "|")
    for _ in range(args.rounds):
        for profiler in (True, False):
            results = run(sweep, Path(args.out), args.items, profiler)[1:]
            med = {s: statistics.median(r["stages"][s]["cpu_s"] for r in results) for s in STAGES[1:]}
            item = statistics.median(r["cpu_seconds_worker_process"] for r in results)
            thread = statistics.median(r["task_thread_cpu_s"] for r in results)
            print(f"| {'on' if profiler else 'off'} | {item:.2f} | {thread:.2f} | " + " | ".join(f"{med[s]:.2f}" for s in STAGES[1:])
                  + " |", flush=True)
    print(f"load average {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
