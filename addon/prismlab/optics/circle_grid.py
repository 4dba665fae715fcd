"""OpenCV's asymmetric circle grid (a board part, ``[board] kind = "circles"``), as ``findCirclesGrid`` with
CALIB_CB_ASYMMETRIC_GRID finds it.

``cols`` circles per row, ``rows`` rows; circle (j, i) -- row i, column j -- has its centre at
((2 j + i mod 2) s, i s) of the board frame (``prismlab.optics.boards``), s = ``spacing_mm``: the object
points as OpenCV's calibration sample writes them.  White discs of ``diameter_mm`` on black (the world),
each a regular 256-gon at the minimax radius in the mesh; the features' truth is the area centroid of each
disc's exact image.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..scene import parts
from .boards import WHITE, Board

CIRCLE_SEGMENTS = 256  # polygon sides of a circle in the mesh (minimax radius): <= r * 3.8e-5 from the circle


@parts.register
@dataclass(frozen=True)
class Circles(Board):
    """OpenCV's asymmetric circle grid: ``cols`` x ``rows`` discs of ``diameter_mm``, ``spacing_mm`` apart."""

    KIND = "circles"
    OBJECT_POINTS = "((2 col + row mod 2) * spacing_mm, row * spacing_mm, 0), row-major"
    LENGTHS = ("spacing_mm", "diameter_mm")
    MARGIN = ("margin_mm", 0.0, 1e4, " mm")

    spacing_mm: float
    diameter_mm: float
    margin_mm: float = 0.0

    @classmethod
    def more_keys(cls, t, lengths: dict, cols: int, rows: int) -> dict:
        spacing, diameter = lengths["spacing_mm"], lengths["diameter_mm"]
        if not diameter < spacing * math.sqrt(2.0):
            raise t.error("diameter_mm", f"circles overlap: diameter {diameter:g} mm >= the nearest centres' "
                          f"distance {spacing * math.sqrt(2.0):g} mm (spacing_mm x sqrt 2)")
        return {}

    @property
    def symmetric(self) -> bool:
        """Taken as ambiguous: findCirclesGrid may list an asymmetric grid from either end."""
        return True

    def to_section(self) -> dict:
        return {"cols": self.cols, "rows": self.rows, "spacing_mm": self.spacing_mm,
                "diameter_mm": self.diameter_mm, "margin_mm": self.margin_mm}

    def object_points(self) -> np.ndarray:
        i, j = np.meshgrid(np.arange(self.rows), np.arange(self.cols), indexing="ij")
        i, j = i.ravel(), j.ravel()
        return np.column_stack([(2 * j + i % 2) * self.spacing_mm, i * self.spacing_mm,
                                np.zeros(i.size)]).astype(np.float64)

    def extent_mm(self) -> tuple[float, float, float, float]:
        r = self.diameter_mm / 2.0 + self.margin_mm
        s = self.spacing_mm
        return (-r, -r, (2 * (self.cols - 1) + 1) * s + r, (self.rows - 1) * s + r)

    def feature_outlines_mm(self, n: int = 256) -> list[np.ndarray]:
        """Each circle's exact outline, ``n`` points (the truth's polygons, traced)."""
        theta = 2.0 * math.pi * np.arange(n) / n
        r = self.diameter_mm / 2.0
        ring = np.column_stack([r * np.cos(theta), r * np.sin(theta)])
        return [c[:2] + ring for c in self.object_points()]

    def edges_mm(self) -> list[np.ndarray]:
        """Each circle's outline as a closed polyline (the mesh's polygon lies within r * 3.8e-5 of it)."""
        return [np.vstack([o, o[:1]]) for o in self.feature_outlines_mm(CIRCLE_SEGMENTS)]

    def colour_at(self, xy_mm: np.ndarray) -> np.ndarray:
        """(N,) int: 1 inside a circle, else 0 (in blocks: N x circles distances at a time stay small)."""
        centres = self.object_points()[:, :2]
        r = self.diameter_mm / 2.0
        out = np.zeros(len(xy_mm), np.int64)
        step = max(1, (1 << 22) // len(centres))
        for a in range(0, len(xy_mm), step):
            d2 = ((xy_mm[a:a + step, None, :] - centres[None, :, :]) ** 2).sum(axis=-1)
            out[a:a + step] = d2.min(axis=1) <= r * r
        return out

    def mesh(self) -> tuple[np.ndarray, list[list[int]], np.ndarray]:
        """One white regular polygon per circle (vertices at the minimax radius 2r/(1 + cos(pi/N)), so the
        polygon departs from the circle by at most r tan^2(pi/2N) either way), wound toward the camera."""
        n = CIRCLE_SEGMENTS
        r = self.diameter_mm / 2.0 * 2.0 / (1.0 + math.cos(math.pi / n))
        theta = -2.0 * math.pi * np.arange(n) / n
        ring = np.column_stack([r * np.cos(theta), r * np.sin(theta), np.zeros(n)])
        verts = np.vstack([ring + c for c in self.object_points()])
        faces = [list(range(k * n, (k + 1) * n)) for k in range(self.cols * self.rows)]
        return verts, faces, np.full(len(faces), WHITE, np.int64)
