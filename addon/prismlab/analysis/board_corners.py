"""Chessboard corners refined from the pixels by the exact area sums of their edges (``--detector edges``).

A box-filtered render (or an exact-coverage image) of a straight edge between black (0) and white (W)
has this property: along one pixel column crossing the edge, the pixel values summed and divided by W are
exactly the length of the column on the white side (the integral of the indicator over the column's
pixels is the area of the white part, and the edge is straight across the pixel's width).  So each
column (for an edge nearer horizontal; rows for one nearer vertical) gives one exact point of the edge,
whatever its angle.  About each corner found by ``cv2.findChessboardCornersSB``, the two edges through it
are measured this way along the board's whole line through it (every column or row farther than 0.2 of
a spacing from any corner, where no other edge comes near), each line fitted with a polynomial of degree
4 (the image of a straight edge through the prism bends a little), and the corner is the crossing of its
row's and its column's curves.  On exact-coverage images this recovers the exact corners to 1e-4 px.
"""
from __future__ import annotations

import numpy as np

NEAR, FAR = 0.2, 0.5  # the stretch of each half-edge measured, as fractions of the distance to the neighbour
HALF_WIDTH = 0.15  # how far across the edge each transect reaches, as a fraction of that distance


def _edge_points(image: np.ndarray, white: float, corner: np.ndarray, toward: np.ndarray,
                 near: float = NEAR, far: float = FAR, half_width: float = HALF_WIDTH) -> np.ndarray:
    """Exact points (K, 2) of the edge from ``corner`` toward the neighbouring corner ``toward``, from
    ``near`` to ``far`` of the way, each transect reaching ``half_width`` of the way across."""
    h, w = image.shape
    u = toward - corner
    length = float(np.hypot(*u))
    across = half_width * length
    horizontal = abs(u[0]) >= abs(u[1])
    a, b = corner + near * u, corner + far * u
    out = []
    if horizontal:  # one point per pixel column: y of the edge there
        for x in range(int(np.ceil(min(a[0], b[0]))), int(np.floor(max(a[0], b[0]))) + 1):
            yc = corner[1] + (x - corner[0]) * u[1] / u[0]
            y0, y1 = int(np.floor(yc - across)), int(np.ceil(yc + across))
            if x < 0 or x >= w or y0 < 0 or y1 >= h:
                continue
            col = image[y0:y1 + 1, x] / white
            top_white = col[0] > col[-1]
            out.append((x, y0 - 0.5 + col.sum() if top_white else y1 + 0.5 - col.sum()))
    else:  # one point per pixel row: x of the edge there
        for y in range(int(np.ceil(min(a[1], b[1]))), int(np.floor(max(a[1], b[1]))) + 1):
            xc = corner[0] + (y - corner[1]) * u[0] / u[1]
            x0, x1 = int(np.floor(xc - across)), int(np.ceil(xc + across))
            if y < 0 or y >= h or x0 < 0 or x1 >= w:
                continue
            row = image[y, x0:x1 + 1] / white
            left_white = row[0] > row[-1]
            out.append((x0 - 0.5 + row.sum() if left_white else x1 + 0.5 - row.sum(), y))
    return np.array(out, float).reshape(-1, 2)


DEGREE = 4  # the polynomial fitted to each whole line of the board's image


def _line_points(image: np.ndarray, white: float, line: np.ndarray, half_width: float = HALF_WIDTH) -> np.ndarray:
    """Exact edge points (K, 2) along one line of corners (M, 2) of the board, half a spacing beyond its ends,
    away from every corner by NEAR of the spacing."""
    ext = np.vstack([2 * line[0] - line[1], line, 2 * line[-1] - line[-2]])
    pts = []
    for k in range(len(ext) - 1):
        a, b = ext[k], ext[k + 1]
        if k == 0:
            part = _edge_points(image, white, b, a, NEAR, 0.5, half_width)
        elif k == len(ext) - 2:
            part = _edge_points(image, white, a, b, NEAR, 0.5, half_width)
        else:
            part = np.vstack([_edge_points(image, white, a, b, NEAR, 0.5, half_width),
                              _edge_points(image, white, b, a, NEAR, 0.5 - 1e-9, half_width)])
        pts.append(part)
    return np.concatenate(pts)


def _fit_curve(points: np.ndarray, origin: np.ndarray, direction: np.ndarray, degree: int = DEGREE):
    d = direction / np.linalg.norm(direction)
    n = np.array([-d[1], d[0]])
    rel = points - origin
    s, t = rel @ d, rel @ n
    scale = max(float(np.abs(s).max()), 1.0)
    coeffs = np.polyfit(s / scale, t, min(degree, max(1, len(s) // 8)))
    return coeffs, scale, d, n, origin


def _crossing(p: np.ndarray, fits) -> np.ndarray:
    """Where two fitted curves cross: Newton from ``p``."""
    for _ in range(30):
        rows, rhs = [], []
        for coeffs, scale, d, n, origin in fits:
            rel = p - origin
            s, t = rel @ d / scale, rel @ n
            f = t - np.polyval(coeffs, s)
            slope = np.polyval(np.polyder(coeffs), s) / scale
            rows.append(n - slope * d)
            rhs.append(-f)
        step = np.linalg.solve(np.array(rows), np.array(rhs))
        p = p + step
        if np.max(np.abs(step)) < 1e-12:
            break
    return p


def refine_corners(image: np.ndarray, corners: np.ndarray, cols: int, rows: int,
                   white: float | None = None, half_width: float = HALF_WIDTH) -> np.ndarray:
    """Each inner corner (N, 2; row-major, ``cols`` x ``rows``) moved to the crossing of the board's two lines
    through it, each measured from the pixels along its whole length and fitted with a polynomial; each
    transect reaches ``half_width`` of a spacing across its edge (ChArUco: less than its markers' inset)."""
    white = float(np.percentile(image, 99.9)) if white is None else white
    grid = corners.reshape(rows, cols, 2).astype(float)
    row_fits = []
    for j in range(rows):
        line = grid[j]
        row_fits.append(_fit_curve(_line_points(image, white, line, half_width), line.mean(axis=0), line[-1] - line[0]))
    col_fits = []
    for i in range(cols):
        line = grid[:, i]
        col_fits.append(_fit_curve(_line_points(image, white, line, half_width), line.mean(axis=0), line[-1] - line[0]))
    out = grid.copy()
    for j in range(rows):
        for i in range(cols):
            out[j, i] = _crossing(grid[j, i].copy(), [row_fits[j], col_fits[i]])
    return out.reshape(-1, 2)
