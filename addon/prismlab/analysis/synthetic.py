"""Synthetic exposures with exact area coverage, to test the analyzer without Blender.

Each pixel of a hole image gets exactly the fraction of its area that the hole
image covers (times the backlight), computed in closed form for discs and
axis-aligned ellipses: the area centroid of what is painted is exactly the
centre given.  ``write_render_folder`` writes a folder in the renderer's
contract (``before.exr``, ``after.exr``, ``scene.json``) from given positions.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np
import OpenEXR

from .. import render_folder
from ..outputs.atomic import atomic_path, write_text
from ..optics import derived, trace
from ..optics.polygons import polygon_area
from ..render_folder import EXPOSURE_FILES, SCENE_FILE
from ..scene.model import Scene


def _half_disc_primitive(x: np.ndarray) -> np.ndarray:
    """Integral of sqrt(1 - s^2) from 0 to x, for the unit disc (x clipped to [-1, 1])."""
    x = np.clip(x, -1.0, 1.0)
    return 0.5 * (x * np.sqrt(1.0 - x * x) + np.arcsin(x))


def unit_disc_coverage(x0, x1, y0, y1) -> np.ndarray:
    """Exact area of the unit disc inside each rectangle [x0, x1] x [y0, y1] (arrays broadcast).

    The height of the disc inside the rectangle is piecewise one of y1 - y0,
    y1 + h, h - y0, 2h or 0 with h = sqrt(1 - x^2); between the breakpoints
    (x = +-1 and where h meets |y0| or |y1|) each piece integrates in closed form.
    """
    x0, x1, y0, y1 = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (x0, x1, y0, y1)))

    def crossing(y):
        return np.sqrt(np.maximum(1.0 - y * y, 0.0))

    c0, c1 = crossing(y0), crossing(y1)
    ones = np.ones_like(x0)
    pts = np.stack([x0, x1, c0, -c0, c1, -c1, ones, -ones], axis=-1)
    pts = np.clip(pts, x0[..., None], x1[..., None])
    pts.sort(axis=-1)
    a, b = pts[..., :-1], pts[..., 1:]
    mid = 0.5 * (a + b)
    h = np.sqrt(np.maximum(1.0 - mid * mid, 0.0))
    lo, hi = y0[..., None], y1[..., None]
    under_h = _half_disc_primitive(b) - _half_disc_primitive(a)
    length = b - a
    top = np.where(h < hi, under_h, hi * length)
    bottom = np.where(-h > lo, -under_h, lo * length)
    inside = np.minimum(hi, h) > np.maximum(lo, -h)
    return np.sum(np.where(inside, top - bottom, 0.0), axis=-1)


def paint_ellipse(image: np.ndarray, cx: float, cy: float, a: float, b: float | None = None, level: float = 1.0) -> None:
    """Add an axis-aligned ellipse (semi-axes ``a`` along x, ``b`` along y; a disc if ``b`` is None).

    ``image`` is indexed [y, x] with pixel centres at integers (OpenCV).
    """
    b = a if b is None else b
    h, w = image.shape
    xa, xb = max(int(math.floor(cx - a - 1)), 0), min(int(math.ceil(cx + a + 1)) + 1, w)
    ya, yb = max(int(math.floor(cy - b - 1)), 0), min(int(math.ceil(cy + b + 1)) + 1, h)
    if xa >= xb or ya >= yb:
        return
    ys, xs = np.mgrid[ya:yb, xa:xb].astype(float)
    cover = unit_disc_coverage((xs - 0.5 - cx) / a, (xs + 0.5 - cx) / a, (ys - 0.5 - cy) / b, (ys + 0.5 - cy) / b)
    image[ya:yb, xa:xb] += level * a * b * cover


def paint_discs(shape: tuple[int, int], centres: Iterable[tuple[float, float]], radius_px: float, level: float = 1.0) -> np.ndarray:
    """An image (H, W) of discs of one radius at the given centres (OpenCV px)."""
    image = np.zeros(shape, dtype=float)
    for cx, cy in centres:
        paint_ellipse(image, cx, cy, radius_px, None, level)
    return image


def write_exr(path: Path, image: np.ndarray, header: Mapping[str, str] | None = None) -> None:
    """Write ``image`` as R = G = B 32-bit FLOAT channels of a single-part scanline EXR."""
    plane = np.ascontiguousarray(image, dtype=np.float32)
    head = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    head.update(header or {})
    exr = OpenEXR.File(head, {"R": plane, "G": plane.copy(), "B": plane.copy()})
    with atomic_path(path) as tmp:
        exr.write(str(tmp))


def hole_image_radius_px(scene: Scene) -> float:
    """Radius of a target's pinhole image on the axis (``TargetPart.image_radius_px``): a hole's (d/2)(v/u)/p,
    or the collimator cone's v tan(rho)/p."""
    return scene.target.image_radius_px(scene)


def scene_record(scene: Scene, scene_file: str = "") -> dict:
    """A ``scene.json`` in the renderer's contract for ``scene``."""
    return render_folder.scene_record(
        scene, scene_file, derived.derived_quantities(scene), {"engine": "prismlab.analysis.synthetic (exact area coverage)"}, {},
        {name: {"file": EXPOSURE_FILES[name], "seconds": 0.0} for name in EXPOSURE_FILES})


def write_render_folder(
    folder: Path,
    scene: Scene,
    before: Iterable[tuple[float, float]],
    after: Iterable[tuple[float, float]],
    *,
    scene_file: str = "",
    radius_px: float | None = None,
    level: float = 1.0,
) -> Path:
    """Write ``before.exr``, ``after.exr`` (discs at the given centres) and ``scene.json`` into ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    w, h = scene.camera.resolution_px
    r = hole_image_radius_px(scene) if radius_px is None else radius_px
    for name, centres in (("before", before), ("after", after)):
        write_exr(folder / EXPOSURE_FILES[name], paint_discs((h, w), centres, r, level), {"prismlab:exposure": name})
    write_text(folder / SCENE_FILE, json.dumps(scene_record(scene, scene_file), indent=2) + "\n")
    return folder


def ellipse_polygon(cx: float, cy: float, a: float, b: float, angle_deg: float = 0.0, n: int = 1024) -> np.ndarray:
    """An ellipse (semi-axis ``a`` at ``angle_deg`` from +x toward +y, ``b`` across) as an n-gon (OpenCV px).

    The vertices are the affine image of a regular n-gon, so the polygon's area centroid is (cx, cy)
    exactly, whatever n.
    """
    t = 2.0 * math.pi * np.arange(n) / n
    ca, sa = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    u, v = a * np.cos(t), b * np.sin(t)
    return np.column_stack([cx + ca * u - sa * v, cy + sa * u + ca * v])


def _interval(start, delta, bound):
    """The t in [0, 1] with start + t * delta < bound, as (lo, hi) before clipping to [0, 1]."""
    with np.errstate(divide="ignore", invalid="ignore"):
        cut = (bound - start) / delta
    lo = np.where(delta < 0, cut, -np.inf)
    hi = np.where(delta > 0, cut, np.inf)
    hi = np.where((delta == 0) & (start >= bound), -np.inf, hi)
    return lo, hi


def _quadrant_area(poly: np.ndarray, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """Area of the polygon inside {x < X, y < Y} for every X of ``gx`` (ascending) and Y of ``gy``, as
    (len(gy), len(gx)): by Green's theorem the sum over the edges of the integral of (x - X) dy over each
    edge's part in the quadrant (the form vanishes on the quadrant's own sides x = X and y = Y).

    An edge adds nothing where X <= its smallest x; where X > its largest x only y clips it, so it adds
    a(Y) - X b(Y) there (summed over the edges by a running sum over the columns); only the columns
    within its x extent are integrated point by point."""
    origin = np.array([gx[0], gy[0]])
    p = np.asarray(poly, dtype=float) - origin  # near the grid: no large products cancel
    gx, gy = gx - origin[0], gy - origin[1]
    q = np.roll(p, -1, axis=0)
    px, py, dx, dy = p[:, 0], p[:, 1], q[:, 0] - p[:, 0], q[:, 1] - p[:, 1]
    nx = len(gx)
    lo_y, hi_y = _interval(py[:, None], dy[:, None], gy[None, :])  # (edges, rows)
    k0 = np.searchsorted(gx, np.minimum(px, q[:, 0]), side="right")  # first column with X > min x
    k1 = np.searchsorted(gx, np.maximum(px, q[:, 0]), side="right")  # first column with X > max x
    # Beyond the edge: the y clip alone.
    lo, hi = np.clip(lo_y, 0.0, 1.0), np.clip(hi_y, 0.0, 1.0)
    hi = np.maximum(hi, lo)
    a = dy[:, None] * (px[:, None] * (hi - lo) + dx[:, None] * (hi * hi - lo * lo) / 2.0)
    b = dy[:, None] * (hi - lo)
    sa, sb = np.zeros((nx + 1, len(gy))), np.zeros((nx + 1, len(gy)))
    np.add.at(sa, k1, a)
    np.add.at(sb, k1, b)
    F = np.cumsum(sa, axis=0)[:nx] - gx[:, None] * np.cumsum(sb, axis=0)[:nx]  # (columns, rows)
    # Within the edge's x extent: both clips, column by column.
    width = k1 - k0
    e = np.repeat(np.arange(len(p)), width)
    if len(e):
        col = k0[e] + np.arange(len(e)) - np.repeat(np.cumsum(width) - width, width)
        X = gx[col][:, None]
        lo_x, hi_x = _interval(px[e][:, None], dx[e][:, None], X)
        lo = np.clip(np.maximum(lo_x, lo_y[e]), 0.0, 1.0)
        hi = np.clip(np.minimum(hi_x, hi_y[e]), 0.0, 1.0)
        hi = np.maximum(hi, lo)
        np.add.at(F, col, dy[e][:, None] * ((px[e][:, None] - X) * (hi - lo)
                                           + dx[e][:, None] * (hi * hi - lo * lo) / 2.0))
    return F.T


def polygon_coverage(poly: np.ndarray, xs0: int, xs1: int, ys0: int, ys1: int) -> np.ndarray:
    """Exact area of a simple polygon (OpenCV px) inside each pixel of columns xs0..xs1-1, rows ys0..ys1-1."""
    poly = np.asarray(poly, dtype=float)
    gx = np.arange(xs0, xs1 + 1) - 0.5
    gy = np.arange(ys0, ys1 + 1) - 0.5
    F = _quadrant_area(poly, gx, gy)
    sign = 1.0 if polygon_area(poly) > 0 else -1.0
    return sign * (F[1:, 1:] - F[1:, :-1] - F[:-1, 1:] + F[:-1, :-1])


def paint_polygon(image: np.ndarray, poly: np.ndarray, level: float = 1.0) -> None:
    """Add the exact area coverage of a simple polygon (OpenCV px; e.g. ``trace.image_outline_px``) to ``image``."""
    h, w = image.shape
    xa, xb = max(int(math.floor(poly[:, 0].min())) - 1, 0), min(int(math.ceil(poly[:, 0].max())) + 2, w)
    ya, yb = max(int(math.floor(poly[:, 1].min())) - 1, 0), min(int(math.ceil(poly[:, 1].max())) + 2, h)
    if xa >= xb or ya >= yb:
        return
    image[ya:yb, xa:xb] += level * polygon_coverage(poly, xa, xb, ya, yb)



def _crossings(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(edge, t) of every point where the edges from ``a`` to ``b`` (E,) cross an integer."""
    lo, hi = np.floor(np.minimum(a, b)), np.floor(np.maximum(a, b))
    count = (hi - lo).astype(np.int64)
    edge = np.repeat(np.arange(len(a)), count)
    k = lo[edge] + 1 + np.arange(len(edge)) - np.repeat(np.cumsum(count) - count, count)
    return edge, (k - a[edge]) / (b[edge] - a[edge])


def paint_polygons(image: np.ndarray, polys, levels) -> None:
    """Add the exact area coverage of many simple polygons (OpenCV px, either orientation), each times its
    level, to ``image``: ``paint_polygon`` of each, summed, to rounding (~1e-13), in one pass.

    Signed-area accumulation (Green's theorem along each pixel row): every edge is cut where it crosses a
    pixel's side; a piece of height dy inside pixel (r, c) adds dy times the part of the pixel to its right
    there and dy to every pixel further right (a running sum along the row)."""
    h, w = image.shape
    sizes = [len(p) for p in polys]
    a = np.concatenate(polys).astype(float) + 0.5  # pixel (r, c) = [c, c + 1] x [r, r + 1]
    b = np.concatenate([np.roll(p, -1, axis=0) for p in polys]).astype(float) + 0.5
    weight = np.repeat([-level * math.copysign(1.0, polygon_area(p)) for p, level in zip(polys, levels)], sizes)
    ex, tx = _crossings(a[:, 0], b[:, 0])
    ey, ty = _crossings(a[:, 1], b[:, 1])
    n = len(a)
    edge = np.concatenate([np.arange(n), np.arange(n), ex, ey])
    t = np.concatenate([np.zeros(n), np.ones(n), tx, ty])
    order = np.lexsort((t, edge))
    edge, t = edge[order], t[order]
    points = a[edge] + t[:, None] * (b[edge] - a[edge])
    points[t == 1.0] = b[edge[t == 1.0]]
    same = edge[1:] == edge[:-1]  # consecutive points of one edge bound a piece inside one pixel
    p, q, e = points[:-1][same], points[1:][same], edge[1:][same]
    mid = 0.5 * (p + q)
    col, row = np.floor(mid[:, 0]).astype(np.int64), np.floor(mid[:, 1]).astype(np.int64)
    dy = weight[e] * (q[:, 1] - p[:, 1])
    frac = mid[:, 0] - col
    keep = (row >= 0) & (row < h) & (col < w)
    left = col < 0  # wholly left of the image: all of dy to every pixel of the row
    here = np.where(left, 0, col)
    right_part = np.where(left, dy, dy * (1.0 - frac))
    idx = np.concatenate([row * (w + 1) + here, row * (w + 1) + here + 1])
    val = np.concatenate([right_part, np.where(left, 0.0, dy * frac)])
    kk = np.concatenate([keep, keep])
    acc = np.bincount(idx[kk], weights=val[kk], minlength=h * (w + 1)).reshape(h, w + 1)
    image += np.cumsum(acc, axis=1)[:, :w]


def paint_outlines(scene: Scene, exposure: str, level: float = 1.0, outline_points: int = 256) -> np.ndarray:
    """An exposure (H, W) with the exact area coverage of every target's exact image outline
    (``trace.image_outline_px``): its pixels' area centroids are the centroid truth exactly."""
    w, h = scene.camera.resolution_px
    image = np.zeros((h, w), dtype=float)
    for outline in trace.image_outlines_px(scene, scene.targets(), exposure, outline_points):
        paint_polygon(image, outline, level)
    return image


def write_outline_render_folder(folder: Path, scene: Scene, *, scene_file: str = "", level: float = 1.0) -> Path:
    """Write a render folder whose exposures are ``paint_outlines`` of both exposures of ``scene``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for name in EXPOSURE_FILES:
        write_exr(folder / EXPOSURE_FILES[name], paint_outlines(scene, name, level), {"prismlab:exposure": name})
    write_text(folder / SCENE_FILE, json.dumps(scene_record(scene, scene_file), indent=2) + "\n")
    return folder


def ellipse_grid(d_px: float, stretch: float, angle_deg: float, phases, polygon_points: int = 512):
    """An image of exact-coverage ellipses (axes stretch * d/2 and d/2, the first at ``angle_deg``), one at every
    (x, y) sub-pixel phase of ``phases``; returns the image and the exact centres (N, 2), OpenCV px.  At 0 deg
    the coverage is the closed form (``paint_ellipse``), else that of a ``polygon_points``-gon."""
    a, b = stretch * d_px / 2.0, d_px / 2.0
    step = int(math.ceil(3.5 * a + 10))
    n = len(phases)
    image = np.zeros((step * (n + 2), step * (n + 2)))
    centres = []
    for i, fy in enumerate(phases):
        for j, fx in enumerate(phases):
            cx, cy = (j + 1.5) * step + fx + 0.0371, (i + 1.5) * step + fy + 0.0613
            if angle_deg == 0.0:
                paint_ellipse(image, cx, cy, a, b)
            else:
                paint_polygon(image, ellipse_polygon(cx, cy, a, b, angle_deg, polygon_points))
            centres.append((cx, cy))
    return image, np.array(centres)
