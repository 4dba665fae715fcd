"""Plane polygons as (N, 2) numpy arrays: signed area, area centroid, winding and convex clipping (numpy only).

Counter-clockwise means positive signed area in the polygon's own axes (in OpenCV pixels, y down, that is
clockwise on screen).
"""
from __future__ import annotations

import math

import numpy as np


def minimax_vertex_radius(radius: float, segments: int) -> float:
    """Vertex radius of the regular N-gon that departs least from a circle: its vertices lie as far outside as
    its edges' midpoints inside, radius * tan^2(pi / 2N) each (a hole's polygon)."""
    return 2.0 * radius / (1.0 + math.cos(math.pi / segments))


def minimax_segments(radius: float, tolerance: float) -> float:
    """The (real) N at which the minimax N-gon of a circle departs from it by ``tolerance`` (same unit)."""
    return math.pi / (2.0 * math.atan(math.sqrt(tolerance / radius)))


def polygon_area(poly: np.ndarray) -> float:
    """Signed area of a polygon (shoelace)."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def polygon_centroid(poly: np.ndarray) -> tuple[float, float]:
    """Area centroid of a simple polygon (shoelace), about its first vertex for precision."""
    origin = poly[0]
    p = poly - origin
    x, y = p[:, 0], p[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * np.sum(cross)
    cx = np.sum((x + xn) * cross) / (6.0 * area)
    cy = np.sum((y + yn) * cross) / (6.0 * area)
    return float(cx + origin[0]), float(cy + origin[1])


def counter_clockwise(poly: np.ndarray) -> np.ndarray:
    """``poly`` wound counter-clockwise (positive signed area)."""
    return poly if polygon_area(poly) > 0 else poly[::-1]


def clip_convex(subject: np.ndarray, clip: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman: the part of polygon ``subject`` inside convex polygon ``clip`` (both counter-clockwise)."""
    out = list(subject)
    for a, b in zip(clip, np.roll(clip, -1, axis=0)):
        edge = b - a
        inp, out = out, []
        if not inp:
            break

        def inside(p):
            return edge[0] * (p[1] - a[1]) - edge[1] * (p[0] - a[0]) >= 0

        prev = inp[-1]
        for cur in inp:
            if inside(cur):
                if not inside(prev):
                    out.append(_intersect(prev, cur, a, b))
                out.append(cur)
            elif inside(prev):
                out.append(_intersect(prev, cur, a, b))
            prev = cur
    return np.array(out)


def _intersect(p, q, a, b):
    """Where segment p-q crosses the line through a and b."""
    r, s = q - p, b - a
    t = ((a[0] - p[0]) * s[1] - (a[1] - p[1]) * s[0]) / (r[0] * s[1] - r[1] * s[0])
    return p + t * r
