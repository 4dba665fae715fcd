"""Peak memory and wall time of prismlab refusing hostile inputs at and beyond its bounds (issue 18).

Each case runs ``python -m prismlab ...`` in a fresh process; its peak resident set (``ru_maxrss`` from
``os.wait4``, the interpreter and its imports included) and wall time are printed as one Markdown row, with
the exit status and whether stderr was one line.  The goal: every refusal <= 200 MB and <= 2 s.

    .venv/bin/python scripts/hostile_bounds.py            # every case
    .venv/bin/python scripts/hostile_bounds.py dotted     # the cases whose name contains "dotted"
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "addon"))
sys.path.insert(0, str(ROOT / "tests"))

KIB = 1 << 10


def _fig6() -> str:
    from prismlab.scene.presets import preset_path

    return preset_path("fig6").read_text()


TIPS_10 = [f"{i / 10:.1f}" for i in range(10)]
"""Ten camera tips, 0.0-0.9 degrees: the second key of the 10 000-item grids."""


def _grid(base: Path, *keys: tuple[str, list[str]]) -> str:
    """A sweep file over ``base`` whose [grid] varies each key over its values (as written)."""
    return f'base = "{base}"\n[grid]\n' + "".join(f'"{key}" = [{", ".join(values)}]\n' for key, values in keys)


def _cases(tmp: Path) -> list[tuple[str, list[str], str]]:
    """(name, argv after ``prismlab``, the load of the case); files are written into ``tmp``."""
    fig6 = _fig6()
    sweep_base = tmp / "small.toml"
    import small_scenes

    sweep_base.write_text('title = "small"\n' + small_scenes.PLATE + "[render]\nsamples = 4\n")

    def scene(name: str, text: str | bytes) -> str:
        path = tmp / name
        path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))
        return str(path)

    cases = _scene_cases(tmp, scene, fig6) + _sweep_cases(tmp, scene, sweep_base)
    cases += _score_cases(tmp)
    cases += _render_folder_cases(tmp)
    return cases


def _scene_cases(tmp: Path, scene, fig6: str) -> list[tuple[str, list[str]]]:
    """The scene files' cases (``scene`` writes a file into ``tmp``)."""
    return [
        ("scene: dotted key of 50 000 parts (100 kB; was 64 s, 14.7 GB)",
         ["truth", scene("dotted50k.toml", fig6 + "[render]\n" + "a." * 50_000 + "b = 1\n")]),
        ("scene: dotted key of 200 000 parts (400 kB; was > 120 s)",
         ["truth", scene("dotted200k.toml", fig6 + "[render]\n" + "a." * 200_000 + "b = 1\n")]),
        ("scene: dotted key of 30 000 parts within the size bound (60 kB)",
         ["truth", scene("dotted30k.toml", fig6 + "[render]\n" + "a." * 30_000 + "b = 1\n")]),
        ("scene: table header of 100 000 quoted parts",
         ["truth", scene("header.toml", fig6 + "[" + ".".join(['"k"'] * 100_000) + "]\n")]),
        ("scene: 62 KiB of nested empty arrays under an unknown key (the parser's worst case found)",
         ["truth", scene("pairs.toml", fig6 + "x = [" + "[[]]," * (62 * KIB // 5) + "]\n")]),
        ("scene: 62 KiB of inline tables under an unknown key",
         ["truth", scene("inline.toml", fig6 + "x = [" + "{a=1}," * (62 * KIB // 6) + "]\n")]),
        ("scene: 62 KiB array of floats under an unknown key",
         ["truth", scene("floats.toml", fig6 + "x = [" + "1.5, " * (62 * KIB // 5) + "]\n")]),
        ("scene: 1960 keys, one a line, then an unknown one", ["truth", scene("keys.toml", fig6 + "[x]\n" + "".join(
            f"k{i} = {i}\n" for i in range(1960)))]),
        ("scene: 3000 lines", ["truth", scene("lines.toml", fig6 + "\n" * 3000)]),
        ("scene: 100 000-deep array", ["truth", scene("deep.toml", "a = " + "[" * 100_000 + "]" * 100_000)]),
        ("scene: 4301-digit integer", ["truth", scene("digits.toml", "a = " + "9" * 4301)]),
        ("scene: 1 GiB sparse file", ["truth", _sparse(tmp / "sparse.toml", 1 << 30)]),
        ("scene: a FIFO", ["truth", _fifo(tmp / "fifo.toml")]),
        ("scene: NUL and ESC in a title",
         ["truth", scene("nul.toml", 'title = "a\\u0000\\u001b[2J"\n' + fig6.split("\n", 1)[1])]),
    ]


def _sweep_cases(tmp: Path, scene, sweep_base: Path) -> list[tuple[str, list[str]]]:
    """The sweep files' and the sweep command's cases."""
    out = str(tmp / "out")
    closed = ["--scheduler", "tcp://127.0.0.1:9"]  # nothing listens on the discard port
    return [
        ("sweep: 50 MB file (was accepted)", ["sweep", _sparse(tmp / "big_sweep.toml", 50_000_000), "--out", out]),
        ("sweep: nested 500 deep (was a RecursionError)",
         ["sweep", scene("deep_sweep.toml", 'base = "fig6"\nseed = ' + "[" * 500 + "]" * 500), "--out", out]),
        ("sweep: a FIFO (was a hang)", ["sweep", _fifo(tmp / "fifo_sweep.toml"), "--out", out]),
        ("sweep: 126 KiB of nested empty arrays under an unknown key",
         ["sweep", scene("pairs_sweep.toml", 'base = "fig6"\nx = [' + "[[]]," * (126 * KIB // 5) + "]\n"), "--out", out]),
        ("sweep: 100 items of distinct geometry, the last one's prism beyond the plate",
         ["sweep", scene("last_bad.toml", f'base = "{sweep_base}"\n[grid]\n"prism.distance_mm" = ['
                         + ", ".join(f"{10 + i / 100:.2f}" for i in range(99)) + ", 900.0]\n"), "--out", out]),
        ("sweep: 100 items of distinct geometry, the last one's targets outside the frame (a traced check)",
         ["sweep", scene("last_outside.toml", f'base = "{sweep_base}"\n[grid]\n"camera.tip_deg" = ['
                         + ", ".join(f"{i / 100:.2f}" for i in range(99)) + ", 40.0]\n"), "--out", out]),
        *((f"sweep: {10 * n} items of distinct geometry (10 tips x {n} azimuths), one tipped past the frame toward "
           "180 deg, no key's extreme picked first (a traced check; was ~0.03 CPU s a geometry before it)",
           ["sweep", scene(f"tip_azimuth_{n}.toml", _grid(sweep_base, (
               "camera.tip_deg", [*(f"{1 + 0.2 * i:.1f}" for i in range(9)), "2.9"]),
               ("camera.tip_azimuth_deg", [f"{360 * i / n:.4f}" for i in range(n)]))), "--out", out])
          for n in (100, 360, 1000)),
        ("sweep: 10000 items of distinct geometry (1000 prism distances x 10 thicknesses), the last distance's "
         "prism beyond the plate (a parts check)",
         ["sweep", scene("parts_10k.toml", _grid(sweep_base, (
             "prism.distance_mm", [*(f"{10 + i / 100:.2f}" for i in range(999)), "900.0"]),
             ("prism.axial_thickness_mm", [f"{2 + i / 10:.1f}" for i in range(10)]))), "--out", out]),
        ("sweep: 10000 items (1000 tip azimuths x 10 tips), the last azimuth beyond 360 deg: first at item 9990 "
         "(a scene-file check)",
         ["sweep", scene("azimuth_10k.toml", _grid(sweep_base, (
             "camera.tip_azimuth_deg", [*(f"{i * 0.36:.2f}" for i in range(999)), "400.0"]),
             ("camera.tip_deg", TIPS_10))), "--out", out]),
        ("sweep: 10000 items (1000 read noises x 10 tips), the last read noise beyond its range: first at item 9990 "
         "(a sensor check)",
         ["sweep", scene("noise_10k.toml", _grid(sweep_base, (
             "sensor.read_noise_e", [*(f"{1 + i / 100:.2f}" for i in range(999)), "1e9"]),
             ("camera.tip_deg", TIPS_10))), "--out", out]),
        ("sweep: 10000 items (1000 frames of the base's aspect x 10 tips), the last frame 1240 x 40 px: nothing "
         "measurable in it (a traced check, fit_frame)",
         ["sweep", scene("frames_10k.toml", _grid(sweep_base, (
             "camera.resolution_px", [*(f"[{240 + i}, {round((240 + i) * 200 / 240)}]" for i in range(999)),
                                      "[1240, 40]"]),
             ("camera.tip_deg", TIPS_10))), "--out", out]),
        ("sweep: a grid of 10^30 items",
         ["sweep", scene("huge_grid.toml", 'base = "fig6"\n[grid]\n' + "".join(
             f'"prism.{k}" = [{", ".join(str(1 + i / 1000) for i in range(1000))}]\n'
             for k in ("distance_mm", "axial_thickness_mm", "refractive_index")) + '"camera.tip_deg" = ['
             + ", ".join(str(i / 1000) for i in range(1000)) + "]\n"), "--out", out]),
        ("sweep: apex and power in one grid",
         ["sweep", scene("apex_power.toml", f'base = "{sweep_base}"\n[grid]\n"prism.apex_deg" = [1, 2]\n'
                         '"prism.power_prism_dioptres" = [3, 5]\n'), "--out", out]),
        ("sweep: --scheduler where nothing listens (was 33 s, files written)",
         ["sweep", scene("ok_sweep.toml", f'base = "{sweep_base}"\n[grid]\n"prism.base_azimuth_deg" = [0, 90]\n'),
          "--out", out, *closed]),
        ("sweep: --scheduler file:///etc/passwd (was a traceback)",
         ["sweep", str(tmp / "ok_sweep.toml"), "--out", out, "--scheduler", "file:///etc/passwd"]),
    ]


def _score_cases(tmp: Path) -> list[tuple[str, list[str]]]:
    from prismlab.scene import reader as spec
    from prismlab.studies.sweep import ITEM_JSON, ITEMS_DIR, SWEEP_JSON, TRUTH_CSV, load_sweep, truth_csv

    (tmp / "score_sweep.toml").write_text(f'base = "{tmp / "small.toml"}"\n[grid]\n"prism.base_azimuth_deg" = [0, 90]\n')
    sweep = load_sweep(tmp / "score_sweep.toml")
    folder = tmp / "sweep_out"
    for item in sweep.items:
        item_dir = folder / ITEMS_DIR / item.id
        item_dir.mkdir(parents=True)
        (item_dir / TRUTH_CSV).write_text(truth_csv(spec.from_dict(item.scene)))
        (item_dir / ITEM_JSON).write_text(json.dumps({"digest": item.digest, "varied": item.varied}))
    (folder / SWEEP_JSON).write_text(json.dumps({"sweep": sweep.to_dict()}))
    first = sweep.items[0].id
    from prismlab.scene import reader

    rows = reader.DETECTIONS.max_bytes // 24
    big = tmp / "big.csv"
    with big.open("w") as fh:
        fh.write("item,exposure,x,y\n")
        line = f"{first},before,100.25,80.5\n"
        fh.write(line * (min(rows, reader.DETECTIONS.max_bytes // len(line)) - 2))
        fh.write(f"{first},during,1,2\n")
    from prismlab.studies import detections
    from prismlab.studies.sweep_file import MAX_ITEMS

    bigger = tmp / "bigger.csv"
    with bigger.open("w") as fh:  # at the fixed bounds (32 MiB, 2 000 000 lines), every row but the last good
        fh.write("item,exposure,x,y\n")
        line = "0000,before,100.25,80.5\n"
        rows = min(reader.DETECTIONS.max_lines - 2, (reader.DETECTIONS.max_bytes - 64) // len(line))
        fh.write(line * rows)
        fh.write("0000,during,1,2\n")
    # the sweep (>= 19 900 true images: 204 items of Fig. 6), and the smallest whose row bound allows it all
    sweeps = [_big_sweep_folder(tmp, count) for count in
              (210, -(-(rows + 2 - detections.DETECTIONS_SLACK_ROWS) // (detections.DETECTIONS_PER_IMAGE * 98)), MAX_ITEMS)]
    bad_first = tmp / "bad_first.csv"
    bad_first.write_text("item,exposure,x,y\n0000,during,1,2\n")
    field = tmp / "field.csv"
    field.write_text(f"item,exposure,x,y\n{first},before,1.0,{'9' * 200_000}\n")
    return [
        (f"score: detections of {big.stat().st_size >> 20} MiB, bad last row", ["score", str(folder), "--detections", str(big)]),
        *((f"score: detections of {bigger.stat().st_size / (1 << 20):.1f} MiB ({rows + 2} lines, the fixed bounds), "
           f"bad last row, against {len(ids)} items of Fig. 6 "
           f"({detections.DETECTIONS_PER_IMAGE * 98 * len(ids) + detections.DETECTIONS_SLACK_ROWS} rows allowed)",
           ["score", str(big_folder), "--detections", str(bigger)]) for big_folder, ids in sweeps),
        *((f"score: (reference, not a refusal) a good detections file of 2 rows against the {len(ids)} items",
           ["score", str(big_folder), "--detections", str(_good(tmp, ids))]) for big_folder, ids in sweeps[:2]),
        (f"score: detections whose first row is bad, against {MAX_ITEMS} items of Fig. 6 (the largest sweep)",
         ["score", str(sweeps[-1][0]), "--detections", str(bad_first)]),
        ("score: a 200 000-character field (was a _csv.Error traceback)",
         ["score", str(folder), "--detections", str(field)]),
        ("score: 1 GiB sparse detections file", ["score", str(folder), "--detections", _sparse(tmp / "sparse.csv", 1 << 30)]),
        ("score: a FIFO as --detections (was a hang)", ["score", str(folder), "--detections", _fifo(tmp / "fifo.csv")]),
    ]


def _good(tmp: Path, ids: list[str]) -> Path:
    path = tmp / f"good_{len(ids)}.csv"
    path.write_text(f"item,exposure,x,y\n{ids[0]},before,100.25,80.5\n{ids[-1]},after,1,2\n")
    return path


def _big_sweep_folder(tmp: Path, count: int) -> tuple[Path, list[str]]:
    """A sweep folder of ``count`` complete items of Fig. 6 (49 targets: 98 true images each; one truth table
    traced, copied to every item) for ``score``: enough true images that a detections file at the fixed bounds
    is within its row bound."""
    import hashlib

    from prismlab.scene import reader as spec
    from prismlab.scene.presets import preset_path
    from prismlab.studies.sweep import ITEM_JSON, ITEMS_DIR, SWEEP_JSON, TRUTH_CSV, truth_csv

    text = truth_csv(spec.load(preset_path("fig6"))).encode()
    files = {TRUTH_CSV: {"bytes": len(text), "sha256": hashlib.sha256(text).hexdigest()}}
    folder = tmp / f"big_sweep_{count}"
    ids = [f"{k:04d}" for k in range(count)]
    for k, item_id in enumerate(ids):
        item_dir = folder / ITEMS_DIR / item_id
        item_dir.mkdir(parents=True)
        (item_dir / TRUTH_CSV).write_bytes(text)
        (item_dir / ITEM_JSON).write_text(json.dumps({"digest": f"d{k}", "varied": {"prism.base_azimuth_deg": k},
                                                      "files": files}))
    (folder / SWEEP_JSON).write_text(json.dumps({"sweep": {"varied_keys": ["prism.base_azimuth_deg"], "items": [
        {"id": item_id, "digest": f"d{k}", "varied": {"prism.base_azimuth_deg": k}} for k, item_id in enumerate(ids)]}}))
    return folder, ids


def _render_folder_cases(tmp: Path) -> list[tuple[str, list[str]]]:
    import tomllib

    import small_scenes
    from prismlab.scene import reader as spec
    from prismlab.analysis import synthetic
    from prismlab.optics import trace

    scene = spec.from_dict(tomllib.loads(small_scenes.PLATE + "[render]\nsamples = 4\n"), source="small")
    truth = trace.truth(scene)
    cases = []
    for name, mutate in (("scene.json 100 000 deep", lambda f: (f / "scene.json").write_text("[" * 100_000 + "]" * 100_000)),
                         ("scene.json of 8 MiB + 1", lambda f: (f / "scene.json").write_text(" " * ((8 << 20) + 1))),
                         ("EXR header prismlab:scene 100 000 deep (was a RecursionError)",
                          lambda f: synthetic.write_exr(f / "after.exr", synthetic.paint_discs(
                              (200, 240), [t.centroid_after for t in truth], 4.0),
                              {"prismlab:exposure": "after", "prismlab:scene": "[" * 100_000 + "]" * 100_000}))):
        folder = tmp / f"render_{len(cases)}"
        synthetic.write_render_folder(folder, scene, [t.centroid_before for t in truth],
                                      [t.centroid_after for t in truth], scene_file="small.toml")
        mutate(folder)
        cases += [(f"analyze: {name}", ["analyze", str(folder)]), (f"fit: {name}", ["fit", str(folder)])]
    return cases


def _sparse(path: Path, size: int) -> str:
    with path.open("wb") as fh:
        fh.truncate(size)
    return str(path)


def _fifo(path: Path) -> str:
    os.mkfifo(path)
    return str(path)


# The child reports its own peak (VmHWM: this process image only; ru_maxrss would count the parent's image
# it was forked from).
CHILD = """
import atexit, os, sys
def hwm():
    with open("/proc/self/status") as fh:
        kb = next(line.split()[1] for line in fh if line.startswith("VmHWM:"))
    with open(os.environ["PRISMLAB_HWM_FILE"], "w") as out:
        out.write(kb)
atexit.register(hwm)
from prismlab.cli import main
sys.exit(main(sys.argv[1:]))
"""


def measure(argv: list[str], hwm_file: Path) -> tuple[int, float, float, float, str]:
    """(exit status, wall s, CPU s, peak RSS MB, stderr) of ``prismlab argv`` in a fresh process (killed after
    120 s); the CPU seconds include the interpreter's start and imports."""
    hwm_file.unlink(missing_ok=True)
    env = {**os.environ, "PYTHONPATH": str(ROOT / "addon"), "PRISMLAB_HWM_FILE": str(hwm_file)}
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", CHILD, *argv], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, env=env)
    timer = threading.Timer(120, proc.kill)
    timer.start()
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    timer.cancel()
    wall = time.perf_counter() - start
    rss = int(hwm_file.read_text()) / 1024 if hwm_file.is_file() else float("nan")
    return proc.returncode, wall, usage.ru_utime + usage.ru_stime, rss, err.decode("utf-8", "replace")


def main(argv: list[str]) -> int:
    pattern = argv[0] if argv else ""
    print(f"load before: {os.getloadavg()[0]:.2f} (1-min average, {os.cpu_count()} cores)")
    print("| input | exit | stderr lines | wall s | CPU s | peak RSS MB |")
    print("|---|---:|---:|---:|---:|---:|")
    rc, wall, cpu, rss, err = measure(["--version"], Path(tempfile.gettempdir()) / "prismlab-hwm-version.txt")
    print(f"| (baseline: `prismlab --version`, the interpreter's start) | {rc} | 0 | {wall:.2f} | {cpu:.2f} | {rss:.0f} |")
    worst = (0.0, 0.0, 0.0)
    with tempfile.TemporaryDirectory(prefix="prismlab-hostile-") as tmp:
        for name, args in _cases(Path(tmp)):
            if pattern not in name:
                continue
            rc, wall, cpu, rss, err = measure(args, Path(tmp) / "hwm.txt")
            worst = (max(worst[0], wall), max(worst[1], cpu), max(worst[2], rss))
            print(f"| {name} | {rc} | {err.count(chr(10))} | {wall:.2f} | {cpu:.2f} | {rss:.0f} |", flush=True)
            if rc != 2 or err.count("\n") != 1:
                print(f"  ^ {err.strip()[:300]!r}", flush=True)
    print(f"worst: {worst[0]:.2f} s wall, {worst[1]:.2f} CPU s, {worst[2]:.0f} MB; load after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
