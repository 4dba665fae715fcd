"""``prismlab bench`` on a tiny scene: outputs that parse, errors equal to the analyzer's, the stated merits.

The scene is 160 x 160 px with 9 holes; 4 and 8 samples, two repeats.  The
renders are deterministic, so a separate ``prismlab render`` + ``analyze`` with
a bench run's samples and seed must report exactly the bench's errors.  No
test looks at how many seconds anything took, only that seconds are finite
and positive and that the figures of merit follow from them as documented.
"""
from __future__ import annotations

import contextlib
import io
import json
import math
import re
import statistics

import numpy as np
import pytest

from conftest import DOCS
from prismlab import cli

pytestmark = pytest.mark.blender


TINY = """
title = "tiny bench plate"
[camera]
focal_length_mm = 50.0
reduction = 2.0
sensor_mm = 24.0
resolution_px = [160, 160]
[plate]
pitch_mm = 4.0
holes_per_semidiagonal = 2
hole_diameter_mm = 1.6
[prism]
power_prism_dioptres = 5.0
refractive_index = 1.5
base_azimuth_deg = 225.0
distance_mm = 10.0
axial_thickness_mm = 3.0
[render]
samples = 64
seed = 5
"""
SAMPLES = (4, 8)
REPEATS = 2


def _main(argv: list[str]) -> tuple[int, str, str]:
    """Run the CLI; (exit status, stdout, stderr), argparse's exits included."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = cli.main(argv)
        except SystemExit as exc:
            status = exc.code
    return status, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bench")
    scene = tmp / "tiny.toml"
    scene.write_text(TINY, encoding="utf-8")
    out = tmp / "out"
    out.mkdir()
    (out / "keep.txt").write_text("not the bench's\n")
    status, stdout, stderr = _main(["bench", str(scene), "--samples", *map(str, SAMPLES),
                                    "--repeats", str(REPEATS), "--out", str(out), "--force"])
    assert status == 0, stderr
    return {"scene": scene, "out": out, "stdout": stdout, "stderr": stderr, "tmp": tmp,
            "data": json.loads((out / "bench.json").read_text(encoding="utf-8"))}


def _blender_version() -> str:
    import bpy

    return "{}.{}.".format(*bpy.app.version[:2])  # 4.2, 4.5 (make compat) or 5.0


def test_outputs_parse_one_row_per_scene_and_samples(bench):
    data, out = bench["data"], bench["out"]
    assert data["format"] == "prismlab-bench/1" and "OpenCV" in data["pixel_convention"]
    assert data["machine"]["cores"] >= 1 and data["versions"]["blender"].startswith(_blender_version())
    assert [(r["scene"], r["samples"]) for r in data["rows"]] == [(str(bench["scene"]), n) for n in SAMPLES]
    assert len(data["runs"]) == REPEATS * len(SAMPLES)
    for row in data["rows"]:
        assert row["repeats"] == REPEATS and row["seeds"] == [5, 6]
        assert row["resolution"] == [160, 160] and row["pixels"] == 160 * 160
        assert row["exposures"]["before"]["targets"] == row["exposures"]["after"]["targets"] == 9
    assert (out / "keep.txt").read_text() == "not the bench's\n"
    assert sorted(p.name for p in out.iterdir()) == ["bench.json", "bench.md", "keep.txt"]

    md = (out / "bench.md").read_text(encoding="utf-8")
    assert bench["stdout"] == md
    for exposure in ("before", "after"):
        block = md.split(f"**{exposure} exposure**")[1].split("\n\n")[1]
        lines = block.strip().splitlines()
        header = [c.strip() for c in lines[0].strip("|").split("|")]
        cells = [[c.strip() for c in line.strip("|").split("|")] for line in lines[2:]]
        assert len(cells) == len(SAMPLES)
        for row, line in zip(data["rows"], cells):
            e = row["exposures"][exposure]
            printed = dict(zip(header, line))
            assert printed["samples"] == str(row["samples"])
            assert float(printed["RMS px"]) == pytest.approx(e["rms_px"], abs=5e-5)
            assert float(printed["1/(RMS²·CPU s)"]) == pytest.approx(e["precision_per_cpu_s"], abs=0.05)


def test_one_progress_line_per_render(bench):
    lines = [line for line in bench["stderr"].splitlines() if line.startswith("bench ")]
    assert len(lines) == REPEATS * len(SAMPLES)
    assert lines[-1].startswith(f"bench {len(lines)}/{len(lines)}: ")


def test_seconds_finite_positive_and_split_by_exposure(bench):
    for run in bench["data"]["runs"]:
        parts = [run["exposures"][e] for e in ("before", "after")]
        for value in [run["cpu_s"], run["wall_s"], *(p[k] for p in parts for k in ("cpu_s", "wall_s"))]:
            assert math.isfinite(value) and value > 0
        # The exposures' Cycles renders lie inside the whole render (scene.json rounds them to 1 ms).
        assert sum(p["cpu_s"] for p in parts) <= run["cpu_s"] + 2e-3
        assert sum(p["wall_s"] for p in parts) <= run["wall_s"] + 2e-3


def test_errors_are_the_analyzers_for_the_same_render(bench):
    """Re-render one bench run (same samples, seed, scene) and analyze it: the same RMS, worst and count."""
    run = bench["data"]["runs"][-1]
    folder = bench["tmp"] / "again"
    assert _main(["render", str(bench["scene"]), "--out", str(folder),
                  "--samples", str(run["samples"]), "--seed", str(run["seed"])])[0] == 0
    assert _main(["analyze", str(folder)])[0] == 0
    errors = json.loads((folder / "summary.json").read_text())["error_vs_centroid_truth_px"]
    for exposure in ("before", "after"):
        mine = run["exposures"][exposure]
        assert mine["rms_px"] == errors[exposure]["rms_px"]
        assert mine["worst_px"] == errors[exposure]["worst_px"]
        assert mine["worst_label"] == errors[exposure]["worst_label"]
        assert mine["targets"] == errors[exposure]["count"]


def test_medians_and_figures_of_merit_as_documented(bench):
    data = bench["data"]
    docs = (DOCS / "bench.md").read_text(encoding="utf-8")
    for name, text in data["definitions"].items():
        assert f"`{name}`" in docs, name
    assert "1 / (RMS² · CPU-s)" in data["definitions"]["precision_per_cpu_s"] and "1 / (RMS² · CPU-s)" in docs
    assert "samples · (rms_px / 0.01)²" in data["definitions"]["samples_for_0.01px"]
    assert "samples · (rms_px / 0.01)²" in docs
    runs = data["runs"]
    for row in data["rows"]:
        mine = [r for r in runs if r["samples"] == row["samples"]]
        assert sorted(r["seed"] for r in mine) == row["seeds"]
        for exposure in ("before", "after"):
            e = row["exposures"][exposure]
            for key in ("cpu_s", "wall_s", "rms_px", "worst_px"):
                assert e[key] == statistics.median(r["exposures"][exposure][key] for r in mine)
            rms, cpu, n = e["rms_px"], e["cpu_s"], row["samples"]
            assert e["precision_per_cpu_s"] == pytest.approx(1 / (rms**2 * cpu), rel=1e-12)
            assert e["samples_for_0.01px"] == pytest.approx(n * (rms / 0.01) ** 2, rel=1e-12)
            assert e["cpu_s_for_0.01px"] == pytest.approx(cpu * (rms / 0.01) ** 2, rel=1e-12)
            assert e["cpu_s_per_target"] == pytest.approx(cpu / 9, rel=1e-12)
            assert e["cpu_s_per_megapixel"] == pytest.approx(cpu / 0.0256, rel=1e-12)
            assert e["cpu_over_wall"] == pytest.approx(cpu / e["wall_s"], rel=1e-12)
            first = data["rows"][0]["exposures"][exposure]["precision_per_cpu_s"]
            assert e["precision_vs_fewest_samples"] == pytest.approx(e["precision_per_cpu_s"] / first, rel=1e-12)
        assert row["after_over_before_cpu"] == pytest.approx(
            row["exposures"]["after"]["cpu_s"] / row["exposures"]["before"]["cpu_s"], rel=1e-12)
    # Repeats really differ: another seed, other noise.
    first = [r["exposures"]["after"]["rms_px"] for r in runs if r["samples"] == SAMPLES[0]]
    assert first[0] != first[1]
    for fit in data["scaling"]:
        rms = [row["exposures"][fit["exposure"]]["rms_px"] for row in data["rows"]]
        assert fit["rms_exponent"] == pytest.approx(np.polyfit(np.log(SAMPLES), np.log(rms), 1)[0], rel=1e-9)
        # The error falls with the samples (8 vs 4 samples: 2x the samples, about 0.7x the RMS).
        assert fit["rms_exponent"] < -0.2


@pytest.mark.parametrize("args, message", [
    (["--samples", "0"], "must be >= 1"),
    (["--samples", "x"], "argument --samples"),
    (["--repeats", "0"], "must be >= 1"),
    (["--resolution", "4", "4"], "--resolution: must be two whole numbers"),
    (["--samples", "4", "4"], "--samples: given more than once: 4"),
    (["--samples"], "expected at least one argument"),
])
def test_bad_arguments_exit_2_and_write_nothing(bench, args, message):
    out = bench["tmp"] / "bad"
    status, stdout, stderr = _main(["bench", str(bench["scene"]), *args, "--out", str(out)])
    assert status == 2 and message in stderr and stdout == ""
    assert not out.exists()


def test_missing_scene_and_non_empty_out_refused(bench):
    out = bench["tmp"] / "missing"
    status, _, stderr = _main(["bench", str(bench["tmp"] / "nope.toml"), "--out", str(out)])
    assert status == 2 and "nope.toml" in stderr and not out.exists()
    same = bench["scene"].parent / "." / bench["scene"].name
    status, _, stderr = _main(["bench", str(bench["scene"]), str(same), "--out", str(out)])
    assert status == 2 and "scene: given more than once" in stderr and not out.exists()
    status, stdout, stderr = _main(["bench", str(bench["scene"]), "--samples", "4", "--out", str(bench["out"])])
    assert status == 2 and "not empty; use --force" in stderr and stdout == ""
    assert "bench " not in stderr  # refused before any render


def test_help():
    status, stdout, _ = _main(["bench", "--help"])
    assert status == 0 and "--repeats" in stdout and "default: 16 32 64" in stdout


def test_exponents_shown_only_when_fitted(bench):
    from prismlab.studies.bench import bench_markdown

    data = bench["data"]
    assert "**scaling over" in bench_markdown(data)
    single = {**data, "scaling": [{**s, "rms_exponent": None, "cpu_exponent": None} for s in data["scaling"]]}
    assert "**scaling over" not in bench_markdown(single) and "**after exposure**" in bench_markdown(single)


def test_regions_flag_compares_full_and_region_renders_of_each_configuration(tmp_path):
    """Region renders are bit-identical inside their windows, so both modes measure the same errors."""
    scene = tmp_path / "tiny.toml"
    scene.write_text(TINY, encoding="utf-8")
    out = tmp_path / "out"
    status, stdout, stderr = _main(["bench", str(scene), "--samples", "4", "--regions", "--out", str(out)])
    assert status == 0, stderr
    data = json.loads((out / "bench.json").read_text(encoding="utf-8"))
    assert data["settings"]["regions_compared"] is True
    assert [(r["samples"], r["regions"]) for r in data["rows"]] == [(4, False), (4, True)]
    full, regions = data["rows"]
    # the 9 holes are about 13 px apart: their windows overlap, but merging them would render more pixels
    assert full["windows"] is None and regions["windows"] == {"before": 9, "after": 9}
    assert len(re.findall(r"^bench \d/2: .*4 samples seed 5, regions: ", stderr, re.M)) == 1
    for exposure in ("before", "after"):
        f, r = full["exposures"][exposure], regions["exposures"][exposure]
        for key in ("rms_px", "worst_px", "targets"):
            assert f[key] == r[key], (exposure, key)
        assert f["cpu_vs_full"] is None
        assert r["cpu_vs_full"] == pytest.approx(r["cpu_s"] / f["cpu_s"], rel=1e-12)
    assert "| regions (9 / 9 windows) |" in stdout and "| full |" in stdout
    assert {(s["regions"], s["exposure"]) for s in data["scaling"]} == {
        (m, e) for m in (False, True) for e in ("before", "after")}
