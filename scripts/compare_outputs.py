"""Byte-identity of every command's outputs between two revisions of prismlab (a refactor changes nothing).

    python scripts/compare_outputs.py OLD_REV [NEW_REV] [--resolution N] [--samples N] [--no-report]
        [--presets NAME,...] [--expect-change GLOB=REASON ...]

OLD_REV (and NEW_REV, if given; else this working tree) is checked out into a temporary git worktree; with
the same Python (this venv, ``PYTHONPATH`` pointed at each tree's ``addon/``) both run, on every preset:
``truth`` (md, csv), ``render`` (N x N pixels, 2N for ``bench``; few samples), ``analyze`` with both
methods and ``fit``; and once ``model`` for every table and figure and ``report --quick``.  Then every
file written and every command's stdout, stderr and exit status are compared: files ``cmp``-identical,
EXR pixels bitwise and their headers, JSON and text after setting aside what is not the code's output —
timings (JSON keys ``seconds``, ``cpu_seconds``, ``cycles_seconds``, ``cycles_cpu_seconds``, ``timings``; EXR ``prismlab:seconds``/``cpu_seconds``;
the seconds in the progress lines on stderr, analyze's "in N s:", report.md's "N s wall, N CPU s
(load average ...)" and "Made: <date>") and paths (each tree's root, its presets folder, its output folder).

A deliberate change is declared, never silently tolerated: ``--expect-change 'report/report.md=Table 3's Δ
signed'`` (a glob over the compared files' paths, e.g. ``render/*/summary.json``, ``logs/report-quick.*``; repeat
it for more) lists each file it matches as EXPECTED with its reason instead of as a difference, and names any
declaration that matched no differing file.  Exit 0 when every file is identical or declared, 1 otherwise, with
the differences listed.
"""
from __future__ import annotations

import argparse
import fnmatch
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import OpenEXR

REPO = Path(__file__).resolve().parents[1]
MODELS = ("table3", "table4", "table6", "table7", "fig1", "fig2", "fig3", "fig4")
TIMING_KEYS = {"seconds", "cpu_seconds", "timings", "cycles_seconds", "cycles_cpu_seconds"}
EXR_TIMING = {"prismlab:seconds", "prismlab:cpu_seconds"}
# What reports how long a command took or when it ran (analyze's first line, report.md): set aside.
TIMING_LINES = re.compile(r"[\d.]+ s wall, [\d.]+ CPU s \(load average [\d. ]+(?: at the end)?\)|(?<=^analyzed )(.*) in [\d.]+ s:"
                          r"|(?<=Made:)(\*\*|</strong>) \d{4}-\d\d-\d\d \d\d:\d\d UTC", re.M)
# The "seconds" cell of a row of the report's table of photographs (report.md and report.html): a timing.
PHOTO_SECONDS = re.compile(r"((?:\| |<td[^>]*>)(?:fit of the exact pixel coverage|centroid)(?: \| |</td><td>))\d+"
                           r"((?: \|$|</td>))", re.M)
# The bench preset's small collimator images need more pixels to be found and named than the others.
RESOLUTION_SCALE = {"bench": 2}


def _timing_aside(m: re.Match) -> str:
    if m[1] is not None:
        return f"{m[1]} in N s:"
    if m[2] is not None:
        return f"{m[2]} <date> UTC"
    return "N s wall, N CPU s (load average N)"


TEXT = {".md", ".csv", ".txt", ".html", ".toml", ".stdout", ".stderr", ".status"}


def git(*args: str, cwd: Path = REPO) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True, text=True).stdout.strip()


class Side:
    """One revision's tree and the folder its commands write into."""

    def __init__(self, name: str, tree: Path, out: Path):
        self.name, self.tree, self.out = name, tree, out
        out.mkdir(parents=True)

    def presets(self) -> list[str]:
        for folder in ("addon/prismlab/scene/presets", "addon/prismlab/scenes"):
            if (self.tree / folder).is_dir():
                return sorted(p.stem for p in (self.tree / folder).glob("*.toml"))
        raise SystemExit(f"{self.tree}: no presets folder")

    def run_all(self, commands: list[tuple[str, list[str]]]) -> None:
        """Run ``prismlab ARGS`` for every (key, ARGS) in one process of this tree (``cli.main``, imports paid
        once), in the output folder; each command's stdout, stderr and exit status kept as ``logs/key.*``."""
        env = dict(os.environ, PYTHONPATH=str(self.tree / "addon"), OPENBLAS_NUM_THREADS="1")
        with open(self.out.parent / f"{self.out.name}.console", "w") as console:  # Blender's own output
            subprocess.run([sys.executable, "-c", DRIVER, json.dumps(commands)], cwd=self.out, env=env, check=True,
                           stdout=console, stderr=subprocess.STDOUT)

    def normalize(self, text: str) -> str:
        for path, name in ((self.out, "<OUT>"), (self.tree / "addon/prismlab/scene/presets", "<PRESETS>"),
                           (self.tree / "addon/prismlab/scenes", "<PRESETS>"), (self.tree, "<TREE>")):
            text = text.replace(str(path), name)
        return text


DRIVER = """
import contextlib, io, json, os, shutil, sys
from pathlib import Path
from prismlab import cli
os.makedirs("logs", exist_ok=True)
for key, args in json.loads(sys.argv[1]):
    if args[0] == "copy":  # copy a render folder (analyze writes into the folder it measures)
        if Path(args[1], "scene.json").is_file():
            shutil.copytree(args[1], args[2])
        continue
    if args[0] != "render" and args[0] in ("analyze", "fit") and not Path(args[1], "scene.json").is_file():
        continue
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = cli.main(args)
        except SystemExit as exc:
            status = exc.code
    for suffix, text in (("stdout", out.getvalue()), ("stderr", err.getvalue()), ("status", f"{status}\\n")):
        Path("logs", f"{key}.{suffix}").write_text(text)
"""


def commands(presets: list[str], resolution: int, samples: int, report: bool) -> list[tuple[str, list[str]]]:
    out: list[tuple[str, list[str]]] = []
    for name in presets:
        res = ["--resolution", *[str(resolution * RESOLUTION_SCALE.get(name, 1))] * 2]
        out += [(f"truth-{name}-md", ["truth", name]), (f"truth-{name}-csv", ["truth", name, "--format", "csv"]),
                (f"render-{name}", ["render", name, "--out", f"render/{name}", "--samples", str(samples), *res]),
                ("", ["copy", f"render/{name}", f"render/{name}-fit"]),
                (f"analyze-{name}-centroid", ["analyze", f"render/{name}", "--method", "centroid"]),
                (f"analyze-{name}-fit", ["analyze", f"render/{name}-fit", "--method", "fit"]),
                (f"fit-{name}", ["fit", f"render/{name}"])]
    for model in MODELS:
        out += [(f"model-{model}-md", ["model", model]), (f"model-{model}-csv", ["model", model, "--format", "csv"])]
    if report:
        out.append(("report-quick", ["report", "--quick", "--out", "report"]))
    return out


def _strip_timings(value):
    if isinstance(value, dict):
        return {k: _strip_timings(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [_strip_timings(v) for v in value]
    return value


def _exr(path: Path) -> tuple[dict, dict]:
    with OpenEXR.File(str(path)) as f:
        header = {k: v for k, v in f.header().items() if k not in EXR_TIMING}
        pixels = {name: np.ascontiguousarray(ch.pixels).view(np.uint8).tobytes() for name, ch in f.channels().items()}
    return header, pixels


def compare_file(rel: Path, old: Side, new: Side) -> str | None:
    """None if ``rel`` is the same on both sides, else what differs."""
    a, b = old.out / rel, new.out / rel
    if rel.suffix == ".exr":
        (ha, pa), (hb, pb) = _exr(a), _exr(b)
        if pa.keys() != pb.keys() or any(pa[k] != pb[k] for k in pa):
            return "pixels differ"
        ha = {k: old.normalize(v) if isinstance(v, str) else repr(v) for k, v in ha.items()}
        hb = {k: new.normalize(v) if isinstance(v, str) else repr(v) for k, v in hb.items()}
        ha = {k: json.dumps(_strip_timings(json.loads(v))) if k in ("prismlab:render",) else v for k, v in ha.items()}
        hb = {k: json.dumps(_strip_timings(json.loads(v))) if k in ("prismlab:render",) else v for k, v in hb.items()}
        keys = sorted(k for k in ha.keys() | hb.keys() if ha.get(k) != hb.get(k))
        return f"EXR header differs: {', '.join(keys)}" if keys else None
    if rel.suffix == ".json":
        ja = _strip_timings(json.loads(old.normalize(a.read_text())))
        jb = _strip_timings(json.loads(new.normalize(b.read_text())))
        return None if ja == jb else "JSON differs (timings and paths aside)"
    if rel.suffix in TEXT:
        ta, tb = old.normalize(a.read_text()), new.normalize(b.read_text())
        ta, tb = (TIMING_LINES.sub(_timing_aside, t) for t in (ta, tb))
        ta, tb = (PHOTO_SECONDS.sub(r"\1N\2", t) for t in (ta, tb))
        if rel.suffix == ".stderr":  # the render's progress lines carry its seconds
            ta, tb = (re.sub(r"\s+\d+(\.\d+)? s\b", " N s", t) for t in (ta, tb))
        if ta == tb:
            return None
        la, lb = ta.splitlines(), tb.splitlines()
        line = next((i for i, (x, y) in enumerate(zip(la, lb)) if x != y), min(len(la), len(lb)))
        shown = lambda lines: lines[line][:100] if line < len(lines) else "<end>"  # noqa: E731
        return f"line {line + 1}: {shown(la)!r} != {shown(lb)!r}"
    return None if a.read_bytes() == b.read_bytes() else "bytes differ (cmp)"


def compare(old: Side, new: Side) -> tuple[int, list[tuple[str, str]]]:
    """The number of files on both sides, and every (path, what differs): a file on one side only, or one that
    ``compare_file`` finds different."""
    files = lambda side: {p.relative_to(side.out) for p in side.out.rglob("*") if p.is_file()}  # noqa: E731
    fa, fb = files(old), files(new)
    problems = [(str(p), f"only in {old.name}") for p in sorted(fa - fb)] + \
               [(str(p), f"only in {new.name}") for p in sorted(fb - fa)]
    for rel in sorted(fa & fb):
        why = compare_file(rel, old, new)
        if why:
            problems.append((str(rel), why))
    return len(fa & fb), problems


def expectation(text: str) -> tuple[str, str]:
    """``GLOB=REASON`` of ``--expect-change``: both parts non-empty."""
    glob, sep, reason = text.partition("=")
    if not sep or not glob.strip() or not reason.strip():
        raise argparse.ArgumentTypeError(f"expected GLOB=REASON, got {text!r}")
    return glob.strip(), reason.strip()


def sort_out(problems: list[tuple[str, str]], expected: list[tuple[str, str]]):
    """Split the differences into the declared ones ((path, what, reason) of the first glob that matches the path)
    and the rest; and name the declarations that matched nothing."""
    declared, unexpected, used = [], [], set()
    for path, why in problems:
        match = next(((glob, reason) for glob, reason in expected if fnmatch.fnmatchcase(path, glob)), None)
        if match is None:
            unexpected.append((path, why))
        else:
            declared.append((path, why, match[1]))
            used.add(match[0])
    unused = [glob for glob, _ in expected if glob not in used]
    return declared, unexpected, unused


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("old", help="the old revision (e.g. 722ce1b)")
    ap.add_argument("new", nargs="?", help="the new revision (default: this working tree)")
    ap.add_argument("--resolution", type=int, default=400, help="render size N x N (default: 400)")
    ap.add_argument("--samples", type=int, default=8, help="render samples (default: 8)")
    ap.add_argument("--no-report", action="store_true", help="skip report --quick")
    ap.add_argument("--keep", type=Path, help="keep the outputs in this folder")
    ap.add_argument("--presets", help="compare only these presets (comma-separated; default: every preset)")
    ap.add_argument("--expect-change", type=expectation, action="append", default=[], metavar="GLOB=REASON",
                    help="a deliberate change: the files whose paths match GLOB may differ, listed with REASON")
    args = ap.parse_args(argv)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # a killed comparison still removes its worktrees
    work = Path(tempfile.mkdtemp(prefix="prismlab-compare-"))
    worktrees = []
    try:
        trees = {}
        for side, rev in (("old", args.old), ("new", args.new)):
            if rev is None:
                trees[side] = REPO
                continue
            tree = work / f"tree-{side}"
            git("worktree", "add", "--detach", str(tree), rev)
            worktrees.append(tree)
            trees[side] = tree
        sides = {s: Side(f"{s} ({(args.old if s == 'old' else args.new) or 'working tree'})", trees[s], work / f"out-{s}")
                 for s in ("old", "new")}
        old_presets, new_presets = sides["old"].presets(), sides["new"].presets()
        presets = [p for p in new_presets if p in old_presets]
        if presets != new_presets or presets != old_presets:
            print(f"presets of one side only (not compared): {sorted(set(old_presets) ^ set(new_presets))}")
        if args.presets:
            chosen = [p.strip() for p in args.presets.split(",") if p.strip()]
            missing = [p for p in chosen if p not in presets]
            if missing:
                raise SystemExit(f"--presets: not on both sides: {', '.join(missing)}")
            presets = chosen
        for side in sides.values():
            start = time.perf_counter()
            side.run_all(commands(presets, args.resolution, args.samples, not args.no_report))
            print(f"{side.name}: commands run in {time.perf_counter() - start:.0f} s")
        count, problems = compare(sides["old"], sides["new"])
        declared, unexpected, unused = sort_out(problems, args.expect_change)
        runs = len(list((sides["new"].out / "logs").glob("*.status")))
        failed = [p.stem for p in (sides["new"].out / "logs").glob("*.status") if p.read_text().strip() != "0"]
        print(f"{runs} commands on {len(presets)} presets ({', '.join(presets)}); {count} files compared; "
              f"{len(problems)} differ: {len(declared)} declared (--expect-change), {len(unexpected)} not; "
              f"commands with a non-zero exit (same on both sides if not listed): {', '.join(sorted(failed)) or 'none'}")
        for path, why, reason in declared:
            print(f"  EXPECTED {path}: {why} -- {reason}")
        for path, why in unexpected:
            print(f"  DIFFERS {path}: {why}")
        for glob in unused:
            print(f"  --expect-change {glob!r} matched no differing file")
        if args.keep:
            shutil.copytree(work, args.keep, dirs_exist_ok=True, ignore=shutil.ignore_patterns("tree-*"))
        return 1 if unexpected else 0
    finally:
        for tree in worktrees:
            subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=REPO, capture_output=True)
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
