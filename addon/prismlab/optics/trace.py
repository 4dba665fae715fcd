"""Exact vector-Snell ray trace of a scene: the truth every measurement is judged by (ray operations only).

Frame (mm): the lens centre (pinhole, front nodal point) is the origin, the
optical axis toward the targets is -Z, +X right and +Y up in the image.  A ray
leaves the lens centre with camera-frame direction (dx, dy, dz), crosses each
optic's surfaces in turn (each part's ``surfaces``: Snell's law in vector form,
``refract``), is turned into the world frame by the camera tipping, and lands
on the target's object surface (``PlaneZ``, or ``AT_INFINITY`` by its
direction).  Snell's law is reversible, so tracing outward from the pinhole
gives exactly the chief ray that reaches the target.

* Point truth: the image of a feature's object point (the chief ray to it).
* Centroid truth: the area centroid of the exact image of the feature's outline
  (``TargetPart.outline``), traced at many outline points; what an ideal
  centroid of a uniformly lit target measures.  A feature with several outlines
  (a thick plate's hole: its front and back rims) is lit where their images
  overlap; a feature without an outline has its point as its centroid.

Image positions invert the forward trace by Newton's method, converged to
1e-9 px.  Frames and pixel conventions: ``prismlab.scene.frames``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..render_folder import EXPOSURES
from ..scene.frames import sensor_mm_to_px
from ..scene.model import Scene, Target, untipped
from .polygons import clip_convex, counter_clockwise, polygon_area, polygon_centroid

NEWTON_TOLERANCE_PX = 1e-9


class TraceError(ValueError):
    """A ray that cannot be traced: it reflects totally or misses a surface."""


class VignettedError(TraceError):
    """The walls of a thick plate's hole hide it entirely: its front and back rims' images do not overlap."""


# --------------------------------------------------------------------------- object surfaces


@dataclass(frozen=True)
class PlaneZ:
    """The world plane Z = z: rays land at their (X, Y) on it."""

    z: float

    def land(self, origin: np.ndarray, d: np.ndarray) -> np.ndarray:
        s = (self.z - origin[:, 2:3]) / d[:, 2:3]
        return origin[:, :2] + s * d[:, :2]

    def start(self, xy: np.ndarray) -> np.ndarray:
        """World points (N, 3) of object points (N, 2): Newton's start is their pinhole image."""
        return np.column_stack([xy, np.full(len(xy), self.z)])


@dataclass(frozen=True)
class AtInfinity:
    """Targets at infinity: a ray lands at its direction's (dx, dy)/(-dz)."""

    def land(self, origin: np.ndarray, d: np.ndarray) -> np.ndarray:
        return d[:, :2] / -d[:, 2:3]

    def start(self, xy: np.ndarray) -> np.ndarray:
        return np.column_stack([xy, -np.ones(len(xy))])


AT_INFINITY = AtInfinity()


# --------------------------------------------------------------------------- rays


def _check_exposure(exposure: str) -> None:
    if exposure not in EXPOSURES:
        raise ValueError(f"exposure must be one of {EXPOSURES}, got {exposure!r}")


def optics_of(scene: Scene, exposure: str) -> tuple:
    """The optics an exposure photographs through: all of them after, none before."""
    _check_exposure(exposure)
    return scene.optics if exposure == "after" else ()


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


def camera_rotations(tip_deg: np.ndarray, tip_azimuth_deg: np.ndarray, exposure: str = "after") -> np.ndarray:
    """``camera_rotation`` of many cameras at once (G, 3, 3), from their tips and tip azimuths (numpy's sine and
    cosine: equal to ``camera_rotation``'s to an ulp or so; for estimates over many scenes, not the truth)."""
    _check_exposure(exposure)
    eps = np.radians(tip_deg) if exposure == "after" else np.zeros(len(tip_deg))
    psi = np.radians(tip_azimuth_deg)
    zero = np.zeros_like(psi)
    k = np.stack([np.sin(psi), -np.cos(psi), zero], axis=1)
    kx = np.stack([np.stack([zero, -k[:, 2], k[:, 1]], axis=1), np.stack([k[:, 2], zero, -k[:, 0]], axis=1),
                   np.stack([-k[:, 1], k[:, 0], zero], axis=1)], axis=1)
    return np.eye(3) + np.sin(eps)[:, None, None] * kx + (1.0 - np.cos(eps))[:, None, None] * (kx @ kx)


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


def through_optics(optics, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict[tuple[int, int], np.ndarray]]:
    """Rays from the lens centre with unit directions ``d`` (N, 3) through ``optics`` in turn, camera frame:
    (origin, direction) after the last, and the hits {(optic i, surface k): points (N, 3)}."""
    origin = np.zeros_like(d)
    hits = {}
    for i, optic in enumerate(optics):
        for k, (points, after) in enumerate(optic.surfaces(origin, d)):
            hits[(i, k)] = points
            origin, d = points, after
    return origin, d, hits


def surface_hits(scene: Scene, d: np.ndarray) -> dict[tuple[int, int], np.ndarray]:
    """Where rays from the lens centre (unit directions ``d``, camera frame) meet every optic's surfaces."""
    return through_optics(scene.optics, d)[2]


def _forward(scene: Scene, exposure: str, sensor_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-frame ray (origin, unit direction) that leaves the scene for sensor points (N, 2) in mm."""
    v = scene.image_distance_mm
    d = np.column_stack([sensor_mm[:, 0], sensor_mm[:, 1], np.full(len(sensor_mm), -v)])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    origin, d, _ = through_optics(optics_of(scene, exposure), d)
    rot = camera_rotation(scene, exposure)
    return origin @ rot.T, d @ rot.T


# --------------------------------------------------------------------------- the inverse trace


def _solve(scene: Scene, exposure: str, object_xy: np.ndarray, surface) -> np.ndarray:
    """Sensor points (N, 2) in mm whose rays reach ``object_xy`` (N, 2) on ``surface``: Newton's method on
    the forward trace, all rows one problem (``_solve_groups`` with one group)."""
    return _solve_groups(scene, exposure, object_xy, surface, np.zeros(len(object_xy), dtype=int))


def _solve_groups(scene: Scene, exposure: str, object_xy: np.ndarray, surface, groups: np.ndarray) -> np.ndarray:
    """Newton's method on the forward trace for many independent problems at once: the sensor points (N, 2)
    in mm whose rays reach ``object_xy`` (N, 2) on ``surface``, row k belonging to problem ``groups[k]``;
    the start is the pinhole image of the object points in the (tipped) camera frame.

    Every problem stops iterating when its own largest step falls below the
    tolerance, as a separate ``_solve`` of its rows would; the rows are only
    computed together.
    """
    v = scene.image_distance_mm
    rot = camera_rotation(scene, exposure)
    cam = surface.start(object_xy) @ rot
    s = v * cam[:, :2] / -cam[:, 2:3]
    h = 1e-4
    tol_mm = NEWTON_TOLERANCE_PX * scene.camera.pixel_pitch_mm
    dx, dy = np.array([h, 0.0]), np.array([0.0, h])
    n_groups = int(groups.max()) + 1 if len(groups) else 0
    active = np.ones(n_groups, bool)

    def g(points: np.ndarray) -> np.ndarray:
        return surface.land(*_forward(scene, exposure, points))

    for _ in range(60):
        rows = np.flatnonzero(active[groups])
        if len(rows) == 0:
            return s
        sr, object_rows = s[rows], object_xy[rows]
        # the points and their central-difference neighbours traced in one call, each ray its own: the same
        # numbers as five calls, except for a single point (numpy multiplies one row by another kernel)
        probes = (sr, sr + dx, sr - dx, sr + dy, sr - dy)
        landed = (np.concatenate([g(q) for q in probes]) if len(rows) == 1 else g(np.concatenate(probes)))
        g0, gxp, gxm, gyp, gym = landed.reshape(5, len(rows), 2)
        f = g0 - object_rows
        jx = (gxp - gxm) / (2 * h)
        jy = (gyp - gym) / (2 * h)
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


# --------------------------------------------------------------------------- image points and outlines


def image_point_mm(scene: Scene, target: Target, exposure: str) -> tuple[float, float]:
    """Point truth on the sensor (mm, +X right, +Y up): the chief ray to the feature's object point."""
    _check_exposure(exposure)
    object_xy, surface = scene.target.object_point(scene, target)
    s = _solve(scene, exposure, object_xy[None, :], surface)[0]
    return float(s[0]), float(s[1])


def image_point_px(scene: Scene, target: Target, exposure: str) -> tuple[float, float]:
    """Point truth in OpenCV pixels."""
    x, y = sensor_mm_to_px(scene, *image_point_mm(scene, target, exposure))
    return float(x), float(y)


def image_points_px(scene: Scene, targets, exposure: str) -> list[tuple[float, float]]:
    """``image_point_px`` of many features, solved together (the same numbers, one Newton run per surface)."""
    _check_exposure(exposure)
    by_surface: dict = {}
    object_points = [scene.target.object_point(scene, t) for t in targets]
    for k, (_, surface) in enumerate(object_points):
        by_surface.setdefault(surface, []).append(k)
    out: list[tuple[float, float]] = [(0.0, 0.0)] * len(targets)
    for surface, ks in by_surface.items():
        object_xy = np.array([object_points[k][0] for k in ks])
        s = _solve_groups(scene, exposure, object_xy, surface, np.arange(len(ks)))
        for k, (sx, sy) in zip(ks, s):
            x, y = sensor_mm_to_px(scene, float(sx), float(sy))
            out[k] = (float(x), float(y))
    return out


def _overlap(polygons: list[np.ndarray]) -> np.ndarray:
    """The overlap of a feature's outline images (each counter-clockwise, the later ones convex)."""
    poly = polygons[0]
    for other in polygons[1:]:
        poly = clip_convex(poly, other)
    if len(polygons) > 1 and (len(poly) < 3 or not polygon_area(poly) > 0):
        raise VignettedError("the hole's walls hide it entirely (its front and back rims do not overlap in the image)")
    return poly


def image_outline_px(scene: Scene, target: Target, exposure: str, outline_points: int = 256) -> np.ndarray | None:
    """The exact image of the feature's lit outline as a polygon (N, 2) in OpenCV pixels; None for a
    feature without area.

    Wound to a positive signed area (``polygons.counter_clockwise``): with y down, clockwise on screen.
    """
    _check_exposure(exposure)
    polygons = []
    for object_xy, surface in scene.target.outline(scene, target, outline_points):
        s = _solve(scene, exposure, object_xy, surface)
        x, y = sensor_mm_to_px(scene, s[:, 0], s[:, 1])
        polygons.append(counter_clockwise(np.column_stack([x, y])))
    return _overlap(polygons) if polygons else None


def image_outlines_px(scene: Scene, targets, exposure: str, outline_points: int = 256) -> list[np.ndarray | None]:
    """``image_outline_px`` of many features, solved together (one Newton run per surface)."""
    _check_exposure(exposure)
    rims = [scene.target.outline(scene, t, outline_points) for t in targets]
    solved: list[list[np.ndarray]] = [[None] * len(r) for r in rims]  # type: ignore[list-item]
    by_surface: dict = {}
    for k, r in enumerate(rims):
        for i, (_, surface) in enumerate(r):
            by_surface.setdefault(surface, []).append((k, i))
    for surface, keys in by_surface.items():
        object_xy = np.concatenate([rims[k][i][0] for k, i in keys])
        groups = np.repeat(np.arange(len(keys)), [len(rims[k][i][0]) for k, i in keys])
        s = _solve_groups(scene, exposure, object_xy, surface, groups)
        for g, (k, i) in enumerate(keys):
            part = s[groups == g]
            x, y = sensor_mm_to_px(scene, part[:, 0], part[:, 1])
            solved[k][i] = counter_clockwise(np.column_stack([x, y]))
    return [_overlap(polys) if polys else None for polys in solved]


def _geometry(scene: Scene) -> dict:
    """The scene file but its title and ``[render]``, which the trace never reads."""
    return {k: v for k, v in scene.to_dict().items() if k not in ("title", "render")}


def kept_last(cache: dict, limit: int, key, compute):
    """``cache[key]``, made by ``compute()`` when missing; the cache keeps at most ``limit`` entries, the oldest
    dropped first."""
    if key not in cache:
        while len(cache) >= limit:
            del cache[next(iter(cache))]
        cache[key] = compute()
    return cache[key]


def exposure_geometry(scene: Scene, exposure: str) -> str:
    """What an exposure's trace reads of a scene, as a key: the scene file but its title and ``[render]`` (the
    trace never reads them) and, before, its optics and camera tipping (the before exposure photographs no
    optics, untipped: ``optics_of``, ``camera_rotation``)."""
    import json

    from ..scene import parts

    _check_exposure(exposure)
    data = _geometry(scene)
    if exposure == "before":
        for key in (parts.OPTICS_SECTION, *parts.own_sections(parts.OPTIC)):
            data.pop(key, None)
        data["camera"] = untipped(data["camera"])
    return json.dumps(data, sort_keys=True, default=repr)


_OUTLINES: dict[tuple[str, str, int], tuple[np.ndarray | None, ...]] = {}  # ``exposure_outlines_px``'s last few
OUTLINES_KEPT = 8


def exposure_outlines_px(scene: Scene, exposure: str, outline_points: int = 256) -> tuple[np.ndarray | None, ...]:
    """``image_outlines_px`` of all the scene's features (read-only arrays), kept for the last
    ``OUTLINES_KEPT`` exposures by their geometry (``exposure_geometry``): a sweep's items that differ only in
    their seed, sensor or (before) optics share one trace, for the render plan and the truth alike."""
    def trace_all() -> tuple[np.ndarray | None, ...]:
        outlines = image_outlines_px(scene, scene.targets(), exposure, outline_points)
        for poly in outlines:
            if poly is not None:
                poly.flags.writeable = False
        return tuple(outlines)

    return kept_last(_OUTLINES, OUTLINES_KEPT, (exposure_geometry(scene, exposure), exposure, outline_points),
                     trace_all)


def image_centroid_px(scene: Scene, target: Target, exposure: str, outline_points: int = 256) -> tuple[float, float]:
    """Centroid truth in OpenCV pixels: area centroid of the exact image of the lit outline (the point
    truth for a feature without area)."""
    poly = image_outline_px(scene, target, exposure, outline_points)
    if poly is None:
        return image_point_px(scene, target, exposure)
    cx, cy = polygon_centroid(poly)
    return float(cx), float(cy)


# --------------------------------------------------------------------------- truth of a scene


@dataclass(frozen=True)
class TargetTruth:
    """Exact image positions of one feature, OpenCV pixels."""

    target: Target
    point_before: tuple[float, float]
    point_after: tuple[float, float]
    centroid_before: tuple[float, float]
    centroid_after: tuple[float, float]


_TRUTHS: dict[tuple[str, int], tuple[TargetTruth, ...]] = {}  # the last few scenes' truth (``truth``)
TRUTHS_KEPT = 4


def truth(scene: Scene, outline_points: int = 256) -> tuple[TargetTruth, ...]:
    """Point and centroid truth of every feature in both exposures.

    The same Newton solves as ``image_point_px`` and ``image_centroid_px``
    feature by feature, computed for all features together (``_solve_groups``).
    Kept for the last ``TRUTHS_KEPT`` scenes, by the scene file's geometry (all but its title and
    ``[render]``, which the trace never reads): a sweep item's ``truth.csv`` and its analysis trace one scene.
    """
    import json

    key = (json.dumps(_geometry(scene), sort_keys=True, default=repr), outline_points)
    return kept_last(_TRUTHS, TRUTHS_KEPT, key, lambda: _truth(scene, outline_points))


def _truth(scene: Scene, outline_points: int) -> tuple[TargetTruth, ...]:
    """``truth``, traced."""
    targets = scene.targets()
    points, centroids = {}, {}
    for exposure in EXPOSURES:
        points[exposure] = image_points_px(scene, targets, exposure)
        outlines = exposure_outlines_px(scene, exposure, outline_points)
        centroids[exposure] = [point if poly is None else polygon_centroid(poly)
                               for point, poly in zip(points[exposure], outlines)]
    return tuple(
        TargetTruth(target, points["before"][k], points["after"][k], centroids["before"][k], centroids["after"][k])
        for k, target in enumerate(targets)
    )
