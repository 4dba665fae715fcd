"""A toy part defined only here, outside prismlab: a flat glass plate (two parallel faces) in front of the
lens.  Registering it (``parts.register``, and in Blender ``builders.register``) is all it takes for a
scene file to name it, the exact trace to refract through it and Blender to render it: no module of
prismlab is edited (tests/optics/test_toy_part.py, tests/blender/test_toy_part_render.py)."""
from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass

import numpy as np

from prismlab.optics import trace
from prismlab.scene import parts

from small_scenes import CAMERA_AND_HOLES

KIND = "toy_flat_plate"


@dataclass(frozen=True)
class FlatPlate(parts.OpticPart):
    """A plane-parallel glass plate: faces Z = -d and Z = -(d + t), normals (0, 0, 1), index n."""

    KIND = KIND

    refractive_index: float
    distance_mm: float
    thickness_mm: float

    @classmethod
    def from_section(cls, t) -> "FlatPlate":
        n = t.number("refractive_index", required=True)
        if not n > 1.0:
            raise t.error("refractive_index", f"must be > 1, got {n:g}")
        d = t.number("distance_mm", required=True)
        thickness = t.number("thickness_mm", required=True)
        for key, value in (("distance_mm", d), ("thickness_mm", thickness)):
            if not value > 0:
                raise t.error(key, f"must be > 0, got {value:g}")
        t.finish()
        return cls(n, d, thickness)

    def to_section(self) -> dict:
        return {"refractive_index": self.refractive_index, "distance_mm": self.distance_mm,
                "thickness_mm": self.thickness_mm}

    def surfaces(self, origin, d):
        out = []
        n = self.refractive_index
        for z, n1, n2 in ((-self.distance_mm, 1.0, n), (-(self.distance_mm + self.thickness_mm), n, 1.0)):
            s = (z - origin[:, 2:3]) / d[:, 2:3]
            origin = origin + s * d
            d = trace.refract(d, np.array([0.0, 0.0, 1.0]), n1, n2)
            out.append((origin, d))
        return out

    def surface_normal(self, k, points):
        return np.broadcast_to(np.array([0.0, 0.0, 1.0]), np.shape(points))

    @property
    def front_mm(self) -> float:
        return self.distance_mm

    @property
    def deviation_bound_rad(self) -> float:
        return 0.0  # a parallel plate turns no ray

    def mesh(self, radius_mm: float, segments: int = 64):
        """Two discs of ``radius_mm`` joined by a side (camera frame, mm): (vertices, faces, material index)."""
        phi = 2.0 * math.pi * np.arange(segments) / segments
        x, y = radius_mm * np.cos(phi), radius_mm * np.sin(phi)
        front = np.column_stack([x, y, np.full(segments, -self.distance_mm)])
        back = np.column_stack([x, y, np.full(segments, -(self.distance_mm + self.thickness_mm))])
        m = segments
        faces = [list(range(m)), list(range(2 * m - 1, m - 1, -1))]
        faces += [[k, m + k, m + (k + 1) % m, (k + 1) % m] for k in range(m)]
        return np.vstack([front, back]), faces, [0, 0] + [1] * m


@contextlib.contextmanager
def registered():
    """The toy part registered for the duration (and gone after, so no other test sees it)."""
    parts.register(FlatPlate)
    try:
        yield FlatPlate
    finally:
        parts.unregister(FlatPlate)


SCENE = '\ntitle = "a toy part: a flat glass plate before the lens"' + CAMERA_AND_HOLES + """[[optics]]
kind = "toy_flat_plate"
refractive_index = 1.5
distance_mm = 10.0
thickness_mm = 8.0
"""
