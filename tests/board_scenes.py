"""Small board scenes for the calibration tests: a 480 x 360 camera, a 6 x 4 chessboard."""
from __future__ import annotations

import tomllib

from prismlab.optics.checks import check_scene
from prismlab.scene.reader import from_dict

SMALL = """
title = "a small chessboard through a prism"
[camera]
focal_length_mm = 4.0
sensor_mm = 3.6
resolution_px = [480, 360]
[board]
kind = "chessboard"
cols = 6
rows = 4
square_mm = 25.0
[captures]
count = 8
seed = 3
distance_mm = [330.0, 450.0]
tilt_deg = [10.0, 35.0]
roll_deg = [-20.0, 20.0]
[prism]
power_prism_dioptres = 3.0
refractive_index = 1.5
base_azimuth_deg = 225.0
distance_mm = 5.0
axial_thickness_mm = 2.0
[render]
samples = 16
"""


def small(prism: bool = True, **captures) -> dict:
    """The small scene as a parsed file, without the prism if asked, with [captures] keys replaced."""
    data = tomllib.loads(SMALL)
    if not prism:
        del data["prism"]
    data["captures"].update(captures)
    return data


def small_circles(**captures) -> dict:
    """The small scene with OpenCV's 4 x 11 asymmetric circle grid instead of the chessboard."""
    data = small(**captures)
    data["board"] = {"kind": "circles", "cols": 4, "rows": 11, "spacing_mm": 15.0, "diameter_mm": 10.0}
    return data


def board_scene(data: dict, source: str = ""):
    """A parsed board scene file read and checked as ``prismlab.api.load_scene`` does (the poses drawn)."""
    scene = from_dict(data, source)
    check_scene(scene)
    return scene


def small_charuco(**captures) -> dict:
    """The small scene with a 6 x 5 ChArUco board (DICT_4X4_50, 20 inner corners) instead of the chessboard."""
    data = small(**captures)
    data["board"] = {"kind": "charuco", "cols": 6, "rows": 5, "square_mm": 25.0, "marker_mm": 18.0,
                     "dictionary": "DICT_4X4_50", "margin_squares": 0.5}
    return data
