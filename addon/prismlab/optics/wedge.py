"""The thin prism (``[prism]``, kind "prism"): a glass wedge in front of the lens, in the camera frame.

Surfaces (mm, camera frame: lens centre at the origin, -Z toward the target):

* first face, the plane Z = -d (d = ``distance_mm``), normal (0, 0, 1);
* second face, the plane Z = -(d + t) - (b . (X, Y)) tan(a), normal (b_x tan a, b_y tan a, 1)/|.|:
  thicker toward the base b = (cos phi, sin phi, 0) (phi = ``base_azimuth_deg``), apex angle a,
  axial thickness t.  From a power P, a solves asin(n sin a) - a = atan(P/100).

A ray is refracted at each face by Snell's law in vector form (``trace.refract``).  Its faces are
discs about the axis of the clear aperture (``derived.clear_aperture_radius_mm``), joined by a black side.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..scene.errors import SpecError
from ..scene.model import MAX_LENGTH_MM, MAX_REFRACTIVE_INDEX
from ..scene.parts import OpticPart, register
from ..scene.reader import at_most, azimuth, positive
from ..scene.schema import section_schema
from .trace import refract

MESH_SEGMENTS = 256  # segments of each face's disc


@functools.lru_cache(maxsize=4096)  # a pure function of two numbers: a sweep's items solve each pair once
def apex_from_power(power_prism_dioptres: float, n: float) -> float | None:
    """Apex angle (rad) of the prism whose axial ray is deviated by atan(P/100).

    Solves asin(n sin a) - a = atan(P/100) (first face normal to the axis) by
    bisection; the deviation grows monotonically with a up to n sin a = 1.
    Returns None when no apex gives that deviation.
    """
    target = math.atan(power_prism_dioptres / 100.0)
    hi = math.asin(1.0 / n)
    if math.asin(min(1.0, n * math.sin(hi))) - hi <= target:
        return None
    lo = 0.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if math.asin(n * math.sin(mid)) - mid < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def faces(n, distance_mm, thickness_mm, normal2: np.ndarray, origin: np.ndarray,
          d: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Rays (``origin``, unit ``d``: (..., 3), camera frame, from the lens side) through a prism's two faces, Snell
    at each: [(hits, directions)] at the first face, then the second (NaN where a ray reflects totally).  One
    prism (``n``, ``distance_mm``, ``thickness_mm`` numbers, ``normal2`` its second face's normal (3,)) or a batch
    (G, 1, 1) each and (G, 1, 3), the rays (G, K, 3): ``Prism.surfaces`` and the frame screen's batches alike."""
    s1 = (-distance_mm - origin[..., 2:3]) / d[..., 2:3]
    p1 = origin + s1 * d
    d1 = refract(d, np.array([0.0, 0.0, 1.0]), 1.0, n)
    # Second face: normal2 . p = normal2 . (0, 0, -(dist + thickness)).
    c = normal2[..., 2:3] * -(distance_mm + thickness_mm)
    s2 = (c - _dot(p1, normal2)) / _dot(d1, normal2)
    p2 = p1 + s2 * d1
    d2 = refract(d1, normal2, n, 1.0)
    return [(p1, d1), (p2, d2)]


def _dot(v: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """v . normal (..., 1) of vectors v (..., 3) and one normal (3,) or one per batch (G, 1, 3)."""
    return (v @ normal)[..., None] if normal.ndim == 1 else v @ np.swapaxes(normal, -1, -2)


@register
@dataclass(frozen=True)
class Prism(OpticPart):
    """Thin refracting prism in front of the lens, in the camera frame."""

    KIND: ClassVar[str] = "prism"
    SECTION: ClassVar[str | None] = "prism"

    refractive_index: float
    base_azimuth_deg: float
    distance_mm: float
    axial_thickness_mm: float
    apex_deg: float
    power_prism_dioptres: float | None = None
    fresnel: bool = False

    @property
    def apex_rad(self) -> float:
        return math.radians(self.apex_deg)

    @property
    def axial_deviation_rad(self) -> float:
        """Deviation of a ray along the axis: asin(n sin a) - a (first face normal to the axis)."""
        return math.asin(self.refractive_index * math.sin(self.apex_rad)) - self.apex_rad

    @property
    def base_direction(self) -> tuple[float, float, float]:
        """b = (cos phi, sin phi, 0): from the axis toward the base."""
        phi = math.radians(self.base_azimuth_deg)
        return (math.cos(phi), math.sin(phi), 0.0)

    # ------------------------------------------------------------------ the file section

    @classmethod
    def from_section(cls, t) -> "Prism":
        n = t.number("refractive_index", required=True)
        if not n > 1.0:
            raise t.error("refractive_index", f"must be > 1, got {n:g}")
        at_most(t, "refractive_index", n, MAX_REFRACTIVE_INDEX)
        has_power, has_apex = t.has("power_prism_dioptres"), t.has("apex_deg")
        if has_power == has_apex:
            raise SpecError(t.source, t.name, "give exactly one of power_prism_dioptres and apex_deg")
        power = None
        if has_power:
            power = t.number("power_prism_dioptres")
            positive(t, "power_prism_dioptres", power)
            apex = apex_from_power(power, n)
            if apex is None:
                raise t.error(
                    "power_prism_dioptres",
                    f"no prism of index {n:g} deviates the axial ray by {power:g} prism dioptres "
                    "(it would reflect totally)",
                )
            apex_deg = math.degrees(apex)
        else:
            apex_deg = t.number("apex_deg")
            positive(t, "apex_deg", apex_deg)
            if not apex_deg < 90.0:
                raise t.error("apex_deg", f"must be in (0, 90) degrees, got {apex_deg:g}")
            if n * math.sin(math.radians(apex_deg)) >= 1.0:
                raise t.error("apex_deg", "the axial ray reflects totally at the second face (n sin a >= 1)")
        base_azimuth = azimuth(t, "base_azimuth_deg", None)
        distance = t.number("distance_mm", required=True)
        positive(t, "distance_mm", distance)
        at_most(t, "distance_mm", distance, MAX_LENGTH_MM, " mm")
        thickness = t.number("axial_thickness_mm", required=True)
        positive(t, "axial_thickness_mm", thickness)
        at_most(t, "axial_thickness_mm", thickness, MAX_LENGTH_MM, " mm")
        fresnel = t.boolean("fresnel", False)
        t.finish()
        return cls(n, base_azimuth % 360.0, distance, thickness, apex_deg, power, fresnel)

    @classmethod
    def section_schema(cls) -> dict[str, Any]:
        out = section_schema(cls, {
            "apex_deg": {"type": "number", "description": "or power_prism_dioptres: exactly one of the two"},
            "power_prism_dioptres": {"type": "number", "description": "100 tan(deviation) of the axial ray; "
                                     "or apex_deg: exactly one of the two"},
        }, required=("refractive_index", "base_azimuth_deg", "distance_mm", "axial_thickness_mm"))
        out["oneOf"] = [{"required": ["power_prism_dioptres"], "not": {"required": ["apex_deg"]}},
                        {"required": ["apex_deg"], "not": {"required": ["power_prism_dioptres"]}}]
        return out

    def to_section(self) -> dict[str, Any]:
        out = {"refractive_index": self.refractive_index, "base_azimuth_deg": self.base_azimuth_deg,
               "distance_mm": self.distance_mm, "axial_thickness_mm": self.axial_thickness_mm,
               "apex_deg": self.apex_deg, "power_prism_dioptres": self.power_prism_dioptres,
               "fresnel": self.fresnel}
        del out["apex_deg" if self.power_prism_dioptres is not None else "power_prism_dioptres"]
        return out

    @property
    def regions_exact(self) -> bool:
        """Fresnel reflections cast ghosts outside the targets' windows."""
        return not self.fresnel

    # ------------------------------------------------------------------ the trace step

    def second_face_z(self, x, y):
        """Z of the second face: -(d + t) - (b . (X, Y)) tan(apex)."""
        bx, by, _ = self.base_direction
        return -(self.distance_mm + self.axial_thickness_mm) - (bx * x + by * y) * math.tan(self.apex_rad)

    def second_face_normal(self) -> np.ndarray:
        bx, by, _ = self.base_direction
        ta = math.tan(self.apex_rad)
        n = np.array([bx * ta, by * ta, 1.0])
        return n / np.linalg.norm(n)

    def surfaces(self, origin: np.ndarray, d: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """[(hits, directions)] at the first face, then the second (``faces``)."""
        return faces(self.refractive_index, self.distance_mm, self.axial_thickness_mm, self.second_face_normal(),
                     origin, d)

    def surface_normal(self, k: int, points: np.ndarray) -> np.ndarray:
        normal = np.array([0.0, 0.0, 1.0]) if k == 0 else self.second_face_normal()
        return np.broadcast_to(normal, np.shape(points))

    @property
    def front_mm(self) -> float:
        return self.distance_mm

    @property
    def deviation_bound_rad(self) -> float:
        return 2.0 * self.axial_deviation_rad

    def check(self, scene, index: int, aperture_mm: float) -> None:
        """In front of the target, and thick enough to cover the aperture."""
        key = scene.optic_key(index)
        far = self.distance_mm + self.axial_thickness_mm + aperture_mm * math.tan(self.apex_rad)
        if scene.object_distance_mm is not None and far >= scene.object_distance_mm:
            raise SpecError(scene.source, f"{key}.distance_mm",
                            f"the prism reaches {far:.1f} mm from the lens, beyond the plate at "
                            f"{scene.object_distance_mm:.1f} mm")
        edge = self.axial_thickness_mm - aperture_mm * math.tan(self.apex_rad)
        if edge <= 0:
            need = aperture_mm * math.tan(self.apex_rad)
            raise SpecError(
                scene.source, f"{key}.axial_thickness_mm",
                f"the prism does not cover the field: its apex edge falls inside the aperture of radius "
                f"{aperture_mm:.1f} mm; make it thicker than {need:.2f} mm",
            )

    # ------------------------------------------------------------------ its mesh

    def mesh(self, aperture_mm: float) -> tuple[np.ndarray, list[list[int]], list[int]]:
        """The prism in the camera frame (mm): (vertices, faces, material index per face).

        Both faces discs of radius ``aperture_mm``, every face normal outward: polygon 0 is the first face,
        1 the second (material 0, glass), then the cylindrical side (material 1, black).
        """
        m = MESH_SEGMENTS
        phi = 2.0 * math.pi * np.arange(m) / m
        x, y = aperture_mm * np.cos(phi), aperture_mm * np.sin(phi)
        front = np.column_stack([x, y, np.full(m, -self.distance_mm)])
        back = np.column_stack([x, y, self.second_face_z(x, y)])
        faces = [list(range(m)), list(range(2 * m - 1, m - 1, -1))]
        faces += [[k, m + k, m + (k + 1) % m, (k + 1) % m] for k in range(m)]
        return np.vstack([front, back]), faces, [0, 0] + [1] * m
