"""Calibration boards (target parts): their geometry in the board's own frame, as OpenCV takes them.

Board frame (mm): origin at the first inner corner (ChArUco: its first corner; circles: the first
circle's centre), x along the columns, y along the rows, z = 0 the board's plane, +z away from the
camera that sees its lit face.  Object points are exactly what ``cv2.calibrateCamera`` takes:
``(col * s, row * s, 0)``, row-major, columns fastest -- the order of ``findChessboardCorners``.

A board is self-luminous white on black, like Washer's backlit plate: its mesh (``mesh``) is a planar grid
whose faces are white (material 0, emitting) or black (material 1, not emitting), every edge a straight
line of the exact pattern, so a pixel's coverage -- and the truth -- are exact.  A white margin of
``margin_squares`` squares surrounds the pattern (detectors want a quiet zone); beyond it the world is black.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

WHITE, BLACK = 0, 1  # material indices of a board's mesh
MAX_BOARD_CORNERS = 2500  # inner corners (or circles) of one board: bounds the truth and the detection
MAX_BOARD_SIDE = 100  # squares (or circles) along one side


@dataclass(frozen=True)
class Chessboard:
    """OpenCV's chessboard: ``cols`` x ``rows`` inner corners (``patternSize``), squares of ``square_mm``.

    (cols + 1) x (rows + 1) squares; square (i, j) spans x in [(i - 1) s, i s], y in [(j - 1) s, j s]
    and is black where i + j is even (the top-left square, seen from the camera, is black).
    """

    cols: int
    rows: int
    square_mm: float
    margin_squares: float = 1.0
    kind: str = "chessboard"

    @property
    def pattern_size(self) -> tuple[int, int]:
        """OpenCV's ``patternSize`` (points per row, points per column)."""
        return (self.cols, self.rows)

    def object_points(self) -> np.ndarray:
        """(N, 3) float64 mm: (col s, row s, 0), row-major, columns fastest."""
        c, r = np.meshgrid(np.arange(self.cols), np.arange(self.rows))
        return np.column_stack([c.ravel() * self.square_mm, r.ravel() * self.square_mm,
                                np.zeros(c.size)]).astype(np.float64)

    def labels(self) -> list[str]:
        """Each object point's id: its index in ``object_points``."""
        return [str(k) for k in range(self.cols * self.rows)]

    def extent_mm(self) -> tuple[float, float, float, float]:
        """(x0, y0, x1, y1) of the whole board, margin included, in the board frame."""
        s, m = self.square_mm, self.margin_squares * self.square_mm
        return (-s - m, -s - m, self.cols * s + m, self.rows * s + m)

    def outline_mm(self) -> np.ndarray:
        """The board's outer edge (4, 2), margin included: what must lie wholly in the frame."""
        x0, y0, x1, y1 = self.extent_mm()
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)

    def centre_mm(self) -> np.ndarray:
        """The board's centre (3,) in its frame."""
        x0, y0, x1, y1 = self.extent_mm()
        return np.array([(x0 + x1) / 2.0, (y0 + y1) / 2.0, 0.0])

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
        """(N,) int: 1 on white, 0 on black or off the board (``cell_colour``)."""
        return cell_colour(self, xy_mm)

    def feature_outlines_mm(self, n: int = 256) -> None:
        """A chessboard's features are points (its inner corners), not areas."""
        return None


CIRCLE_SEGMENTS = 256  # polygon sides of a circle in the mesh (minimax radius): <= r * 3.8e-5 from the circle


@dataclass(frozen=True)
class Circles:
    """OpenCV's asymmetric circle grid: ``cols`` circles per row, ``rows`` rows, ``findCirclesGrid`` with
    CALIB_CB_ASYMMETRIC_GRID.  Circle (j, i) -- row i, column j -- has its centre at ((2 j + i mod 2) s, i s),
    s = ``spacing_mm``, the object points as OpenCV's calibration sample writes them.  White discs of
    ``diameter_mm`` on black (the world); the features' truth is the area centroid of each disc's exact image.
    """

    cols: int
    rows: int
    spacing_mm: float
    diameter_mm: float
    margin_mm: float = 0.0
    kind: str = "circles"

    @property
    def pattern_size(self) -> tuple[int, int]:
        return (self.cols, self.rows)

    def object_points(self) -> np.ndarray:
        i, j = np.meshgrid(np.arange(self.rows), np.arange(self.cols), indexing="ij")
        i, j = i.ravel(), j.ravel()
        return np.column_stack([(2 * j + i % 2) * self.spacing_mm, i * self.spacing_mm,
                                np.zeros(i.size)]).astype(np.float64)

    def labels(self) -> list[str]:
        return [str(k) for k in range(self.cols * self.rows)]

    def extent_mm(self) -> tuple[float, float, float, float]:
        r = self.diameter_mm / 2.0 + self.margin_mm
        s = self.spacing_mm
        return (-r, -r, (2 * (self.cols - 1) + 1) * s + r, (self.rows - 1) * s + r)

    def outline_mm(self) -> np.ndarray:
        x0, y0, x1, y1 = self.extent_mm()
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)

    def centre_mm(self) -> np.ndarray:
        x0, y0, x1, y1 = self.extent_mm()
        return np.array([(x0 + x1) / 2.0, (y0 + y1) / 2.0, 0.0])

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


def board_to_camera(points_mm: np.ndarray, rvec: np.ndarray, tvec_mm: np.ndarray) -> np.ndarray:
    """Board-frame points (N, 3) -> OpenCV camera frame (x right, y down, z forward): R p + t."""
    import cv2

    rot, _ = cv2.Rodrigues(np.asarray(rvec, float).reshape(3, 1))
    return np.asarray(points_mm, float) @ rot.T + np.asarray(tvec_mm, float).reshape(1, 3)


def opencv_to_scene(points: np.ndarray) -> np.ndarray:
    """OpenCV camera frame (x right, y down, z forward) -> prismlab's scene frame (x right, y up, -z forward)."""
    return np.asarray(points, float) * np.array([1.0, -1.0, -1.0])


def board_rotation(tilt_deg: float, tilt_azimuth_deg: float, roll_deg: float) -> np.ndarray:
    """Board -> camera rotation: roll about the board's normal, then a tilt of the normal by ``tilt_deg``
    about the in-plane axis at ``tilt_azimuth_deg`` from the camera's x axis (OpenCV frame)."""
    roll = math.radians(roll_deg)
    cr, sr = math.cos(roll), math.sin(roll)
    rz = np.array([[cr, -sr, 0.0], [sr, cr, 0.0], [0.0, 0.0, 1.0]])
    az, tilt = math.radians(tilt_azimuth_deg), math.radians(tilt_deg)
    k = np.array([math.cos(az), math.sin(az), 0.0])
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    rt = np.eye(3) + math.sin(tilt) * kx + (1.0 - math.cos(tilt)) * (kx @ kx)
    return rt @ rz


__all__ = ["BLACK", "WHITE", "Chessboard", "MAX_BOARD_CORNERS", "MAX_BOARD_SIDE", "board_rotation",
           "board_to_camera", "opencv_to_scene"]


# --------------------------------------------------------------------------- the file's [board] section

BOARD_KINDS = ("chessboard", "circles")


def _length(t, key: str, default: float | None = None) -> float:
    value = t.number(key, default, required=default is None)
    if not 0.0 < value <= 1e4:
        raise t.error(key, f"must be in (0, 10000] mm, got {value:g}")
    return value


def parse_board(t):
    """``[board]`` of a scene file (a ``scene.reader.SectionReader``): ``kind`` and the kind's keys, bounded."""
    kind = t.string("kind", "")
    if kind not in BOARD_KINDS:
        raise t.error("kind", f"must be one of {', '.join(map(repr, BOARD_KINDS))}, got {kind!r}")
    cols, rows = t.integer("cols", required=True), t.integer("rows", required=True)
    for key, value in (("cols", cols), ("rows", rows)):
        if not 2 <= value <= MAX_BOARD_SIDE:
            raise t.error(key, f"must be in [2, {MAX_BOARD_SIDE}], got {value}")
    if cols * rows > MAX_BOARD_CORNERS:
        raise t.error("cols", f"cols x rows must be at most {MAX_BOARD_CORNERS}, got {cols * rows}")
    if kind == "circles":
        spacing = _length(t, "spacing_mm")
        diameter = _length(t, "diameter_mm")
        if not diameter < spacing * math.sqrt(2.0):
            raise t.error("diameter_mm", f"circles overlap: diameter {diameter:g} mm >= the nearest centres' "
                          f"distance {spacing * math.sqrt(2.0):g} mm (spacing_mm x sqrt 2)")
        margin = t.number("margin_mm", 0.0)
        if not 0.0 <= margin <= 1e4:
            raise t.error("margin_mm", f"must be in [0, 10000] mm, got {margin:g}")
        t.finish()
        return Circles(cols, rows, spacing, diameter, margin)
    square = t.number("square_mm", required=True)
    if not 0.0 < square <= 1e4:
        raise t.error("square_mm", f"must be in (0, 10000] mm, got {square:g}")
    margin = t.number("margin_squares", 1.0)
    if not 0.0 <= margin <= 10.0:
        raise t.error("margin_squares", f"must be in [0, 10], got {margin:g}")
    t.finish()
    return Chessboard(cols, rows, square, margin)


def grid_lines_mm(board) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every straight edge of the board's mesh as a segment (start (2,), end (2,)) in the board frame: the
    lines between squares, between the pattern and the margin, and the board's outer edge."""
    verts, _, _ = board.mesh()
    xs, ys = np.unique(verts[:, 0]), np.unique(verts[:, 1])
    lines = [(np.array([x, ys[0]]), np.array([x, ys[-1]])) for x in xs]
    lines += [(np.array([xs[0], y]), np.array([xs[-1], y])) for y in ys]
    return lines


def cell_colour(board, xy_mm: np.ndarray) -> np.ndarray:
    """(N,) int: 1 where board-frame points (N, 2) lie on white, 0 on black squares or off the board."""
    x0, y0, x1, y1 = board.extent_mm()
    x, y = xy_mm[:, 0], xy_mm[:, 1]
    on = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    s = board.square_mm
    i = np.floor(x / s).astype(np.int64) + 1  # square (i, j) spans [(i - 1) s, i s]
    j = np.floor(y / s).astype(np.int64) + 1
    pattern = (i >= 0) & (i <= board.cols) & (j >= 0) & (j <= board.rows)
    black = pattern & ((i + j) % 2 == 0)
    return (on & ~black).astype(np.int64)
