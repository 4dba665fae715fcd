"""The "Prism Effect" add-on: register twice, every operator, the TOML round trip, errors as reports."""
from __future__ import annotations

import json
import re

import pytest

bpy = pytest.importorskip("bpy")  # collected without Blender too: -m "not blender" then deselects it by its marker

from conftest import SCENES
import prismlab
from prismlab.scene import presets
from prismlab.blender import ui
from prismlab.blender.ui import panel, props
from prismlab.scene import reader

pytestmark = pytest.mark.blender


SMALL = """
title = "small plate"
[camera]
focal_length_mm = 50.0
reduction = 2.0
sensor_mm = 24.0
resolution_px = [60, 50]
[plate]
pitch_mm = 4.0
holes_per_semidiagonal = 2
hole_diameter_mm = 1.6
[prism]
apex_deg = 3.0
refractive_index = 1.5
base_azimuth_deg = 225.0
distance_mm = 10.0
axial_thickness_mm = 3.0
[render]
samples = 2
"""


@pytest.fixture()
def addon(fresh_blender):
    prismlab.register()
    yield bpy.context.scene.prismlab
    prismlab.unregister()


def test_register_and_unregister_twice(fresh_blender):
    prismlab.register()
    prismlab.register()
    assert hasattr(bpy.types.Scene, "prismlab")
    assert panel.PRISMLAB_PT_panel.is_registered
    assert panel.PRISMLAB_PT_panel.bl_space_type == "VIEW_3D" and panel.PRISMLAB_PT_panel.bl_region_type == "UI"
    assert panel.PRISMLAB_PT_panel.bl_label == "Prism Effect"
    operators = ("load_scene", "load_preset", "save_scene", "build_scene", "render_exposures")
    for name in operators:  # an operator's RNA type exists only while its class is registered
        assert getattr(bpy.ops.prismlab, name).get_rna_type().identifier == f"PRISMLAB_OT_{name}"
    with pytest.raises(KeyError):
        bpy.ops.prismlab.no_such_operator.get_rna_type()
    prismlab.unregister()
    prismlab.unregister()
    assert not hasattr(bpy.types.Scene, "prismlab")
    for name in operators:
        with pytest.raises(KeyError):
            getattr(bpy.ops.prismlab, name).get_rna_type()
    assert not any(cls.is_registered for cls in ui.CLASSES)


@pytest.mark.parametrize("name", ["fig6.toml", "fig9.toml", "aerial_150mm.toml", "tipping.toml", "bench.toml"])
def test_load_then_save_round_trips_the_scene_file(addon, tmp_path, name):
    assert bpy.ops.prismlab.load_scene(filepath=str(SCENES / name)) == {"FINISHED"}
    assert addon.scene_file == str(SCENES / name)
    saved = tmp_path / name
    assert bpy.ops.prismlab.save_scene(filepath=str(saved)) == {"FINISHED"}
    assert reader.load(saved).to_dict() == reader.load(SCENES / name).to_dict()


def test_edited_properties_are_saved(addon, tmp_path):
    bpy.ops.prismlab.load_scene(filepath=str(SCENES / "fig6.toml"))
    addon.distance_mm = 12.5
    addon.keep_every_I = 2
    addon.prism_by = "APEX"
    addon.apex_deg = 5.5
    addon.use_prism = True
    saved = tmp_path / "edited.toml"
    bpy.ops.prismlab.save_scene(filepath=str(saved))
    scene = reader.load(saved)
    assert scene.prism.distance_mm == 12.5 and scene.prism.apex_deg == 5.5
    assert scene.prism.power_prism_dioptres is None
    assert dict(scene.plate.keep_every) == {"I": 2, "III": 3, "IV": 3}
    assert scene.camera.focal_length_mm == 90.9  # unedited: the file's 64-bit value, not float32's


def test_build_operator_builds_before_and_after(addon, tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    bpy.ops.prismlab.load_scene(filepath=str(path))
    assert bpy.ops.prismlab.build_scene(exposure="after") == {"FINISHED"}
    names = sorted(o.name for o in bpy.data.collections["prismlab"].objects)
    assert names == ["prismlab.backlight", "prismlab.camera", "prismlab.plate", "prismlab.prism"]
    assert bpy.context.scene.camera.name == "prismlab.camera"
    assert bpy.ops.prismlab.build_scene(exposure="before") == {"FINISHED"}
    assert "prismlab.prism" not in bpy.data.collections["prismlab"].objects


def test_render_operator_writes_the_folder(addon, tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    bpy.ops.prismlab.load_scene(filepath=str(path))
    addon.output_dir = str(tmp_path / "out")
    assert bpy.ops.prismlab.render_exposures() == {"FINISHED"}
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["after.exr", "before.exr", "scene.json"]
    data = json.loads((tmp_path / "out" / "scene.json").read_text())
    assert data["scene_file"] == str(path) and data["scene"]["camera"]["resolution_px"] == [60, 50]
    with pytest.raises(RuntimeError, match="not empty; use --force"):
        bpy.ops.prismlab.render_exposures()
    addon.force = True
    assert bpy.ops.prismlab.render_exposures() == {"FINISHED"}


def test_errors_reach_the_user_as_reports_and_write_nothing(addon, tmp_path):
    with pytest.raises(RuntimeError, match="cannot read the scene file"):
        bpy.ops.prismlab.load_scene(filepath=str(tmp_path / "missing.toml"))
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL.replace("pitch_mm = 4.0", "pitch_mm = 1.0"))
    with pytest.raises(RuntimeError, match="plate.hole_diameter_mm: holes overlap"):
        bpy.ops.prismlab.load_scene(filepath=str(bad))
    good = tmp_path / "small.toml"
    good.write_text(SMALL)
    bpy.ops.prismlab.load_scene(filepath=str(good))
    addon.hole_diameter_mm = 5.0
    with pytest.raises(RuntimeError, match="plate.hole_diameter_mm"):
        bpy.ops.prismlab.save_scene(filepath=str(tmp_path / "saved.toml"))
    assert not (tmp_path / "saved.toml").exists()
    addon.hole_diameter_mm = 1.6
    addon.axial_thickness_mm = 0.01
    with pytest.raises(RuntimeError, match="prism.axial_thickness_mm: the prism does not cover the field"):
        bpy.ops.prismlab.build_scene()
    addon.output_dir = str(tmp_path / "out")
    with pytest.raises(RuntimeError, match="prism.axial_thickness_mm"):
        bpy.ops.prismlab.render_exposures()
    assert not (tmp_path / "out").exists()
    addon.targets = "COLLIMATORS"
    addon.angles_deg = "0, five"
    with pytest.raises(RuntimeError, match="collimators.angles_deg: must be numbers"):
        bpy.ops.prismlab.save_scene(filepath=str(tmp_path / "saved.toml"))
    assert not (tmp_path / "saved.toml").exists()


def test_region_setting_round_trips_through_the_panel(addon, tmp_path):
    text = re.sub(r"\nsamples = \d+", "\nregions = true\nsamples = 8", (SCENES / "fig6.toml").read_text())
    source = tmp_path / "regions.toml"
    source.write_text(text)
    assert bpy.ops.prismlab.load_scene(filepath=str(source)) == {"FINISHED"}
    assert addon.regions == "REGIONS"
    saved = tmp_path / "saved.toml"
    assert bpy.ops.prismlab.save_scene(filepath=str(saved)) == {"FINISHED"}
    assert reader.load(saved).render.regions is True
    for mode, value in (("FULL", False), ("AUTO", None)):
        addon.regions = mode
        assert bpy.ops.prismlab.save_scene(filepath=str(saved)) == {"FINISHED"}
        assert reader.load(saved).render.regions is value
    assert "regions" not in saved.read_text()  # automatic: the key left out, regions wherever exact


def test_every_preset_loads_from_the_presets_menu(addon):
    assert "PRISMLAB_MT_presets" in dir(bpy.types)
    for name in presets.preset_names(boards=False):
        assert bpy.ops.prismlab.load_preset(name=name) == {"FINISHED"}
        assert addon.scene_file == str(presets.preset_path(name))
        assert addon.title == presets.preset_title(name) and addon.title
        assert props.scene_from_props(addon).to_dict() == reader.load(presets.preset_path(name)).to_dict()
    with pytest.raises(RuntimeError, match="fig7: no such preset"):
        bpy.ops.prismlab.load_preset(name="fig7")

