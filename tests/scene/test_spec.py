"""The scene-file contract: presets load, defaults fill in, round trips, and every kind of bad input is refused."""
from __future__ import annotations

import math
import tomllib

import pytest

from conftest import SCENES
from prismlab import cli
from prismlab.report import paper_values
from prismlab.optics import checks, wedge
from prismlab.scene import model, reader

PRESETS = ("fig6", "fig9", "aerial_150mm", "tipping", "bench")

FIG6 = """
[camera]
focal_length_mm = 90.9
reduction = 1.97
sensor_mm = 240.0
resolution_px = [2000, 2000]

[plate]
pitch_mm = 12.7
holes_per_semidiagonal = 18
hole_diameter_mm = 3.175
keep_every = { III = 3, IV = 3 }

[prism]
power_prism_dioptres = 5.0
refractive_index = 1.5
base_azimuth_deg = 225.0
distance_mm = 14.0
axial_thickness_mm = 4.0
"""


@pytest.mark.parametrize("name", PRESETS)
def test_presets_load_check_and_round_trip(name):
    from prismlab.optics import trace

    scene = checks.load_scene(SCENES / f"{name}.toml")
    again = reader.from_dict(tomllib.loads(reader.dumps_toml(scene)), scene.source)
    assert again == scene
    assert reader.from_dict(scene.to_dict(), scene.source) == scene


def test_fig6_geometry_follows_the_paper():
    scene = reader.load(SCENES / "fig6.toml")
    f, m = paper_values.FIG6_FOCAL_MM, paper_values.FIG6_REDUCTION
    assert scene.object_distance_mm == pytest.approx(f * (1 + m))
    assert scene.image_distance_mm == pytest.approx(f * (1 + 1 / m))
    labels = [t.label for t in scene.targets()]
    assert len(labels) == 1 + 18 + 18 + 6 + 6
    assert "III-3" in labels and "III-4" not in labels and "I-17" in labels
    beta = {t.label: t.beta_deg for t in scene.targets()}
    # Table 1: beta = 8.0, 15.7, 22.9, 29.4, 35.1, 40.2 degrees for holes 3..18
    for k in (3, 6, 9, 12, 15, 18):
        assert beta[f"IV-{k}"] == pytest.approx(paper_values.TABLE1[f"IV-{k}"][0], abs=0.15)
    # 5 prism dioptres: the axial ray is deviated by atan(0.05)
    assert scene.prism.axial_deviation_rad == pytest.approx(math.atan(paper_values.FIG6_PRISM_DIOPTRES / 100), abs=1e-12)
    fx = scene.camera_matrix[0][0]
    assert fx == pytest.approx(scene.image_distance_mm / 0.12)
    assert scene.principal_point_px == (999.5, 999.5)


def test_collimator_labels_and_directions():
    scene = reader.load(SCENES / "aerial_150mm.toml")
    t = next(t for t in scene.targets() if t.label == "III-7.5")
    assert t.semidiagonal == "III" and t.beta_deg == 7.5
    b = math.radians(7.5)
    assert t.direction == pytest.approx((-math.sin(b) / math.sqrt(2), -math.sin(b) / math.sqrt(2), -math.cos(b)))
    assert scene.image_distance_mm == 150.0


def test_apex_from_power_solves_the_deviation_equation():
    a = wedge.apex_from_power(5.0, 1.5)
    assert math.asin(1.5 * math.sin(a)) - a == pytest.approx(math.atan(0.05), abs=1e-14)
    assert wedge.apex_from_power(500.0, 1.5) is None


def _edit(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new)


BAD = [
    ("missing key", lambda t: _edit(t, "pitch_mm = 12.7\n", ""), "plate.pitch_mm", "missing"),
    ("unknown key", lambda t: _edit(t, "[prism]\n", "[prism]\ncolour = 1\n"), "prism.colour", "unknown"),
    ("unknown table", lambda t: t + "\n[lens]\nx = 1\n", "lens", "unknown"),
    ("mistyped", lambda t: _edit(t, "sensor_mm = 240.0", 'sensor_mm = "240"'), "camera.sensor_mm", "number"),
    ("bool is not int", lambda t: _edit(t, "holes_per_semidiagonal = 18", "holes_per_semidiagonal = true"),
     "plate.holes_per_semidiagonal", "whole number"),
    ("n <= 1", lambda t: _edit(t, "refractive_index = 1.5", "refractive_index = 1.0"), "prism.refractive_index", "> 1"),
    ("no deviation solution", lambda t: _edit(t, "power_prism_dioptres = 5.0", "power_prism_dioptres = 400.0"),
     "prism.power_prism_dioptres", "no prism"),
    ("total reflection", lambda t: _edit(t, "power_prism_dioptres = 5.0", "apex_deg = 45.0"), "prism.apex_deg",
     "reflects totally"),
    ("both power and apex", lambda t: _edit(t, "[prism]\n", "[prism]\napex_deg = 3.0\n"), "prism", "exactly one"),
    ("holes overlap", lambda t: _edit(t, "hole_diameter_mm = 3.175", "hole_diameter_mm = 13.0"),
     "plate.hole_diameter_mm", "overlap"),
    ("bad keep_every", lambda t: _edit(t, "III = 3", "V = 3"), "plate.keep_every.V", "semi-diagonal"),
    ("bad resolution", lambda t: _edit(t, "[2000, 2000]", "[2000]"), "camera.resolution_px", "[W, H]"),
    ("negative pitch", lambda t: _edit(t, "pitch_mm = 12.7", "pitch_mm = -12.7"), "plate.pitch_mm", "> 0"),
    ("plate and collimators", lambda t: t + "\n[collimators]\nangles_deg = [0, 10]\ndiameter_arcmin = 20.0\n",
     "plate", "exactly one"),
    ("reduction with collimators", lambda t: (SCENES / "aerial_150mm.toml").read_text().replace(
        "[camera]\n", "[camera]\nreduction = 2.0\n"), "camera.reduction", "absent"),
    ("collimator targets overlap", lambda t: (SCENES / "aerial_150mm.toml").read_text().replace(
        "diameter_arcmin = 20.0", "diameter_arcmin = 500.0"), "collimators.diameter_arcmin", "targets overlap"),
    ("not TOML", lambda t: t + "\n[camera\n", "", "not valid TOML"),
    ("target outside frame", lambda t: _edit(t, "sensor_mm = 240.0", "sensor_mm = 160.0"), "camera.sensor_mm",
     "outside the frame"),
    ("prism does not cover the field", lambda t: _edit(t, "axial_thickness_mm = 4.0", "axial_thickness_mm = 1.5"),
     "prism.axial_thickness_mm", "does not cover"),
    ("prism beyond the plate", lambda t: _edit(t, "distance_mm = 14.0", "distance_mm = 300.0"), "prism.distance_mm",
     "beyond the plate"),
]


@pytest.mark.parametrize("kind, edit, key, words", BAD, ids=[b[0] for b in BAD])
def test_bad_scene_is_refused_naming_file_and_key(tmp_path, capsys, kind, edit, key, words):
    path = tmp_path / "bad.toml"
    path.write_text(edit(FIG6))
    before = set(tmp_path.iterdir())
    assert cli.main(["truth", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert str(path) in err and key in err and words in err
    assert set(tmp_path.iterdir()) == before


def test_good_scene_text_passes(tmp_path, capsys):
    path = tmp_path / "good.toml"
    path.write_text(FIG6)
    assert cli.main(["truth", str(path), "--format", "csv"]) == 0
    assert capsys.readouterr().out.count("\n") == 1 + 49


def test_missing_scene_file_is_refused(tmp_path, capsys):
    assert cli.main(["truth", str(tmp_path / "nope.toml")]) == 2
    assert "nope.toml" in capsys.readouterr().err


def test_a_scene_file_that_is_not_utf8_text_is_refused(tmp_path, capsys):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe title = 1\n")
    assert cli.main(["truth", str(path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert str(path) in err and "not a UTF-8 text file" in err
