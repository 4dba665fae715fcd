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

Its surfaces and exact trace: ``optics.sphere`` (the equations); its mesh: ``optics.lens_mesh``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..scene.errors import SpecError
from ..scene.model import MAX_LENGTH_MM, MAX_REFRACTIVE_INDEX
from ..scene.parts import OpticPart, register
from ..scene.reader import at_most, azimuth, positive
from . import derived, trace
from .lens_mesh import MeshDensity, mesh_density
from .sphere import reach_mm, sag, sphere_normal, trace_element
from .trace import refract

# Smallest edge thickness accepted, mm (the two spheres must not meet inside the clear aperture).
MIN_EDGE_THICKNESS_MM = 0.05
MAX_TILT_DEG = 45.0
MAX_MESH_RINGS = 2000
MAX_MESH_SEGMENTS = 16384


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
        origin, d, _ = trace.through_optics(scene.optics[:index], derived.frame_rays(scene))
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
