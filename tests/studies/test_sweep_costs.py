"""A sweep item's seconds by stage (issue 24): rendered in this process (``render_item``, no Dask) on a 240 x 200 px
scene at 8 samples, two items one after the other; the stages of ``item.json`` add up to the item's own CPU and
wall seconds, Cycles' part is what the renderer recorded in ``scene.json``, and the manifest's cost columns read
with pandas equal ``item.json``'s."""
from __future__ import annotations

import io
import json

import pytest

bpy = pytest.importorskip("bpy")  # collected without Blender too: -m "not blender" then deselects it by its marker

import pandas as pd

from prismlab.studies.sweep import COST_COLUMNS, item_task, load_sweep, manifest_csv
from prismlab.studies.sweep_worker import STAGES, render_item
from prismlab.studies.sweep_folder import ITEMS_DIR, STAGING_DIR

from small_scenes import PLATE

pytestmark = pytest.mark.blender

SWEEP = """
base = "small.toml"
seed = 5
samples = 8
regions = true
[grid]
"sensor.read_noise_e" = [2.0, 20.0]
[sensor]
psf = "gaussian"
psf_sigma_px = 0.6
bit_depth = 12
"""
# The stages are laps of one clock; what lies outside them is the few statements between the task's start and its
# first lap and after its last one (the item.json write): milliseconds.
TOLERANCE_S = 0.05


def test_stages_add_up_to_the_item(tmp_path):
    (tmp_path / "small.toml").write_text('title = "small"\n' + PLATE)
    (tmp_path / "sweep.toml").write_text(SWEEP)
    sweep = load_sweep(tmp_path / "sweep.toml")
    out = tmp_path / "out"
    (out / STAGING_DIR).mkdir(parents=True)
    results, plates = [], []
    for item in sweep.items:
        results.append(render_item(item_task(out, sweep, item)))
        plates.append(bpy.data.objects["prismlab.plate"].as_pointer())
    assert plates[0] == plates[1]  # the worker's session kept, and its plate: item 1 changed only the seed
    for result in results:
        info = json.loads((out / ITEMS_DIR / result["id"] / "item.json").read_text())
        stages = info["stages"]
        assert list(stages) == list(STAGES)
        assert all(s["cpu_s"] >= 0 for s in stages.values())
        in_task = [name for name in STAGES if name != "scheduler"]
        cpu = sum(stages[n]["cpu_s"] for n in in_task)
        wall = sum(stages[n]["wall_s"] for n in in_task)
        assert cpu == pytest.approx(info["cpu_seconds_worker_process"], abs=TOLERANCE_S)
        assert wall == pytest.approx(info["seconds"], abs=TOLERANCE_S)
        exposures = json.loads((out / ITEMS_DIR / result["id"] / "scene.json").read_text())["exposures"].values()
        cycles = sum(e["cycles_cpu_seconds"] for e in exposures)
        assert cycles > 0 and stages["cycles"]["cpu_s"] == pytest.approx(cycles, abs=2e-3)
        assert stages["cycles"]["cpu_s"] + stages["windows"]["cpu_s"] == pytest.approx(
            sum(e["cpu_seconds"] for e in exposures), abs=2e-3)
        for name in ("scene_build", "truth", "sensor", "analysis_exr", "writing"):
            assert stages[name]["cpu_s"] > 0 and stages[name]["wall_s"] > 0, name
    # the first item of a worker has no previous one: its scheduler stage has no wall seconds; the second has
    assert results[0]["stages"]["scheduler"]["wall_s"] is None
    assert results[1]["stages"]["scheduler"]["wall_s"] >= 0
    frame = pd.read_csv(io.StringIO(manifest_csv(out, sweep, {})), dtype={"id": str})
    assert set(COST_COLUMNS) <= set(frame.columns)
    for result, (_, row) in zip(results, frame.iterrows()):
        assert row["cpu_s"] == pytest.approx(result["cpu_seconds_worker_process"], abs=1e-4)
        for name in STAGES:
            assert row[f"cpu_s_{name}"] == pytest.approx(result["stages"][name]["cpu_s"], abs=1e-4)
    assert pd.isna(frame.loc[0, "wall_s_scheduler"]) and frame.loc[1, "wall_s_scheduler"] >= 0


def test_a_kept_session_renders_what_a_fresh_one_does(tmp_path):
    """Item 1 rendered after item 0 in the worker's kept session, and alone in a fresh one with another number of
    Cycles threads: the same pixels."""
    import os

    import numpy as np

    from prismlab.analysis.inputs import read_exposure

    (tmp_path / "small.toml").write_text('title = "small"\n' + PLATE)
    (tmp_path / "sweep.toml").write_text(SWEEP.replace("[grid]", "[grid]\n\"prism.base_azimuth_deg\" = [0.0, 90.0]"))
    sweep = load_sweep(tmp_path / "sweep.toml")
    folders = []
    for name, items in (("kept", sweep.items[:2]), ("fresh", sweep.items[1:2])):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        out = tmp_path / name
        (out / STAGING_DIR).mkdir(parents=True)
        threads = len(os.sched_getaffinity(0)) + 1 if name == "fresh" else None  # None: the host's cores
        for item in items:
            result = render_item(item_task(out, sweep, item, cycles_threads=threads))
            assert threads is None or result["cycles_threads"] == threads
        folders.append(out / ITEMS_DIR / sweep.items[1].id)
    for name in ("before", "after"):
        a, b = (read_exposure(f / f"{name}.exr", name).image for f in folders)
        assert a.any() and np.array_equal(a, b)
        assert (folders[0] / f"{name}.png").read_bytes() == (folders[1] / f"{name}.png").read_bytes()
