"""Where a sweep item's time goes: render items of a sweep in this process (no Dask), one after another, and
print each item's seconds by stage (``item.json``'s ``stages``, docs/sweeps.md) and, with ``--profile``, the
functions that took most CPU (cProfile, cumulative) over all of them.

    python scripts/profile_item.py sweeps/throughput.toml --out /tmp/profile --items 3 [--profile 25]
"""
from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import shutil
import sys
from pathlib import Path

from prismlab.studies.sweep import item_task, load_sweep
from prismlab.studies.sweep_worker import STAGES, render_item
from prismlab.studies.sweep_folder import ITEMS_DIR, STAGING_DIR


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep")
    parser.add_argument("--out", required=True, help="a scratch folder (replaced)")
    parser.add_argument("--items", type=int, default=2, help="how many of the sweep's first items")
    parser.add_argument("--profile", type=int, default=0, help="print this many functions of cProfile's report")
    args = parser.parse_args()
    sweep = load_sweep(args.sweep)
    out = Path(args.out)
    shutil.rmtree(out, ignore_errors=True)
    (out / STAGING_DIR).mkdir(parents=True)
    (out / ITEMS_DIR).mkdir()
    profiler = cProfile.Profile() if args.profile else None
    print(f"load average {os.getloadavg()[0]:.1f}; CPU s by stage (wall s)")
    print("| item | " + " | ".join(STAGES) + " | item CPU s |")
    print("|---" * (len(STAGES) + 2) + "|")
    for item in sweep.items[:args.items]:
        if profiler:
            profiler.enable()
        result = render_item(item_task(out, sweep, item))
        if profiler:
            profiler.disable()
        st = result["stages"]
        print(f"| {item.id} | " + " | ".join(f"{st[s]['cpu_s']:.2f}" + (f" ({st[s]['wall_s']:.2f})" if st[s]["wall_s"]
                                                                          is not None else "") for s in STAGES)
              + f" | {result['cpu_seconds_worker_process']:.2f} |")
    print(f"load average {os.getloadavg()[0]:.1f}")
    if profiler:
        pstats.Stats(profiler, stream=sys.stdout).sort_stats("cumulative").print_stats(args.profile)
    return 0


if __name__ == "__main__":
    sys.exit(main())
