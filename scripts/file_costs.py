"""Measure each pure test file's cost and write ``tests/file_costs.txt``, the order in which ``--dist loadfile``
hands files to the workers (tests/conftest.py: the costliest first, so no large file is the run's tail).

    python scripts/file_costs.py [--out tests/file_costs.txt] [-- PYTEST_ARGS ...]

Runs the pure suite once (``-m "not blender" -n 2 --dist loadfile --durations=0``, the Makefile's run) and
sums pytest's durations (setup + call + teardown, wall seconds in the worker) per file.  Rerun it when a
file's cost changes much; a file missing from the list goes last (a stale list costs balance, never a test).
"""
from __future__ import annotations

import argparse
import collections
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LINE = re.compile(r"^\s*([0-9.]+)s (setup|call|teardown)\s+(\S+?)::")


def file_costs(output: str) -> dict[str, float]:
    """Seconds per test file from pytest's ``--durations=0`` report."""
    costs: dict[str, float] = collections.defaultdict(float)
    for line in output.splitlines():
        m = LINE.match(line)
        if m:
            costs[m.group(3)] += float(m.group(1))
    return dict(costs)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "tests" / "file_costs.txt")
    ap.add_argument("pytest_args", nargs="*")
    args = ap.parse_args(argv)
    cmd = [sys.executable, "-m", "pytest", "-q", "-n", "2", "--dist", "loadfile", "-m", "not blender",
           "-p", "no:cacheprovider", "--durations=0", "--durations-min=0", *args.pytest_args]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        sys.stderr.write(done.stdout[-4000:] + done.stderr[-4000:])
        return done.returncode
    costs = file_costs(done.stdout)
    lines = ["# Seconds of each pure test file's tests (setup + call + teardown), from scripts/file_costs.py;",
             "# tests/conftest.py hands the costliest files to the xdist workers first (--dist loadfile).",
             *(f"{s:.2f} {f}" for f, s in sorted(costs.items(), key=lambda fs: (-fs[1], fs[0])))]
    args.out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"{args.out}: {len(costs)} files, {sum(costs.values()):.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
