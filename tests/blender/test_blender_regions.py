"""Region renders (``[render] regions = true``): one Cycles border render per target window.

A region render of a small scene must equal the full-frame render with the
same seed bit for bit inside every window and be exactly 0 outside, carry the
same EXR layout and header, and give ``prismlab analyze`` the same
measurements.  16 samples: only the equality matters here, not the noise.
"""
from __future__ import annotations

import json
import os
import tomllib
from pathlib import Path

import numpy as np
import OpenEXR
import pytest

pytest.importorskip("bpy")  # prismlab.blender.render imports it; collected without Blender too: -m "not blender" then deselects it by its marker

from conftest import SCENES
import small_scenes
from prismlab import cli
from prismlab.blender import render
from prismlab.optics import trace
from prismlab.optics import checks, render_plan
from prismlab.scene import errors, reader

pytestmark = pytest.mark.blender

PLATE = 'title = "small plate, regions"\n' + small_scenes.PLATE + """[render]
samples = 16
seed = 3
backlight_strength = 0.75
"""

COLLIMATORS = 'title = "small collimators, regions"\n' + small_scenes.COLLIMATORS + """[collimators]
angles_deg = [0, 10]
diameter_arcmin = 60.0
[render]
samples = 8
"""

EXPOSURES = ("before", "after")


def _write(tmp: Path, name: str, text: str, **render_keys) -> Path:
    data = tomllib.loads(text)
    data["render"].update(render_keys)
    path = tmp / f"{name}.toml"
    path.write_text(reader.dumps_toml(reader.from_dict(data)), encoding="utf-8")
    return path


def _read(path: Path) -> tuple[np.ndarray, dict]:
    exr = OpenEXR.File(str(path), separate_channels=True)
    planes = {c: np.asarray(exr.channels()[c].pixels) for c in "RGB"}
    assert all(p.dtype == np.float32 for p in planes.values())
    return np.stack([planes[c] for c in "RGB"], axis=-1), exr.header()


def _window_mask(scene, exposure) -> np.ndarray:
    w, h = scene.camera.resolution_px
    mask = np.zeros((h, w), bool)
    for x0, y0, x1, y1 in render_plan.plan_render(scene).exposures[exposure].windows:
        mask[y0:y1 + 1, x0:x1 + 1] = True
    return mask


@pytest.fixture(scope="module")
def plate_pair(tmp_path_factory):
    """(scene, full-frame render folder, region render folder via the CLI's --regions)."""
    tmp = tmp_path_factory.mktemp("regions")
    path = _write(tmp, "plate", PLATE)
    full = render.render_exposures(path, out_dir=tmp / "full", regions=False)
    assert cli.main(["render", str(path), "--out", str(tmp / "regions"), "--regions"]) == 0
    return checks.resolve_scene(path), full, tmp / "regions"


def test_region_render_equals_the_full_render_inside_the_windows_and_is_zero_outside(plate_pair):
    scene, full, regions = plate_pair
    for exposure in EXPOSURES:
        a, _ = _read(full / f"{exposure}.exr")
        b, _ = _read(regions / f"{exposure}.exr")
        assert a.shape == b.shape == (200, 240, 3)
        mask = _window_mask(scene, exposure)
        assert np.array_equal(a[mask], b[mask]), exposure
        assert np.all(b[~mask] == 0.0), exposure
        assert np.count_nonzero(b) > 0 and 0.01 < mask.mean() < 0.5, exposure
        # every lit pixel of the full frame lies in a window: the images are identical
        assert np.array_equal(a, b), exposure


def test_exact_adaptive_windows_equal_the_full_render_bit_for_bit(tmp_path):
    """At 64 samples adaptive sampling stops many window pixels early (Cycles first checks after 16); the
    default region render re-renders the edge pixels among them and equals the full frame everywhere.
    Collimators keep plain windows (adaptive sampling changes some of their full-sample pixels)."""
    path = _write(tmp_path, "plate64", PLATE, samples=64)
    full = render.render_exposures(path, out_dir=tmp_path / "full", regions=False)
    regions = render.render_exposures(path, out_dir=tmp_path / "regions", regions=True)
    record = json.loads((regions / "scene.json").read_text())
    assert record["render"]["window_sampling"] == "exact" and record["render"]["adaptive_sampling"] is False
    for exposure in EXPOSURES:
        a, _ = _read(full / f"{exposure}.exr")
        b, _ = _read(regions / f"{exposure}.exr")
        assert np.array_equal(a, b), exposure
        again = record["exposures"][exposure]["rerendered"]
        assert again["stopped_early"] > again["pixels"] > 0 and again["window_pixels"] >= again["pixels"], exposure
    collimators = _write(tmp_path, "collimators", COLLIMATORS)
    folder = render.render_exposures(collimators, out_dir=tmp_path / "collimators", regions=True)
    record = json.loads((folder / "scene.json").read_text())
    assert record["render"]["window_sampling"] == "plain"
    assert all("rerendered" not in record["exposures"][e] for e in EXPOSURES)


def test_windows_cover_each_target_image_and_merge_only_when_cheaper():
    scene = reader.from_dict(tomllib.loads(PLATE))
    w, h = scene.camera.resolution_px
    for exposure in EXPOSURES:
        windows = render_plan.plan_render(scene).exposures[exposure].windows
        count = np.zeros((h, w), int)
        for x0, y0, x1, y1 in windows:
            assert 0 <= x0 <= x1 < w and 0 <= y0 <= y1 < h
            count[y0:y1 + 1, x0:x1 + 1] += 1
        # holes 4 mm apart (about 16 px): diagonal neighbours' windows may share corner pixels, and merging
        # them would render more pixels than the two, so they stay apart (rendered at most twice there)
        assert count.max() <= 2, exposure
        for i, a in enumerate(windows):
            for b in windows[i + 1:]:
                if a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]:
                    box = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
                    assert render_plan._area(box) > render_plan._area(a) + render_plan._area(b), (exposure, a, b)
        for target in scene.targets():
            poly = trace.image_outline_px(scene, target, exposure)
            lo = np.floor(poly.min(axis=0) - render_plan.REGION_TOLERANCE_PX + 0.5).astype(int)
            hi = np.floor(poly.max(axis=0) + render_plan.REGION_TOLERANCE_PX + 0.5).astype(int)
            inside = [x0 <= lo[0] and y0 <= lo[1] and hi[0] <= x1 and hi[1] <= y1 for x0, y0, x1, y1 in windows]
            assert sum(inside) == 1, (exposure, target.label)


def test_windows_of_a_dense_plate_stay_small():
    """fig6 at 400 px: its holes' windows overlap along the rows and diagonals; merging every overlapping pair
    into its bounding box made one window over 54 % of the frame."""
    scene = checks.resolve_scene(SCENES / "fig6.toml", resolution=(400, 400))
    for exposure in EXPOSURES:
        windows = render_plan.plan_render(scene).exposures[exposure].windows
        assert len(windows) == len(scene.targets()) == 49, exposure
        assert sum(render_plan._area(box) for box in windows) < 0.04 * 400 * 400, exposure


def test_region_render_keeps_the_exr_contract_and_records_the_windows(plate_pair):
    scene, full, regions = plate_pair
    record = json.loads((regions / "scene.json").read_text())
    full_record = json.loads((full / "scene.json").read_text())
    windows = {e: len(render_plan.plan_render(scene).exposures[e].windows) for e in EXPOSURES}
    assert record["render"]["regions"] is True and record["render"]["windows"] == windows
    assert full_record["render"]["regions"] is False and full_record["render"]["windows"] is None
    assert record["scene"]["render"]["regions"] is True and full_record["scene"]["render"]["regions"] is False
    assert record["render"]["window_sampling"] == "exact" and full_record["render"]["window_sampling"] is None
    assert {k: v for k, v in record["render"].items() if k not in ("regions", "windows", "window_sampling")} == \
        {k: v for k, v in full_record["render"].items() if k not in ("regions", "windows", "window_sampling")}
    varying = {"prismlab:seconds", "prismlab:cpu_seconds", "prismlab:scene", "prismlab:render", "prismlab:title"}
    for exposure in EXPOSURES:
        _, ha = _read(full / f"{exposure}.exr")
        _, hb = _read(regions / f"{exposure}.exr")
        assert sorted(ha) == sorted(hb)
        for key in ha:
            if key not in varying:
                assert str(ha[key]) == str(hb[key]), key
        assert json.loads(hb["prismlab:render"]) == record["render"]
        assert hb["prismlab:exposure"] == exposure and float(hb["prismlab:cpu_seconds"]) > 0


def test_analyze_measures_a_region_render_as_the_full_render(plate_pair, capsys):
    _, full, regions = plate_pair
    for folder in (full, regions):
        assert cli.main(["analyze", str(folder)]) == 0
    capsys.readouterr()
    for name in ("measurements.csv", "distortion.csv", "table1.csv", "table2.csv"):
        assert (full / name).read_text() == (regions / name).read_text(), name
    a, b = (json.loads((f / "summary.json").read_text()) for f in (full, regions))
    assert a["error_vs_centroid_truth_px"] == b["error_vs_centroid_truth_px"]
    assert a["targets"] == b["targets"] and a["targets"]["found_before"] == 11


def test_collimator_region_render_equals_the_full_render(tmp_path):
    full = render.render_exposures(_write(tmp_path, "full", COLLIMATORS, regions=False), out_dir=tmp_path / "full")
    regions = render.render_exposures(_write(tmp_path, "regions", COLLIMATORS, regions=True),
                                      out_dir=tmp_path / "regions")
    scene = checks.resolve_scene(tmp_path / "regions.toml")
    for exposure in EXPOSURES:
        a, _ = _read(full / f"{exposure}.exr")
        b, _ = _read(regions / f"{exposure}.exr")
        assert np.count_nonzero(a) > 0 and np.array_equal(a, b), exposure
        assert len(render_plan.plan_render(scene).exposures[exposure].windows) == len(scene.targets()) == 5


@pytest.mark.parametrize("value", [1, "yes", 0.0])
def test_bad_regions_key_is_refused_naming_it(tmp_path, value):
    data = tomllib.loads(PLATE)
    data["render"]["regions"] = value
    with pytest.raises(errors.SpecError, match=r"render\.regions: must be true or false"):
        reader.from_dict(data)
    path = tmp_path / "bad.toml"
    path.write_text(PLATE.replace("seed = 3", f"seed = 3\nregions = {json.dumps(value)}"), encoding="utf-8")
    assert cli.main(["render", str(path), "--out", str(tmp_path / "out"), "--regions"]) == 2
    assert not (tmp_path / "out").exists()


def test_regions_key_round_trips_and_defaults_to_regions_wherever_exact():
    assert reader.from_dict(tomllib.loads(PLATE)).render.regions is None
    assert reader.from_dict(tomllib.loads(PLATE)).render_regions is True
    fresnel = tomllib.loads(PLATE)
    fresnel["prism"]["fresnel"] = True
    assert reader.from_dict(fresnel).render_regions is False  # its ghosts fall outside the windows
    fresnel["render"]["regions"] = True
    assert reader.from_dict(fresnel).render_regions is True
    assert "regions =" not in reader.dumps_toml(reader.from_dict(tomllib.loads(PLATE)))
    scene = reader.from_dict(tomllib.loads(PLATE.replace("seed = 3", "seed = 3\nregions = true")))
    assert scene.render.regions is True
    assert reader.from_dict(tomllib.loads(reader.dumps_toml(scene))) == scene


def test_cli_regions_flag_takes_no_value(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["render", "scene.toml", "--regions=yes"])
    assert exc.value.code == 2
    assert "--regions" in capsys.readouterr().err


@pytest.mark.parametrize("fresnel, options, regions", [
    (False, [], True), (False, ["--full-frame"], False), (True, [], False), (True, ["--regions"], True),
])
def test_regions_are_the_default_wherever_exact_and_scene_json_records_the_mode(tmp_path, capsys, fresnel, options,
                                                                               regions):
    data = tomllib.loads(PLATE)
    data["prism"]["fresnel"] = fresnel
    path = tmp_path / "scene.toml"
    path.write_text(reader.dumps_toml(reader.from_dict(data)), encoding="utf-8")
    out = tmp_path / "out"
    assert cli.main(["render", str(path), "--out", str(out), "--samples", "1", "--resolution", "80", "64",
                     *options]) == 0
    record = json.loads((out / "scene.json").read_text())
    assert record["render"]["regions"] is regions and record["scene"]["render"]["regions"] is regions
    assert (record["render"]["windows"] is None) is not regions
    for exposure in EXPOSURES:
        _, header = _read(out / f"{exposure}.exr")
        assert json.loads(header["prismlab:render"])["regions"] is regions
        assert json.loads(header["prismlab:scene"])["render"]["regions"] is regions


def test_full_frame_and_regions_flags_exclude_each_other(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["render", "fig6", "--regions", "--full-frame"])
    assert exc.value.code == 2 and "not allowed with argument" in capsys.readouterr().err


def test_uncompressed_window_files_are_read_exactly_and_a_missing_scanline_is_refused(tmp_path):
    from prismlab.blender import exr

    rng = np.random.default_rng(7)
    planes = {c: rng.random((5, 7), dtype=np.float32) for c in "RGB"}
    path = tmp_path / "window.exr"
    OpenEXR.File({"compression": OpenEXR.NO_COMPRESSION, "type": OpenEXR.scanlineimage},
                 {c: planes[c] for c in "RGB"}).write(str(path))
    read = exr.read_uncompressed(path)
    assert sorted(read) == ["B", "G", "R"] and all(np.array_equal(read[c], planes[c]) for c in "RGB")
    # the offset table (5 uint64) ends where the first scanline block begins
    data = bytearray(path.read_bytes())
    table = next(p for p in range(8, len(data) - 40) if int.from_bytes(data[p:p + 8], "little") == p + 40)
    second = int.from_bytes(data[table + 8:table + 16], "little")
    data[second:second + 4] = (0).to_bytes(4, "little")  # the second scanline claims row 0: row 1 is missing
    path.write_bytes(bytes(data))
    with pytest.raises(exr.ExrLayoutError, match="1 scanlines missing"):
        exr.read_uncompressed(path)


def test_a_tipped_scene_takes_the_before_exposure_of_its_untipped_twin(tmp_path):
    """The report renders curve 1's before exposure once for the tipped curves 2-5: camera tipping and the
    prism are the after exposure's only, so a tipped scene rendered in full has the untipped twin's before
    pixels bit for bit; rendered with ``before_from``, it takes them (its own header) and analyzes alike;
    a folder of another scene is refused."""
    untipped = _write(tmp_path, "flat", COLLIMATORS)
    data = tomllib.loads(COLLIMATORS)
    data["camera"]["tip_deg"], data["camera"]["tip_azimuth_deg"] = 0.4, 45.0
    data["title"] = "tipped twin"
    tipped = tmp_path / "tipped.toml"
    tipped.write_text(reader.dumps_toml(reader.from_dict(data)), encoding="utf-8")
    flat = render.render_exposures(untipped, out_dir=tmp_path / "flat_r")
    full = render.render_exposures(tipped, out_dir=tmp_path / "full_r")
    reused = render.render_exposures(tipped, out_dir=tmp_path / "reused_r", before_from=flat)
    for folder in (full, reused):
        assert np.array_equal(_read(folder / "before.exr")[0], _read(flat / "before.exr")[0])
        assert np.array_equal(_read(folder / "after.exr")[0], _read(full / "after.exr")[0])
    assert _read(reused / "before.exr")[1]["prismlab:scene"] == _read(full / "before.exr")[1]["prismlab:scene"]
    record = json.loads((reused / "scene.json").read_text())
    assert record["exposures"]["before"]["reused_from"] == str(flat)
    assert cli.main(["analyze", str(reused), "--no-figures", "--method", "fit"]) == 0
    assert cli.main(["analyze", str(full), "--no-figures", "--method", "fit"]) == 0
    assert (reused / "measurements.csv").read_text() == (full / "measurements.csv").read_text().replace(
        "full_r", "reused_r")
    other = _write(tmp_path, "other", COLLIMATORS, samples=4)
    with pytest.raises(ValueError, match="not this scene's"):
        render.render_exposures(other, out_dir=tmp_path / "other_r", before_from=flat)


def test_window_folders_of_killed_processes_are_removed_before_a_render_s_own(tmp_path, monkeypatch):
    from prismlab.blender import windows
    import subprocess
    import sys
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True)
    orphan = tmp_path / f"{windows.WINDOW_FOLDER}{int(gone.stdout)}-abc"
    alive = tmp_path / f"{windows.WINDOW_FOLDER}{os.getpid()}-def"
    unnamed = tmp_path / f"{windows.WINDOW_FOLDER}xyz"  # an old-style name: not ours to judge
    for folder in (orphan, alive, unnamed):
        folder.mkdir()
        (folder / "after-window.exr").write_bytes(b"x")
    monkeypatch.setattr(windows, "MEMORY_FOLDERS", (str(tmp_path),))
    with windows._window_files(tmp_path / "scratch") as files:
        assert files.parent == tmp_path and files.name.startswith(f"{windows.WINDOW_FOLDER}{os.getpid()}-")
        assert not orphan.exists() and alive.exists() and unnamed.exists()
    assert not files.exists()
