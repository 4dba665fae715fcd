"""Rendered exposures of small scenes against the exact trace; files, determinism, bad input.

Each hole image is compared two ways: its plain intensity centroid against the
trace's centroid truth, and its pixels against the exact area coverage of the
trace's outline polygon (which pins the pixel grid, the row order and the hole
size; only the Monte Carlo noise of the edge pixels remains).
"""
from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import OpenEXR
import pytest

pytest.importorskip("bpy")  # prismlab.blender.render imports it; collected without Blender too: -m "not blender" then deselects it by its marker

import small_scenes
from prismlab import __version__, cli
from prismlab.optics import checks, polygons, render_plan
from prismlab.blender import render
from prismlab.optics import derived, trace
from prismlab.scene import errors, reader

pytestmark = pytest.mark.blender

PLATE = 'title = "small plate"\n' + small_scenes.PLATE + """[render]
samples = 64
seed = 3
backlight_strength = 0.75
"""

COLLIMATORS = 'title = "small collimators"\n' + small_scenes.COLLIMATORS + """[collimators]
angles_deg = [0, 5, 10]
diameter_arcmin = 60.0
[render]
samples = 64
"""

# Tolerances of the small scenes at 64 samples (holes ~8 px across): the renders are
# deterministic; measured 0.007-0.008 px RMS and 0.013 px worst, including ~0.003 px of the plain
# centroid's own pixelisation bias.
RMS_PX, WORST_PX = 0.015, 0.03
NOISE_PX = 0.15  # largest edge-pixel error, in units of the backlight, at 64 samples


def _write(tmp: Path, name: str, text: str, **changes) -> Path:
    data = tomllib.loads(text)
    for key, value in changes.items():
        table, field = key.split("__")
        data.setdefault(table, {})[field] = value
    path = tmp / f"{name}.toml"
    path.write_text(reader.dumps_toml(reader.from_dict(data)), encoding="utf-8")
    return path


def _read(path: Path) -> tuple[np.ndarray, dict]:
    exr = OpenEXR.File(str(path), separate_channels=True)
    channels = exr.channels()
    planes = [np.asarray(channels[c].pixels, dtype=np.float64) for c in "RGB"]
    assert np.array_equal(planes[0], planes[1]) and np.array_equal(planes[0], planes[2])
    return planes[0], exr.header()


def _coverage(scene, target, exposure) -> tuple[np.ndarray, int, int]:
    """Exact area of the trace's outline polygon in each pixel: (window, x0, y0)."""
    poly = trace.image_outline_px(scene, target, exposure, 256)
    x0, y0 = np.floor(poly.min(axis=0)).astype(int) - 2
    x1, y1 = np.ceil(poly.max(axis=0)).astype(int) + 2
    window = np.zeros((y1 - y0 + 1, x1 - x0 + 1))
    for y in range(y0, y1 + 1):
        for x in range(x0, x1 + 1):
            square = np.array([[x - 0.5, y - 0.5], [x + 0.5, y - 0.5], [x + 0.5, y + 0.5], [x - 0.5, y + 0.5]])
            part = polygons.clip_convex(square, poly)
            if len(part) >= 3:
                window[y - y0, x - x0] = abs(polygons.polygon_area(part))
    return window, x0, y0


def _compare(scene, image, exposure, strength):
    """(centroid errors vs truth (N, 2), worst pixel error vs exact coverage, all inner pixels exact?)."""
    errors, worst_pixel, exact_inside = [], 0.0, True
    for target in scene.targets():
        cover, x0, y0 = _coverage(scene, target, exposure)
        sub = image[y0:y0 + cover.shape[0], x0:x0 + cover.shape[1]]
        border = np.r_[sub[0], sub[-1], sub[:, 0], sub[:, -1]]
        assert np.all(border == 0.0), target.label
        yy, xx = np.mgrid[y0:y0 + cover.shape[0], x0:x0 + cover.shape[1]]
        centroid = np.array([(xx * sub).sum(), (yy * sub).sum()]) / sub.sum()
        errors.append(centroid - trace.image_centroid_px(scene, target, exposure))
        worst_pixel = max(worst_pixel, float(np.max(np.abs(sub / strength - cover))))
        exact_inside &= bool(np.allclose(sub[cover > 1 - 1e-12], strength, rtol=1e-6))
        exact_inside &= bool(np.all(sub[cover == 0.0] == 0.0))
    return np.array(errors), worst_pixel, exact_inside


def _assert_matches_truth(scene, folder, strength, rms=RMS_PX, worst=WORST_PX, noise=NOISE_PX):
    for exposure in ("before", "after"):
        image, _ = _read(folder / f"{exposure}.exr")
        assert image.shape == scene.camera.resolution_px[::-1]
        errors, worst_pixel, exact_inside = _compare(scene, image, exposure, strength)
        distance = np.hypot(errors[:, 0], errors[:, 1])
        assert math.sqrt(np.mean(distance ** 2)) <= rms, exposure
        assert distance.max() <= worst, exposure
        assert worst_pixel <= noise, exposure
        assert exact_inside, exposure


@pytest.fixture(scope="module")
def plate_render(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("plate")
    path = _write(tmp, "plate", PLATE)
    out = render.render_exposures(path, out_dir=tmp / "out")
    return path, out


def test_plate_exposures_match_the_trace(plate_render):
    path, out = plate_render
    _assert_matches_truth(checks.load_scene(path), out, 0.75)


def test_outside_the_holes_the_frame_is_black(plate_render):
    path, out = plate_render
    scene = checks.load_scene(path)
    for exposure in ("before", "after"):
        image, _ = _read(out / f"{exposure}.exr")
        # only pixels a hole image touches are lit (a convex shape of area A and perimeter P
        # touches fewer than A + sqrt(2) P + 4 pixels): no leaks round the plate, no stray light
        bound = 0.0
        for t in scene.targets():
            poly = trace.image_outline_px(scene, t, exposure, 64)
            perimeter = np.sum(np.hypot(*(np.roll(poly, -1, axis=0) - poly).T))
            bound += abs(polygons.polygon_area(poly)) + math.sqrt(2) * perimeter + 4
        assert np.count_nonzero(image) < bound
        assert image.max() == pytest.approx(0.75, rel=1e-6) and image.min() == 0.0


def test_render_folder_files_and_record(plate_render):
    path, out = plate_render
    assert sorted(p.name for p in out.iterdir()) == ["after.exr", "before.exr", "scene.json"]
    data = json.loads((out / "scene.json").read_text())
    scene = checks.load_scene(path)
    assert data["format"] == "prismlab-scene/1"
    assert data["pixel_convention"].startswith("OpenCV: pixel centres at integers")
    assert data["scene_file"] == str(path)
    as_rendered = scene.to_dict()
    as_rendered["render"]["regions"] = scene.render_regions  # the mode made explicit: regions wherever exact
    assert reader.from_dict(data["scene"]).to_dict() == as_rendered
    assert data["render"]["regions"] is True
    assert data["render"]["windows"] == render_plan.plan_render(scene).window_counts
    d = data["derived"]
    assert d["object_distance_mm"] == scene.object_distance_mm
    assert d["image_distance_mm"] == scene.image_distance_mm
    assert d["apex_deg"] == scene.prism.apex_deg
    assert d["pixel_pitch_mm"] == scene.camera.pixel_pitch_mm == 0.1
    assert d["camera_matrix"] == [list(r) for r in scene.camera_matrix]
    assert d["camera_matrix"][0][2] == (240 - 1) / 2 and d["camera_matrix"][1][2] == (200 - 1) / 2
    assert d["image_size"] == [240, 200]
    assert d["prism_aperture_radius_mm"] == derived.prism_aperture_radius_mm(scene)
    r = data["render"]
    assert (r["engine"], r["device"], r["samples"], r["seed"]) == ("CYCLES", "CPU", 64, 3)
    assert (r["pixel_filter"], r["filter_width_px"], r["adaptive_sampling"], r["denoising"]) == ("BOX", 1.0, False, False)
    assert data["versions"]["prismlab"] == __version__ and data["versions"]["blender"]
    for exposure in ("before", "after"):
        e = data["exposures"][exposure]
        assert e["file"] == f"{exposure}.exr" and e["seconds"] > 0


def test_exr_layout_and_header(plate_render):
    path, out = plate_render
    data = json.loads((out / "scene.json").read_text())
    for exposure in ("before", "after"):
        exr = OpenEXR.File(str(out / f"{exposure}.exr"), separate_channels=True)
        assert len(exr.parts) == 1
        header = exr.header()
        assert header["type"] == OpenEXR.scanlineimage
        channels = exr.channels()
        assert sorted(channels) == ["B", "G", "R"]
        assert all(channels[c].type() == OpenEXR.FLOAT for c in "RGB")
        assert header["prismlab:exposure"] == exposure
        assert header["prismlab:pixel_convention"] == data["pixel_convention"]
        assert header["prismlab:format"] == data["format"]
        assert header["prismlab:title"] == "small plate"
        assert (header["prismlab:seed"], header["prismlab:samples"]) == ("3", "64")
        assert header["prismlab:version"] == __version__
        assert header["prismlab:blender"] == data["versions"]["blender"]
        assert json.loads(header["prismlab:scene"]) == data["scene"]
        assert json.loads(header["prismlab:derived"]) == data["derived"]
        assert float(header["prismlab:seconds"]) == pytest.approx(data["exposures"][exposure]["seconds"], abs=1e-3)
        assert not any(k.startswith("cycles.") for k in header)  # no run-to-run render times


def test_collimators_tipped_behind_a_prism_match_the_trace(tmp_path):
    path = _write(tmp_path, "col", COLLIMATORS)
    out = render.render_exposures(path, out_dir=tmp_path / "out")
    _assert_matches_truth(checks.load_scene(path), out, 1.0)


def test_thick_plate_matches_the_overlap_truth(tmp_path):
    path = _write(tmp_path, "thick", PLATE, plate__thickness_mm=0.6, render__samples=32)
    out = render.render_exposures(path, out_dir=tmp_path / "out")
    _assert_matches_truth(checks.load_scene(path), out, 0.75, rms=0.02, worst=0.04, noise=0.25)


def test_fresnel_prism_transmits_less(tmp_path):
    path = _write(tmp_path, "glass", PLATE, prism__fresnel=True, render__samples=32)
    out = render.render_exposures(path, out_dir=tmp_path / "out")
    scene = checks.load_scene(path)
    image, _ = _read(out / "after.exr")
    inner = []
    for target in scene.targets():
        x, y = (int(round(c)) for c in trace.image_centroid_px(scene, target, "after"))
        inner.append(image[y - 2:y + 3, x - 2:x + 3].mean() / 0.75)
    # two faces at normal incidence: (1 - ((n - 1)/(n + 1))^2)^2 = 0.9216
    assert np.mean(inner) == pytest.approx(0.9216, abs=0.02)
    before, _ = _read(out / "before.exr")
    assert before.max() == pytest.approx(0.75, rel=1e-6)


def test_same_seed_is_bit_identical_other_seed_changes_only_the_noise(plate_render, tmp_path, capfd):
    path, _ = plate_render
    small = dict(resolution=(120, 100), samples=16)
    steps = []
    first = render.render_exposures(path, out_dir=tmp_path / "a", seed=5, progress=steps.append, **small)
    assert capfd.readouterr().err == ""  # progress is called back, never printed by the renderer
    done = [s.task for s in steps if s.fraction == 1.0]
    assert done[0] == "render before" and done[-1] == "render after" and set(done) == {"render before", "render after"}
    again = render.render_exposures(path, out_dir=tmp_path / "b", seed=5, **small)
    other = render.render_exposures(path, out_dir=tmp_path / "c", seed=6, **small)
    scene = reader.from_dict(json.loads((first / "scene.json").read_text())["scene"])
    assert scene.camera.resolution_px == (120, 100) and scene.camera.pixel_pitch_mm == 0.2
    for exposure in ("before", "after"):
        a, _ = _read(first / f"{exposure}.exr")
        b, _ = _read(again / f"{exposure}.exr")
        c, _ = _read(other / f"{exposure}.exr")
        assert a.tobytes() == b.tobytes()
        edge = (a > 0) & (a < 0.75) | (c > 0) & (c < 0.75)
        assert np.any(a != c)
        assert np.array_equal(a[~edge], c[~edge])  # plate and hole interiors do not change
        assert np.abs(a - c).max() < 0.5


def test_verbose_shows_cycles_log(plate_render, tmp_path, capfd):
    path, _ = plate_render
    lines = []
    render.render_exposures(path, out_dir=tmp_path / "v", samples=1, resolution=(60, 50), verbose=True,
                            progress=lines.append)
    assert any("Sample 1/1" in line for line in lines if isinstance(line, str))  # Cycles' stats, called back
    assert "render" in capfd.readouterr().out  # Blender's own log on stdout


# --------------------------------------------------------------------------- bad input


def _refused(match: str, path, out: Path, **kwargs) -> None:
    with pytest.raises(errors.InputError, match=match):
        render.render_exposures(path, out_dir=out, **kwargs)


def test_non_empty_folder_is_refused_without_force(plate_render, tmp_path):
    path, _ = plate_render
    out = tmp_path / "busy"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    _refused("not empty; use --force", path, out)
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    render.render_exposures(path, out_dir=out, force=True, samples=1, resolution=(60, 50))
    assert sorted(p.name for p in out.iterdir()) == ["after.exr", "before.exr", "notes.txt", "scene.json"]


@pytest.mark.parametrize("kwargs, match", [
    ({"resolution": (4, 100)}, "--resolution: must be two whole numbers"),
    ({"samples": 0}, "--samples: must be a whole number >= 1"),
    ({"seed": -1}, "--seed: must be a whole number >= 0"),
])
def test_bad_overrides_are_refused_and_nothing_written(plate_render, tmp_path, kwargs, match):
    path, _ = plate_render
    _refused(match, path, tmp_path / "out", **kwargs)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("changes, match", [
    ({"prism__axial_thickness_mm": 0.1}, "prism.axial_thickness_mm: the prism does not cover the field"),
    ({"camera__sensor_mm": 8.0}, "camera.sensor_mm: target .* falls outside the frame"),
    ({"prism__distance_mm": 145.0, "prism__axial_thickness_mm": 10.0}, "prism.distance_mm: the prism reaches"),
])
def test_bad_geometry_is_refused_and_nothing_written(tmp_path, changes, match):
    data = tomllib.loads(PLATE)
    for key, value in changes.items():
        table, field = key.split("__")
        data[table][field] = value
    path = tmp_path / "bad.toml"
    path.write_text(reader.dumps_toml(reader.from_dict(data)), encoding="utf-8")
    _refused(match, path, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_missing_scene_file_and_file_as_folder_are_refused(plate_render, tmp_path):
    _refused("cannot read the scene file", tmp_path / "nope.toml", tmp_path / "out")
    assert not (tmp_path / "out").exists()
    path, _ = plate_render
    blocker = tmp_path / "file"
    blocker.write_text("x")
    _refused("not a folder", path, blocker)
    _refused("cannot create the output folder: .*file is not a folder", path, blocker / "out")
    assert blocker.read_text() == "x"


def test_cli_render_reports_bad_input_with_exit_status_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(PLATE.replace("focal_length_mm = 50.0", "focal_length_mm = -1.0"))
    assert cli.main(["render", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("prismlab: error: ") and "camera.focal_length_mm" in err
    assert not (tmp_path / "out").exists()


def test_default_output_folder_is_renders_scene_stem(plate_render, tmp_path, monkeypatch):
    path, _ = plate_render
    monkeypatch.chdir(tmp_path)
    out = render.render_exposures(path, samples=1, resolution=(60, 50))
    assert out == Path("renders") / "plate"
    assert (tmp_path / "renders" / "plate" / "scene.json").is_file()


def test_an_interrupted_render_leaves_no_half_written_file(plate_render, tmp_path, monkeypatch):
    path, _ = plate_render
    written = []

    def interrupted(src, dst, strings):
        Path(dst).write_bytes(Path(src).read_bytes()[:100])
        written.append(Path(dst))
        raise KeyboardInterrupt

    monkeypatch.setattr(render.exr, "stamp", interrupted)
    with pytest.raises(KeyboardInterrupt):
        render.render_exposures(path, out_dir=tmp_path / "out", samples=1, resolution=(60, 50))
    # Written into the staging folder beside the output folder, which is removed: nothing is left.
    assert written and written[0].parent.parent == tmp_path and written[0].parent.name.startswith(".out.prismlab-new.")
    assert not (tmp_path / "out").exists()
    assert list(tmp_path.iterdir()) == []


def test_a_render_interrupted_in_the_after_exposure_leaves_the_folder_as_it_was(plate_render, tmp_path, monkeypatch):
    path, _ = plate_render
    out = tmp_path / "out"
    render.render_exposures(path, out_dir=out, samples=1, resolution=(60, 50), regions=False)
    old = {p.name: p.read_bytes() for p in out.iterdir()}
    real = render._render_still

    def interrupted(exposure, verbose, *rest):
        if exposure == "after":
            raise KeyboardInterrupt
        return real(exposure, verbose, *rest)

    monkeypatch.setattr(render, "_render_still", interrupted)
    with pytest.raises(KeyboardInterrupt):
        render.render_exposures(path, out_dir=out, force=True, samples=2, seed=5, resolution=(60, 50), regions=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == old
    with pytest.raises(KeyboardInterrupt):
        render.render_exposures(path, out_dir=tmp_path / "fresh", samples=1, resolution=(60, 50), regions=False)
    assert not (tmp_path / "fresh").exists()
