"""Parts compose: a toy optic defined only in the test suite (``toy_parts.FlatPlate``) is read from a scene
file, checked and traced exactly, without a line of prismlab edited.  The trace is compared with the
closed form of a plane-parallel plate."""
from __future__ import annotations

import math

import numpy as np
import pytest

import toy_parts
from prismlab.optics import checks, trace
from prismlab.scene import parts
from prismlab.scene.errors import SpecError
from prismlab.scene.reader import dumps_toml, loads


def _chief_ray_angle(r_mm: float, u_mm: float, t_mm: float, n: float) -> float:
    """The angle theta from the axis of the chief ray that lands r from the axis on the plate at distance u
    through a parallel plate of thickness t: r = (u - t) tan(theta) + t tan(asin(sin(theta) / n))."""
    lo, hi = 0.0, math.atan(r_mm / (u_mm - t_mm))
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        reach = (u_mm - t_mm) * math.tan(mid) + t_mm * math.tan(math.asin(math.sin(mid) / n))
        lo, hi = (mid, hi) if reach < r_mm else (lo, mid)
    return 0.5 * (lo + hi)


def test_a_toy_optic_is_read_checked_and_traced_exactly():
    with toy_parts.registered() as FlatPlate:
        scene = loads(toy_parts.SCENE, "toy.toml")
        checks.check_scene(scene)
        (plate,) = scene.optics
        assert isinstance(plate, FlatPlate) and plate.thickness_mm == 8.0
        v, u = scene.image_distance_mm, scene.object_distance_mm
        shifts = []
        for target in scene.targets():
            before = np.array(trace.image_point_mm(scene, target, "before"))
            after = np.array(trace.image_point_mm(scene, target, "after"))
            r = math.hypot(*target.position_mm[:2])
            unit = np.array(target.position_mm[:2]) / r if r else np.zeros(2)
            theta = _chief_ray_angle(r, u, plate.thickness_mm, plate.refractive_index) if r else 0.0
            assert after == pytest.approx(v * math.tan(theta) * unit, abs=1e-9)
            assert before == pytest.approx(v * r / u * unit, abs=1e-9)  # no optic before: a pinhole
            shifts.append(float(np.hypot(*(after - before))) / scene.camera.pixel_pitch_mm)
        # the plate draws every off-axis image toward the centre, measurably (px), and the centre not at all
        assert shifts[0] == pytest.approx(0.0, abs=1e-9) and min(shifts[1:]) > 0.3
        truth = trace.truth(scene)
        assert len(truth) == len(scene.targets())


def test_a_toy_optic_round_trips_through_its_file_section():
    with toy_parts.registered():
        scene = loads(toy_parts.SCENE, "toy.toml")
        text = dumps_toml(scene)
        assert '[[optics]]\nkind = "toy_flat_plate"' in text
        assert loads(text, "toy.toml") == scene
        assert scene.to_dict()["optics"] == [{"kind": "toy_flat_plate", "refractive_index": 1.5,
                                               "distance_mm": 10.0, "thickness_mm": 8.0}]
        with pytest.raises(SpecError, match=r"optics\[0\]\.thickness_mm: must be > 0, got -1"):
            loads(toy_parts.SCENE.replace("thickness_mm = 8.0", "thickness_mm = -1.0"), "bad.toml")


def test_a_kind_nobody_registered_is_refused_naming_the_key():
    assert parts.kind(parts.OPTIC, toy_parts.KIND) is None  # gone with its registration
    with pytest.raises(SpecError, match=r"bad\.toml: optics\[0\]\.kind: unknown optic kind 'toy_flat_plate'"):
        loads(toy_parts.SCENE, "bad.toml")
