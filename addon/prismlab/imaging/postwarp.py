"""The post-warp peer: an "after" image made by warping the before exposure through the exact prism mapping.

What most synthetic-data tools do instead of rendering through the glass:
render the undistorted image once, then ``cv2.remap`` it through the
distortion.  Here the mapping comes from the exact trace (``prismlab.optics``),
never from Blender: for every pixel of the after frame, the ray from the lens
centre is traced through the prism's two faces and the camera tipping to the
plate (or to infinity for collimators), and that point's pinhole image in the
before frame is where the pixel takes its value.  Three warps:

* ``linear``, ``lanczos4``: ``cv2.remap`` with INTER_LINEAR / INTER_LANCZOS4,
  the map evaluated at each pixel centre (one point per pixel);
* ``area``: the map evaluated on a 4 x 4 grid of points inside each pixel,
  each point taken by INTER_LINEAR, averaged (an area-integrating warp: each
  output pixel is the mean over its square, as a box-filtered render is).

Blender-free (numpy, OpenCV).  Pixel coordinates follow OpenCV (``prismlab.scene.frames``).
"""
from __future__ import annotations

import time

import cv2
import numpy as np

from ..scene import frames
from ..optics import trace
from ..scene.model import Scene

WARPS = ("linear", "lanczos4", "area")
SUPERSAMPLING = 4          # points per pixel side of the area warp
_BAND_ROWS = 32            # output rows of the area warp traced at a time (bounds the memory)
_INTERPOLATION = {"linear": cv2.INTER_LINEAR, "lanczos4": cv2.INTER_LANCZOS4}


def _surface(scene: Scene):
    """Where the warp maps through: the central feature's object surface (the plate's front face, or
    infinity for collimators); ``trace.PlaneZ`` or ``trace.AT_INFINITY``."""
    return scene.target.object_point(scene, scene.targets()[0])[1]


def after_to_before_px(scene: Scene, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Before-frame pixel (OpenCV) seen by the after-frame pixel positions ``x``, ``y`` (any shape).

    The after ray of each position is traced exactly (prism faces by Snell's
    law, camera tipping) to the plate's front face or to infinity; the before
    exposure (no prism, no tipping) is a pinhole, so that point's before image
    is in closed form.  NaN where a ray reflects totally.
    """
    shape = np.shape(x)
    sx, sy = frames.px_to_sensor_mm(scene, np.ravel(x), np.ravel(y))
    origin, d = trace._forward(scene, "after", np.column_stack([sx, sy]))
    surface = _surface(scene)
    object_xy = surface.land(origin, d)
    v = scene.image_distance_mm
    scale = v / -surface.z if isinstance(surface, trace.PlaneZ) else v
    bx, by = frames.sensor_mm_to_px(scene, scale * object_xy[:, 0], scale * object_xy[:, 1])
    return np.reshape(bx, shape), np.reshape(by, shape)


def exact_maps(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """The exact after -> before maps (map_x, map_y) at the pixel centres, (H, W) float32 each."""
    w, h = scene.camera.resolution_px
    return _band_maps(scene, w, 0, h, 1)


def _band_maps(scene: Scene, w: int, r0: int, r1: int, s: int) -> tuple[np.ndarray, np.ndarray]:
    """Maps of output rows r0 .. r1 - 1 at s x s points per pixel, ((r1 - r0)·s, w·s) each;
    sub-point (i, j) of pixel (x, y) at (x - 1/2 + (i + 1/2)/s, y - 1/2 + (j + 1/2)/s)."""
    sub = (np.arange(s) + 0.5) / s - 0.5
    xs = (np.arange(w)[:, None] + sub[None, :]).ravel()
    ys = (np.arange(r0, r1)[:, None] + sub[None, :]).ravel()
    gx, gy = np.meshgrid(xs, ys)
    bx, by = after_to_before_px(scene, gx, gy)
    return bx.astype(np.float32), by.astype(np.float32)


def remap(before: np.ndarray, maps: tuple[np.ndarray, np.ndarray], method: str) -> np.ndarray:
    """``cv2.remap`` of the ``before`` image (H, W) through ``maps`` with ``method`` ('linear' or
    'lanczos4'); float32.  Points mapped outside the before frame take 0 (the plate is dark there)."""
    if method not in _INTERPOLATION:
        raise ValueError(f"method must be one of {tuple(_INTERPOLATION)}, got {method!r}")
    src = np.ascontiguousarray(before, dtype=np.float32)
    return cv2.remap(src, maps[0], maps[1], _INTERPOLATION[method], borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def area_warp(scene: Scene, before: np.ndarray) -> tuple[np.ndarray, float, float]:
    """The area-integrating warp: (image, CPU s tracing the map, CPU s remapping).

    Each output pixel is the mean of INTER_LINEAR samples of ``before`` at
    SUPERSAMPLING² points of its square, every point's position traced exactly;
    the map is traced band by band and not kept (it would be S² times the frame).
    """
    w, h = scene.camera.resolution_px
    s = SUPERSAMPLING
    src = np.ascontiguousarray(before, dtype=np.float32)
    out = np.empty((h, w), np.float32)
    map_cpu = remap_cpu = 0.0
    for r0 in range(0, h, _BAND_ROWS):
        r1 = min(r0 + _BAND_ROWS, h)
        t0 = time.process_time()
        map_x, map_y = _band_maps(scene, w, r0, r1, s)
        t1 = time.process_time()
        fine = cv2.remap(src, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        out[r0:r1] = fine.reshape(r1 - r0, s, w, s).mean(axis=(1, 3), dtype=np.float64)
        map_cpu += t1 - t0
        remap_cpu += time.process_time() - t1
    return out, map_cpu, remap_cpu
