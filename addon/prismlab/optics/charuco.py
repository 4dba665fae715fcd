"""The ChArUco board (a board part, ``[board] kind = "charuco"``): a chessboard of ``cols`` x ``rows`` squares
with an ArUco marker in each white square, as ``cv2.aruco.CharucoBoard`` lays it out and numbers it.

Board frame (mm, ``prismlab.optics.boards``): OpenCV's own -- origin at the outer corner of square (0, 0),
x along the columns, y along the rows.  Square (i, j) (column i, row j) spans [i s, (i + 1) s] x
[j s, (j + 1) s] and is black where i + j is even (OpenCV's pattern since 4.6: the first square black).
Each white square holds one marker, numbered row by row (ids 0, 1, ... as ``CharucoBoard.getIds``), of side
``marker_mm`` centred in it: (n + 2) x (n + 2) cells of m / (n + 2) (n = the dictionary's marker size), the
outer ring black, the inner n x n the marker's bits from the dictionary's bytes
(``cv2.aruco.Dictionary.getBitsFromByteList``; 1 white), row r of the bits along +y.  A white margin of
``margin_squares`` squares surrounds the board; beyond it the world is black.

Object points: the inner corners ((x + 1) s, (y + 1) s, 0), id y (cols - 1) + x -- exactly
``CharucoBoard.getChessboardCorners``.  The mesh is one rectilinear grid through every square's and every
marker cell's edges (no T-junctions), each cell white or black, so the pattern -- and the truth -- are exact.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..scene import parts
from .boards import BLACK, WHITE, Board


def aruco_dictionary(name: str):
    """``cv2.aruco``'s predefined dictionary of that name ("DICT_4X4_50"), or None."""
    import cv2

    if not (isinstance(name, str) and name.startswith("DICT_") and isinstance(getattr(cv2.aruco, name, None), int)):
        return None
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


def dictionary_names() -> tuple[str, ...]:
    """The names of ``cv2.aruco``'s predefined dictionaries."""
    import cv2

    return tuple(sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_") and isinstance(getattr(cv2.aruco, n), int)))


@functools.lru_cache(maxsize=8)
def marker_bits(name: str, count: int) -> np.ndarray:
    """(count, n, n) uint8: the bits of markers 0 .. count - 1 of dictionary ``name`` (1 white), row r first."""
    import cv2

    d = aruco_dictionary(name)
    return np.stack([cv2.aruco.Dictionary.getBitsFromByteList(d.bytesList[k:k + 1], d.markerSize)
                     for k in range(count)]).astype(np.uint8)


@parts.register
@dataclass(frozen=True)
class Charuco(Board):
    """ChArUco: ``cols`` x ``rows`` squares of ``square_mm``, markers of ``marker_mm`` from ``dictionary``."""

    KIND = "charuco"
    PARTIAL: ClassVar[bool] = True  # its detector gives any subset of the corners, each with its id
    OBJECT_POINTS = "cv2.aruco.CharucoBoard.getChessboardCorners: ((x + 1) * square_mm, (y + 1) * square_mm, 0), id = y (cols - 1) + x"
    LENGTHS = ("square_mm", "marker_mm")

    square_mm: float
    marker_mm: float
    dictionary: str = "DICT_4X4_50"
    margin_squares: float = 1.0

    @classmethod
    def more_keys(cls, t, lengths: dict, cols: int, rows: int) -> dict:
        square, marker = lengths["square_mm"], lengths["marker_mm"]
        if not marker < square:
            raise t.error("marker_mm", f"must be smaller than square_mm ({square:g} mm), got {marker:g}")
        name = t.string("dictionary", "DICT_4X4_50")
        d = aruco_dictionary(name)
        if d is None:
            raise t.error("dictionary", f"must name one of cv2.aruco's predefined dictionaries (DICT_4X4_50, "
                          f"DICT_5X5_100, DICT_ARUCO_ORIGINAL, ...), got {name[:40]!r}")
        if len(d.bytesList) < cols * rows // 2:
            raise t.error("dictionary", f"{name} has {len(d.bytesList)} markers; {cols} x {rows} squares need "
                          f"{cols * rows // 2}")
        return {"dictionary": name}

    def to_section(self) -> dict:
        return {"cols": self.cols, "rows": self.rows, "square_mm": self.square_mm, "marker_mm": self.marker_mm,
                "dictionary": self.dictionary, "margin_squares": self.margin_squares}

    @property
    def pattern_size(self) -> tuple[int, int]:
        """The inner corners per row and per column."""
        return (self.cols - 1, self.rows - 1)

    @property
    def symmetric(self) -> bool:
        """Never: every corner has its id."""
        return False

    def object_points(self) -> np.ndarray:
        """(N, 3) float64 mm: ((x + 1) s, (y + 1) s, 0), id = y (cols - 1) + x (``getChessboardCorners``)."""
        x, y = np.meshgrid(np.arange(1, self.cols), np.arange(1, self.rows))
        return np.column_stack([x.ravel() * self.square_mm, y.ravel() * self.square_mm,
                                np.zeros(x.size)]).astype(np.float64)

    def extent_mm(self) -> tuple[float, float, float, float]:
        m = self.margin_squares * self.square_mm
        return (-m, -m, self.cols * self.square_mm + m, self.rows * self.square_mm + m)

    def markers(self) -> list[tuple[int, int, int]]:
        """(id, i, j) of each marker: the white squares (i + j odd), row by row (``getIds``)."""
        white = [(i, j) for j in range(self.rows) for i in range(self.cols) if (i + j) % 2 == 1]
        return [(k, i, j) for k, (i, j) in enumerate(white)]

    def marker_corners_mm(self) -> np.ndarray:
        """(markers, 4, 2): each marker's corners, clockwise from its top-left (``getObjPoints``' order)."""
        s, m = self.square_mm, self.marker_mm
        off = (s - m) / 2.0
        out = []
        for _, i, j in self.markers():
            x0, y0 = i * s + off, j * s + off
            out.append([[x0, y0], [x0 + m, y0], [x0 + m, y0 + m], [x0, y0 + m]])
        return np.array(out, float)

    @functools.cached_property
    def _grid(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(xs, ys, colour (len(ys) - 1, len(xs) - 1): 1 white, 0 black) of the board's rectilinear grid."""
        s, m = self.square_mm, self.marker_mm
        n = int(marker_bits(self.dictionary, 1).shape[1])
        off, cell = (s - m) / 2.0, m / (n + 2)
        local = np.r_[0.0, off + cell * np.arange(n + 3)]
        margin = self.margin_squares * s

        def lines(count: int) -> np.ndarray:
            inner = np.concatenate([i * s + local for i in range(count)] + [np.array([count * s])])
            return np.unique(np.r_[-margin, inner, count * s + margin] if margin > 0 else inner)

        xs, ys = lines(self.cols), lines(self.rows)
        xc, yc = (xs[:-1] + xs[1:]) / 2.0, (ys[:-1] + ys[1:]) / 2.0
        gx, gy = np.meshgrid(xc, yc)
        i, j = np.floor(gx / s).astype(int), np.floor(gy / s).astype(int)
        inside = (i >= 0) & (i < self.cols) & (j >= 0) & (j < self.rows)
        colour = np.where(inside & ((i + j) % 2 == 0), 0, 1)
        bits = marker_bits(self.dictionary, len(self.markers()))
        ids = {(mi, mj): k for k, mi, mj in self.markers()}
        u, v = gx - i * s - off, gy - j * s - off  # within the square's marker
        in_marker = inside & ((i + j) % 2 == 1) & (u > 0) & (u < m) & (v > 0) & (v < m)
        for b, a in zip(*np.nonzero(in_marker)):
            c, r = int(u[b, a] // cell), int(v[b, a] // cell)
            border = c in (0, n + 1) or r in (0, n + 1)
            colour[b, a] = 0 if border else bits[ids[(int(i[b, a]), int(j[b, a]))]][r - 1, c - 1]
        return xs, ys, colour.astype(np.int64)

    def mesh(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(vertices (V, 3) mm, quads (F, 4), material (F,): WHITE or BLACK): every cell of the grid, wound
        toward the camera (normal -z)."""
        xs, ys, colour = self._grid
        nx = len(xs)
        gx, gy = np.meshgrid(xs, ys)
        verts = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
        j, i = np.meshgrid(np.arange(len(ys) - 1), np.arange(nx - 1), indexing="ij")
        a = (j * nx + i).ravel()
        quads = np.column_stack([a, a + nx, a + nx + 1, a + 1])
        return verts, quads, np.where(colour.ravel() == 1, WHITE, BLACK).astype(np.int64)

    def edges_mm(self) -> list[np.ndarray]:
        """The boundaries between white and black (and the board's outer edge) as straight segments (2, 2),
        each the longest run along its grid line."""
        xs, ys, colour = self._grid
        padded = np.pad(colour, 1)  # the black world around the board
        out = []
        for lines, other, diff in ((xs, ys, padded[1:-1, 1:] != padded[1:-1, :-1]),   # vertical: (rows, nx)
                                   (ys, xs, (padded[1:, 1:-1] != padded[:-1, 1:-1]).T)):  # horizontal: (cols, ny)
            for a in range(len(lines)):
                run = np.r_[False, diff[:, a], False].astype(np.int8)
                starts, ends = np.nonzero(np.diff(run) == 1)[0], np.nonzero(np.diff(run) == -1)[0]
                for b0, b1 in zip(starts, ends):
                    seg = np.array([[lines[a], other[b0]], [lines[a], other[b1]]])
                    out.append(seg if lines is xs else seg[:, ::-1])
        return out

    def colour_at(self, xy_mm: np.ndarray) -> np.ndarray:
        """(N,) int: 1 where board-frame points (N, 2) lie on white, 0 on black or off the board."""
        xs, ys, colour = self._grid
        a = np.searchsorted(xs, xy_mm[:, 0], side="right") - 1
        b = np.searchsorted(ys, xy_mm[:, 1], side="right") - 1
        on = (a >= 0) & (a < len(xs) - 1) & (b >= 0) & (b < len(ys) - 1)
        out = np.zeros(len(xy_mm), np.int64)
        out[on] = colour[b[on], a[on]]
        return out

    def black_rectangles_mm(self) -> list[tuple[float, float, float, float]]:
        """Each black cell of the grid (x0, y0, x1, y1), row by row."""
        xs, ys, colour = self._grid
        return [(xs[a], ys[b], xs[a + 1], ys[b + 1]) for b, a in zip(*np.nonzero(colour == 0))]
