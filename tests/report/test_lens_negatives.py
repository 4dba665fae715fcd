"""Sec. 3's negatives (``report.lens.negative_scene``): the element or the camera turned about the axis normal to
III-IV, traced; the lens turn's asymmetric distortion against the camera turn's on the exact trace."""
from __future__ import annotations

import math

import numpy as np
import pytest

from prismlab.analysis import lens_fits
from prismlab.optics import checks, trace
from prismlab.report import lens


@pytest.mark.parametrize("kind, angle", [("lens", -0.6), ("lens", 0.0), ("camera", 0.6)])
def test_a_negative_turns_the_element_or_the_camera(kind, angle):
    scene = lens.negative_scene(kind, angle)
    checks.check_scene(scene)
    (element,) = scene.optics
    turned = element.tilt_deg if kind == "lens" else scene.camera.tip_deg
    assert turned == abs(angle) and (scene.camera.tip_deg if kind == "lens" else element.tilt_deg) == 0.0
    if angle:
        azimuth = element.tilt_azimuth_deg if kind == "lens" else scene.camera.tip_azimuth_deg
        assert azimuth == (45.0 if angle > 0 else 225.0)
    assert {t.label.split("-")[0] for t in scene.targets()} == {"0", "III", "IV"}  # the lens-testing camera's row


def test_the_lens_turn_is_about_a_twentieth_of_the_camera_turn_on_the_exact_trace():
    """Half the difference of the +0.6 and -0.6 deg negatives' asymmetric distortion at 45 deg: the camera turn
    about f eps tan^2(beta) (1.6-1.8 mm), the lens turn 1/20.7 of it (the paper: less than 1/20)."""
    def asym(kind, angle):
        scene = lens.negative_scene(kind, angle)
        after = {t.target.label: t.centroid_after for t in trace.truth(scene)}
        return np.array(lens_fits.turn_distortion(scene, after).asymmetric_mm)

    lens_turn = 0.5 * (asym("lens", 0.6) - asym("lens", -0.6))
    camera_turn = 0.5 * (asym("camera", 0.6) - asym("camera", -0.6))
    eps = math.radians(0.6)
    assert abs(camera_turn[-1]) == pytest.approx(150.0 * eps * math.tan(math.radians(45.0)) ** 2, rel=0.15)
    ratio = np.abs(lens_turn / camera_turn)
    assert ratio[-1] == pytest.approx(0.0483, abs=5e-4) and ratio.max() == ratio[-1] < 0.05
    assert np.allclose(asym("lens", 0.0), 0.0, atol=1e-9)  # centred and untilted: no asymmetry
