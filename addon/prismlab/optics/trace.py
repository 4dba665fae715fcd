"""Exact vector-Snell ray trace of a scene: the truth every measurement is judged by.

Frame (mm): the lens centre (pinhole, front nodal point) is the origin, the
optical axis toward the targets is -Z, +X right and +Y up in the image.  A ray
leaves the lens centre with camera-frame direction (dx, dy, dz), crosses the
prism's two faces (Snell's law in vector form at each), is turned into the
world frame by the camera tipping, and meets the plate (or, for a collimator,
is compared by direction).  Snell's law is reversible, so tracing outward from
the pinhole gives exactly the chief ray that reaches the target.

* Point truth: the image of a target's centre (the chief ray to it).
* Centroid truth: the area centroid of the exact image of the target's outline
  (a circle of the plate, or the cone of a collimator), traced at many outline
  points; what an ideal centroid of a uniformly lit target measures.  With a
  plate of thickness T the hole is a cylinder: the lit image is the overlap of
  the images of its front rim (Z = -u) and back rim (Z = -u - T) as seen from
  the pinhole, and the truth is the centroid of that overlap.

Image positions invert the forward trace by Newton's method, converged to
1e-9 px.  Frames and pixel conventions: ``prismlab.scene.frames``.
"""
from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..scene.frames import frame_extent_px, principal_point_px, px_to_sensor_mm, sensor_mm_to_px
from .polygons import clip_convex, counter_clockwise, polygon_area, polygon_centroid
from ..render_folder import EXPOSURES
from ..scene.model import Scene, Target
from ..scene.errors import SpecError
from ..scene.reader import load

NEWTON_TOLERANCE_PX = 1e-9
# Margin kept between a target's image and the edge of the frame, px.
FRAME_MARGIN_PX = 2.0
# Smallest image of a target check_scene accepts: the diameter of a disc of its lit area, px.
MIN_IMAGE_DIAMETER_PX = 0.01
# Widest field check_scene accepts: the frame's full diagonal angle, degrees.
MAX_FIELD_DEG = 160.0


class TraceError(ValueError):
    """A ray that cannot be traced: it reflects totally or misses a surface."""


class VignettedError(TraceError):
    """The walls of a thick plate's hole hide it entirely: its front and back rims' images do not overlap."""


# --------------------------------------------------------------------------- geometry


def camera_rotation(scene: Scene, exposure: str = "after") -> np.ndarray:
    """Camera -> world rotation: eps_T = tip_deg about (sin psi, -cos psi, 0), right-handed.

    Identity for the 'before' exposure and for an untipped camera.
    """
    _check_exposure(exposure)
    eps = math.radians(scene.camera.tip_deg) if exposure == "after" else 0.0
    psi = math.radians(scene.camera.tip_azimuth_deg)
    k = np.array([math.sin(psi), -math.cos(psi), 0.0])
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(eps) * kx + (1.0 - math.cos(eps)) * (kx @ kx)


def prism_second_face_z(prism, x, y):
    """Z of the prism's second face: -(d + t) - (b . (X, Y)) tan(apex)."""
    bx, by, _ = prism.base_direction
    return -(prism.distance_mm + prism.axial_thickness_mm) - (bx * x + by * y) * math.tan(prism.apex_rad)


def refract(d: np.ndarray, normal: np.ndarray, n1: float, n2: float) -> np.ndarray:
    """Snell's law in vector form for unit rays ``d`` (N, 3) through a surface of unit ``normal``.

    The normal may point either way.  Returns unit refracted rays, NaN where the
    ray reflects totally.
    """
    normal = np.broadcast_to(normal, d.shape)
    cos_i = -np.sum(normal * d, axis=-1, keepdims=True)
    normal = np.where(cos_i < 0, -normal, normal)
    cos_i = np.abs(cos_i)
    eta = n1 / n2
    k = 1.0 - eta * eta * (1.0 - cos_i * cos_i)
    with np.errstate(invalid="ignore"):
        out = eta * d + (eta * cos_i - np.sqrt(k)) * normal
    return np.where(k < 0, np.nan, out)


def _second_face_normal(prism) -> np.ndarray:
    bx, by, _ = prism.base_direction
    ta = math.tan(prism.apex_rad)
    n = np.array([bx * ta, by * ta, 1.0])
    return n / np.linalg.norm(n)


def _through_prism(prism, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Trace rays from the lens centre through both faces (camera frame).

    Returns (hit on the first face, hit on the second face, exit point, exit direction).
    """
    n = prism.refractive_index
    s1 = -prism.distance_mm / d[:, 2:3]
    p1 = s1 * d
    d1 = refract(d, np.array([0.0, 0.0, 1.0]), 1.0, n)
    normal2 = _second_face_normal(prism)
    # Second face: normal2 . p = normal2 . (0, 0, -(dist + thickness)).
    c = normal2[2] * -(prism.distance_mm + prism.axial_thickness_mm)
    s2 = (c - p1 @ normal2)[:, None] / (d1 @ normal2)[:, None]
    p2 = p1 + s2 * d1
    d2 = refract(d1, normal2, n, 1.0)
    return p1, p2, p2, d2


def _forward(scene: Scene, exposure: str, sensor_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-frame ray (origin, unit direction) that leaves the scene for sensor points (N, 2) in mm."""
    v = scene.image_distance_mm
    d = np.column_stack([sensor_mm[:, 0], sensor_mm[:, 1], np.full(len(sensor_mm), -v)])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    origin = np.zeros_like(d)
    if exposure == "after" and scene.prism is not None:
        _, _, origin, d = _through_prism(scene.prism, d)
    rot = camera_rotation(scene, exposure)
    return origin @ rot.T, d @ rot.T


def _object_points_of_rays(origin: np.ndarray, d: np.ndarray, plane_z: float | None) -> np.ndarray:
    """Where rays land, as object points (N, 2): (X, Y) mm on the plane Z = plane_z (a plate's holes), or the
    direction's (dx, dy)/(-dz) at infinity (plane_z None: a collimator's target). The inverse trace solves
    for the sensor points whose rays reach given object points."""
    if plane_z is None:
        return d[:, :2] / -d[:, 2:3]
    s = (plane_z - origin[:, 2:3]) / d[:, 2:3]
    return origin[:, :2] + s * d[:, :2]


def _solve(scene: Scene, exposure: str, object_xy: np.ndarray, plane_z: float | None) -> np.ndarray:
    """Sensor points (N, 2) in mm whose rays reach ``object_xy`` (N, 2): Newton's method on the forward trace,
    all rows one problem (``_solve_groups`` with one group)."""
    return _solve_groups(scene, exposure, object_xy, plane_z, np.zeros(len(object_xy), dtype=int))


def _solve_groups(scene: Scene, exposure: str, object_xy: np.ndarray, plane_z: float | None,
                  groups: np.ndarray) -> np.ndarray:
    """Newton's method on the forward trace for many independent problems at once: the sensor points (N, 2)
    in mm whose rays reach ``object_xy`` (N, 2), row k belonging to problem ``groups[k]``; the start is the
    pinhole image of the object points in the (tipped) camera frame.

    Every problem stops iterating when its own largest step falls below the
    tolerance, as a separate ``_solve`` of its rows would; the rows are only
    computed together.
    """
    v = scene.image_distance_mm
    rot = camera_rotation(scene, exposure)
    if plane_z is None:
        world = np.column_stack([object_xy, -np.ones(len(object_xy))])
    else:
        world = np.column_stack([object_xy, np.full(len(object_xy), plane_z)])
    cam = world @ rot
    s = v * cam[:, :2] / -cam[:, 2:3]
    h = 1e-4
    tol_mm = NEWTON_TOLERANCE_PX * scene.camera.pixel_pitch_mm
    dx, dy = np.array([h, 0.0]), np.array([0.0, h])
    n_groups = int(groups.max()) + 1 if len(groups) else 0
    active = np.ones(n_groups, bool)

    def g(points: np.ndarray) -> np.ndarray:
        return _object_points_of_rays(*_forward(scene, exposure, points), plane_z)

    for _ in range(60):
        rows = np.flatnonzero(active[groups])
        if len(rows) == 0:
            return s
        sr, object_rows = s[rows], object_xy[rows]
        f = g(sr) - object_rows
        jx = (g(sr + dx) - g(sr - dx)) / (2 * h)
        jy = (g(sr + dy) - g(sr - dy)) / (2 * h)
        det = jx[:, 0] * jy[:, 1] - jy[:, 0] * jx[:, 1]
        step = np.column_stack(
            [(jy[:, 1] * f[:, 0] - jy[:, 0] * f[:, 1]) / det, (-jx[:, 1] * f[:, 0] + jx[:, 0] * f[:, 1]) / det]
        )
        s[rows] = sr - step
        if not np.all(np.isfinite(s[rows])):
            raise TraceError("a ray to a target reflects totally or misses the prism")
        largest = np.zeros(n_groups)
        np.maximum.at(largest, groups[rows], np.max(np.abs(step), axis=1))
        active &= ~(largest < tol_mm)
    if np.any(active):
        raise TraceError("the inverse trace did not converge")
    return s


# --------------------------------------------------------------------------- targets


def _target_object_point(scene: Scene, target: Target) -> tuple[np.ndarray, float | None]:
    if target.position_mm is not None:
        return np.array(target.position_mm[:2]), target.position_mm[2]
    dx, dy, dz = target.direction
    return np.array([dx / -dz, dy / -dz]), None


def _check_exposure(exposure: str) -> None:
    if exposure not in EXPOSURES:
        raise ValueError(f"exposure must be one of {EXPOSURES}, got {exposure!r}")


def image_point_mm(scene: Scene, target: Target, exposure: str) -> tuple[float, float]:
    """Point truth on the sensor (mm, +X right, +Y up): the chief ray to the target's centre."""
    _check_exposure(exposure)
    object_xy, plane_z = _target_object_point(scene, target)
    s = _solve(scene, exposure, object_xy[None, :], plane_z)[0]
    return float(s[0]), float(s[1])


def image_point_px(scene: Scene, target: Target, exposure: str) -> tuple[float, float]:
    """Point truth in OpenCV pixels."""
    x, y = sensor_mm_to_px(scene, *image_point_mm(scene, target, exposure))
    return float(x), float(y)


def image_points_px(scene: Scene, targets, exposure: str) -> list[tuple[float, float]]:
    """``image_point_px`` of many targets, solved together (the same numbers, one Newton run per plane)."""
    _check_exposure(exposure)
    return _points_px(scene, targets, exposure)


def image_outlines_px(scene: Scene, targets, exposure: str, outline_points: int = 256) -> list[np.ndarray]:
    """``image_outline_px`` of many targets, solved together (one Newton run per plane)."""
    _check_exposure(exposure)
    return _outlines_px(scene, targets, exposure, outline_points)


def _outline_object_points(scene: Scene, target: Target, n: int) -> list[tuple[np.ndarray, float | None]]:
    """The target's outline(s) as object points: the hole's rims, or the collimator's cone."""
    theta = 2.0 * math.pi * np.arange(n) / n
    if target.position_mm is not None:
        r = scene.plate.hole_diameter_mm / 2.0
        x0, y0, z0 = target.position_mm
        rim = np.column_stack([x0 + r * np.cos(theta), y0 + r * np.sin(theta)])
        rims = [(rim, z0)]
        if scene.plate.thickness_mm > 0:
            rims.append((rim, z0 - scene.plate.thickness_mm))
        return rims
    axis = np.array(target.direction)  # the collimator's axis
    e1 = np.cross(axis, [0.0, 1.0, 0.0] if abs(axis[1]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    rho = math.radians(scene.collimators.diameter_arcmin / 60.0) / 2.0
    dirs = (
        math.cos(rho) * axis[None, :]
        + math.sin(rho) * (np.cos(theta)[:, None] * e1[None, :] + np.sin(theta)[:, None] * e2[None, :])
    )
    return [(dirs[:, :2] / -dirs[:, 2:3], None)]


def image_outline_px(scene: Scene, target: Target, exposure: str, outline_points: int = 256) -> np.ndarray:
    """The exact image of the target's lit outline as a polygon (N, 2) in OpenCV pixels.

    Wound to a positive signed area (``polygons.counter_clockwise``): with y down, clockwise on screen.
    """
    _check_exposure(exposure)
    polygons = []
    for object_xy, plane_z in _outline_object_points(scene, target, outline_points):
        s = _solve(scene, exposure, object_xy, plane_z)
        x, y = sensor_mm_to_px(scene, s[:, 0], s[:, 1])
        polygons.append(counter_clockwise(np.column_stack([x, y])))
    poly = polygons[0]
    for other in polygons[1:]:
        poly = clip_convex(poly, other)
    if len(polygons) > 1 and (len(poly) < 3 or not polygon_area(poly) > 0):
        raise VignettedError("the hole's walls hide it entirely (its front and back rims do not overlap in the image)")
    return poly


def image_centroid_px(scene: Scene, target: Target, exposure: str, outline_points: int = 256) -> tuple[float, float]:
    """Centroid truth in OpenCV pixels: area centroid of the exact image of the lit outline."""
    cx, cy = polygon_centroid(image_outline_px(scene, target, exposure, outline_points))
    return float(cx), float(cy)


# --------------------------------------------------------------------------- truth of a scene


@dataclass(frozen=True)
class TargetTruth:
    """Exact image positions of one target, OpenCV pixels."""

    target: Target
    point_before: tuple[float, float]
    point_after: tuple[float, float]
    centroid_before: tuple[float, float]
    centroid_after: tuple[float, float]


def truth(scene: Scene, outline_points: int = 256) -> tuple[TargetTruth, ...]:
    """Point and centroid truth of every target in both exposures.

    The same Newton solves as ``image_point_px`` and ``image_centroid_px``
    target by target, computed for all targets together (``_solve_groups``).
    """
    targets = scene.targets()
    points, centroids = {}, {}
    for exposure in EXPOSURES:
        points[exposure] = _points_px(scene, targets, exposure)
        centroids[exposure] = [polygon_centroid(poly) for poly in _outlines_px(scene, targets, exposure, outline_points)]
    return tuple(
        TargetTruth(target, points["before"][k], points["after"][k], centroids["before"][k], centroids["after"][k])
        for k, target in enumerate(targets)
    )


def _points_px(scene: Scene, targets, exposure: str) -> list[tuple[float, float]]:
    """``image_point_px`` of every target."""
    by_plane: dict[float | None, list[int]] = {}
    object_points = [_target_object_point(scene, t) for t in targets]
    for k, (_, plane_z) in enumerate(object_points):
        by_plane.setdefault(plane_z, []).append(k)
    out: list[tuple[float, float]] = [(0.0, 0.0)] * len(targets)
    for plane_z, ks in by_plane.items():
        object_xy = np.array([object_points[k][0] for k in ks])
        s = _solve_groups(scene, exposure, object_xy, plane_z, np.arange(len(ks)))
        for k, (sx, sy) in zip(ks, s):
            x, y = sensor_mm_to_px(scene, float(sx), float(sy))
            out[k] = (float(x), float(y))
    return out


def _outlines_px(scene: Scene, targets, exposure: str, n: int) -> list[np.ndarray]:
    """``image_outline_px`` of every target."""
    rims = [_outline_object_points(scene, t, n) for t in targets]
    solved: list[list[np.ndarray]] = [[None] * len(r) for r in rims]  # type: ignore[list-item]
    by_plane: dict[float | None, list[tuple[int, int]]] = {}
    for k, r in enumerate(rims):
        for i, (_, plane_z) in enumerate(r):
            by_plane.setdefault(plane_z, []).append((k, i))
    for plane_z, keys in by_plane.items():
        object_xy = np.concatenate([rims[k][i][0] for k, i in keys])
        groups = np.repeat(np.arange(len(keys)), [len(rims[k][i][0]) for k, i in keys])
        s = _solve_groups(scene, exposure, object_xy, plane_z, groups)
        for g, (k, i) in enumerate(keys):
            part = s[groups == g]
            x, y = sensor_mm_to_px(scene, part[:, 0], part[:, 1])
            solved[k][i] = counter_clockwise(np.column_stack([x, y]))
    out = []
    for polys in solved:
        poly = polys[0]
        for other in polys[1:]:
            poly = clip_convex(poly, other)
        if len(polys) > 1 and (len(poly) < 3 or not polygon_area(poly) > 0):
            raise VignettedError("the hole's walls hide it entirely (its front and back rims do not overlap in the image)")
        out.append(poly)
    return out


# --------------------------------------------------------------------------- scene checks


def prism_aperture_radius_mm(scene: Scene) -> float | None:
    """Radius about the axis of the prism's circular faces: passes every ray of the whole frame, with margin.

    Covering the frame (not only the targets) means no target is ever seen
    around the prism.  None without a prism.
    """
    if scene.prism is None:
        return None
    (x_lo, x_hi), (y_lo, y_hi) = frame_extent_px(*scene.camera.resolution_px)
    cx, cy = principal_point_px(*scene.camera.resolution_px)
    xs = np.array([x_lo, cx, x_hi])
    ys = np.array([y_lo, cy, y_hi])
    gx, gy = np.meshgrid(xs, ys)
    sx, sy = px_to_sensor_mm(scene, gx.ravel(), gy.ravel())
    v = scene.image_distance_mm
    d = np.column_stack([sx, sy, np.full(sx.size, -v)])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    p1, p2, _, _ = _through_prism(scene.prism, d)
    reach = np.nanmax(np.hypot(np.r_[p1[:, 0], p2[:, 0]], np.r_[p1[:, 1], p2[:, 1]]))
    return float(1.05 * reach + 1.0)


def derived_quantities(scene: Scene) -> dict[str, Any]:
    """What follows from a scene: u, v, the apex angle, the pixel pitch, OpenCV's K and image size, the
    prism's aperture (``scene.json``'s ``derived``)."""
    return {
        "object_distance_mm": scene.object_distance_mm,
        "image_distance_mm": scene.image_distance_mm,
        "apex_deg": scene.prism.apex_deg if scene.prism is not None else None,
        "pixel_pitch_mm": scene.camera.pixel_pitch_mm,
        "camera_matrix": [list(row) for row in scene.camera_matrix],
        "image_size": list(scene.camera.resolution_px),
        "prism_aperture_radius_mm": prism_aperture_radius_mm(scene),
    }


def check_scene(scene: Scene) -> None:
    """Geometry the scene file alone cannot tell: raise ``SpecError`` naming the key to change.

    The prism must stay in front of the plate and keep a positive thickness
    across its aperture; every target must be traceable in both exposures (a
    ray to it that reflects totally inside the prism names ``prism``) and lie
    in the frame.
    """
    _checked(scene, None)


def targets_outside_frame(scene: Scene) -> tuple[str, ...]:
    """Labels of the targets whose image, in either exposure, is not wholly inside the frame (with
    ``FRAME_MARGIN_PX``); every other check of ``check_scene`` is made and refuses as there."""
    outside: list[str] = []
    _checked(scene, outside)
    return tuple(outside)


def _checked(scene: Scene, outside: list[str] | None) -> None:
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            _check_scene(scene, outside)
        except (ArithmeticError, OverflowError) as exc:
            raise SpecError(scene.source, "camera", f"the scene cannot be traced ({exc})") from None


def _check_scene(scene: Scene, outside: list[str] | None = None) -> None:
    """``check_scene``; with ``outside`` a target outside the frame is appended to it instead of refused."""
    src = scene.source
    prism = scene.prism
    w, h = scene.camera.resolution_px
    (x_lo, x_hi), (y_lo, y_hi) = frame_extent_px(w, h)
    field = 2.0 * math.degrees(math.atan(0.5 * math.hypot(w, h) * scene.camera.pixel_pitch_mm / scene.image_distance_mm))
    if not field <= MAX_FIELD_DEG:
        raise SpecError(src, "camera.sensor_mm",
                        f"the frame spans {field:.4g} degrees across its diagonal; at most {MAX_FIELD_DEG:g} are imaged")
    aperture = prism_aperture_radius_mm(scene)
    if prism is not None:
        far = prism.distance_mm + prism.axial_thickness_mm + aperture * math.tan(prism.apex_rad)
        if scene.object_distance_mm is not None and far >= scene.object_distance_mm:
            raise SpecError(src, "prism.distance_mm",
                            f"the prism reaches {far:.1f} mm from the lens, beyond the plate at "
                            f"{scene.object_distance_mm:.1f} mm")
        edge = prism.axial_thickness_mm - aperture * math.tan(prism.apex_rad)
        if edge <= 0:
            need = aperture * math.tan(prism.apex_rad)
            raise SpecError(
                src, "prism.axial_thickness_mm",
                f"the prism does not cover the field: its apex edge falls inside the aperture of radius "
                f"{aperture:.1f} mm; make it thicker than {need:.2f} mm",
            )
    targets = scene.targets()
    try:  # all targets traced together; one by one only to name the target that cannot be traced
        outlines = {exposure: _outlines_px(scene, targets, exposure, 64) for exposure in EXPOSURES}
    except TraceError:
        outlines = None
    for k, target in enumerate(targets):
        for exposure in EXPOSURES:
            try:
                poly = outlines[exposure][k] if outlines else image_outline_px(scene, target, exposure, 64)
            except VignettedError as exc:
                thin = dataclasses.replace(scene, plate=dataclasses.replace(scene.plate, thickness_mm=0.0))
                _check_image_size(thin, target, exposure, image_outline_px(thin, target, exposure, 64))
                raise SpecError(src, "plate.thickness_mm",
                                f"target {target.label} cannot be imaged in the {exposure} exposure: {exc}; "
                                "use a thinner plate or wider holes") from None
            except TraceError as exc:
                key = "prism" if prism is not None and exposure == "after" else "camera"
                raise SpecError(src, key, f"target {target.label} cannot be imaged in the {exposure} exposure: {exc}") from None
            _check_image_size(scene, target, exposure, poly)
            lo, hi = poly.min(axis=0), poly.max(axis=0)
            m = FRAME_MARGIN_PX
            if lo[0] < x_lo + m or lo[1] < y_lo + m or hi[0] > x_hi - m or hi[1] > y_hi - m:
                if outside is not None:
                    outside.append(target.label)
                    break
                raise SpecError(
                    src, "camera.sensor_mm",
                    f"target {target.label} falls outside the frame in the {exposure} exposure "
                    f"(its image spans x {lo[0]:.1f}..{hi[0]:.1f}, y {lo[1]:.1f}..{hi[1]:.1f} px of {w}x{h}); "
                    "enlarge the sensor or remove the target",
                )


def _check_image_size(scene: Scene, target: Target, exposure: str, poly: np.ndarray) -> None:
    size = math.sqrt(4.0 * abs(polygon_area(poly)) / math.pi)
    if not size >= MIN_IMAGE_DIAMETER_PX:
        key = "plate.hole_diameter_mm" if scene.plate is not None else "collimators.diameter_arcmin"
        raise SpecError(scene.source, key,
                        f"target {target.label}'s image in the {exposure} exposure is {size:.3g} px across; "
                        f"at least {MIN_IMAGE_DIAMETER_PX:g} px are needed (a larger target, a finer pixel "
                        "or a smaller reduction)")


def load_scene(path: str | Path) -> Scene:
    """Read, validate and check a scene file; raises ``SpecError`` naming the file and key."""
    scene = load(path)
    check_scene(scene)
    return scene
