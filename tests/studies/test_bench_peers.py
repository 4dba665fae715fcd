"""``prismlab bench --peers`` on a tiny scene: every peer measured, and each one what it claims to be.

prismlab's row must be a region render's errors (``prismlab render --regions`` +
``analyze`` with the same samples and seed report the same numbers), the floor's
a 1-sample full-frame render's, and every post-warp's before exposure prismlab's
own.  No test looks at how many seconds anything took.
"""
from __future__ import annotations

import json
import math

import pytest

from test_bench import TINY, _main

pytestmark = pytest.mark.blender

NAMES = ["prismlab", "prismlab_plain", "prismlab_adaptive", "floor", "postwarp_linear", "postwarp_lanczos4", "postwarp_area"]
# enough samples for adaptive sampling to act (Cycles checks convergence every 16 samples)
SAMPLES = 48


@pytest.fixture(scope="module")
def peers(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("peers")
    scene = tmp / "tiny.toml"
    scene.write_text(TINY, encoding="utf-8")
    status, stdout, stderr = _main(["bench", str(scene), "--peers", "--samples", str(SAMPLES), "--out", str(tmp / "out")])
    assert status == 0, stderr
    return {"scene": scene, "tmp": tmp, "stdout": stdout,
            "data": json.loads((tmp / "out" / "bench.json").read_text(encoding="utf-8"))}


def test_every_peer_is_measured(peers):
    rows = peers["data"]["peers"]
    assert [p["name"] for p in rows] == NAMES
    for p in rows:
        for key in ("cpu_s", "wall_s", "rms_px", "worst_px"):
            assert math.isfinite(p[key]) and p[key] > 0, (p["name"], key)
        assert p["rms_px"] == max(e["rms_px"] for e in p["exposures"].values())
        assert p["cpu_s"] == pytest.approx(sum(e["cpu_s"] for e in p["exposures"].values()))
        assert p["rms_px"] <= p["worst_px"]
        assert all(e["targets"] == 9 for e in p["exposures"].values()), p["name"]
    md = (peers["tmp"] / "out" / "bench.md").read_text(encoding="utf-8")
    assert peers["stdout"] == md and "**peers:" in md
    for name in NAMES:
        assert f"| {name} |" in md


def _analyzed(peers, name, *args):
    folder = peers["tmp"] / name
    assert _main(["render", str(peers["scene"]), "--out", str(folder), *args])[0] == 0
    assert _main(["analyze", str(folder), "--no-figures"])[0] == 0
    assert not (folder / "distortion.png").exists()
    return json.loads((folder / "summary.json").read_text())["error_vs_centroid_truth_px"]


def test_prismlab_is_a_region_render_and_the_floor_a_one_sample_full_render(peers):
    rows = {p["name"]: p for p in peers["data"]["peers"]}
    seed = "5"
    for name, args in (("prismlab", ["--regions", "--samples", str(SAMPLES)]), ("floor", ["--samples", "1"])):
        err = _analyzed(peers, name, "--seed", seed, *args)
        for exposure in ("before", "after"):
            mine = rows[name]["exposures"][exposure]
            assert mine["rms_px"] == err[exposure]["rms_px"] and mine["worst_px"] == err[exposure]["worst_px"]
    assert rows["prismlab"]["regions"] is True and rows["floor"]["regions"] is False
    # the floor at 1 sample is far noisier than prismlab at 48 over the same scene
    assert rows["floor"]["rms_px"] > 2 * rows["prismlab"]["rms_px"]


def test_exact_windows_equal_plain_ones_pixel_for_pixel(peers):
    """prismlab's default (adaptive windows, the edge pixels that stopped early rendered again) is the plain
    render of every window pixel at all samples, bit for bit, and did re-render some pixels."""
    rows = {p["name"]: p for p in peers["data"]["peers"]}
    plain = rows["prismlab_plain"]
    assert plain["pixels_differing"] == {"before": 0, "after": 0}
    assert plain["centroid_change_max_px"] == {"before": 0.0, "after": 0.0}
    for exposure in ("before", "after"):
        assert plain["exposures"][exposure]["rms_px"] == rows["prismlab"]["exposures"][exposure]["rms_px"]
        again = rows["prismlab"]["rerendered"][exposure]
        assert 0 < again["pixels"] <= again["window_pixels"] and again["windows"] >= 1, exposure


def test_adaptive_windows_change_few_pixels_and_hardly_any_centroid(peers):
    rows = {p["name"]: p for p in peers["data"]["peers"]}
    adaptive = rows["prismlab_adaptive"]
    assert adaptive["regions"] is True
    for exposure in ("before", "after"):
        # 9 holes of ~7 px: about 200 partial pixels; only the few whose even and odd samples agree change
        assert adaptive["pixels_differing"][exposure] < 40, exposure
        # a pixel stopped at 16 or 32 of 48 samples moves its hole's centroid by less than the noise does
        exact = rows["prismlab"]["exposures"][exposure]
        assert adaptive["centroid_change_max_px"][exposure] < exact["worst_px"], exposure
        assert adaptive["exposures"][exposure]["rms_px"] == pytest.approx(exact["rms_px"], rel=0.25)


def test_post_warps_start_from_prismlabs_own_before_exposure(peers):
    rows = {p["name"]: p for p in peers["data"]["peers"]}
    for name in NAMES[4:]:
        assert rows[name]["exposures"]["before"] == rows["prismlab"]["exposures"]["before"]
        # the warp's cost is its map (the exact trace of every pixel, ~20x the resampling on this scene)
        assert 0 <= rows[name]["remap_cpu_s"] < rows[name]["map_cpu_s"], name
        assert rows[name]["exposures"]["after"]["cpu_s"] == pytest.approx(rows[name]["map_cpu_s"] + rows[name]["remap_cpu_s"])
    assert rows["postwarp_area"]["supersampling"] == 4 and rows["postwarp_linear"]["supersampling"] == 1
    afters = {rows[n]["exposures"]["after"]["rms_px"] for n in NAMES[4:]}
    assert len(afters) == 3  # three different resamplings


def test_adaptive_windows_need_region_rendering(peers, tmp_path):
    status, _, stderr = _main(["render", str(peers["scene"]), "--full-frame", "--adaptive-windows",
                                 "--out", str(tmp_path / "out")])
    assert status == 2 and "--adaptive-windows: needs region rendering" in stderr
    assert not (tmp_path / "out").exists()
    folder = tmp_path / "adaptive"
    assert _main(["render", str(peers["scene"]), "--regions", "--adaptive-windows", "--samples", str(SAMPLES),
                  "--out", str(folder)])[0] == 0
    record = json.loads((folder / "scene.json").read_text())
    assert record["render"]["adaptive_sampling"].startswith("windows") and record["render"]["regions"] is True


@pytest.mark.parametrize("argv", [["--samples", "4", "8"], ["--repeats", "2"], ["--regions"]])
def test_peers_takes_one_scene_and_one_sample_count(tmp_path, argv):
    scene = tmp_path / "tiny.toml"
    scene.write_text(TINY, encoding="utf-8")
    status, _, stderr = _main(["bench", str(scene), "--peers", *argv, "--out", str(tmp_path / "out")])
    assert status == 2 and "--peers" in stderr
    assert not (tmp_path / "out").exists()
