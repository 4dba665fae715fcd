"""Everything a render takes from the truth, computed once per exposure into one value: ``RenderPlan``.

``plan_render(scene, window_sampling)`` decides the render's mode (region windows or the full frame; how
the windows are sampled); the plan holds what the camera and the optics' meshes take from the trace
(clip range, clear apertures, ``scene.json``'s derived quantities) and, per exposure, the pixel frame,
every target's exact image outline (``trace.image_outlines_px``, 256 points), the region windows
(``target_windows``), the edge pixels (``ExposurePlan.edge_pixels``) and the pixels whose rays cross a
seam of an optic's mesh (``ExposurePlan.seam_pixels``, given the seams Blender triangulated).  Each is
computed once, when first asked for (a full-frame render asks for no outline).
``prismlab.blender`` consumes the plan; it never traces.  Pixel coordinates follow OpenCV (``prismlab.scene.frames``).
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..scene.errors import InputError
from ..scene.frames import blender_border, pixel_index, px_to_sensor_mm
from ..scene.model import Scene
from . import derived, trace

Window = tuple[int, int, int, int]  # inclusive pixel window (x0, y0, x1, y1), OpenCV
# A window holds every pixel that a target's exact image outline, grown by this much, touches: the hole
# polygon departs from the traced circle by <= 0.001 px, Blender's float32 geometry by less; the plate
# outside is exactly 0.
REGION_TOLERANCE_PX = 0.01
# pixel_windows starts from at most this many windows (bounding boxes of square tiles when there are more pixels)
MAX_START_WINDOWS = 400
OUTLINE_POINTS = 256
# How the windows of a region render are sampled (docs/rendering.md):
#   exact: adaptive sampling, then every edge pixel that stopped early re-rendered with all samples
#          (bit-identical to "plain" and to the full frame; the default where the target allows it, a plate --
#          collimators get "plain": behind a prism, Cycles' adaptive sampling changes some of their pixels that
#          took all samples, measured on aerial_150mm);
#   plain: every pixel of every window with all samples;
#   adaptive: adaptive sampling only (not bit-identical: docs/rendering.md).
WINDOW_SAMPLING = ("exact", "plain", "adaptive")


_EDGE_PIXELS: dict[tuple[str, str], np.ndarray] = {}  # ``ExposurePlan.edge_pixels`` of the last few exposures
EDGE_PIXELS_KEPT = 4


@dataclass(frozen=True)
class ExposurePlan:
    """One exposure's render: its frame, its targets' exact outlines and its windows; each field computed
    once, when first asked for."""

    scene: Scene
    exposure: str

    @property
    def size_px(self) -> tuple[int, int]:
        return self.scene.camera.resolution_px

    @functools.cached_property
    def optics(self) -> tuple:
        """The optics the exposure photographs through (``trace.optics_of``: none before, all after)."""
        return trace.optics_of(self.scene, self.exposure)

    @functools.cached_property
    def outlines_px(self) -> tuple[np.ndarray, ...]:
        """Every target's exact image outline (OUTLINE_POINTS points, OpenCV px; ``trace.image_outlines_px``)."""
        return trace.exposure_outlines_px(self.scene, self.exposure, OUTLINE_POINTS)

    @functools.cached_property
    def windows(self) -> tuple[Window, ...] | None:
        """The region windows (``target_windows``); None for a full-frame render."""
        if not self.scene.render_regions:
            return None
        return tuple(target_windows(self.size_px, self.outlines_px))

    def border(self, window: Window) -> tuple[float, float, float, float]:
        """Blender's render border of ``window`` (``frames.blender_border``)."""
        return blender_border(window, *self.size_px)

    @functools.cached_property
    def edge_pixels(self) -> np.ndarray:
        """(H, W) bool, read-only: ``edge_pixels`` of the outlines, kept for the last few exposures by their
        geometry (``trace.exposure_geometry``: a sweep's items that differ only in seed or sensor share it)."""
        def mask() -> np.ndarray:
            pixels = edge_pixels(self.size_px, self.outlines_px)
            pixels.flags.writeable = False
            return pixels

        key = (trace.exposure_geometry(self.scene, self.exposure), self.exposure)
        return trace.kept_last(_EDGE_PIXELS, EDGE_PIXELS_KEPT, key, mask)

    def seam_pixels(self, seams_mm: Mapping[tuple[int, int], np.ndarray], windows) -> np.ndarray:
        """(H, W) bool: ``seam_pixels`` of ``windows`` for seams on the optics' surfaces."""
        return seam_pixels(self.scene, seams_mm, windows)


@dataclass(frozen=True)
class RenderPlan:
    """A render of ``scene`` (its region mode made explicit): how it is sampled, what the camera and the
    optics' meshes take from the trace, and each exposure's plan."""

    scene: Scene
    window_sampling: str | None  # WINDOW_SAMPLING of a region render; None for the full frame
    exposures: Mapping[str, ExposurePlan]

    @functools.cached_property
    def apertures_mm(self) -> tuple[float, ...]:
        """Each optic's clear aperture radius (``derived.clear_aperture_radius_mm``), mm."""
        return tuple(derived.clear_aperture_radius_mm(self.scene, i) for i in range(len(self.scene.optics)))

    @functools.cached_property
    def derived(self) -> dict:
        """``scene.json``'s ``derived`` (``derived.derived_quantities``)."""
        return derived.derived_quantities(self.scene)

    @property
    def clip_m(self) -> tuple[float, float]:
        """The camera's clip range (``camera_clip_m``), m."""
        return camera_clip_m(self.scene)

    @property
    def window_counts(self) -> dict[str, int] | None:
        """The number of windows of each exposure of a region render (None: the full frame)."""
        if self.window_sampling is None:
            return None
        return {e: len(plan.windows) for e, plan in self.exposures.items()}


def plan_render(scene: Scene, window_sampling: str = "exact") -> RenderPlan:
    """The plan of a render of a checked ``scene``; ``window_sampling`` (WINDOW_SAMPLING) as asked: "exact"
    becomes the target's own sampling where it cannot be exact (collimators: "plain")."""
    if window_sampling not in WINDOW_SAMPLING:
        raise ValueError(f"window_sampling {window_sampling!r}: expected one of {WINDOW_SAMPLING}")
    if window_sampling == "exact":
        window_sampling = scene.target.WINDOW_SAMPLING
    if window_sampling == "adaptive" and not scene.render_regions:
        raise InputError("--adaptive-windows: needs region rendering (not --full-frame, [render] regions = false "
                         "or a Fresnel prism)")
    # the mode made explicit ([render] regions unset: regions wherever exact), so scene.json records it
    scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, regions=scene.render_regions))
    plans = {exposure: ExposurePlan(scene, exposure) for exposure in trace.EXPOSURES}
    return RenderPlan(scene, window_sampling if scene.render.regions else None, plans)


# --------------------------------------------------------------------------- windows


def target_windows(size_px: tuple[int, int], outlines_px) -> list[Window]:
    """The pixel windows of a region render: one per target outline (its exact image), merged.

    Each is the bounding box of the pixels that the outline, grown by REGION_TOLERANCE_PX, touches,
    clipped to the frame.  Two windows sharing a pixel are merged into their bounding box when it has
    no more pixels than the two (a chain of diagonal neighbours would otherwise grow into one window
    over most of the frame); windows left overlapping render their shared pixels twice, identically.
    Sorted top to bottom, left to right.
    """
    w, h = size_px
    boxes = []
    for poly in outlines_px:
        (x0, y0) = pixel_index(poly.min(axis=0) - REGION_TOLERANCE_PX)
        (x1, y1) = pixel_index(poly.max(axis=0) + REGION_TOLERANCE_PX)
        boxes.append((max(0, int(x0)), max(0, int(y0)), min(w - 1, int(x1)), min(h - 1, int(y1))))
    merged = True
    while merged:
        merged = False
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                a, b = boxes[i], boxes[j]
                box = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
                if _overlap(a, b) and _area(box) <= _area(a) + _area(b):
                    boxes[i] = box
                    del boxes[j]
                    merged = True
                    break
            if merged:
                break
    return sorted(boxes, key=lambda box: (box[1], box[0]))


def _overlap(a: Window, b: Window) -> bool:
    """Whether two inclusive pixel windows share a pixel."""
    return a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]


def _area(box: Window) -> int:
    """Pixels of an inclusive pixel window."""
    return (box[2] - box[0] + 1) * (box[3] - box[1] + 1)


def edge_pixels(size_px: tuple[int, int], outlines_px) -> np.ndarray:
    """(H, W) bool, OpenCV rows: the pixels whose square comes within REGION_TOLERANCE_PX of some
    target's exact image outline (the polygons ``target_windows`` takes).

    Every other pixel lies wholly inside an outline or wholly outside all of
    them, both by more than the tolerance: every sample of it sees the
    backlight, or every sample the black plate, so its value does not depend
    on the samples.  Conservative: the outline's edges are taken at points at
    most ``step`` apart, and a pixel is marked when a point lies within the
    tolerance plus half a step of its square (in each axis).
    """
    w, h = size_px
    mask = np.zeros((h, w), bool)
    step = 0.02
    margin = REGION_TOLERANCE_PX + step / 2.0
    polys = [poly for poly in outlines_px]
    if not polys:
        return mask
    a = np.concatenate(polys)
    b = np.concatenate([np.roll(poly, -1, axis=0) for poly in polys])
    pieces = np.maximum(1, np.ceil(np.hypot(*(b - a).T) / step).astype(int))
    # t: 0, 1/k, ..., (k-1)/k along each edge of k pieces (np.arange(k) / k, all edges at once)
    first = np.repeat(np.cumsum(pieces) - pieces, pieces)
    t = (np.arange(int(pieces.sum())) - first) / np.repeat(pieces, pieces)
    start = np.repeat(a, pieces, axis=0)
    mark_pixels(mask, start + (np.repeat(b, pieces, axis=0) - start) * t[:, None], margin)
    return mask


def mark_pixels(mask: np.ndarray, points: np.ndarray, margin: float) -> None:
    """Set the pixels of ``mask`` (H, W) holding each point (N, 2) px moved by +-``margin`` in each axis (pixel
    i covers [i - 0.5, i + 0.5]; margin < 0.5), points off the frame left out."""
    h, w = mask.shape
    for sx, sy in ((-1, -1), (-1, 1), (1, -1), (1, 1)):
        x = np.floor(points[:, 0] + sx * margin + 0.5).astype(int)
        y = np.floor(points[:, 1] + sy * margin + 0.5).astype(int)
        keep = (x >= 0) & (x < w) & (y >= 0) & (y < h)
        mask[y[keep], x[keep]] = True


def pixel_windows(mask: np.ndarray, window_cost_px: float) -> list[Window]:
    """Inclusive windows (x0, y0, x1, y1), OpenCV, covering every True pixel of ``mask`` (H, W).

    Starting from one window per pixel, the two windows whose bounding box
    costs least beyond their own pixels are merged while that box has no more
    pixels than the two plus ``window_cost_px`` (what one more window costs,
    in pixels: a Cycles render's fixed cost over a pixel's); windows the new
    box contains are dropped.  Sorted top to bottom, left to right.
    """
    ys, xs = np.nonzero(mask)
    tile = 1  # many pixels: start from the bounding boxes of the pixels in square tiles (a few hundred)
    while len(np.unique((ys // tile) * (mask.shape[1] // tile + 1) + xs // tile)) > MAX_START_WINDOWS:
        tile *= 2
    key = np.unique((ys // tile) * (mask.shape[1] // tile + 1) + xs // tile, return_inverse=True)[1]
    boxes = np.zeros((key.max() + 1 if len(key) else 0, 4), np.int64)
    boxes[:, :2] = np.iinfo(np.int64).max
    np.minimum.at(boxes[:, 0], key, xs)
    np.minimum.at(boxes[:, 1], key, ys)
    np.maximum.at(boxes[:, 2], key, xs)
    np.maximum.at(boxes[:, 3], key, ys)
    while len(boxes) > 1:
        x0 = np.minimum.outer(boxes[:, 0], boxes[:, 0])
        y0 = np.minimum.outer(boxes[:, 1], boxes[:, 1])
        x1 = np.maximum.outer(boxes[:, 2], boxes[:, 2])
        y1 = np.maximum.outer(boxes[:, 3], boxes[:, 3])
        area = (boxes[:, 2] - boxes[:, 0] + 1) * (boxes[:, 3] - boxes[:, 1] + 1)
        excess = (x1 - x0 + 1) * (y1 - y0 + 1) - area[:, None] - area[None, :]
        np.fill_diagonal(excess, np.iinfo(np.int64).max)
        i, j = np.unravel_index(np.argmin(excess), excess.shape)
        if excess[i, j] > window_cost_px:
            break
        box = np.array([x0[i, j], y0[i, j], x1[i, j], y1[i, j]])
        inside = ((boxes[:, 0] >= box[0]) & (boxes[:, 1] >= box[1])
                  & (boxes[:, 2] <= box[2]) & (boxes[:, 3] <= box[3]))
        boxes = np.vstack([boxes[~inside], box])
    return sorted((tuple(int(v) for v in b) for b in boxes), key=lambda b: (b[1], b[0]))


# --------------------------------------------------------------------------- seams


def seam_pixels(scene: Scene, seams_mm: Mapping[tuple[int, int], np.ndarray], windows) -> np.ndarray:
    """(H, W) bool: the pixels of ``windows`` whose camera rays cross a seam: ``seams_mm[(i, k)]`` (S, 2, 3)
    are segments on surface k of optic i (``scene.optics``), in the camera frame (mm), such as the edges
    between a face's triangles.

    Near the camera a pixel's rays meet a face on a tiny patch, and float32
    ray-triangle tests let about 1e-3 of them through a seam unrefracted
    (``blender.windows``).  Each pixel's four corners are traced to every
    surface (``trace.surface_hits``); a pixel is marked when its corners come
    within REGION_TOLERANCE_PX of its footprint (or lie on both sides) of a
    seam on that surface.  All False without seams.
    """
    w, h = scene.camera.resolution_px
    mask = np.zeros((h, w), bool)
    seams = {key: np.asarray(s, float).reshape(-1, 2, 3) for key, s in seams_mm.items()}
    seams = {key: s for key, s in seams.items() if len(s)}
    if not seams:
        return mask
    windows = list(windows)
    if not windows:
        return mask
    v = scene.image_distance_mm
    rays, shapes = [], []
    for x0, y0, x1, y1 in windows:
        gx, gy = np.meshgrid(np.arange(x0, x1 + 2) - 0.5, np.arange(y0, y1 + 2) - 0.5)
        sx, sy = px_to_sensor_mm(scene, gx, gy)
        rays.append(np.stack([sx, sy, np.full_like(sx, -v)], axis=-1).reshape(-1, 3))
        shapes.append(gx.shape)
    ray = np.concatenate(rays)
    # every window's corners traced at once (the trace is per ray: the same hits as window by window)
    traced = trace.surface_hits(scene, ray / np.linalg.norm(ray, axis=1, keepdims=True))
    start = 0
    for (x0, y0, x1, y1), shape in zip(windows, shapes):
        stop = start + shape[0] * shape[1]
        near = np.zeros((y1 - y0 + 1, x1 - x0 + 1), bool)
        for (i, k), segments in seams.items():
            near |= _near_seams(scene.optics[i], k, traced[(i, k)][start:stop].reshape(*shape, 3), segments)
        mask[y0:y1 + 1, x0:x1 + 1] |= near
        start = stop
    return mask


def _near_seams(optic, k: int, hits: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """(h, w) bool: the pixels whose corner hits (h + 1, w + 1, 3) on surface k come near one of ``segments``."""
    corners = np.stack([hits[:-1, :-1], hits[:-1, 1:], hits[1:, :-1], hits[1:, 1:]])  # (4, h, w, 3)
    size = np.linalg.norm(hits[1:, 1:] - hits[:-1, :-1], axis=-1) / math.sqrt(2.0)  # a pixel's side, mm
    margin = REGION_TOLERANCE_PX * size
    near = np.zeros(size.shape, bool)
    for a, b in _seams_near(segments, hits, 2.0 * float(size.max())):
        along = (b - a) / np.linalg.norm(b - a)
        across = np.cross(along, optic.surface_normal(k, 0.5 * (a + b)[None, :])[0])
        across /= np.linalg.norm(across)
        off = (corners - a) @ across
        pos = (corners - a) @ along
        crosses = (off.min(axis=0) <= margin) & (off.max(axis=0) >= -margin)
        within = (pos.max(axis=0) >= -margin) & (pos.min(axis=0) <= np.linalg.norm(b - a) + margin)
        near |= crosses & within
    return near


def _seams_near(seams: np.ndarray, hits: np.ndarray, pad: float) -> np.ndarray:
    """The seams (S, 2, 3) whose X-Y projection passes within about ``pad`` of the X-Y box of ``hits``."""
    if not len(seams):
        return seams
    lo = hits[..., :2].reshape(-1, 2).min(axis=0) - pad
    hi = hits[..., :2].reshape(-1, 2).max(axis=0) + pad
    a, b = seams[:, 0, :2], seams[:, 1, :2]
    overlap = (np.minimum(a, b) <= hi).all(axis=1) & (np.maximum(a, b) >= lo).all(axis=1)
    box = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [lo[0], hi[1]], [hi[0], hi[1]]])
    direction = b - a
    side = direction[:, None, 0] * (box[None, :, 1] - a[:, None, 1]) - direction[:, None, 1] * (box[None, :, 0] - a[:, None, 0])
    straddles = (side.min(axis=1) <= 0) & (side.max(axis=1) >= 0)
    return seams[overlap & straddles]


def camera_clip_m(scene: Scene) -> tuple[float, float]:
    """The camera's clip range (m): from a tenth of the nearest surface (an optic's front or the image
    distance, at most 1 mm) to four times the target's distance (at least 1 m); bpy 5.0's default 0.1 m
    cuts a near prism."""
    nearest = min((optic.front_mm for optic in scene.optics), default=scene.image_distance_mm)
    far = scene.object_distance_mm or 0.0
    return min(1.0, nearest / 10.0) * 1e-3, max(1.0, 4.0 * far * 1e-3)
