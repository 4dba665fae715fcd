"""The lens element's two surfaces and its exact trace (``optics.lens``): spheres, Snell at each.

Surfaces (element frame: origin at the centre, axis along z, back vertex at
z = +t/2, front vertex at z = -t/2): the sphere c(x^2 + y^2 + z'^2) - 2 z' = 0 with
z' = z - z_vertex and c = 1/R, cut by the cylinder x^2 + y^2 <= (clear_aperture/2)^2.
The rays are traced from the pinhole outward (Snell's law is reversible): the
root of the ray-sphere quadratic nearer the vertex (the one that becomes the
plane's as c -> 0), the normal (c x, c y, c z' - 1), Snell in vector form.
Rays outside the clear aperture are lost (NaN); ``check`` refuses a scene whose frame they leave.
The element's placement in the camera frame: ``optics.lens``.
"""
from __future__ import annotations

import dataclasses
from typing import Protocol

import numpy as np

from .trace import refract


class Element(Protocol):
    """What the trace reads of an element (``optics.lens.Lens``)."""

    refractive_index: float
    clear_aperture_mm: float

    @property
    def rotation(self) -> np.ndarray: ...

    @property
    def centre_mm(self) -> np.ndarray: ...

    def vertices(self) -> tuple[tuple[float, float], tuple[float, float]]: ...


def sag(c: float, rho) -> np.ndarray:
    """z - z_vertex of the sphere of curvature c at radial distance rho: c rho^2 / (1 + sqrt(1 - c^2 rho^2))."""
    rho = np.asarray(rho, float)
    with np.errstate(invalid="ignore"):
        return c * rho ** 2 / (1.0 + np.sqrt(1.0 - (c * rho) ** 2))


def sphere_hit(q: np.ndarray, d: np.ndarray, c: float) -> np.ndarray:
    """Ray parameter s (N, 1) where q + s d (vertex-relative, unit d) meets c(x^2+y^2+z^2) - 2z = 0, the root
    nearer the vertex; NaN where the ray misses the sphere."""
    b = c * np.sum(q * d, axis=-1) - d[:, 2]
    cq = c * np.sum(q * q, axis=-1) - 2.0 * q[:, 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        disc = b * b - c * cq
        root = np.sqrt(disc)
        s = -cq / (b + np.where(b >= 0, root, -root))
    return np.where(disc >= 0, s, np.nan)[:, None]


def sphere_normal(q: np.ndarray, c: float) -> np.ndarray:
    """Unit normal (N, 3) of the sphere at vertex-relative points q (pointing away from the centre for c > 0
    at the vertex: (0, 0, -1))."""
    n = np.column_stack([c * q[:, 0], c * q[:, 1], c * q[:, 2] - 1.0])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def _steps(lens: Element, origin: np.ndarray, d: np.ndarray, refract, surface_step=None) -> list:
    """[(points, directions)] in the element frame after the back surface, then the front; NaN rows for rays
    outside the clear aperture, missing a sphere or reflecting totally."""
    rot = lens.rotation
    p = (origin - lens.centre_mm) @ rot  # rows: R^T (o - C)
    u = d @ rot
    n = lens.refractive_index
    a = lens.clear_aperture_mm / 2.0
    out = []
    for k, ((zv, c), (n1, n2)) in enumerate(zip(lens.vertices(), ((1.0, n), (n, 1.0)))):
        q = p - np.array([0.0, 0.0, zv])
        if surface_step is None:
            q = q + sphere_hit(q, u, c) * u
            normal = sphere_normal(q, c)
        else:
            q, normal = surface_step(k, q, u)
        u = refract(u, normal, n1, n2)
        lost = ~(np.hypot(q[:, 0], q[:, 1]) <= a)
        q[lost] = np.nan
        u = np.where(lost[:, None], np.nan, u)
        p = q + np.array([0.0, 0.0, zv])
        out.append((p, u))
    return out


def trace_element(lens: Element, origin: np.ndarray, d: np.ndarray, refract=refract, surface_step=None,
                  camera_frame: bool = False):
    """Trace rays (camera frame, origin (N, 3), unit d (N, 3)) outward through the element.

    Returns (hits, origin out, direction out): ``hits`` the points on the back
    and front surfaces in the element frame (``camera_frame``: [(points,
    directions)] per surface in the camera frame, ``OpticPart.surfaces``); NaN
    rows for rays outside the clear aperture, missing a sphere or reflecting
    totally.  ``surface_step(k, q, d) -> (q_hit, normal)`` replaces the exact
    sphere of surface k (0 back, 1 front) in vertex-relative coordinates (the
    mesh model of ``MeshModel.step``).
    """
    steps = _steps(lens, origin, d, refract, surface_step)
    rot, centre = lens.rotation, lens.centre_mm
    p, u = steps[-1]
    if camera_frame:
        return [(q @ rot.T + centre, v @ rot.T) for q, v in steps], p @ rot.T + centre, u @ rot.T
    return [q for q, _ in steps], p @ rot.T + centre, u @ rot.T


def reach_mm(lens: Element, d: np.ndarray, origin: np.ndarray | None = None) -> float:
    """The largest distance from the element's axis at which rays ``d`` (N, 3; from ``origin``, the pinhole
    by default) meet either surface, the clear aperture ignored (to check that it passes them all)."""
    wide = dataclasses.replace(lens, clear_aperture_mm=1e9)
    o = np.zeros_like(d) if origin is None else origin
    hits = trace_element(wide, o, d)[0]
    return float(np.nanmax([np.nanmax(np.hypot(h[:, 0], h[:, 1])) for h in hits]))
