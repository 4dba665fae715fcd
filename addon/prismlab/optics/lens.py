"""The lens element (kind "lens", ``[[optics]] kind = "lens"``): a real spherical singlet in front of the
camera's entrance pupil; its data, its exact trace, its mesh.

Frame: the scene (camera) frame of ``prismlab.scene.frames`` (pinhole at the origin,
-Z toward the targets, mm).  Light travels from the targets toward the camera
(+Z); the element's *front* surface (radius R1) is the one the light meets
first, the *back* surface (R2) faces the camera.  Radii are signed as in lens
design: R > 0 when the centre of curvature lies on the camera side (+Z) of the
vertex, so an equiconvex element has R1 > 0 > R2; 0 means flat.

Placement: centred and untilted, the back vertex lies on the axis at
Z = -distance_mm and the front vertex at Z = -(distance_mm + thickness_mm).
The element is then decentred by (decentre_x_mm, decentre_y_mm) and turned by
tilt_deg about the axis (sin psi, -cos psi, 0) through its centre (the midpoint
of its two vertices), psi = tilt_azimuth_deg: a positive turn moves its
front vertex toward the azimuth psi, as ``trace.camera_rotation`` tips the camera.

Surfaces (element frame: origin at the centre, axis along z, back vertex at
z = +t/2, front vertex at z = -t/2): the sphere c(x^2 + y^2 + z'^2) - 2 z' = 0 with
z' = z - z_vertex and c = 1/R, cut by the cylinder x^2 + y^2 <= (clear_aperture/2)^2.
The rays are traced from the pinhole outward (Snell's law is reversible): the
root of the ray-sphere quadratic nearer the vertex (the one that becomes the
plane's as c -> 0), the normal (c x, c y, c z' - 1), Snell in vector form.
Rays outside the clear aperture are lost (NaN); ``check`` refuses a scene whose frame they leave.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..scene.errors import SpecError
from ..scene.frames import px_to_sensor_mm
from ..scene.model import MAX_LENGTH_MM, MAX_REFRACTIVE_INDEX
from ..scene.parts import OpticPart, register
from ..scene.reader import at_most, azimuth, positive
from . import trace
from .trace import refract

# Smallest edge thickness accepted, mm (the two spheres must not meet inside the clear aperture).
MIN_EDGE_THICKNESS_MM = 0.05
MAX_TILT_DEG = 45.0
MAX_MESH_RINGS = 2000
MAX_MESH_SEGMENTS = 16384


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





@register
@dataclass(frozen=True)
class Lens(OpticPart):
    """One spherical element (a singlet) in front of the lens centre, in the camera frame."""

    KIND: ClassVar[str] = "lens"

    front_radius_mm: float
    back_radius_mm: float
    thickness_mm: float
    refractive_index: float
    clear_aperture_mm: float
    distance_mm: float
    decentre_x_mm: float = 0.0
    decentre_y_mm: float = 0.0
    tilt_deg: float = 0.0
    tilt_azimuth_deg: float = 0.0
    mesh_rings: int = 0  # the caps' polar grid in Blender; 0: automatic (``mesh_density``)
    mesh_segments: int = 0

    @property
    def mesh(self) -> MeshDensity | None:
        """The mesh density the file asks for; None: automatic."""
        return MeshDensity(self.mesh_rings, self.mesh_segments) if self.mesh_rings else None

    # ------------------------------------------------------------------ the file section

    @classmethod
    def from_section(cls, t) -> "Lens":
        """Every key bounded, the geometry checked (``SpecError`` naming ``optics[i].key``)."""
        def length(key: str, default: float | None = None, sign_free: bool = False) -> float:
            value = t.number(key, default, required=default is None)
            if not sign_free:
                positive(t, key, value)
            if abs(value) > MAX_LENGTH_MM:
                raise t.error(key, f"must be within +-{MAX_LENGTH_MM:g} mm, got {value:g}")
            return value

        r1 = length("front_radius_mm", sign_free=True)
        r2 = length("back_radius_mm", sign_free=True)
        thickness = length("thickness_mm")
        n = t.number("refractive_index", required=True)
        if not n > 1.0:
            raise t.error("refractive_index", f"must be > 1, got {n:g}")
        at_most(t, "refractive_index", n, MAX_REFRACTIVE_INDEX)
        aperture = length("clear_aperture_mm")
        distance = length("distance_mm")
        dx = length("decentre_x_mm", 0.0, sign_free=True)
        dy = length("decentre_y_mm", 0.0, sign_free=True)
        tilt = t.number("tilt_deg", 0.0)
        if not -MAX_TILT_DEG < tilt < MAX_TILT_DEG:
            raise t.error("tilt_deg", f"must be in (-{MAX_TILT_DEG:g}, {MAX_TILT_DEG:g}) degrees, got {tilt:g}")
        tilt_azimuth = azimuth(t, "tilt_azimuth_deg", 0.0)
        rings = t.integer("mesh_rings", 0)
        segments = t.integer("mesh_segments", 0)
        if (rings == 0) != (segments == 0):
            raise t.error("mesh_rings" if rings == 0 else "mesh_segments",
                          "give both mesh_rings and mesh_segments, or neither (0: automatic)")
        if rings and not 2 <= rings <= MAX_MESH_RINGS:
            raise t.error("mesh_rings", f"must be 0 (automatic) or in [2, {MAX_MESH_RINGS}], got {rings}")
        if segments and not 16 <= segments <= MAX_MESH_SEGMENTS:
            raise t.error("mesh_segments",
                          f"must be 0 (automatic) or in [16, {MAX_MESH_SEGMENTS}], got {segments}")
        t.finish()
        lens = cls(r1, r2, thickness, n, aperture, distance, dx, dy, tilt, tilt_azimuth % 360.0, rings, segments)
        a = aperture / 2.0
        for key, r in (("front_radius_mm", r1), ("back_radius_mm", r2)):
            if r != 0 and abs(r) <= a:
                raise t.error(key, f"|R| = {abs(r):g} mm must exceed the clear aperture's radius {a:g} mm")
        if not lens.edge_thickness_mm() >= MIN_EDGE_THICKNESS_MM:
            raise t.error("thickness_mm", f"the surfaces meet inside the clear aperture (edge thickness "
                          f"{lens.edge_thickness_mm():.3g} mm); at least {MIN_EDGE_THICKNESS_MM:g} mm is needed")
        return lens

    def to_section(self) -> dict[str, Any]:
        """Every key (mesh 0 = automatic)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    # ------------------------------------------------------------------ paraxial optics (thick lens)

    @property
    def curvatures(self) -> tuple[float, float]:
        """(c1, c2) = (1/R1, 1/R2) in 1/mm, 0 for a flat surface."""
        return tuple(0.0 if r == 0 else 1.0 / r for r in (self.front_radius_mm, self.back_radius_mm))

    @property
    def power_per_mm(self) -> float:
        """Thick-lens power 1/f' = (n-1)(c1 - c2) + (n-1)^2 t c1 c2 / n, 1/mm."""
        c1, c2 = self.curvatures
        n, t = self.refractive_index, self.thickness_mm
        return (n - 1.0) * (c1 - c2) + (n - 1.0) ** 2 * t * c1 * c2 / n

    @property
    def power_dioptres(self) -> float:
        """F = 1000 / f' (f' in mm)."""
        return 1000.0 * self.power_per_mm

    @property
    def focal_length_mm(self) -> float:
        """The effective focal length f' = 1/power (inf for an afocal element)."""
        p = self.power_per_mm
        return math.inf if p == 0 else 1.0 / p

    @property
    def decentre_mm(self) -> float:
        return math.hypot(self.decentre_x_mm, self.decentre_y_mm)

    @property
    def prentice_prism_dioptres(self) -> float:
        """Prentice's rule P = c F: the decentre c in cm times the power F in dioptres (prism dioptres)."""
        return self.decentre_mm / 10.0 * abs(self.power_dioptres)

    @property
    def prentice_base_azimuth_deg(self) -> float | None:
        """Azimuth of the equivalent prism's base: toward the optical centre for a positive element, away from
        it for a negative one (the axial ray's displacement from the centre is -decentre). None if centred."""
        if self.decentre_mm == 0 or self.power_per_mm == 0:
            return None
        az = math.degrees(math.atan2(self.decentre_y_mm, self.decentre_x_mm))
        return (az if self.power_per_mm > 0 else az + 180.0) % 360.0

    # ------------------------------------------------------------------ placement

    @property
    def centre_mm(self) -> np.ndarray:
        """The element's centre (pivot of the tilt) in the camera frame."""
        return np.array([self.decentre_x_mm, self.decentre_y_mm, -(self.distance_mm + self.thickness_mm / 2.0)])

    @property
    def rotation(self) -> np.ndarray:
        """Element -> camera rotation: tilt_deg about (sin psi, -cos psi, 0), right-handed."""
        return tilt_rotation(math.radians(self.tilt_deg), math.radians(self.tilt_azimuth_deg))

    def vertices(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """(vertex z, curvature) of the surfaces in the order the outward trace meets them: back, then front."""
        c1, c2 = self.curvatures
        return ((+self.thickness_mm / 2.0, c2), (-self.thickness_mm / 2.0, c1))

    def edge_thickness_mm(self) -> float:
        """Axial distance between the two surfaces at the rim of the clear aperture (element frame)."""
        a = self.clear_aperture_mm / 2.0
        (zb, cb), (zf, cf) = self.vertices()
        return (zb + sag(cb, a)) - (zf + sag(cf, a))

    # ------------------------------------------------------------------ the trace step (parts.OpticPart)

    def surfaces(self, origin: np.ndarray, d: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """[(hits, directions)] in the camera frame at the back surface, then the front (NaN: lost)."""
        return trace_element(self, origin, d, refract, camera_frame=True)[0]

    def surface_normal(self, k: int, points: np.ndarray) -> np.ndarray:
        zv, c = self.vertices()[k]
        q = (np.asarray(points, float) - self.centre_mm) @ self.rotation - np.array([0.0, 0.0, zv])
        return sphere_normal(q, c) @ self.rotation.T

    @property
    def front_mm(self) -> float:
        """The element's nearest depth from the lens centre: the back vertex, less a concave back cap's sag
        and what the tilt brings the rim forward (at least a tenth of ``distance_mm``)."""
        a = self.clear_aperture_mm / 2.0
        zb, cb = self.vertices()[0]
        bulge = max(0.0, float(sag(cb, a))) + a * abs(math.sin(math.radians(self.tilt_deg)))
        return max(self.distance_mm / 10.0, self.distance_mm - bulge)

    @property
    def deviation_bound_rad(self) -> float:
        """A ray meeting the element h from its axis turns by about h |F| (h <= the aperture's radius);
        twice that, and the tilt."""
        a = self.clear_aperture_mm / 2.0
        return 2.0 * a * abs(self.power_per_mm) + abs(math.radians(self.tilt_deg))

    def check(self, scene, index: int, aperture_mm: float) -> None:
        """The frame's rays pass within the clear aperture (so no target is seen around the element), and the
        element lies before the plate."""
        key = scene.optic_key(index)
        origin, d, _ = trace.through_optics(scene.optics[:index], trace.frame_rays(scene))
        reach = reach_mm(self, d, origin)
        if not reach <= self.clear_aperture_mm / 2.0:
            raise SpecError(scene.source, f"{key}.clear_aperture_mm",
                            f"the frame's rays meet the element up to {reach:.2f} mm from its axis; make the "
                            f"clear aperture at least {2 * reach:.2f} mm")
        far = self.distance_mm + self.thickness_mm + self.decentre_mm + self.clear_aperture_mm
        if scene.object_distance_mm is not None and far >= scene.object_distance_mm:
            raise SpecError(scene.source, f"{key}.distance_mm",
                            f"the element may reach {far:.1f} mm from the lens, beyond the plate at "
                            f"{scene.object_distance_mm:.1f} mm")

    def derived(self, scene, index: int) -> dict[str, Any]:
        """What ``scene.json`` records of the element: its power, Prentice's prism, its mesh."""
        density, worst = mesh_density(scene, index)
        return {"kind": self.KIND, "power_dioptres": self.power_dioptres, "focal_length_mm": self.focal_length_mm,
                "prentice_prism_dioptres": self.prentice_prism_dioptres,
                "prentice_base_azimuth_deg": self.prentice_base_azimuth_deg,
                "mesh_rings": density.rings, "mesh_segments": density.segments,
                "mesh_triangles": 2 * density.triangles_per_cap, "mesh_worst_px": worst}


def tilt_rotation(angle_rad: float, azimuth_rad: float) -> np.ndarray:
    """The rotation by ``angle_rad`` about (sin psi, -cos psi, 0): Rodrigues' formula."""
    k = np.array([math.sin(azimuth_rad), -math.cos(azimuth_rad), 0.0])
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle_rad) * kx + (1.0 - math.cos(angle_rad)) * (kx @ kx)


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


def _steps(lens: Lens, origin: np.ndarray, d: np.ndarray, refract, surface_step=None) -> list:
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


def trace_element(lens: Lens, origin: np.ndarray, d: np.ndarray, refract=refract, surface_step=None,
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


# --------------------------------------------------------------------------- the mesh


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


def cap_grid(lens: Lens, surface: int, density: MeshDensity) -> tuple[np.ndarray, np.ndarray]:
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


def lens_mesh(lens: Lens, density: MeshDensity) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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

    def __init__(self, lens: Lens, density: MeshDensity, float32: bool = True):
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


def mesh_error_rad(lens: Lens, density: MeshDensity, d: np.ndarray, refract=refract,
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


def choose_density(lens: Lens, d: np.ndarray, focal_px: float, refract=refract,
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


def reach_mm(lens: Lens, d: np.ndarray, origin: np.ndarray | None = None) -> float:
    """The largest distance from the element's axis at which rays ``d`` (N, 3; from ``origin``, the pinhole
    by default) meet either surface, the clear aperture ignored (to check that it passes them all)."""
    wide = dataclasses.replace(lens, clear_aperture_mm=1e9)
    o = np.zeros_like(d) if origin is None else origin
    hits = trace_element(wide, o, d)[0]
    return float(np.nanmax([np.nanmax(np.hypot(h[:, 0], h[:, 1])) for h in hits]))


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
