"""Every bad input to ``prismlab analyze`` is refused: one message naming the file, exit status 2, nothing written."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import OpenEXR
import pytest

from conftest import SCENES
from prismlab import cli
from prismlab.analysis import synthetic
from prismlab.optics import trace
from prismlab.scene import reader


@pytest.fixture(scope="module")
def small_fig6():
    """scenes/fig6.toml at 600 x 600 px (hole images 4 px across) and its centroid truth."""
    data = reader.load(SCENES / "fig6.toml").to_dict()
    data["camera"]["resolution_px"] = [600, 600]
    scene = reader.from_dict(data, source="fig6-600")
    return scene, trace.truth(scene)


@pytest.fixture(scope="module")
def good_folder(small_fig6, tmp_path_factory):
    scene, truth = small_fig6
    folder = tmp_path_factory.mktemp("good")
    return synthetic.write_render_folder(
        folder, scene, [t.centroid_before for t in truth], [t.centroid_after for t in truth], scene_file="scenes/fig6.toml"
    )


@pytest.fixture
def folder(good_folder, tmp_path):
    out = tmp_path / "render"
    shutil.copytree(good_folder, out)
    return out


def _refused(folder: Path, capsys, *fragments: str) -> str:
    before = sorted(p.name for p in folder.iterdir()) if folder.is_dir() else None
    assert cli.main(["analyze", str(folder)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("prismlab: error: ") and err.count("\n") == 1, err
    for fragment in fragments:
        assert fragment in err, err
    if before is not None:
        assert sorted(p.name for p in folder.iterdir()) == before
    return err


def _image(folder: Path, name: str) -> np.ndarray:
    return OpenEXR.File(str(folder / name), separate_channels=True).channels()["R"].pixels.astype(float)


def test_the_good_folder_is_accepted(folder, capsys):
    assert cli.main(["analyze", str(folder), "--no-figures"]) == 0  # the figures: test_analysis_report
    assert (folder / "summary.json").is_file()


def test_missing_folder(tmp_path, capsys):
    _refused(tmp_path / "nowhere", capsys, "nowhere: not a folder")


@pytest.mark.parametrize("name", ["before.exr", "after.exr", "scene.json"])
def test_missing_file(folder, capsys, name):
    (folder / name).unlink()
    _refused(folder, capsys, f"{name}: missing")


def test_scene_json_not_json(folder, capsys):
    (folder / "scene.json").write_text("{not json")
    _refused(folder, capsys, "scene.json: not valid JSON")


def test_scene_json_of_another_format(folder, capsys):
    data = json.loads((folder / "scene.json").read_text())
    data["format"] = "something-else/2"
    (folder / "scene.json").write_text(json.dumps(data))
    _refused(folder, capsys, "scene.json: format is 'something-else/2'")


def test_scene_json_with_a_bad_scene_names_the_key(folder, capsys):
    data = json.loads((folder / "scene.json").read_text())
    data["scene"]["camera"]["focal_length_mm"] = -1.0
    (folder / "scene.json").write_text(json.dumps(data))
    _refused(folder, capsys, "scene.json: camera.focal_length_mm: must be > 0")


@pytest.mark.parametrize("size", [[600, 500], 600])
def test_scene_json_whose_image_size_disagrees(folder, capsys, size):
    data = json.loads((folder / "scene.json").read_text())
    data["derived"]["image_size"] = size
    (folder / "scene.json").write_text(json.dumps(data))
    _refused(folder, capsys, f"scene.json: derived.image_size {size} disagrees with camera.resolution_px [600, 600]")


def test_not_an_exr(folder, capsys):
    (folder / "after.exr").write_bytes(b"GIF89a not an image")
    _refused(folder, capsys, "after.exr: not an OpenEXR file")


def test_truncated_exr(folder, capsys):
    data = (folder / "before.exr").read_bytes()
    (folder / "before.exr").write_bytes(data[: len(data) // 3])
    _refused(folder, capsys, "before.exr: unreadable OpenEXR file")


def test_wrong_channels(folder, capsys):
    y = _image(folder, "after.exr").astype(np.float32)
    OpenEXR.File({"type": OpenEXR.scanlineimage}, {"Y": y}).write(str(folder / "after.exr"))
    _refused(folder, capsys, "after.exr: missing channel(s) R, G, B; has Y")


def test_half_float_channels(folder, capsys):
    img = _image(folder, "before.exr").astype(np.float16)
    OpenEXR.File({"type": OpenEXR.scanlineimage}, {"R": img, "G": img, "B": img}).write(str(folder / "before.exr"))
    _refused(folder, capsys, "before.exr: channel R is HALF; expected 32-bit FLOAT")


def test_non_finite_pixels(folder, capsys):
    img = _image(folder, "after.exr")
    img[10, 10] = np.nan
    synthetic.write_exr(folder / "after.exr", img, {"prismlab:exposure": "after"})
    _refused(folder, capsys, "after.exr: 1 pixel(s) are NaN or infinite")


def test_empty_image(folder, capsys):
    synthetic.write_exr(folder / "after.exr", np.zeros((600, 600)), {"prismlab:exposure": "after"})
    _refused(folder, capsys, "after.exr: empty image")


def test_saturated_image(folder, capsys):
    synthetic.write_exr(folder / "before.exr", np.ones((600, 600)), {"prismlab:exposure": "before"})
    _refused(folder, capsys, "before.exr: saturated image")


def test_too_few_images(folder, small_fig6, capsys):
    scene, truth = small_fig6
    img = synthetic.paint_discs((600, 600), [t.centroid_before for t in truth[:5]], synthetic.hole_image_radius_px(scene))
    synthetic.write_exr(folder / "before.exr", img, {"prismlab:exposure": "before"})
    _refused(folder, capsys, "before.exr: too few hole images: found 5, the scene has 49")


def test_exposures_of_another_size(folder, capsys):
    synthetic.write_exr(folder / "after.exr", _image(folder, "after.exr")[:500, :], {"prismlab:exposure": "after"})
    _refused(folder, capsys, "after.exr: image is 600x500 px; scene.json says 600x600 px (mismatched exposures)")


def test_exposures_swapped(folder, capsys):
    b, a = folder / "before.exr", folder / "after.exr"
    tmp = folder / "swap"
    b.rename(tmp)
    a.rename(b)
    tmp.rename(a)
    _refused(folder, capsys, "before.exr: header prismlab:exposure is 'after'; expected 'before' (mismatched exposures)")


def test_exposure_rendered_from_another_scene(folder, small_fig6, capsys):
    scene, _ = small_fig6
    other = scene.to_dict()
    other["prism"]["base_azimuth_deg"] = 90.0
    header = {"prismlab:exposure": "after", "prismlab:scene": json.dumps(other)}
    synthetic.write_exr(folder / "after.exr", _image(folder, "after.exr"), header)
    _refused(folder, capsys, "after.exr: rendered from another scene than scene.json describes")


def test_after_exposure_of_another_render(folder, small_fig6, capsys):
    scene, truth = small_fig6
    rng = np.random.default_rng(1)
    spots = rng.uniform(30, 570, size=(len(truth), 2))
    synthetic.write_exr(folder / "after.exr", synthetic.paint_discs((600, 600), spots, 2.0), {"prismlab:exposure": "after"})
    _refused(folder, capsys, "after.exr: only", "(mismatched exposures?)")


@pytest.mark.parametrize("threshold", ["-0.01", "0", "nan"])
def test_a_threshold_that_is_not_a_positive_number_is_refused(folder, capsys, threshold):
    names = sorted(p.name for p in folder.iterdir())
    assert cli.main(["analyze", str(folder), "--strict", "--threshold", threshold]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--threshold: must be a positive number of pixels" in err
    assert sorted(p.name for p in folder.iterdir()) == names
