"""Install prismlab's wheel the way a user would and use it (``make compat``).

``python scripts/compat_wheel.py [--tests SET ...] [SET ...]``

Builds the wheel from this checkout once, then for every SET (extra requirements, space-separated, given
to pip beside the wheel: ``"bpy==4.2.23"``; ``""`` for the wheel alone, i.e. the newest of everything
pyproject's ranges allow) makes a fresh venv in a temporary folder outside the checkout and there:

1. ``pip install <wheel> SET`` -- the user's command, no constraints file (pip's cache is used);
2. from another temporary folder, the commands that read what the wheel ships (docs, example sweeps,
   schemas, presets), then fig6 rendered and analyzed at its defaults (``--strict --threshold 0.003``:
   any warning, or an RMS above 0.003 px on either exposure, fails);
3. for a ``--tests`` SET: ``pip install <wheel>[test] SET`` (the test tools beside what step 1 chose) and
   the Blender tests of this checkout against the installed wheel (``pytest -m blender``, without the
   Blender binary's own checks).

Prints one line per set: the versions pip chose, the seconds of each step and fig6's RMS against the
exact truth. Exit status 1 on any failure.
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REPORTED = ("bpy", "numpy", "OpenEXR", "opencv-python-headless", "matplotlib", "dask", "distributed", "bokeh")
# what a user runs from any folder after the install; every command must exit 0
SHIPPED_COMMANDS = (["--version"], ["scenes"], ["sweeps"], ["docs"], ["docs", "sweeps"],
                    ["schema", "scene"], ["schema", "sweep"])
PIP = ("-m", "pip", "install", "--quiet", "--disable-pip-version-check")
BLENDER_TESTS = ("-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", "blender",
                 "--ignore=tests/blender/test_blender_binary.py")
FIG6_RMS_PX = 0.003  # README's promise for fig6 at its defaults (docs/bench.md)


def _run(cmd: list[str], cwd: Path, log: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    """Run ``cmd``; its output goes to ``log``; raises with the log's tail on a non-zero exit."""
    done = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=env)
    with log.open("a", encoding="utf-8") as fh:
        fh.write(f"$ {shlex.join(cmd)}\n{done.stdout}{done.stderr}\n")
    if done.returncode != 0:
        tail = "\n".join((done.stdout + done.stderr).splitlines()[-15:])
        raise RuntimeError(f"{shlex.join(cmd)} exited {done.returncode}:\n{tail}")
    return done


def build_wheel(python: str, out: Path, log: Path) -> Path:
    """The wheel of this checkout, built in pip's isolated build environment."""
    _run([python, "-m", "pip", "wheel", "--quiet", "--no-deps", "--wheel-dir", str(out), str(ROOT)], out, log)
    (wheel,) = out.glob("prismlab-*.whl")
    return wheel


def _outside(env: dict) -> dict:
    """The environment of a user's shell: no PYTHONPATH into the checkout, no venv of the caller's."""
    env = {k: v for k, v in env.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    return env


def try_set(python: str, wheel: Path, extra: list[str], tmp: Path, log: Path, tests: bool) -> dict:
    """A fresh venv with ``pip install wheel *extra``; fig6 rendered and analyzed there; with ``tests`` the
    checkout's Blender tests run against it."""
    env = _outside(dict(os.environ))
    times: dict[str, float] = {}
    start = time.perf_counter()
    venv = tmp / "venv"
    _run([python, "-m", "venv", str(venv)], tmp, log, env)
    py = str(venv / "bin" / "python")
    _run([py, *PIP, str(wheel), *extra], tmp, log, env)
    times["install_s"] = time.perf_counter() - start
    freeze = _run([py, "-m", "pip", "list", "--format", "json"], tmp, log, env).stdout
    versions = {p["name"].lower(): p["version"] for p in json.loads(freeze)}
    work = tmp / "work"  # the user's folder: neither the checkout nor the venv
    work.mkdir()
    prismlab = str(venv / "bin" / "prismlab")
    t0 = time.perf_counter()
    for args in SHIPPED_COMMANDS:
        _run([prismlab, *args], work, log, env)
    _run([prismlab, "render", "fig6", "--out", "fig6", "--quiet"], work, log, env)
    _run([prismlab, "analyze", "fig6", "--strict", "--threshold", str(FIG6_RMS_PX)], work, log, env)
    times["fig6_s"] = time.perf_counter() - t0
    summary = json.loads((work / "fig6" / "summary.json").read_text(encoding="utf-8"))
    result = {"versions": {name: versions.get(name.lower(), "-") for name in REPORTED},
              "rms_px": {e: summary["error_vs_centroid_truth_px"][e]["rms_px"] for e in ("before", "after")},
              "targets": summary["targets"]}
    if tests:
        t0 = time.perf_counter()
        _run([py, *PIP, f"{wheel}[test]", *extra], tmp, log, env)
        where = _run([py, "-c", "import prismlab; print(prismlab.__file__)"], work, log, env).stdout.strip()
        if Path(where).resolve().is_relative_to(ROOT):
            raise RuntimeError(f"the venv imports prismlab from the checkout ({where}), not from the wheel")
        times["test_install_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        # the checkout's tests, run from its root (scenes/, docs/), against the installed package; shown live
        print(f"compat: {' '.join(extra) or 'newest'}: the Blender tests against {where}", flush=True)
        done = subprocess.run([py, *BLENDER_TESTS], cwd=ROOT, env=env)
        times["tests_s"] = time.perf_counter() - t0
        if done.returncode != 0:
            raise RuntimeError(f"the Blender tests exited {done.returncode}")
    times["total_s"] = time.perf_counter() - start
    return {**result, **times}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sets", nargs="*", metavar="SET",
                        help="extra requirements beside the wheel, e.g. 'bpy==4.2.23'; '' for none")
    parser.add_argument("--tests", action="append", default=[], metavar="SET",
                        help="a SET whose venv then runs the checkout's Blender tests too (repeatable)")
    parser.add_argument("--python", default=shutil.which("python3.11") or sys.executable,
                        help="the Python that makes the venvs (default: python3.11)")
    parser.add_argument("--keep", action="store_true", help="keep the temporary folders (their paths are printed)")
    args = parser.parse_args()
    plan = [(spec, True) for spec in args.tests] + [(spec, False) for spec in args.sets]
    if not plan:
        plan = [("", False)]
    failed = 0
    top = Path(tempfile.mkdtemp(prefix="prismlab-compat-"))
    log = top / "compat.log"
    start = time.perf_counter()
    try:
        wheel = build_wheel(args.python, top, log)
        print(f"compat: {wheel.name} built in {time.perf_counter() - start:.0f} s (log {log})", flush=True)
        for k, (spec, tests) in enumerate(plan):
            extra = spec.split()
            tmp = top / f"set{k}"
            tmp.mkdir()
            name = f"pip install {wheel.name}" + (f" {' '.join(extra)}" if extra else "")
            try:
                r = try_set(args.python, wheel, extra, tmp, log, tests)
            except RuntimeError as exc:
                failed += 1
                print(f"compat: FAILED {name}: {exc}", flush=True)
                continue
            versions = ", ".join(f"{n} {v}" for n, v in r["versions"].items())
            targets = r["targets"]
            line = (f"compat: ok {name}: {versions}; installed in {r['install_s']:.0f} s; fig6 rendered and "
                    f"analyzed in {r['fig6_s']:.0f} s: RMS {r['rms_px']['before']:.4f} px before, "
                    f"{r['rms_px']['after']:.4f} px after, {targets.get('matched_after', '?')}/"
                    f"{targets.get('in_layout', '?')} targets")
            if tests:
                line += f"; Blender tests passed in {r['tests_s']:.0f} s (test tools {r['test_install_s']:.0f} s)"
            print(line + f"; {r['total_s']:.0f} s in all", flush=True)
            if not args.keep:
                shutil.rmtree(tmp, ignore_errors=True)
    finally:
        print(f"compat: {len(plan) - failed} of {len(plan)} sets ok in {time.perf_counter() - start:.0f} s",
              flush=True)
        if not args.keep and not failed:
            shutil.rmtree(top, ignore_errors=True)
        elif failed:
            print(f"compat: the log is {log}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
