"""The JSON Schemas of the scene and sweep files: generated from the dataclasses, shipped as generated,
valid draft-07, accepting every preset and example sweep, and refusing wrong types and unknown keys the
way the readers do."""
from __future__ import annotations

import copy
import dataclasses
import json
import tomllib
from pathlib import Path

import pytest

from conftest import ROOT, SCENES
from prismlab import cli
import toy_parts
from prismlab.scene import model, parts, reader
from prismlab.scene.errors import SpecError
from prismlab.scene.shipped import SWEEPS_DIR
from prismlab.studies import schemas as schema

PRESETS = sorted(SCENES.glob("*.toml"))
SWEEPS = sorted(SWEEPS_DIR.glob("*.toml"))


def _draft7():
    """jsonschema's draft-07 validator class, imported here: only the worker running this module pays for it."""
    import jsonschema

    return jsonschema.Draft7Validator


def _validator(name: str) -> jsonschema.Draft7Validator:
    return _draft7()(json.loads(schema.shipped_schema_path(name).read_text(encoding="utf-8")))


def _errors(name: str, data: dict) -> list[str]:
    return [f"{'.'.join(map(str, e.absolute_path))}: {e.message}" for e in _validator(name).iter_errors(data)]


@pytest.mark.parametrize("name", sorted(schema.SCHEMAS))
def test_the_shipped_schema_is_the_generated_one_and_valid_draft_7(name, capsys):
    shipped = schema.shipped_schema_path(name).read_text(encoding="utf-8")
    assert shipped == schema.schema_text(name), f"regenerate {schema.shipped_schema_path(name).name}"
    _draft7().check_schema(json.loads(shipped))
    assert cli.main(["schema", name]) == 0
    assert capsys.readouterr().out == shipped


def test_the_scene_schema_follows_the_dataclasses_of_every_registered_kind():
    props = schema.scene_schema()["properties"]
    for section, cls in (("camera", model.Camera), ("render", model.Render)):
        assert set(props[section]["properties"]) == set(cls.__dataclass_fields__), section
        assert props[section]["additionalProperties"] is False
    for role in parts.ROLES:
        assert parts.kinds(role), role
        named = {item["properties"]["kind"]["enum"][0]: item for item in (
            props["target"]["oneOf"] if role == parts.TARGET else props["optics"]["items"]["oneOf"])}
        assert sorted(named) == sorted(parts.kinds(role))
        for kind in parts.kinds(role):
            cls = parts.kind(role, kind)
            fields = {f.name for f in dataclasses.fields(cls)} - set(cls.COMPANIONS)
            assert set(named[kind]["properties"]) == {"kind", *fields}, kind
            assert named[kind]["required"][0] == "kind" and named[kind]["additionalProperties"] is False
            for companion in cls.COMPANIONS:  # a section read beside its own ([captures])
                assert props[companion]["additionalProperties"] is False, (kind, companion)
            if cls.SECTION is not None and cls.SHARED_SECTION:  # a shared section: the kind names itself
                shared = {b["properties"]["kind"]["enum"][0]: b for b in props[cls.SECTION]["oneOf"]}
                assert shared[kind] == named[kind], kind
            elif cls.SECTION is not None:  # its own section: the same keys, without kind
                assert set(props[cls.SECTION]["properties"]) == fields, kind
    assert props["render"]["properties"]["samples"] == {"type": "integer"}
    assert props["camera"]["properties"]["tip_deg"] == {"type": "number"}
    assert props["prism"]["properties"]["fresnel"] == {"type": "boolean"}


def test_a_kind_registered_later_appears_in_the_schema_and_is_checked():
    with toy_parts.registered():
        validator = _draft7()(schema.scene_schema())
        data = tomllib.loads(toy_parts.SCENE)
        assert list(validator.iter_errors(data)) == []
        reader.from_dict(data, "toy.toml")  # the reader takes it too
        data["optics"][0]["thickness_mm"] = "8"
        assert [list(e.absolute_path) for e in validator.iter_errors(data)] == [["optics", 0]]
    assert "toy_flat_plate" not in schema.schema_text("scene")  # gone with the kind


def test_a_target_section_and_the_optics_tables_are_checked():
    data = _planted({"prism": None})
    data["optics"] = [{"kind": "prism", **FIG6["prism"]}]
    data["target"] = {"kind": "plate", **data.pop("plate")}
    assert _errors("scene", data) == []
    reader.from_dict(data, "tables.toml")
    for wrong, where in (({"kind": "lentil"}, "optics.0"), ({**data["optics"][0], "distance_mm": "14"}, "optics.0")):
        planted = copy.deepcopy(data)
        planted["optics"] = [wrong]
        assert any(e.startswith(f"{where}:") for e in _errors("scene", planted))
        with pytest.raises(SpecError):
            reader.from_dict(planted, "planted.toml")
    both = copy.deepcopy(data)
    both["prism"] = FIG6["prism"]  # [prism] and [[optics]] together
    assert _errors("scene", both)
    with pytest.raises(SpecError):
        reader.from_dict(both, "planted.toml")


@pytest.mark.parametrize("path", PRESETS, ids=lambda p: p.stem)
def test_every_preset_is_valid(path):
    assert _errors("scene", tomllib.loads(path.read_text(encoding="utf-8"))) == []


@pytest.mark.parametrize("path", SWEEPS, ids=lambda p: p.stem)
def test_every_example_sweep_is_valid(path):
    assert _errors("sweep", tomllib.loads(path.read_text(encoding="utf-8"))) == []


FIG6 = tomllib.loads((SCENES / "fig6.toml").read_text(encoding="utf-8"))


def _planted(changes: dict) -> dict:
    data = copy.deepcopy(FIG6)
    for key, value in changes.items():
        table, _, name = key.rpartition(".")
        where = data[table] if table else data
        if value is None:
            del where[name]
        else:
            where[name] = value
    return data


@pytest.mark.parametrize("changes, where", [
    ({"camera.focal_length_mm": "90.9"}, "camera.focal_length_mm"),        # a string for a number
    ({"render.samples": 25.6}, "render.samples"),                          # a float for a whole number
    ({"render.regions": "yes"}, "render.regions"),                         # a string for a boolean
    ({"camera.resolution_px": [2000]}, "camera.resolution_px"),            # one side
    ({"plate.keep_every": {"V": 3}}, "plate.keep_every"),                  # no such semi-diagonal
    ({"prism.colour": "green"}, "prism"),                                  # an unknown key
    ({"prism.apex_deg": 5.7}, "prism"),                                    # both apex and power
    ({"camera.sensor_mm": None}, "camera"),                                # a required key missing
    ({"paper.figure": "fig7"}, "paper.figure"),                            # not one of the paper's photographs
])
def test_planted_mistakes_are_refused_by_the_schema_and_by_the_reader(changes, where, tmp_path):
    data = _planted(changes)
    errors = _errors("scene", data)
    assert any(e.startswith(f"{where}:") for e in errors), errors
    with pytest.raises(SpecError):  # the schema is not stricter than the reader on these
        reader.from_dict(data, "planted.toml")


def test_the_sweep_schema_refuses_a_wrong_type_and_an_unknown_varied_key():
    data = tomllib.loads((SWEEPS_DIR / "noise_blur.toml").read_text(encoding="utf-8"))
    assert _errors("sweep", data) == []
    wrong = copy.deepcopy(data)
    wrong["grid"]["sensor.read_noise_e"] = ["2", 20.0]
    assert any(e.startswith("grid.sensor.read_noise_e.0:") for e in _errors("sweep", wrong))
    unknown = copy.deepcopy(data)
    unknown["grid"]["camera.colour"] = [1, 2]
    assert _errors("sweep", unknown)
    psf = copy.deepcopy(data)
    psf["sensor"]["psf"] = "box"
    assert any(e.startswith("sensor.psf:") for e in _errors("sweep", psf))


def test_the_wheel_ships_the_schemas():
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "schemas/*.json" in pyproject["tool"]["setuptools"]["package-data"]["prismlab"]
    assert sorted(p.name for p in schema.SCHEMAS_DIR.glob("*.json")) == [
        f"{name}.schema.json" for name in sorted(schema.SCHEMAS)]
    assert Path(schema.SCHEMAS_DIR).parent.name == "prismlab"


def test_a_board_scene_is_checked_as_well():
    from prismlab.optics.captures import Captures

    props = schema.scene_schema()["properties"]
    boards = {b["properties"]["kind"]["enum"][0]: b for b in props["board"]["oneOf"]}
    assert sorted(boards) == sorted(parts.kinds(parts.TARGET, "board")) and len(boards) >= 2
    assert set(props["captures"]["properties"]) == {f.name for f in dataclasses.fields(Captures)}
    for stem in ("calib_chessboard", "calib_circles"):
        assert _errors("scene", tomllib.loads((SCENES / f"{stem}.toml").read_text(encoding="utf-8"))) == [], stem
    data = tomllib.loads((SCENES / "calib_chessboard.toml").read_text(encoding="utf-8"))
    wrong = copy.deepcopy(data)
    wrong["board"]["cols"] = "9"
    assert any(e.startswith("board:") for e in _errors("scene", wrong))
    with pytest.raises(SpecError, match="board.cols"):
        reader.from_dict(wrong, "planted.toml")
    both = copy.deepcopy(data)
    both["plate"] = FIG6["plate"]  # a board and a plate: one kind of target per scene
    assert _errors("scene", both)
    for key, value in (("count", "24"), ("in_frame", "yes")):  # [captures]: a wrong type, as the reader refuses it
        typed = copy.deepcopy(data)
        typed["captures"][key] = value
        assert any(e.startswith(f"captures.{key}:") for e in _errors("scene", typed)), key
        with pytest.raises(SpecError, match=f"captures.{key}"):
            reader.from_dict(typed, "planted.toml")
    poses = copy.deepcopy(data)
    poses["captures"] = {"poses": [{"rvec": [0, 0, 0], "tvec_mm": [0, 0]}]}
    assert any(e.startswith("captures.poses.0.tvec_mm:") for e in _errors("scene", poses))
    mixed = copy.deepcopy(data)
    mixed["captures"]["poses"] = [{"rvec": [0, 0, 0], "tvec_mm": [0, 0, 400]}]  # poses and count together
    assert any(e.startswith("captures:") for e in _errors("scene", mixed))
    with pytest.raises(SpecError, match="captures.poses"):
        reader.from_dict(mixed, "planted.toml")
