"""Install prismlab's wheel the way a user would and use it: ``python scripts/compat_wheel.py [SET ...]``.

Builds the wheel from this checkout once, then for every SET (extra requirements, space-separated, given
to pip beside the wheel: ``"bpy==4.2.23"``; ``""`` for the wheel alone, i.e. the newest of everything
pyproject's ranges allow) makes a fresh venv in a temporary folder outside the checkout, runs
``pip install <wheel> SET`` there (no constraints file), and from another temporary folder renders and
analyzes fig6 at its defaults (``--strict``: any warning fails) and runs the commands that read the
files shipped in the wheel (docs, example sweeps, schemas, presets). Prints one line per set: the
versions pip chose, seconds, and fig6's RMS against the exact truth. Exit status 1 on any failure.
"""
from __future__ import annotations

import argparse
import json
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


def _run(cmd: list[str], cwd: Path, log: Path) -> subprocess.CompletedProcess:
    """Run ``cmd``; its output goes to ``log``; raises with the log's tail on a non-zero exit."""
    done = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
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


def try_set(python: str, wheel: Path, extra: list[str], tmp: Path, log: Path) -> dict:
    """A fresh venv with ``pip install wheel *extra``; fig6 rendered and analyzed there."""
    start = time.perf_counter()
    venv = tmp / "venv"
    _run([python, "-m", "venv", str(venv)], tmp, log)
    bin_dir = venv / "bin"
    _run([str(bin_dir / "python"), "-m", "pip", "install", "--quiet", "--disable-pip-version-check", str(wheel),
          *extra], tmp, log)
    installed = time.perf_counter() - start
    freeze = _run([str(bin_dir / "python"), "-m", "pip", "list", "--format", "json"], tmp, log).stdout
    versions = {p["name"].lower(): p["version"] for p in json.loads(freeze)}
    work = tmp / "work"  # the user's folder: neither the checkout nor the venv
    work.mkdir()
    prismlab = str(bin_dir / "prismlab")
    for args in SHIPPED_COMMANDS:
        _run([prismlab, *args], work, log)
    _run([prismlab, "render", "fig6", "--out", "fig6"], work, log)
    _run([prismlab, "analyze", "fig6", "--strict", "--threshold", "0.003"], work, log)
    summary = json.loads((work / "fig6" / "summary.json").read_text(encoding="utf-8"))
    return {"versions": {name: versions.get(name.lower(), "-") for name in REPORTED},
            "install_s": installed, "total_s": time.perf_counter() - start,
            "rms_px": {e: summary["error_vs_centroid_truth_px"][e]["rms_px"] for e in ("before", "after")}}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sets", nargs="*", default=[""], metavar="SET",
                        help="extra requirements beside the wheel, e.g. 'bpy==4.2.23'; '' for none (default)")
    parser.add_argument("--python", default=shutil.which("python3.11") or sys.executable,
                        help="the Python that makes the venvs (default: python3.11)")
    parser.add_argument("--keep", action="store_true", help="keep the temporary folders (their paths are printed)")
    args = parser.parse_args()
    failed = 0
    top = Path(tempfile.mkdtemp(prefix="prismlab-compat-"))
    log = top / "compat.log"
    try:
        wheel = build_wheel(args.python, top, log)
        print(f"compat: {wheel.name} (log {log})", flush=True)
        for k, spec in enumerate(args.sets):
            extra = spec.split()
            tmp = top / f"set{k}"
            tmp.mkdir()
            name = f"pip install {wheel.name}" + (f" {' '.join(extra)}" if extra else "")
            try:
                r = try_set(args.python, wheel, extra, tmp, log)
            except RuntimeError as exc:
                failed += 1
                print(f"compat: FAILED {name}: {exc}", flush=True)
                continue
            versions = ", ".join(f"{n} {v}" for n, v in r["versions"].items())
            print(f"compat: ok {name}: {versions}; installed in {r['install_s']:.0f} s, fig6 rendered and analyzed "
                  f"({r['total_s']:.0f} s in all): RMS {r['rms_px']['before']:.4f} px before, "
                  f"{r['rms_px']['after']:.4f} px after", flush=True)
            if not args.keep:
                shutil.rmtree(tmp, ignore_errors=True)
    finally:
        if not args.keep and not failed:
            shutil.rmtree(top, ignore_errors=True)
        elif failed:
            print(f"compat: the log is {log}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
