"""The collimator bank (``[collimators]``, kind "collimators"): targets truly at infinity.

A collimator at field angle beta on semi-diagonal S (unit vector in X-Y, ``SEMIDIAGONAL_UNIT``) lies in the
world direction t = (sin beta S, -cos beta); its target is the cone of directions within the angular
radius rho = diameter/2 of t.  The trace lands a ray at infinity by its direction (``trace.AT_INFINITY``:
(dx, dy)/(-dz)).  The camera has no reduction (v = f).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..scene.model import (MAX_COLLIMATOR_ANGLES, MAX_DIAMETER_ARCMIN, SEMIDIAGONAL_UNIT, SEMIDIAGONALS, Target,
                           target_label)
from ..scene.parts import TargetPart, register
from ..scene.reader import at_most, positive
from ..scene.schema import section_schema
from .trace import AT_INFINITY


@register
@dataclass(frozen=True)
class Collimators(TargetPart):
    """Targets at infinity, as in a multi-collimator camera calibrator."""

    KIND: ClassVar[str] = "collimators"
    SECTION: ClassVar[str | None] = "collimators"
    AT_INFINITY: ClassVar[bool] = True
    SIZE_KEY: ClassVar[str] = "collimators.diameter_arcmin"

    angles_deg: tuple[float, ...]
    diameter_arcmin: float
    semidiagonals: tuple[str, ...] = SEMIDIAGONALS

    @property
    def cone_radius_rad(self) -> float:
        """rho: half the target's angular diameter."""
        return math.radians(self.diameter_arcmin / 60.0) / 2.0

    # ------------------------------------------------------------------ the file section

    @classmethod
    def from_section(cls, t) -> "Collimators":
        angles = t.raw("angles_deg", required=True)
        if (
            not isinstance(angles, list)
            or not angles
            or any(isinstance(a, bool) or not isinstance(a, (int, float)) for a in angles)
        ):
            raise t.error("angles_deg", f"must be a non-empty list of numbers, got {angles!r}")
        if len(angles) > MAX_COLLIMATOR_ANGLES:
            raise t.error("angles_deg", f"must have at most {MAX_COLLIMATOR_ANGLES} angles, got {len(angles)}")
        if any(abs(a) > 1e300 for a in angles):
            raise t.error("angles_deg", "every angle must be in [0, 80) degrees")
        angles = [float(a) for a in angles]
        if any(not 0.0 <= a < 80.0 for a in angles):
            raise t.error("angles_deg", "every angle must be in [0, 80) degrees")
        if len(set(angles)) != len(angles):
            raise t.error("angles_deg", "angles must not repeat")
        diameter = t.number("diameter_arcmin", required=True)
        positive(t, "diameter_arcmin", diameter)
        at_most(t, "diameter_arcmin", diameter, MAX_DIAMETER_ARCMIN, "'")
        semis = t.raw("semidiagonals", list(SEMIDIAGONALS))
        if not isinstance(semis, list) or not semis or any(s not in SEMIDIAGONALS for s in semis):
            raise t.error("semidiagonals", f"must be a non-empty list of {', '.join(SEMIDIAGONALS)}, got {semis!r}")
        if len(set(semis)) != len(semis):
            raise t.error("semidiagonals", "semi-diagonals must not repeat")
        t.finish()
        col = cls(tuple(sorted(angles)), diameter, tuple(semis))
        closest = col.closest_pair()
        if closest is not None and closest[0] <= diameter / 60.0:
            gap, a, b = closest
            raise t.error(
                "diameter_arcmin",
                f"targets overlap: {a} and {b} are {60.0 * gap:g}' apart, not more than their diameter {diameter:g}'",
            )
        return col

    @classmethod
    def section_schema(cls) -> dict[str, Any]:
        return section_schema(cls, {
            "angles_deg": {"type": "array", "items": {"type": "number"}, "minItems": 1},
            "semidiagonals": {"type": "array", "items": {"type": "string", "enum": list(SEMIDIAGONALS)},
                              "minItems": 1, "uniqueItems": True}})

    def to_section(self) -> dict[str, Any]:
        return {"angles_deg": list(self.angles_deg), "diameter_arcmin": self.diameter_arcmin,
                "semidiagonals": list(self.semidiagonals)}

    # ------------------------------------------------------------------ features

    def features(self, scene=None) -> tuple[Target, ...]:
        """Every collimator: the centre '0' (at 0 deg) first, then each semi-diagonal's outward."""
        targets = []
        if 0.0 in self.angles_deg:
            targets.append(Target("0", "0", self.angles_deg.index(0.0), 0.0, direction=(0.0, 0.0, -1.0)))
        for s in self.semidiagonals:
            sx, sy = SEMIDIAGONAL_UNIT[s]
            for i, beta in enumerate(self.angles_deg):
                if beta == 0.0:
                    continue
                b = math.radians(beta)
                targets.append(
                    Target(target_label(s, beta), s, i, beta, direction=(math.sin(b) * sx, math.sin(b) * sy, -math.cos(b)))
                )
        return tuple(targets)

    def closest_pair(self) -> tuple[float, str, str] | None:
        """(angle in degrees, label, label) of the two targets nearest each other; None for one target."""
        targets = self.features()
        best = None
        for i, a in enumerate(targets):
            for b in targets[i + 1:]:
                (ax, ay, az), (bx, by, bz) = a.direction, b.direction
                cross = math.hypot(ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx)
                gap = math.degrees(math.atan2(cross, ax * bx + ay * by + az * bz))
                if best is None or gap < best[0]:
                    best = (gap, a.label, b.label)
        return best

    def object_point(self, scene, feature: Target):
        dx, dy, dz = feature.direction
        return np.array([dx / -dz, dy / -dz]), AT_INFINITY

    def outline(self, scene, feature: Target, n: int):
        """The cone of directions within rho of the collimator's axis."""
        theta = 2.0 * math.pi * np.arange(n) / n
        axis = np.array(feature.direction)
        e1 = np.cross(axis, [0.0, 1.0, 0.0] if abs(axis[1]) < 0.9 else [1.0, 0.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(axis, e1)
        rho = self.cone_radius_rad
        dirs = (
            math.cos(rho) * axis[None, :]
            + math.sin(rho) * (np.cos(theta)[:, None] * e1[None, :] + np.sin(theta)[:, None] * e2[None, :])
        )
        return [(dirs[:, :2] / -dirs[:, 2:3], AT_INFINITY)]

    def tan_beta_places(self, scene) -> np.ndarray:
        """tan(beta) of every collimator angle, with 0."""
        return np.tan(np.radians(np.union1d([0.0], self.angles_deg)))

    def image_radius_px(self, scene) -> float:
        """Radius of the cone's pinhole image on the axis: v tan(rho)/p."""
        return scene.image_distance_mm * math.tan(self.cone_radius_rad) / scene.camera.pixel_pitch_mm
