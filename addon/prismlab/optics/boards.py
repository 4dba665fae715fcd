"""Calibration boards: what every board kind (a target part: ``chessboard``, ``circles``, ``charuco``) shares.

Board frame (mm): origin at the first inner corner (ChArUco: its first corner; circles: the first
circle's centre), x along the columns, y along the rows, z = 0 the board's plane, +z away from the
camera that sees its lit face.  Object points are exactly what ``cv2.calibrateCamera`` takes, in the order
its detector gives them (each kind's module).

A board is self-luminous white on black, like Washer's backlit plate: its mesh (``mesh``) is planar, its
faces white (material 0, emitting) or black (material 1, not emitting), every edge a straight line (or a
circle's 256-gon) of the exact pattern, so a pixel's coverage -- and the truth -- are exact.

A board moves (``MOVES``): it is photographed from the poses of the ``[captures]`` section it reads beside
its own ``[board]`` (``prismlab.optics.captures``), each capture an image of its own; the camera (focused at
infinity, v = f: ``AT_INFINITY``, no ``[camera] reduction``) and the optics stay put.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..scene.errors import SpecError
from ..scene.parts import TargetPart
from ..scene.schema import section_schema
from .captures import MAX_CAPTURE_PIXELS, Captures, captures_section, parse_captures, poses

WHITE, BLACK = 0, 1  # material indices of a board's mesh
MAX_BOARD_CORNERS = 2500  # inner corners (or circles) of one board: bounds the truth and the detection
MAX_BOARD_SIDE = 100  # squares (or circles) along one side


@dataclass(frozen=True)
class Board(TargetPart):
    """A calibration board: ``[board] kind = "..."`` and ``[captures]``.  A kind (a frozen dataclass adding
    its lengths ``LENGTHS`` and its margin ``MARGIN`` to ``cols``, ``rows`` and ``captures``) gives
    ``object_points``, ``extent_mm``, ``mesh``, ``edges_mm`` (its mesh's edges, for the region render),
    ``colour_at`` (1 on white) and, for features with area, ``feature_outlines_mm``."""

    SECTION: ClassVar[str] = "board"
    SHARED_SECTION: ClassVar[bool] = True
    COMPANIONS: ClassVar[tuple[str, ...]] = ("captures",)
    MOVES: ClassVar[bool] = True
    AT_INFINITY: ClassVar[bool] = True  # v = f: the pinhole's distance is the focal length
    SIZE_KEY: ClassVar[str] = "board"
    PARTIAL: ClassVar[bool] = False  # True: its detector may give any subset of the features, each with its id
    OBJECT_POINTS: ClassVar[str] = ""  # how the object points are laid out, as captures.json states it
    LENGTHS: ClassVar[tuple[str, ...]] = ()  # its [board] lengths, each in (0, 10000] mm, required
    # its margin's key, default, upper bound and unit (the lower bound 0), read after its own keys
    MARGIN: ClassVar[tuple[str, float, float, str]] = ("margin_squares", 1.0, 10.0, "")

    cols: int
    rows: int
    captures: Captures | None = field(default=None, kw_only=True)

    @property
    def kind(self) -> str:
        return self.KIND

    @property
    def pattern_size(self) -> tuple[int, int]:
        """OpenCV's ``patternSize`` (points per row, points per column)."""
        return (self.cols, self.rows)

    def labels(self) -> list[str]:
        """Each object point's id: its index in ``object_points``."""
        return [str(k) for k in range(len(self.object_points()))]

    def outline_mm(self) -> np.ndarray:
        """The board's outer edge (4, 2), margin included: what must lie wholly in the frame."""
        x0, y0, x1, y1 = self.extent_mm()
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)

    def centre_mm(self) -> np.ndarray:
        """The board's centre (3,) in its frame."""
        x0, y0, x1, y1 = self.extent_mm()
        return np.array([(x0 + x1) / 2.0, (y0 + y1) / 2.0, 0.0])

    @property
    def symmetric(self) -> bool:
        """Whether the board turned half round looks the same, so that a detector cannot tell its first
        feature from its last (then a detection is scored in the better of the two orders)."""
        return (self.cols + self.rows) % 2 == 0

    def feature_outlines_mm(self, n: int = 256) -> list[np.ndarray] | None:
        """Each feature's outline (n, 2) in the board frame; None for point features (corners)."""
        return None

    # ------------------------------------------------------------------ the target part

    def features(self, scene) -> tuple:
        """None in the scene's own frame: the board's features are each capture's (``optics.captures``)."""
        return ()

    def check(self, scene) -> None:
        """The camera untipped, the captures' pixels bounded, every pose drawn (``captures.poses``)."""
        if scene.camera.tip_deg:
            raise SpecError(scene.source, "camera.tip_deg", "must be 0 with [board]: the poses are in the camera's frame")
        w, h = scene.camera.resolution_px
        count = self.captures.count
        if count * w * h > MAX_CAPTURE_PIXELS:
            raise SpecError(scene.source, "captures.count", f"{count} captures of {w}x{h} px are "
                            f"{count * w * h} px; at most {MAX_CAPTURE_PIXELS} are rendered")
        poses(scene)

    @classmethod
    def companion_schema(cls, name: str) -> dict:
        """``[captures]``'s JSON Schema (``prismlab schema scene``): explicit ``poses`` or ``count`` with its
        ranges, not both."""
        out = section_schema(Captures, required=())
        ranges = ("count", "seed", "distance_mm", "tilt_deg", "roll_deg")
        out["oneOf"] = [{"required": ["poses"], "not": {"anyOf": [{"required": [k]} for k in ranges]}},
                        {"required": ["count"], "not": {"required": ["poses"]}}]
        return out

    def companion_sections(self) -> dict:
        return {"captures": captures_section(self.captures)}

    @classmethod
    def from_section(cls, t, captures=None) -> "Board":
        """``[board]``: ``cols`` and ``rows`` (bounded), the kind's own keys (``keys``), then ``[captures]``."""
        cols, rows = t.integer("cols", required=True), t.integer("rows", required=True)
        for key, value in (("cols", cols), ("rows", rows)):
            if not 2 <= value <= MAX_BOARD_SIDE:
                raise t.error(key, f"must be in [2, {MAX_BOARD_SIDE}], got {value}")
        if cols * rows > MAX_BOARD_CORNERS:
            raise t.error("cols", f"cols x rows must be at most {MAX_BOARD_CORNERS}, got {cols * rows}")
        keys = cls.keys(t, cols, rows)
        t.finish()
        return cls(cols, rows, **keys, captures=parse_captures(captures) if captures is not None else None)

    @classmethod
    def keys(cls, t, cols: int, rows: int) -> dict:
        """The kind's own keys of its ``[board]`` section, bounded (``SectionReader`` ``t``): its ``LENGTHS``,
        what ``more_keys`` reads and checks, then its ``MARGIN``."""
        out = {key: cls.length(t, key) for key in cls.LENGTHS}
        out.update(cls.more_keys(t, out, cols, rows))
        key, default, top, unit = cls.MARGIN
        margin = t.number(key, default)
        if not 0.0 <= margin <= top:
            raise t.error(key, f"must be in [0, {top:g}]{unit}, got {margin:g}")
        return {**out, key: margin}

    @classmethod
    def more_keys(cls, t, lengths: dict, cols: int, rows: int) -> dict:
        """Keys beyond the lengths and the margin, and the checks between them (none by default)."""
        return {}

    @staticmethod
    def length(t, key: str, default: float | None = None) -> float:
        """A length of a ``[board]`` section in (0, 10000] mm."""
        value = t.number(key, default, required=default is None)
        if not 0.0 < value <= 1e4:
            raise t.error(key, f"must be in (0, 10000] mm, got {value:g}")
        return value

def board_to_camera(points_mm: np.ndarray, rvec, tvec_mm) -> np.ndarray:
    """Board-frame points (N, 3) -> OpenCV camera frame (x right, y down, z forward): R p + t."""
    import cv2

    rot, _ = cv2.Rodrigues(np.asarray(rvec, float).reshape(3, 1))
    return np.asarray(points_mm, float) @ rot.T + np.asarray(tvec_mm, float).reshape(1, 3)


def grid_lines_mm(board) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every straight edge of a grid mesh (the chessboard's, ChArUco's squares) as a segment (start (2,), end
    (2,)) in the board frame: the lines between squares, between the pattern and the margin, the outer edge."""
    verts, _, _ = board.mesh()
    xs, ys = np.unique(verts[:, 0]), np.unique(verts[:, 1])
    lines = [(np.array([x, ys[0]]), np.array([x, ys[-1]])) for x in xs]
    lines += [(np.array([xs[0], y]), np.array([xs[-1], y])) for y in ys]
    return lines


__all__ = ["BLACK", "Board", "MAX_BOARD_CORNERS", "MAX_BOARD_SIDE", "WHITE", "board_to_camera", "grid_lines_mm"]
