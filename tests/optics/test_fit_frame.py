"""Any frame a user types: square pixels kept (the sensor keeps its width, its height follows the aspect
ratio), targets whose images fall outside simply not photographed (``camera.outside_frame``, named once),
an error only when nothing measurable remains; messages name a preset by its name."""
from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import SCENES
from prismlab.optics import checks, trace
from prismlab.optics.checks import fit_frame, outside_note, resolve_scene
from prismlab.scene import frames, reader
from prismlab.scene.errors import SpecError
from prismlab.scene.presets import PRESETS_DIR, preset_path


def _inside(scene, target, exposure) -> bool:
    (x_lo, x_hi), (y_lo, y_hi) = frames.frame_extent_px(*scene.camera.resolution_px)
    poly = trace.image_outline_px(scene, target, exposure, 64)
    m = checks.FRAME_MARGIN_PX
    return bool(poly[:, 0].min() >= x_lo + m and poly[:, 1].min() >= y_lo + m
                and poly[:, 0].max() <= x_hi - m and poly[:, 1].max() <= y_hi - m)


@pytest.mark.parametrize("resolution", [(400, 300), (200, 150)])
def test_a_4_3_frame_of_fig6_leaves_out_only_what_falls_outside(resolution):
    scene = resolve_scene(preset_path("fig6"), resolution=resolution)
    w, h = resolution
    assert scene.camera.pixel_pitch_mm == pytest.approx(240.0 / w)  # square pixels, the width kept
    assert h * scene.camera.pixel_pitch_mm == pytest.approx(180.0)  # the height follows the aspect ratio
    layout = {t.label: t for t in scene.layout_targets()}
    assert len(layout) == 49 and scene.camera.outside_frame == ("I-18", "IV-18")
    assert [t.label for t in scene.targets()] == [label for label in layout if label not in ("I-18", "IV-18")]
    for target in layout.values():  # exactly those outside in some exposure are left out
        inside = all(_inside(scene, target, e) for e in ("before", "after"))
        assert inside == (target.label not in scene.camera.outside_frame), target.label
    checks.check_scene(scene)
    assert outside_note(scene) == (f"note: 2 targets fall outside the {w} x {h} px frame and are not photographed: "
                                   "I-18, IV-18")


def test_the_frame_as_written_is_unchanged():
    scene = resolve_scene(preset_path("fig6"))
    assert scene.camera.outside_frame == () and len(scene.targets()) == 49 and outside_note(scene) is None
    assert "outside_frame" not in scene.to_dict()["camera"]  # scene.json of every other render as it was
    assert resolve_scene(preset_path("fig6"), resolution=(300, 400)).camera.outside_frame == ()


def test_outside_frame_travels_with_the_scene_into_scene_json():
    scene = resolve_scene(preset_path("fig6"), resolution=(400, 300))
    again = reader.from_dict(json.loads(json.dumps(scene.to_dict())), "scene.json")
    assert again == reader.from_dict(scene.to_dict(), "scene.json")
    assert again.camera.outside_frame == ("I-18", "IV-18") and len(again.targets()) == 47


@pytest.mark.parametrize("value, message", [
    (["I-99"], "no open target 'I-99' in the layout"),
    (["III-1"], "no open target 'III-1' in the layout"),  # blanked by keep_every: not in the layout
    ("I-18", "must be a list of target labels"),
    (["I-18", "I-18"], "must be a list of target labels, each once"),
    ([18], "must be a list of target labels"),
])
def test_a_bad_outside_frame_is_refused_naming_the_key(value, message):
    data = reader.load(SCENES / "fig6.toml").to_dict()
    data["camera"]["outside_frame"] = value
    with pytest.raises(SpecError, match="camera.outside_frame") as info:
        reader.from_dict(data, "s.toml")
    assert message in str(info.value)


def test_nothing_measurable_is_refused_naming_the_option_and_the_preset():
    with pytest.raises(SpecError) as info:
        resolve_scene(preset_path("fig6"), resolution=(400, 8))
    err = str(info.value)
    assert err.startswith("preset fig6: --resolution 400 8: nothing measurable remains in a 400 x 8 px frame")
    assert str(PRESETS_DIR) not in err
    data = reader.load(SCENES / "fig6.toml").to_dict()
    del data["prism"]  # the centre stays put: a strip 44 px (5.3 mm) high holds it alone
    data["camera"]["resolution_px"] = [2000, 44]
    with pytest.raises(SpecError, match=r"^s: the frame 2000 44: .* \(only 1 of its targets fall inside it;"):
        fit_frame(reader.from_dict(data, "s"))


def test_a_scene_file_as_written_still_demands_its_targets(tmp_path):
    data = reader.load(SCENES / "fig6.toml").to_dict()
    data["camera"]["resolution_px"] = [400, 300]
    path = tmp_path / "cut.toml"
    from toml_text import dumps
    path.write_text(dumps(data))
    with pytest.raises(SpecError, match=r"cut.toml: camera.sensor_mm: target I-18 falls outside the frame"):
        resolve_scene(path)
    with pytest.raises(SpecError, match=r"^preset fig6: "):  # a preset is named by its name
        checks.check_scene(reader.from_dict(data, reader.load(SCENES / "fig6.toml").source))


def test_a_sweeps_frame_leaves_out_what_falls_outside(tmp_path):
    from prismlab.studies.sweep import load_sweep

    path = tmp_path / "s.toml"
    path.write_text('base = "fig6"\nresolution_px = [400, 300]\n[grid]\n"prism.power_prism_dioptres" = [2, 5]\n')
    items = load_sweep(path).items
    # at 2 prism dioptres every image stays inside; at 5 the deviated I-18 and IV-18 leave the frame
    assert [tuple(i.scene["camera"].get("outside_frame", ())) for i in items] == [(), ("I-18", "IV-18")]
    assert np.isfinite([t.centroid_after for t in trace.truth(reader.from_dict(items[1].scene))]).all()
