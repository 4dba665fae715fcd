"""The parts registry and the file sections of parts: a kind's own section and the [target] / [[optics]]
tables read the same scene; conflicting or unknown sections are refused naming the key."""
from __future__ import annotations

import dataclasses

import pytest

from conftest import SCENES
from prismlab.optics import wedge
from prismlab.scene import parts
from prismlab.scene.errors import SpecError
from prismlab.scene.reader import dumps_toml, load, loads

FIG6 = (SCENES / "fig6.toml").read_text()


def test_the_prism_as_an_optics_table_is_the_prism_of_its_own_section():
    listed = FIG6.replace("[prism]\n", '[[optics]]\nkind = "prism"\n')
    assert listed != FIG6 and loads(listed, "a.toml") == loads(FIG6, "a.toml")
    # written back in its own section: every preset reads and writes as before
    assert "[prism]" in dumps_toml(loads(listed, "a.toml")) and "[[optics]]" not in dumps_toml(loads(listed, "a.toml"))


def test_two_prisms_are_written_as_optics_tables_in_order():
    scene = load(SCENES / "fig6.toml")
    second = dataclasses.replace(scene.prism, distance_mm=40.0)
    two = dataclasses.replace(scene, optics=(scene.prism, second))
    text = dumps_toml(two)
    assert text.count('[[optics]]\nkind = "prism"') == 2 and "[prism]" not in text
    again = loads(text, scene.source)
    assert again == two and again.optics[1].distance_mm == 40.0 and again.optic_key(1) == "optics[1]"


@pytest.mark.parametrize("edit, key, message", [
    (lambda t: t + "\n[collimators]\nangles_deg = [0]\ndiameter_arcmin = 2\n", "collimators",
     r"give exactly one of \[board\], \[collimators\], \[plate\] and \[target\]"),
    (lambda t: t.replace("[plate]", '[target]\nkind = "hole_board"'), "target.kind",
     r"unknown target kind 'hole_board'; the registered kinds are 'charuco', 'chessboard', 'circles', 'collimators', 'plate'"),
    (lambda t: t + '\n[[optics]]\nkind = "prism"\n', "optics", r"either as one section of its own \(\[prism\]\)"),
    (lambda t: t.replace("[prism]\n", '[[optics]]\nkind = "doublet"\n'), "optics[0].kind",
     r"unknown optic kind 'doublet'; the registered kinds are 'lens', 'prism'"),
    (lambda t: t.replace("[prism]\n", "[[optics]]\n"), "optics[0].kind", "is missing"),
    (lambda t: t.replace("[prism]\n", '[[optics]]\nkind = "prism"\ncolour = 1\n'), "optics[0].colour", "unknown key"),
])
def test_part_sections_that_conflict_or_name_no_kind_are_refused_naming_the_key(edit, key, message):
    with pytest.raises(SpecError, match=message) as err:
        loads(edit(FIG6), "bad.toml")
    assert err.value.key == key


def test_a_kind_registers_once_and_its_section_is_its_own():
    assert parts.kind(parts.OPTIC, "prism") is wedge.Prism and parts.section_kind("prism") is wedge.Prism
    assert parts.register(wedge.Prism) is wedge.Prism  # registering the same class again changes nothing

    class Other(parts.OpticPart):
        KIND = "prism"

    with pytest.raises(ValueError, match="registered already"):
        parts.register(Other)

    class Sectioned(parts.OpticPart):
        KIND, SECTION = "other", "plate"

    with pytest.raises(ValueError, match=r"section \[plate\] is taken"):
        parts.register(Sectioned)
    assert parts.kind(parts.OPTIC, "other") is None
