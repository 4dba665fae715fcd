"""The lens element's mesh as Blender builds it (each cap a polar grid of rings chosen for its vertex
normals), the model of how Cycles renders it (``MeshModel``: flat triangles, smooth-shaded) and the density that
keeps its image error within ``MESH_TOLERANCE_PX`` (``mesh_density``; docs/model.md, The lens element)."""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..scene.frames import px_to_sensor_mm
from . import trace
from .sphere import Element, sag, sphere_hit, trace_element
from .trace import refract


@dataclass(frozen=True)
class MeshDensity:
    """A polar grid on each cap: ``rings`` rings of ``segments`` vertices at radii a k / rings, a centre vertex."""

    rings: int
    segments: int

    @property
    def triangles_per_cap(self) -> int:
        return self.segments * (2 * self.rings - 1)

    @property
    def vertices_per_cap(self) -> int:
        return 1 + self.rings * self.segments


def _tilt_of_vertex_normal(radius: float, dphi: float, inner: float, theta: float, outer: float) -> float:
    """The angle-weighted normal of the grid vertex at polar angle ``theta`` (on the meridian phi = 0) of a
    sphere, with the rings at ``inner`` (0: the centre fan) and ``outer``: its component along the meridian's
    tangent (0 when it is the sphere's normal).  By the grid's mirror symmetry the normal lies in the meridian
    plane; each side's two faces there are mirror images, so one of each is summed (plain floats: this runs
    some 10^4 times per cap)."""
    st, ct = math.sin(theta), math.cos(theta)
    v = (radius * st, 0.0, -radius * ct)
    e1 = (radius * st * math.cos(dphi) - v[0], radius * st * math.sin(dphi), 0.0)  # to the ring's next vertex
    total = 0.0
    for other in (inner, outer):
        e2 = (radius * math.sin(other) - v[0], 0.0, -radius * math.cos(other) - v[2])
        n = (e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0])
        norm = math.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2)
        sign = math.copysign(1.0, n[0] * st - n[2] * ct)  # outward, along the radial (st, 0, -ct)
        l1 = math.sqrt(e1[0] ** 2 + e1[1] ** 2)
        l2 = math.sqrt(e2[0] ** 2 + e2[2] ** 2)
        angle = math.acos(max(-1.0, min(1.0, (e1[0] * e2[0]) / (l1 * l2))))
        total += angle * sign * (n[0] * ct + n[2] * st) / norm
    return total


def _next_ring(radius: float, dphi: float, inner: float, theta: float) -> float:
    """The polar angle of the next ring out that makes the vertex normals of ring ``theta`` exact (secant
    method from the spacing of the ring inside)."""
    x0, x1 = theta + (1.0 - 2.0 * dphi) * (theta - inner), theta + (theta - inner)
    f0 = _tilt_of_vertex_normal(radius, dphi, inner, theta, x0)
    f1 = _tilt_of_vertex_normal(radius, dphi, inner, theta, x1)
    for _ in range(20):
        if f1 == f0 or abs(x1 - x0) < 1e-12 * (theta - inner):
            break
        x0, x1, f0 = x1, x1 - f1 * (x1 - x0) / (f1 - f0), f1
        f1 = _tilt_of_vertex_normal(radius, dphi, inner, theta, x1)
    return x1


@functools.lru_cache(maxsize=16)
def ring_radii(curvature: float, aperture_radius: float, rings: int, segments: int) -> tuple[float, ...]:
    """The radii (mm, in x-y) of a cap's rings 1..rings, the last at the clear aperture.

    Blender shades a smooth mesh with vertex normals that average the faces'
    normals weighted by their corner angles.  On a polar grid of planar
    trapezoids (rings of ``segments`` vertices, every cell symmetric about its
    middle meridian) such a normal lies in the vertex's meridian plane, but the
    inner cells' corners at a ring are acute and the outer ones' obtuse, which
    tilts it by about (ring spacing x 2 pi/segments)/4 from the sphere's normal
    when the rings are evenly spaced.  Here each ring is placed so that the
    weighted normals of the ring inside it are the sphere's own (the spacing
    shrinks by about 1 - 4/segments per ring), the first ring's angle found by
    the secant method so that the last ring lands on the aperture.  A flat
    surface has evenly spaced rings (every normal is exact).
    """
    if curvature == 0:
        return tuple(aperture_radius * np.arange(1, rings + 1) / rings)
    radius = 1.0 / abs(curvature)
    target = math.asin(aperture_radius / radius)
    dphi = 2.0 * math.pi / segments

    def last(first: float) -> list[float]:
        thetas = [0.0, first]
        for _ in range(rings - 1):
            thetas.append(_next_ring(radius, dphi, thetas[-2], thetas[-1]))
        return thetas

    x0, x1 = target / rings, 1.1 * target / rings
    f0, f1 = last(x0)[-1] - target, last(x1)[-1] - target
    for _ in range(12):
        if abs(f1) < 1e-10 * target or f1 == f0:
            break
        x0, x1, f0 = x1, x1 - f1 * (x1 - x0) / (f1 - f0), f1
        f1 = last(x1)[-1] - target
    thetas = np.array(last(x1)[1:])
    thetas[-1] = target
    return tuple(radius * np.sin(thetas))


def cap_grid(lens: Element, surface: int, density: MeshDensity) -> tuple[np.ndarray, np.ndarray]:
    """One cap's vertices (V, 3) in the element frame and its triangles (T, 3), counter-clockwise seen from +z.

    Vertex 0 is the centre; vertex 1 + (j - 1) N + k is ring j (radius
    ``ring_radii``[j - 1]) at angle 2 pi k / N.  The centre fan is ring 1's;
    between rings j and j + 1 each planar quad (j, k) is split along the diagonal
    from (j, k) to (j + 1, k + 1).
    """
    zv, c = lens.vertices()[surface]
    m, n = density.rings, density.segments
    rho = np.array(ring_radii(c, lens.clear_aperture_mm / 2.0, m, n))
    phi = 2.0 * np.pi * np.arange(n) / n
    r, f = np.meshgrid(rho, phi, indexing="ij")
    xy = np.column_stack([(r * np.cos(f)).ravel(), (r * np.sin(f)).ravel()])
    z = zv + sag(c, np.hypot(xy[:, 0], xy[:, 1]))
    verts = np.vstack([[0.0, 0.0, zv], np.column_stack([xy, z])])
    k = np.arange(n)
    k1 = (k + 1) % n
    tris = [np.column_stack([np.zeros(n, int), 1 + k, 1 + k1])]
    for j in range(m - 1):
        a0, b0 = 1 + j * n + k, 1 + j * n + k1
        a1, b1 = 1 + (j + 1) * n + k, 1 + (j + 1) * n + k1
        tris.append(np.column_stack([a0, a1, b1]))
        tris.append(np.column_stack([a0, b1, b0]))
    return verts, np.vstack(tris)


def lens_mesh(lens: Element, density: MeshDensity) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The element as one closed mesh in the element frame (mm): (vertices, triangles, material per triangle).

    Material 0 (glass): the two caps, their normals pointing out of the glass
    (the back cap toward +z, the front cap toward -z); material 1 (black): the
    cylindrical rim between the caps' outer rings.
    """
    back_v, back_t = cap_grid(lens, 0, density)
    front_v, front_t = cap_grid(lens, 1, density)
    nb = len(back_v)
    verts = np.vstack([back_v, front_v])
    tris = [back_t, front_t[:, ::-1] + nb]
    m, n = density.rings, density.segments
    k = np.arange(n)
    k1 = (k + 1) % n
    rb, rf = 1 + (m - 1) * n + k, nb + 1 + (m - 1) * n + k
    rb1, rf1 = 1 + (m - 1) * n + k1, nb + 1 + (m - 1) * n + k1
    rim = np.vstack([np.column_stack([rb, rf, rf1]), np.column_stack([rb, rf1, rb1])])
    material = np.r_[np.zeros(len(back_t) + len(front_t), int), np.ones(len(rim), int)]
    return verts, np.vstack([*tris, rim]), material


def vertex_normals(verts: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Blender's vertex normals of a smooth-shaded mesh: face normals weighted by the corner angle, summed per
    vertex and normalised (``mesh::normals_calc_verts``)."""
    p = verts[tris]  # (T, 3, 3)
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    out = np.zeros_like(verts)
    for i in range(3):
        e1 = p[:, (i + 1) % 3] - p[:, i]
        e2 = p[:, (i + 2) % 3] - p[:, i]
        cosang = np.sum(e1 * e2, axis=1) / (np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1))
        angle = np.arccos(np.clip(cosang, -1.0, 1.0))
        np.add.at(out, tris[:, i], fn * angle[:, None])
    return out / np.linalg.norm(out, axis=1, keepdims=True)


class MeshModel:
    """The element as Cycles renders its mesh: flat triangles, smooth-shaded (barycentric interpolation of
    Blender's vertex normals, normalised), the vertices rounded to float32 metres in the cap's own frame (origin
    at its vertex) as Blender stores them: rounded in the element frame, z's rounding tilts the normals by up
    to 0.001 px at 0.05 mm pixels behind f = 150 mm.  ``step`` is ``trace_element``'s ``surface_step``."""

    def __init__(self, lens: Element, density: MeshDensity, float32: bool = True):
        self.lens, self.density = lens, density
        self.caps = []
        for surface in (0, 1):
            verts, tris = cap_grid(lens, surface, density)
            if float32:
                local = verts - np.array([0.0, 0.0, lens.vertices()[surface][0]])
                verts = (local * 1e-3).astype(np.float32).astype(float) * 1e3 + (verts - local)
            self.caps.append((verts, tris, vertex_normals(verts, tris)))

    def step(self, k: int, q: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        zv, c = self.lens.vertices()[k]
        verts, tris, normals = self.caps[k]
        # the triangle holding the exact hit (its polar cell), then the ray's hit on its plane
        exact = q + sphere_hit(q, u, c) * u
        m, n = self.density.rings, self.density.segments
        a = self.lens.clear_aperture_mm / 2.0
        rho = np.hypot(exact[:, 0], exact[:, 1])
        radii = np.array(ring_radii(c, a, m, n))
        j = np.clip(np.searchsorted(radii, rho, side="right"), 0, m - 1)
        kk = np.floor((np.arctan2(exact[:, 1], exact[:, 0]) % (2 * np.pi)) / (2 * np.pi) * n).astype(int) % n
        # candidate triangles of the cell: index in cap_grid's order
        centre = j == 0
        first = np.where(centre, kk, n + 2 * n * (j - 1) + kk)
        candidates = [first, np.where(centre, kk, first + n)]
        best_q = np.full_like(q, np.nan)
        best_n = np.full_like(q, np.nan)
        best_w = np.full(len(q), -np.inf)
        for t in candidates:
            p0, p1, p2 = (verts[tris[t, i]] - np.array([0.0, 0.0, zv]) for i in range(3))
            fn = np.cross(p1 - p0, p2 - p0)
            s = np.sum((p0 - q) * fn, axis=1) / np.sum(u * fn, axis=1)
            hit = q + s[:, None] * u
            # barycentric coordinates of the hit
            area = np.sum(fn * fn, axis=1)
            w1 = np.sum(np.cross(hit - p0, p2 - p0) * fn, axis=1) / area
            w2 = np.sum(np.cross(p1 - p0, hit - p0) * fn, axis=1) / area
            w0 = 1.0 - w1 - w2
            worst = np.minimum(np.minimum(w0, w1), w2)
            better = worst > best_w
            nrm = (w0[:, None] * normals[tris[t, 0]] + w1[:, None] * normals[tris[t, 1]]
                   + w2[:, None] * normals[tris[t, 2]])
            nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
            best_q[better], best_n[better], best_w[better] = hit[better], nrm[better], worst[better]
        return best_q, best_n


def mesh_error_rad(lens: Element, density: MeshDensity, d: np.ndarray, refract=refract,
                   origin: np.ndarray | None = None) -> np.ndarray:
    """The angle (rad) by which the mesh (``MeshModel``) turns each outward ray ``d`` (N, 3; from ``origin``,
    the pinhole by default) against the exact spheres; times the focal length in px it is the image's error."""
    o = np.zeros_like(d) if origin is None else origin
    exact = trace_element(lens, o, d, refract)[2]
    meshed = trace_element(lens, o, d, refract, MeshModel(lens, density).step)[2]
    return np.linalg.norm(np.cross(exact, meshed), axis=1)


# The automatic densities tried in order; the first whose MeshModel error on every target's image rays is
# within MESH_TOLERANCE_PX is built.  Half of the goal's 0.001 px: Cycles' float32 normals add up to ~4e-7 rad.
DENSITY_LADDER = (MeshDensity(50, 360), MeshDensity(100, 720), MeshDensity(200, 1440), MeshDensity(400, 2880))
MESH_TOLERANCE_PX = 0.0005


def choose_density(lens: Element, d: np.ndarray, focal_px: float, refract=refract,
                   ladder: tuple[MeshDensity, ...] = DENSITY_LADDER,
                   origin: np.ndarray | None = None) -> tuple[MeshDensity, float]:
    """The first of ``ladder`` whose mesh turns none of the rays ``d`` (N, 3; the targets' image rays from
    ``origin``, the pinhole by default) by more than MESH_TOLERANCE_PX; (density, its largest error in px).
    The last if none does."""
    for density in ladder:
        worst = float(np.nanmax(mesh_error_rad(lens, density, d, refract, origin))) * focal_px
        if worst <= MESH_TOLERANCE_PX:
            break
    return density, worst



@functools.lru_cache(maxsize=8)
def mesh_density(scene, index: int) -> tuple[MeshDensity, float]:
    """The mesh Blender builds of ``scene.optics[index]`` and its largest image error (px) by ``MeshModel`` on
    every target's after-image rays (its chief ray and 32 outline points): the file's ``mesh_rings`` x
    ``mesh_segments``, or the first of ``DENSITY_LADDER`` within ``MESH_TOLERANCE_PX``."""
    lens = scene.optics[index]
    targets = scene.targets()
    outlines = [p for p in trace.image_outlines_px(scene, targets, "after", 32) if p is not None]
    px = np.vstack([np.array(trace.image_points_px(scene, targets, "after"))] + outlines)
    sx, sy = px_to_sensor_mm(scene, px[:, 0], px[:, 1])
    d = np.column_stack([sx, sy, np.full(len(sx), -scene.image_distance_mm)])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    origin, d, _ = trace.through_optics(scene.optics[:index], d)
    if lens.mesh is not None:
        worst = float(np.nanmax(mesh_error_rad(lens, lens.mesh, d, refract, origin))) * scene.focal_length_px
        return lens.mesh, worst
    return choose_density(lens, d, scene.focal_length_px, refract, origin=origin)
