"""What follows from a scene by the trace beside the truth: the frame's rays and each optic's clear aperture
(which passes all of them, so no target is seen around an optic), the field's angle bound that sizes a target's
checks, and ``scene.json``'s derived quantities.  Camera frame and units as ``trace``'s."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..scene.frames import frame_extent_px, principal_point_px, px_to_sensor_mm
from ..scene.model import Scene
from .trace import surface_hits


def frame_rays(scene: Scene) -> np.ndarray:
    """Unit camera-frame directions (9, 3) from the lens centre through the frame's corners, edge
    midpoints and centre: the rays an optic's clear aperture must pass."""
    (x_lo, x_hi), (y_lo, y_hi) = frame_extent_px(*scene.camera.resolution_px)
    cx, cy = principal_point_px(*scene.camera.resolution_px)
    gx, gy = np.meshgrid(np.array([x_lo, cx, x_hi]), np.array([y_lo, cy, y_hi]))
    sx, sy = px_to_sensor_mm(scene, gx.ravel(), gy.ravel())
    d = np.column_stack([sx, sy, np.full(sx.size, -scene.image_distance_mm)])
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def clear_aperture_radius_mm(scene: Scene, index: int) -> float:
    """Radius about the axis of optic ``index``'s surfaces: passes every ray of the whole frame, with a
    5 % + 1 mm margin (covering the frame, not only the targets, means no target is seen around it)."""
    hits = surface_hits(scene, frame_rays(scene))
    points = np.concatenate([p for (i, _), p in hits.items() if i == index])
    return float(1.05 * np.nanmax(np.hypot(points[:, 0], points[:, 1])) + 1.0)


def field_half_angle_rad(scene: Scene) -> float:
    """Generous bound (rad) on the angle from the axis of any ray of the frame, in any exposure."""
    w, h = scene.camera.resolution_px
    half_diagonal = 0.5 * scene.camera.sensor_mm * math.hypot(1.0, h / w)
    angle = math.atan(half_diagonal / scene.image_distance_mm) + math.radians(scene.camera.tip_deg)
    for optic in scene.optics:
        angle += optic.deviation_bound_rad
    return min(angle + math.radians(2.0), math.radians(85.0))


def prism_aperture_radius_mm(scene: Scene) -> float | None:
    """The clear aperture radius of the scene's prism (``clear_aperture_radius_mm``); None without one."""
    if scene.prism is None:
        return None
    return clear_aperture_radius_mm(scene, scene.optics.index(scene.prism))


def derived_quantities(scene: Scene) -> dict[str, Any]:
    """What follows from a scene: u, v, the apex angle, the pixel pitch, OpenCV's K and image size, the
    prism's aperture, and what an optic records of itself (``OpticPart.derived``) (``scene.json``'s ``derived``)."""
    out = {
        "object_distance_mm": scene.object_distance_mm,
        "image_distance_mm": scene.image_distance_mm,
        "apex_deg": scene.prism.apex_deg if scene.prism is not None else None,
        "pixel_pitch_mm": scene.camera.pixel_pitch_mm,
        "camera_matrix": [list(row) for row in scene.camera_matrix],
        "image_size": list(scene.camera.resolution_px),
        "prism_aperture_radius_mm": prism_aperture_radius_mm(scene),
    }
    optics = [optic.derived(scene, i) for i, optic in enumerate(scene.optics)]
    if any(record is not None for record in optics):
        out["optics"] = optics
    return out
