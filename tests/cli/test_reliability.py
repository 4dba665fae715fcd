"""Issue 10's reproducers, without Blender: each once crashed, hung or was silently accepted; each is now a
one-line refusal (exit 2, nothing written) or works.  The Blender ones are in test_blender_reliability.py."""
from __future__ import annotations

import json
import os
import re
import shutil
import signal
import tomllib
from pathlib import Path

import pytest

from conftest import SCENES
import small_scenes
import toml_text
from prismlab import cli
from prismlab.outputs import commit
from prismlab.optics import checks, polygons
from prismlab.analysis import synthetic
from prismlab.optics import trace
from prismlab.scene import model, reader

FIG6 = (SCENES / "fig6.toml").read_text()


def _truth(capfd, path: Path) -> tuple[int, str, str]:
    capfd.readouterr()
    rc = cli.main(["truth", str(path)])
    out, err = capfd.readouterr()
    return rc, out, err


def _refused(capfd, path: Path, *fragments: str) -> str:
    before = sorted(p.name for p in path.parent.iterdir())
    rc, out, err = _truth(capfd, path)
    assert rc == 2 and out == "", (rc, err)
    assert err.startswith(f"prismlab: error: {path}: ") and err.count("\n") == 1, err
    assert len(err) < 500, err
    assert "Warning" not in err
    for fragment in fragments:
        assert re.search(fragment, err), err
    assert sorted(p.name for p in path.parent.iterdir()) == before
    return err


def _fig6(tmp_path: Path, table: str, key: str, value, name: str = "scene.toml") -> Path:
    data = tomllib.loads(FIG6)
    data.setdefault(table, {})[key] = value
    path = tmp_path / name
    path.write_text(toml_text.dumps(data), encoding="utf-8")
    return path


# --------------------------------------------------------------------------- 1. thick plates


@pytest.mark.parametrize("thickness", [4.0, 3.8])
def test_1_a_thick_plate_whose_walls_hide_the_holes_is_refused(tmp_path, capfd, thickness):
    path = _fig6(tmp_path, "plate", "thickness_mm", thickness)
    err = _refused(capfd, path, r"plate\.thickness_mm: target \S+ cannot be imaged in the before exposure",
                   "hole's walls hide it entirely")
    assert ": prism" not in err  # the before exposure has no prism


def test_1_a_thick_plate_that_still_shows_every_hole_traces(tmp_path, capfd):
    data = tomllib.loads(FIG6)
    data["plate"]["thickness_mm"] = 3.0
    scene = reader.from_dict(data, "fig6-thick")
    checks.check_scene(scene)
    # The lit image is the overlap of both rims: smaller than the thin plate's, never empty.
    thin = reader.from_dict(tomllib.loads(FIG6), "fig6")
    outer = next(t for t in scene.targets() if t.label == "I-18")
    assert 0 < abs(polygons.polygon_area(trace.image_outline_px(scene, outer, "before"))) < abs(
        polygons.polygon_area(trace.image_outline_px(thin, outer, "before")))


# --------------------------------------------------------------------------- 2. parser limits, FIFOs


@pytest.mark.parametrize("text, fragment", [
    ("a = " + "[" * 500 + "]" * 500, "nested too deeply"),
    ("a = " + "9" * 4301, "not a usable TOML file"),
])
def test_2_parser_limits_are_refused_naming_the_file(tmp_path, capfd, text, fragment):
    path = tmp_path / "scene.toml"
    path.write_text(text)
    _refused(capfd, path, fragment)


def test_2_a_fifo_is_refused_not_waited_on(tmp_path, capfd):
    path = tmp_path / "scene.toml"
    os.mkfifo(path)
    signal.alarm(60)  # a hang fails the test instead of blocking the suite
    try:
        _refused(capfd, path, "not a regular file")
    finally:
        signal.alarm(0)


def test_2_a_huge_scene_file_is_refused_before_it_is_read(tmp_path, capfd):
    path = tmp_path / "scene.toml"
    path.write_text(FIG6 + "\n#" + "x" * reader.SCENE_FILE.max_bytes)
    _refused(capfd, path, f"at most {reader.SCENE_FILE.max_bytes} are read")


@pytest.fixture(scope="module")
def good_folder(tmp_path_factory):
    scene = reader.from_dict(tomllib.loads(small_scenes.PLATE), source="small")
    truth = trace.truth(scene)
    return synthetic.write_render_folder(tmp_path_factory.mktemp("good") / "render", scene,
                                         [t.centroid_before for t in truth], [t.centroid_after for t in truth],
                                         scene_file="small.toml")


def _folder_refused(capfd, folder: Path, command: str, *fragments: str) -> str:
    before = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}
    capfd.readouterr()
    assert cli.main([command, str(folder)]) == 2
    out, err = capfd.readouterr()
    assert err.startswith("prismlab: error: ") and err.count("\n") == 1 and len(err) < 500, err
    for fragment in fragments:
        assert fragment in err, err
    assert {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()} == before
    assert not [p for p in folder.parent.iterdir() if p.name.startswith(f".{folder.name}.")]
    return err


@pytest.mark.parametrize("command", ["analyze", "fit"])
def test_2_a_scene_json_nested_100000_deep_is_refused(good_folder, tmp_path, capfd, command):
    folder = tmp_path / "render"
    shutil.copytree(good_folder, folder)
    (folder / "scene.json").write_text("[" * 100000 + "]" * 100000)
    _folder_refused(capfd, folder, command, f"{folder / 'scene.json'}: ", "nested too deeply")


# --------------------------------------------------------------------------- 3. and 4. bounds


@pytest.mark.parametrize("table, key, value, fragment", [
    ("plate", "holes_per_semidiagonal", 100000000, r"plate\.holes_per_semidiagonal: must be <= 200, got 100000000"),
    ("camera", "resolution_px", [100000, 100000], r"camera\.resolution_px: must be at most 65536 px a side"),
    ("camera", "resolution_px", [65536, 65536], r"camera\.resolution_px: .* 134217728 px in all"),
    ("render", "hole_segments", 1000000000, r"render\.hole_segments: must be <= 4096"),
    ("render", "seed", 2**31, r"render\.seed: must be <= 2147483647"),
    ("render", "threads", 2**40, r"render\.threads: must be <= 1024"),
    ("render", "samples", 2**25, r"render\.samples: must be <= 16777216"),
    ("camera", "sensor_mm", 1e308, r"camera\.sensor_mm: must be <= 1e\+06 mm"),
    ("camera", "reduction", 1e30, r"camera\.reduction: must be <= 10000"),
    ("render", "backlight_strength", 1e300, r"render\.backlight_strength: must be in \[0\.001, 1e\+06\]"),
    ("prism", "refractive_index", 1e9, r"prism\.refractive_index: must be <= 5"),
])
def test_3_4_sizes_and_blender_ranges_are_bounded_before_work(tmp_path, capfd, table, key, value, fragment):
    _refused(capfd, _fig6(tmp_path, table, key, value), fragment)


def test_3_many_small_holes_are_refused_at_once(tmp_path, capfd):
    data = tomllib.loads(FIG6)
    data["plate"].update(holes_per_semidiagonal=3000, pitch_mm=0.05, hole_diameter_mm=0.02)
    path = tmp_path / "scene.toml"
    path.write_text(toml_text.dumps(data))
    _refused(capfd, path, "holes_per_semidiagonal: must be <= 200")


def test_3_thousands_of_collimator_angles_are_refused(tmp_path, capfd):
    scene = small_scenes.COLLIMATORS + "[collimators]\ndiameter_arcmin = 1.0\nangles_deg = [" + ", ".join(
        f"{i * 0.03:.2f}" for i in range(2000)) + "]\n"
    path = tmp_path / "scene.toml"
    path.write_text(scene)
    _refused(capfd, path, r"collimators\.angles_deg: must have at most 100 angles, got 2000")


@pytest.mark.parametrize("argv, fragment", [
    (["--seed", str(2**31)], "must be <= 2147483647"),
    (["--samples", str(2**31)], "must be <= 16777216"),
    (["--samples", str(2**25)], "must be <= 16777216"),
])
def test_4_command_line_overrides_are_bounded(tmp_path, capsys, argv, fragment):
    with pytest.raises(SystemExit) as exc:
        cli.main(["render", str(SCENES / "fig6.toml"), "--out", str(tmp_path / "out"), *argv])
    assert exc.value.code == 2
    assert fragment in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_4_the_largest_values_blender_takes_are_accepted():
    data = tomllib.loads(small_scenes.PLATE)
    data["render"] = {"samples": model.MAX_SAMPLES, "seed": model.MAX_SEED, "threads": model.MAX_THREADS,
                      "hole_segments": model.MAX_HOLE_SEGMENTS}
    scene = reader.from_dict(data)
    assert (scene.render.samples, scene.render.seed, scene.render.threads) == (2**24, 2**31 - 1, 1024)


# --------------------------------------------------------------------------- 5. physical sanity


@pytest.mark.parametrize("table, key, value, fragment", [
    ("plate", "hole_diameter_mm", 1e-12, r"plate\.hole_diameter_mm: target 0's image in the before exposure is .* px across"),
    ("plate", "hole_diameter_mm", 1e-4, r"plate\.hole_diameter_mm: .*at least 0\.01 px"),
    ("camera", "reduction", 9999.0, r"plate\.hole_diameter_mm: .*at least 0\.01 px"),
    ("camera", "focal_length_mm", 1e-300, r"camera\.sensor_mm: the frame spans 180 degrees .* at most 160"),
    ("camera", "sensor_mm", 1e-5, r"camera: target 0 cannot be imaged in the before exposure"),
])
def test_5_geometry_that_cannot_be_imaged_is_refused(tmp_path, capfd, table, key, value, fragment):
    err = _refused(capfd, _fig6(tmp_path, table, key, value), fragment)
    assert "RuntimeWarning" not in err and ": prism" not in err


@pytest.mark.parametrize("apex", [179.0, 185.0, 360.0, 725.0, 90.0])
def test_5_a_prism_apex_outside_0_to_90_degrees_is_refused(tmp_path, capfd, apex):
    data = tomllib.loads(FIG6)
    del data["prism"]["power_prism_dioptres"]
    data["prism"]["apex_deg"] = apex
    path = tmp_path / "scene.toml"
    path.write_text(toml_text.dumps(data))
    _refused(capfd, path, r"prism\.apex_deg: must be in \(0, 90\) degrees")


def test_5_a_prism_that_reflects_totally_is_refused(tmp_path, capfd):
    data = tomllib.loads(FIG6)
    del data["prism"]["power_prism_dioptres"]
    data["prism"]["apex_deg"] = 60.0
    path = tmp_path / "scene.toml"
    path.write_text(toml_text.dumps(data))
    _refused(capfd, path, r"prism\.apex_deg: the axial ray reflects totally")


# --------------------------------------------------------------------------- 6. messages


def test_6_long_numbers_and_huge_key_names_are_shortened(tmp_path, capfd):
    path = tmp_path / "scene.toml"
    path.write_text(FIG6.replace("[render]\n", "[render]\nseed = " + "9" * 300 + "\n"))
    err = _refused(capfd, path, r"render\.seed: must be <= 2147483647, got 999999999999\.\.\.\(300 digits\)")
    path.write_text(FIG6.replace("[render]\n", "[render]\n" + "k" * 50000 + " = 1\n"))
    err = _refused(capfd, path, r"render\.kkkk.*\.\.\.: unknown key")


def test_6_numpy_warnings_never_reach_the_user(tmp_path, capfd):
    # Extreme but finite values: the trace overflows internally; the user sees one refusal, no RuntimeWarning.
    for i, (table, key, value) in enumerate([("camera", "sensor_mm", 1e6), ("camera", "focal_length_mm", 1e-300),
                                            ("prism", "distance_mm", 1e6), ("plate", "pitch_mm", 1e6)]):
        rc, out, err = _truth(capfd, _fig6(tmp_path, table, key, value, f"s{i}.toml"))
        assert rc == 2 and err.count("\n") == 1 and "Warning" not in err, err


# --------------------------------------------------------------------------- 7. folders


@pytest.mark.parametrize("command, name", [("analyze", "summary.json"), ("fit", "opencv_fit.json")])
def test_7_a_folder_in_the_way_is_refused_before_anything_is_written(good_folder, tmp_path, capfd, command, name):
    folder = tmp_path / "render"
    shutil.copytree(good_folder, folder)
    (folder / name).mkdir()
    _folder_refused(capfd, folder, command, f"{folder / name}: in the way")
    assert (folder / name).is_dir()


@pytest.mark.parametrize("command", ["analyze", "fit"])
def test_7_a_read_only_folder_is_refused_in_one_line(good_folder, tmp_path, capfd, command):
    folder = tmp_path / "render"
    shutil.copytree(good_folder, folder)
    if os.geteuid() != 0:
        folder.chmod(0o555)
        fragment = "is not writable"
    elif os.system(f"chattr +i '{folder}' 2>/dev/null") == 0:  # root ignores permissions but not this flag
        fragment = "is not writable"
    else:
        pytest.skip("root without chattr: no folder is read-only")
    try:
        _folder_refused(capfd, folder, command, f"{folder}: ", fragment)
    finally:
        os.system(f"chattr -i '{folder}' 2>/dev/null")
        folder.chmod(0o755)


def test_7_render_force_drops_the_outputs_of_the_previous_analysis(tmp_path):
    folder = tmp_path / "render"
    folder.mkdir()
    for name in (*commit.RENDER_FILES, *commit.ANALYSIS_FILES, *commit.FIT_FILES, "notes.txt", "extra_figure.png"):
        (folder / name).write_text("old")
    (folder / "summary.json").write_text(json.dumps({"outputs": ["extra_figure.png", "table1.md"]}))
    drop = commit.render_drop(folder)
    kept = sorted(p.name for p in folder.iterdir() if not drop(p.name))
    assert kept == ["extra_figure.png", "notes.txt"]  # a name summary.json lists is not prismlab's to remove
