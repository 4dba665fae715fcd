"""The chessboard (a board part, ``[board] kind = "chessboard"``): OpenCV's ``findChessboardCorners`` pattern.

``cols`` x ``rows`` inner corners (``patternSize``), squares of ``square_mm``: (cols + 1) x (rows + 1)
squares; square (i, j) spans x in [(i - 1) s, i s], y in [(j - 1) s, j s] of the board frame
(``prismlab.optics.boards``) and is black where i + j is even (the top-left square, seen from the camera,
is black).  A white margin of ``margin_squares`` squares surrounds the pattern (detectors want a quiet
zone); beyond it the world is black.  Object points ``(col s, row s, 0)``, row-major, columns fastest.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scene import parts
from .boards import BLACK, WHITE, Board, grid_lines_mm


@parts.register
@dataclass(frozen=True)
class Chessboard(Board):
    """OpenCV's chessboard: ``cols`` x ``rows`` inner corners, squares of ``square_mm``."""

    KIND = "chessboard"
    OBJECT_POINTS = "(col * square_mm, row * square_mm, 0), row-major"
    LENGTHS = ("square_mm",)

    square_mm: float
    margin_squares: float = 1.0

    def to_section(self) -> dict:
        return {"cols": self.cols, "rows": self.rows, "square_mm": self.square_mm,
                "margin_squares": self.margin_squares}

    def object_points(self) -> np.ndarray:
        """(N, 3) float64 mm: (col s, row s, 0), row-major, columns fastest."""
        c, r = np.meshgrid(np.arange(self.cols), np.arange(self.rows))
        return np.column_stack([c.ravel() * self.square_mm, r.ravel() * self.square_mm,
                                np.zeros(c.size)]).astype(np.float64)

    def extent_mm(self) -> tuple[float, float, float, float]:
        """(x0, y0, x1, y1) of the whole board, margin included, in the board frame."""
        s, m = self.square_mm, self.margin_squares * self.square_mm
        return (-s - m, -s - m, self.cols * s + m, self.rows * s + m)

    def mesh(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(vertices (V, 3) mm in the board frame, quads (F, 4) vertex indices, material (F,): WHITE or BLACK).

        One grid of the squares and the margin: vertex columns at x = (i - 1) s for i = 0..cols + 1 plus
        the margin's outer edges; every face a square (or a margin strip), no T-junctions.
        """
        s, m = self.square_mm, self.margin_squares * self.square_mm
        xs = np.r_[-s - m, np.arange(self.cols + 2) * s - s, self.cols * s + m] if m > 0 else \
            np.arange(self.cols + 2) * s - s
        ys = np.r_[-s - m, np.arange(self.rows + 2) * s - s, self.rows * s + m] if m > 0 else \
            np.arange(self.rows + 2) * s - s
        nx, ny = len(xs), len(ys)
        gx, gy = np.meshgrid(xs, ys)
        verts = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
        j, i = np.meshgrid(np.arange(ny - 1), np.arange(nx - 1), indexing="ij")
        j, i = j.ravel(), i.ravel()
        a = j * nx + i
        # wound so that the face normal is -z (toward the camera looking along +z)
        quads = np.column_stack([a, a + nx, a + nx + 1, a + 1])
        off = 1 if m > 0 else 0
        si, sj = i - off, j - off  # square indices (i, j) of the pattern; outside 0..cols, 0..rows: margin
        inside = (si >= 0) & (si <= self.cols) & (sj >= 0) & (sj <= self.rows)
        material = np.where(inside & ((si + sj) % 2 == 0), BLACK, WHITE)
        return verts, quads, material.astype(np.int64)

    def edges_mm(self) -> list[np.ndarray]:
        """Every straight edge of the mesh as a polyline (2, 2) in the board frame (``grid_lines_mm``)."""
        return [np.array([a, b]) for a, b in grid_lines_mm(self)]

    def colour_at(self, xy_mm: np.ndarray) -> np.ndarray:
        """(N,) int: 1 where board-frame points (N, 2) lie on white, 0 on black squares or off the board."""
        x0, y0, x1, y1 = self.extent_mm()
        x, y = xy_mm[:, 0], xy_mm[:, 1]
        on = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
        s = self.square_mm
        i = np.floor(x / s).astype(np.int64) + 1  # square (i, j) spans [(i - 1) s, i s]
        j = np.floor(y / s).astype(np.int64) + 1
        pattern = (i >= 0) & (i <= self.cols) & (j >= 0) & (j <= self.rows)
        black = pattern & ((i + j) % 2 == 0)
        return (on & ~black).astype(np.int64)

    def black_rectangles_mm(self) -> list[tuple[float, float, float, float]]:
        """Each black square (x0, y0, x1, y1) of the board frame, row by row."""
        s = self.square_mm
        return [((i - 1) * s, (j - 1) * s, i * s, j * s)
                for j in range(self.rows + 1) for i in range(self.cols + 1) if (i + j) % 2 == 0]
