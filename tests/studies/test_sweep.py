"""prismlab sweep end to end on a local Dask cluster of 2 workers: a 4-item sweep at 240 x 200 px, 8 samples,
killed mid-way with SIGKILL and resumed (no item rendered twice, none lost); manifest and truth.csv checked
against the exact trace; another sweep file refused for the same folder."""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import cv2
import pytest

# the in-process runs below start their workers from a client that imported bpy
bpy = pytest.importorskip("bpy")  # collected without Blender too: -m "not blender" then deselects it by its marker

from prismlab import cli
from prismlab.optics import trace
from prismlab.studies.sweep import run_sweep
from prismlab.studies.items import ITEM_JSON, TRUTH_CSV, read_truth_csv
from prismlab.studies.sweep_folder import ITEMS_DIR, MANIFEST, SWEEP_JSON

from small_scenes import PLATE
from prismlab.scene import reader

pytestmark = pytest.mark.blender

SWEEP = """
base = "small.toml"
seed = 11
samples = 8
regions = true
[grid]
"prism.base_azimuth_deg" = [20, 200]
[random]
count = 2
"camera.tip_deg" = [0.0, 1.5]
[sensor]
psf = "gaussian"
psf_sigma_px = 0.6
full_well_e = 20000
read_noise_e = 5
bit_depth = 12
"""
ITEM_FILES = {"before.exr", "after.exr", "scene.json", "scene.toml", "truth.csv", "before.png", "after.png", ITEM_JSON}


def _item_state(out: Path) -> dict[str, tuple[int, int]]:
    """(inode, mtime_ns) of each complete item's item.json."""
    state = {}
    for folder in sorted((out / ITEMS_DIR).glob("*")) if (out / ITEMS_DIR).is_dir() else []:
        st = (folder / ITEM_JSON).stat()
        state[folder.name] = (st.st_ino, st.st_mtime_ns)
    return state


def test_sweep_killed_and_resumed_on_two_workers(tmp_path):
    (tmp_path / "small.toml").write_text('title = "small"\n' + PLATE)
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(SWEEP)
    out = tmp_path / "out"

    # 1. Start the sweep on 2 local workers and SIGKILL it (client, scheduler, nannies, workers) as soon as
    #    the first item is complete.
    proc = subprocess.Popen([sys.executable, "-m", "prismlab", "sweep", str(sweep_file), "--out", str(out),
                             "--workers", "2", "--png-analysis"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 600
        while not _item_state(out) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    before_kill = _item_state(out)
    assert 1 <= len(before_kill) < 4, "the run was not killed mid-way"
    for item_id in before_kill:  # what looks complete is complete
        assert {p.name for p in (out / ITEMS_DIR / item_id).iterdir()} == ITEM_FILES

    # 2. The same command again renders only what is missing; the dashboard whose address it prints answers
    #    while the sweep runs (bokeh is a dependency: without it LocalCluster serves none).
    lines: list = []
    answers: dict[str, int] = {}

    def progress(event) -> None:
        lines.append(event)
        if isinstance(event, str) and event.startswith("dashboard: "):
            url = event.removeprefix("dashboard: ")
            assert url.startswith("http://127.0.0.1:") and url.endswith("/status")
            with urllib.request.urlopen(url, timeout=30) as response:
                answers[url] = response.status
                assert b"bokeh" in response.read().lower()

    run = run_sweep(sweep_file, out, workers=2, progress=progress, png_analysis=True)
    assert list(answers.values()) == [200]
    assert run.failed == {}
    assert run.already_done == len(before_kill)
    assert sorted(run.rendered) == sorted(set(f"{n:04d}" for n in range(4)) - set(before_kill))
    after = _item_state(out)
    assert sorted(after) == ["0000", "0001", "0002", "0003"]  # none lost
    assert all(after[i] == before_kill[i] for i in before_kill)  # none rendered twice
    assert str(lines[-1]).startswith("sweep: 4/4 done, ") and ", 0 failed" in str(lines[-1])
    assert not (out / ".staging").exists() or not any((out / ".staging").iterdir())

    # 3. The manifest: every item done, its varied keys, the analyzer's error against the truth.
    record = json.loads((out / SWEEP_JSON).read_text())
    items = {i["id"]: i for i in record["sweep"]["items"]}
    with (out / MANIFEST).open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["id"] for r in rows] == ["0000", "0001", "0002", "0003"]
    for r in rows:  # warn: the item's own EXR analysis warned, and says why
        assert r["status"] == "done" and r["warning"] == "" or r["status"] == "warn" and r["warning"].startswith("exr: "), r
    assert [float(r["prism.base_azimuth_deg"]) for r in rows] == [20, 20, 200, 200]
    for r in rows:
        assert float(r["camera.tip_deg"]) == items[r["id"]]["varied"]["camera.tip_deg"]
        assert 0 < float(r["labelled_rms_before_px"]) < 0.2 and 0 < float(r["png_labelled_rms_after_px"]) < 0.2
        assert float(r["seconds"]) > 0

    # 4. truth.csv is the exact trace of the item's scene; the scene is the sweep's item; the PNGs are 16-bit.
    for item_id, item in items.items():
        folder = out / ITEMS_DIR / item_id
        scene_record = json.loads((folder / "scene.json").read_text())
        scene = reader.from_dict(scene_record["scene"])
        assert scene.prism.base_azimuth_deg == item["varied"]["prism.base_azimuth_deg"]
        assert scene.camera.tip_deg == item["varied"]["camera.tip_deg"]
        assert scene.render.seed == item["render_seed"] and scene.render.samples == 8
        assert scene_record["sensor"]["psf_sigma_px"] == 0.6
        assert json.loads((folder / ITEM_JSON).read_text())["blender"] == scene_record["versions"]["blender"] \
            == bpy.app.version_string
        rows = read_truth_csv(folder / TRUTH_CSV)
        truth = trace.truth(scene)
        assert len(rows) == len(truth) == len(scene.targets())
        for row, t in zip(rows, truth):
            assert row["label"] == t.target.label
            for e in ("before", "after"):
                assert (row[f"x_centroid_{e}"], row[f"y_centroid_{e}"]) == getattr(t, f"centroid_{e}")
                assert (row[f"x_point_{e}"], row[f"y_point_{e}"]) == getattr(t, f"point_{e}")
        png = cv2.imread(str(folder / "after.png"), cv2.IMREAD_UNCHANGED)
        assert png.dtype.name == "uint16" and png.shape == (200, 240) and png.max() <= 4095

    # 5. A rerun renders nothing; another sweep file for the same folder is refused, nothing changed.
    assert run_sweep(sweep_file, out).rendered == []
    other = tmp_path / "other.toml"
    other.write_text(SWEEP.replace("seed = 11", "seed = 12"))
    manifest = (out / MANIFEST).read_text()
    assert cli.main(["sweep", str(other), "--out", str(out)]) == 2
    assert (out / MANIFEST).read_text() == manifest and _item_state(out) == after

    # 6. The analyzer reads the sensor images, estimating their background and noise.
    assert cli.main(["analyze", str(out / ITEMS_DIR / "0000"), "--images", "png"]) == 0
    summary = json.loads((out / ITEMS_DIR / "0000" / "summary.json").read_text())
    assert summary["images"]["kind"] == "png"
    assert summary["images"]["before"]["background"] == pytest.approx(64.0, abs=1.0)  # the black level
    assert summary["images"]["before"]["noise"] == pytest.approx(1.04, rel=0.15)  # 5 e read noise at 0.2 DN/e
    assert summary["targets"]["matched_after"] == summary["targets"]["in_layout"]

    # 7. Damaged items (issue 18): score refuses them by name; a resume renders exactly them again.
    truth = out / ITEMS_DIR / "0001" / TRUTH_CSV
    truth.write_text(truth.read_text()[:200])
    exr = out / ITEMS_DIR / "0002" / "after.exr"
    exr.write_bytes(exr.read_bytes()[:1000])
    assert cli.main(["score", str(out)]) == 2
    run = run_sweep(sweep_file, out)
    assert sorted(run.rendered) == ["0001", "0002"] and run.failed == {}
    state = _item_state(out)
    assert all(state[i] == after[i] for i in ("0000", "0003"))
    assert cli.main(["score", str(out)]) == 0
