"""What the region render of a board's capture needs from the truth: the pixels near the exact image of an edge
(``edge_pixels``, rendered with every sample) and the pixels wholly on a white square or disc (``white_pixels``),
from the exact images of a pose (``optics.captures``).  OpenCV pixels."""
from __future__ import annotations

import numpy as np

from ..scene.frames import px_to_sensor_mm
from ..scene.model import Scene
from .captures import Pose, _board_hits, board_points_px, pinhole_points_px
from .render_plan import mark_pixels

EDGE_TOLERANCE_PX = 0.01  # a pixel whose square comes this near an edge's exact image is rendered
_EDGE_SAMPLE_PX = 4.0  # exact points along each edge's image this far apart, joined by chords
_EDGE_STEP_PX = 0.02  # the chords walked at this step when marking pixels


def edge_pixels(scene: Scene, board, pose: Pose) -> np.ndarray:
    """(H, W) bool: the pixels whose square comes within EDGE_TOLERANCE_PX of the exact image of one of the
    board's edges (``board.edges_mm()``: straight segments, or polylines such as circles).  Every other pixel lies wholly on one square (or off the
    board): every sample of it sees one radiance.  The images are traced exactly every 4 px and joined by
    chords (a chord departs from the curved image by far less than 1e-4 px there), walked every 0.02 px;
    a pixel is marked when a point lies within the tolerance plus the chord step of its square."""
    w, h = scene.camera.resolution_px
    mask = np.zeros((h, w), bool)
    lines = board.edges_mm()
    straight = [k for k, line in enumerate(lines) if len(line) == 2]
    if straight:  # a straight edge: exact points every _EDGE_SAMPLE_PX along it
        ends = pinhole_points_px(scene, np.concatenate([lines[k] for k in straight]), pose).reshape(-1, 2, 2)
        dense = _along(np.stack([lines[k] for k in straight]), ends)
        for k, points in zip(straight, dense):
            lines[k] = points
    traced = board_points_px(scene, np.concatenate(lines), pose)  # every point at once, each its own solve
    mark_pixels(mask, _chords(traced, np.array([len(line) for line in lines])), EDGE_TOLERANCE_PX + _EDGE_STEP_PX)
    return mask


def _along(segments_mm: np.ndarray, ends_px: np.ndarray) -> list[np.ndarray]:
    """Each straight edge (S, 2, 2) mm as points every _EDGE_SAMPLE_PX or less of its image (ends ``ends_px``),
    ends included (``np.linspace``'s values: i / (n - 1), the last 1)."""
    n = np.maximum(2, np.ceil(np.hypot(*(ends_px[:, 1] - ends_px[:, 0]).T) / _EDGE_SAMPLE_PX).astype(int) + 1)
    first = np.repeat(np.cumsum(n) - n, n)
    i = np.arange(n.sum()) - first
    f = i * np.repeat(1.0 / (n - 1), n)
    f[np.cumsum(n) - 1] = 1.0
    a, b = np.repeat(segments_mm[:, 0], n, axis=0), np.repeat(segments_mm[:, 1], n, axis=0)
    return np.split(a + f[:, None] * (b - a), np.cumsum(n)[:-1])


def _chords(points_px: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """The points (N, 2) of polylines of ``lengths`` points each, joined by chords walked every _EDGE_STEP_PX
    or less: each chord's start and the points between, and each polyline's last point."""
    last = np.cumsum(lengths) - 1
    joined = np.ones(len(points_px) - 1, bool)  # a point and the next: of one polyline
    joined[last[:-1]] = False
    start, step = points_px[:-1][joined], (points_px[1:] - points_px[:-1])[joined]
    pieces = np.maximum(1, np.ceil(np.hypot(*step.T) / _EDGE_STEP_PX).astype(int))
    t = (np.arange(pieces.sum()) - np.repeat(np.cumsum(pieces) - pieces, pieces)) / np.repeat(pieces, pieces)
    walked = np.repeat(start, pieces, axis=0) + np.repeat(step, pieces, axis=0) * t[:, None]
    return np.concatenate([walked, points_px[last]])


def _rectangle_points_mm(x0: float, y0: float, x1: float, y1: float, points_per_edge: int) -> np.ndarray:
    """(4 points_per_edge, 2) board-frame points along the rectangle [x0, x1] x [y0, y1]'s edges, in order."""
    f = np.arange(points_per_edge) / points_per_edge
    return np.concatenate([np.column_stack([x0 + f * (x1 - x0), np.full_like(f, y0)]),
                           np.column_stack([np.full_like(f, x1), y0 + f * (y1 - y0)]),
                           np.column_stack([x1 - f * (x1 - x0), np.full_like(f, y1)]),
                           np.column_stack([np.full_like(f, x0), y1 - f * (y1 - y0)])])


def rectangle_outline_px(scene: Scene, pose: Pose, x0: float, y0: float, x1: float, y1: float,
                         points_per_edge: int = 16) -> np.ndarray:
    """The exact image (K, 2) px of the board-frame rectangle [x0, x1] x [y0, y1]: ``points_per_edge`` traced
    points along each edge, in order."""
    return board_points_px(scene, _rectangle_points_mm(x0, y0, x1, y1, points_per_edge), pose)


def white_regions_px(scene: Scene, board, pose: Pose, points_per_edge: int = 16) -> tuple[np.ndarray, list[np.ndarray]]:
    """The exact images of the board's outline (margin included) and of each of its black rectangles, each as
    ``rectangle_outline_px``'s: every distinct point traced in one solve (each point its own problem)."""
    rectangles = [board.extent_mm(), *board.black_rectangles_mm()]
    points = np.concatenate([_rectangle_points_mm(*r, points_per_edge) for r in rectangles])
    distinct, back = np.unique(points, axis=0, return_inverse=True)
    traced = board_points_px(scene, distinct, pose)[back.ravel()].reshape(len(rectangles), -1, 2)
    return traced[0], list(traced[1:])


def white_pixels(scene: Scene, board, pose: Pose) -> np.ndarray:
    """(H, W) bool: the pixels whose centre's ray (the exact forward trace) meets a white part of the board."""
    w, h = scene.camera.resolution_px
    gx, gy = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    sx, sy = px_to_sensor_mm(scene, gx.ravel(), gy.ravel())
    with np.errstate(all="ignore"):
        hits = _board_hits(scene, np.column_stack([sx, sy]), pose.rotation(), np.asarray(pose.tvec_mm, float))
    return board.colour_at(hits).reshape(h, w).astype(bool)
