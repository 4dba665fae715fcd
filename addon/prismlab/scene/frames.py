"""The coordinate frames of prismlab and every conversion between them (imports nothing of prismlab).

| frame | origin | axes | unit |
|---|---|---|---|
| scene (camera) | lens centre (pinhole, front nodal point) | +X right, +Y up, -Z toward the targets | mm |
| sensor | principal point (the axis meets the image plane) | +X right, +Y up, the image upright | mm |
| OpenCV pixel | centre of the top-left pixel | x right, y down; centres at integers, pixel i spans [i-0.5, i+0.5) | px |
| OpenCV camera | lens centre | x right, y down, z toward the targets: (dx, dy, dz) -> (dx, -dy, -dz) | - |
| Blender border | bottom-left corner of the frame | x right, y up, fractions of the frame | 1 |
| Blender pixel buffer | bottom row first | rows y up, columns x right | px |

The principal point lies at the centre of the frame, ((W - 1)/2, (H - 1)/2) px; one pixel is
``pixel_pitch_mm`` on the sensor.  Every file prismlab writes uses the OpenCV pixel frame.  numpy is
imported inside the functions: ``spec`` imports this module and must not import numpy (``scripts/render.py``
checks the Blender version first).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    import numpy as np


class Scene(Protocol):
    """What the conversions read of a scene (``prismlab.scene.model.Scene``, which imports this module)."""

    @property
    def camera(self) -> Any: ...

    @property
    def principal_point_px(self) -> tuple[float, float]: ...

PIXEL_CENTRES = "pixel centres at integers, origin at the top-left pixel centre, x right, y down"
PIXEL_CONVENTION = f"OpenCV: {PIXEL_CENTRES}"
"""The OpenCV pixel frame in words, as every file format records it."""


def principal_point_px(width_px: int, height_px: int) -> tuple[float, float]:
    """The principal point (the frame's centre) in OpenCV pixels."""
    return ((width_px - 1) / 2.0, (height_px - 1) / 2.0)


def frame_extent_px(width_px: int, height_px: int) -> tuple[tuple[float, float], tuple[float, float]]:
    """((x_min, x_max), (y_min, y_max)): the frame's outer edges in OpenCV pixels."""
    return ((-0.5, width_px - 0.5), (-0.5, height_px - 0.5))


def pixel_index(coordinate):
    """Index of the pixel whose square holds an OpenCV coordinate (numpy floats; halves go up)."""
    import numpy as np

    return np.floor(coordinate + 0.5)


def sensor_mm_to_px(scene: Scene, xs, ys):
    """Sensor (mm, +X right, +Y up) -> OpenCV pixel (x right, y down, centres at integers)."""
    import numpy as np

    p = scene.camera.pixel_pitch_mm
    cx, cy = scene.principal_point_px
    return cx + np.asarray(xs) / p, cy - np.asarray(ys) / p


def px_to_sensor_mm(scene: Scene, x, y):
    """OpenCV pixel -> sensor (mm, +X right, +Y up)."""
    import numpy as np

    p = scene.camera.pixel_pitch_mm
    cx, cy = scene.principal_point_px
    return (np.asarray(x) - cx) * p, (cy - np.asarray(y)) * p


def up_to_down(ux: float, uy: float) -> np.ndarray:
    """A direction of the sensor or scene plane (+Y up) as an OpenCV pixel direction (y down)."""
    import numpy as np

    return np.array([ux, -uy])


def px_to_normalized(x, y, fx: float, fy: float, cx: float, cy: float):
    """OpenCV pixel -> OpenCV normalized image coordinates ((x - cx)/fx, (y - cy)/fy), y down."""
    return (x - cx) / fx, (y - cy) / fy


def blender_sensor_mm(scene: Scene) -> tuple[float, float]:
    """Blender camera's (sensor_width, sensor_height) in mm, sensor_fit HORIZONTAL: square pixels."""
    cam = scene.camera
    return cam.sensor_mm, cam.sensor_mm * cam.height_px / cam.width_px


def blender_border(window: tuple[int, int, int, int], width_px: int,
                   height_px: int) -> tuple[float, float, float, float]:
    """Blender's render border (min_x, max_x, min_y, max_y), fractions y up, of an inclusive OpenCV window.

    Blender selects pixel columns [min_x W, max_x W); a quarter-pixel offset makes each fraction land on the
    intended pixel whether Blender truncates or rounds it.
    """
    x0, y0, x1, y1 = window
    w, h = width_px, height_px
    return (x0 + 0.25) / w, (x1 + 1.25) / w, (h - 1 - y1 + 0.25) / h, (h - y0 + 0.25) / h


def blender_rows(pixels: np.ndarray) -> np.ndarray:
    """A pixel array between Blender's row order (bottom row first) and OpenCV's (top row first); its own inverse."""
    return pixels[::-1]
