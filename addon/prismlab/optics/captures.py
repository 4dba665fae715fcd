"""Captures of a calibration board: the board's poses before the camera, and the exact image of every
corner through the prism (the truth a calibration is judged by).

The captures are the ``[captures]`` section a board part (``prismlab.optics.boards``) reads beside its
own; ``poses(scene)`` draws them (once per scene).
A pose is OpenCV's: ``rvec``, ``tvec_mm`` take board-frame points (``prismlab.optics.boards``) into the
OpenCV camera frame (x right, y down, z forward), P_cam = R P_board + t.  The prism (and the camera) stay
fixed; only the board moves.  The image of a board point is the sensor point whose ray -- from the lens
centre through both faces of the prism (``trace._forward``) -- meets the board's plane at that point:
Newton's method on the forward trace, converged to 1e-9 px; ``forward_miss_px`` is the independent check
(trace the solved pixel forward, intersect the plane, measure the miss in pixels).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..scene.errors import SpecError
from ..scene.frames import frame_extent_px, px_to_sensor_mm, sensor_mm_to_px
from ..scene.model import Scene
from . import derived, trace

MAX_CAPTURES = 200
MAX_CAPTURE_PIXELS = 1 << 29  # count x W x H of one render: 200 captures of 2.7 Mpx
MAX_PLACEMENT_ATTEMPTS = 2000  # random poses tried per capture before the ranges are refused
OUTLINE_SAMPLES = 16  # points per edge of the board's outline checked against the frame
_FLIP = np.array([1.0, -1.0, -1.0])  # OpenCV camera frame <-> scene frame (its own inverse)


@dataclass(frozen=True)
class Pose:
    """One capture's board pose in OpenCV's camera frame."""

    rvec: tuple[float, float, float]
    tvec_mm: tuple[float, float, float]

    def rotation(self) -> np.ndarray:
        import cv2

        return cv2.Rodrigues(np.asarray(self.rvec, float).reshape(3, 1))[0]


@dataclass(frozen=True)
class Captures:
    """``[captures]``: ``count`` random poses drawn with ``seed`` from the ranges, or explicit ``poses``.

    Ranges (lo, hi): ``distance_mm`` of the board's centre along the axis (OpenCV z), ``tilt_deg`` of its
    normal from the axis (about a random in-plane axis), ``roll_deg`` about its normal.  ``in_frame``: the
    whole board, margin included, at least ``margin_px`` inside the frame in every capture.
    """

    count: int
    seed: int = 0
    distance_mm: tuple[float, float] = (300.0, 500.0)
    tilt_deg: tuple[float, float] = (0.0, 30.0)
    roll_deg: tuple[float, float] = (-15.0, 15.0)
    in_frame: bool = True
    margin_px: float = 8.0
    poses: tuple[Pose, ...] = ()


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


# --------------------------------------------------------------------------- the exact image of board points


def _rays_opencv(scene: Scene, sensor_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rays (origin, unit direction) in OpenCV's camera frame that leave the camera for sensor points (N, 2) mm."""
    origin, d = trace._forward(scene, "after", sensor_mm)
    return origin * _FLIP, d * _FLIP


def _board_hits(scene: Scene, sensor_mm: np.ndarray, rot: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Where the rays of sensor points (N, 2) meet the board's plane, in the board frame (N, 2) mm."""
    o, d = _rays_opencv(scene, sensor_mm)
    ob, db = (o - t) @ rot, d @ rot  # R^T (o - t), R^T d, row-wise
    lam = -ob[:, 2:3] / db[:, 2:3]
    return ob[:, :2] + lam * db[:, :2]


def board_points_px(scene: Scene, points_mm: np.ndarray, pose: Pose) -> np.ndarray:
    """Exact OpenCV pixel images (N, 2) of board points (N, 2 or 3; z = 0) in ``pose``.

    Newton's method on the forward trace, every point its own problem, to 1e-9 px; the start is the
    pinhole image.  ``TraceError`` if a ray reflects totally or the solve does not converge.
    """
    xy = np.asarray(points_mm, float)[:, :2]
    rot, t = pose.rotation(), np.asarray(pose.tvec_mm, float)
    cam = np.column_stack([xy, np.zeros(len(xy))]) @ rot.T + t
    v = scene.image_distance_mm
    s = np.column_stack([v * cam[:, 0] / cam[:, 2], -v * cam[:, 1] / cam[:, 2]])  # sensor mm, +Y up
    h = 1e-4
    tol_mm = trace.NEWTON_TOLERANCE_PX * scene.camera.pixel_pitch_mm
    dx, dy = np.array([h, 0.0]), np.array([0.0, h])
    active = np.ones(len(xy), bool)
    for _ in range(60):
        rows = np.flatnonzero(active)
        if len(rows) == 0:
            break
        sr = s[rows]
        # the points and their central-difference neighbours traced in one call, each ray its own: the same
        # numbers as five calls, except for a single point (numpy multiplies one row by another kernel)
        probes = (sr, sr + dx, sr - dx, sr + dy, sr - dy)
        hits = (np.concatenate([_board_hits(scene, q, rot, t) for q in probes]) if len(rows) == 1
                else _board_hits(scene, np.concatenate(probes), rot, t))
        b0, bxp, bxm, byp, bym = hits.reshape(5, len(rows), 2)
        f = b0 - xy[rows]
        jx = (bxp - bxm) / (2 * h)
        jy = (byp - bym) / (2 * h)
        det = jx[:, 0] * jy[:, 1] - jy[:, 0] * jx[:, 1]
        step = np.column_stack([(jy[:, 1] * f[:, 0] - jy[:, 0] * f[:, 1]) / det,
                                (-jx[:, 1] * f[:, 0] + jx[:, 0] * f[:, 1]) / det])
        s[rows] = sr - step
        if not np.all(np.isfinite(s[rows])):
            raise trace.TraceError("a ray to the board reflects totally or misses the prism")
        active[rows] = np.max(np.abs(step), axis=1) >= tol_mm
    if np.any(active):
        raise trace.TraceError("the inverse trace did not converge")
    x, y = sensor_mm_to_px(scene, s[:, 0], s[:, 1])
    return np.column_stack([x, y])


def forward_miss_px(scene: Scene, px: np.ndarray, points_mm: np.ndarray, pose: Pose) -> np.ndarray:
    """The independent check of ``board_points_px``: trace each pixel forward, intersect the board's plane and
    express the miss from its board point in pixels (through the local derivative of the forward trace)."""
    rot, t = pose.rotation(), np.asarray(pose.tvec_mm, float)
    xy = np.asarray(points_mm, float)[:, :2]
    sx, sy = px_to_sensor_mm(scene, px[:, 0], px[:, 1])
    s = np.column_stack([sx, sy])
    p = scene.camera.pixel_pitch_mm
    # board mm per pixel: d(board)/d(px) by central differences of one pixel (all five traced in one call,
    # as in board_points_px)
    probes = (s, s + [p / 2, 0], s - [p / 2, 0], s - [0, p / 2], s + [0, p / 2])
    hits = (np.concatenate([_board_hits(scene, q, rot, t) for q in probes]) if len(s) == 1
            else _board_hits(scene, np.concatenate(probes), rot, t))
    b0, bxp, bxm, byp, bym = hits.reshape(5, len(s), 2)
    miss = b0 - xy
    jx = bxp - bxm
    jy = byp - bym
    det = jx[:, 0] * jy[:, 1] - jy[:, 0] * jx[:, 1]
    ex = (jy[:, 1] * miss[:, 0] - jy[:, 0] * miss[:, 1]) / det
    ey = (-jx[:, 1] * miss[:, 0] + jx[:, 0] * miss[:, 1]) / det
    return np.hypot(ex, ey)


def pinhole_points_px(scene: Scene, points_mm: np.ndarray, pose: Pose) -> np.ndarray:
    """The pinhole images (no prism) of board points (N, 2 or 3): the starting guess, and the quick check."""
    xy = np.asarray(points_mm, float)[:, :2]
    cam = np.column_stack([xy, np.zeros(len(xy))]) @ pose.rotation().T + np.asarray(pose.tvec_mm, float)
    (fx, _, cx), (_, fy, cy), _ = scene.camera_matrix
    return np.column_stack([fx * cam[:, 0] / cam[:, 2] + cx, fy * cam[:, 1] / cam[:, 2] + cy])


# --------------------------------------------------------------------------- poses


def _outline_samples(outline: np.ndarray, n: int = OUTLINE_SAMPLES) -> np.ndarray:
    """Points along a closed polygon (K, 2): ``n`` per edge."""
    a, b = outline, np.roll(outline, -1, axis=0)
    f = np.arange(n)[:, None, None] / n
    return (a[None] + f * (b - a)[None]).reshape(-1, 2)


def in_frame(scene: Scene, px: np.ndarray, margin_px: float) -> bool:
    (x0, x1), (y0, y1) = frame_extent_px(*scene.camera.resolution_px)
    return bool(np.all(px[:, 0] >= x0 + margin_px) and np.all(px[:, 0] <= x1 - margin_px)
                and np.all(px[:, 1] >= y0 + margin_px) and np.all(px[:, 1] <= y1 - margin_px))


def prism_far_mm(scene: Scene) -> float:
    """How far from the lens the prism reaches (0 without one): every board point must lie beyond."""
    prism = scene.prism
    if prism is None:
        return 0.0
    aperture = derived.prism_aperture_radius_mm(scene)
    return prism.distance_mm + prism.axial_thickness_mm + aperture * math.tan(prism.apex_rad)


def check_pose(scene: Scene, board, captures: Captures, pose: Pose, far_mm: float | None = None) -> str:
    """'' if the pose is usable, else why not: the board behind the prism, facing away, or out of frame
    (``far_mm``: ``prism_far_mm(scene)`` if already known)."""
    rot, t = pose.rotation(), np.asarray(pose.tvec_mm, float)
    outline = _outline_samples(board.outline_mm())
    cam = np.column_stack([outline, np.zeros(len(outline))]) @ rot.T + t
    if cam[:, 2].min() <= (prism_far_mm(scene) if far_mm is None else far_mm) + 1.0:
        return f"the board comes within {cam[:, 2].min():.1f} mm of the lens, not beyond the prism"
    normal = rot[:, 2]
    if not normal @ (rot @ board.centre_mm() + t) > 0:
        return "the board faces away from the camera"
    if captures.in_frame:
        slack = 10.0 + (2.0 * scene.focal_length_px * math.tan(scene.prism.axial_deviation_rad)
                        if scene.prism is not None else 0.0)
        if not in_frame(scene, pinhole_points_px(scene, outline, pose), captures.margin_px - slack):
            return "the board falls outside the frame"
        if not in_frame(scene, board_points_px(scene, outline, pose), captures.margin_px):
            return "the board falls outside the frame"
    return ""


def sample_poses(scene: Scene, board, captures: Captures, source: str = "") -> tuple[Pose, ...]:
    """The captures' poses: the explicit ones (each checked), or ``count`` drawn from the ranges with ``seed``.

    A draw: distance, tilt, tilt azimuth (uniform 0-360 deg), roll, and the board centre's direction
    uniform over the frame; a draw that puts the board out of frame (or behind the prism) is drawn again,
    at most MAX_PLACEMENT_ATTEMPTS times per capture, else ``SpecError`` naming ``captures``.
    """
    if captures.poses:
        for k, pose in enumerate(captures.poses):
            why = check_pose(scene, board, captures, pose)
            if why:
                raise SpecError(source, f"captures.poses[{k}]", why)
        return captures.poses
    try:
        far = prism_far_mm(scene)  # the scene's, once (a trace of the frame's rays), not once per draw
    except trace.TraceError:
        far = None  # then each draw's check raises it, as it would
    rng = np.random.default_rng(captures.seed)
    w, h = scene.camera.resolution_px
    (fx, _, cx), (_, fy, cy), _ = scene.camera_matrix
    half_u, half_v = (w / 2.0) / fx, (h / 2.0) / fy
    poses = []
    for k in range(captures.count):
        for _ in range(MAX_PLACEMENT_ATTEMPTS):
            d = rng.uniform(*captures.distance_mm)
            tilt = rng.uniform(*captures.tilt_deg)
            azimuth = rng.uniform(0.0, 360.0)
            roll = rng.uniform(*captures.roll_deg)
            u, v = rng.uniform(-half_u, half_u), rng.uniform(-half_v, half_v)
            rot = board_rotation(tilt, azimuth, roll)
            t = d * np.array([u, v, 1.0]) - rot @ board.centre_mm()
            import cv2

            rvec = cv2.Rodrigues(rot)[0].ravel()
            pose = Pose(tuple(map(float, rvec)), tuple(map(float, t)))
            try:
                if not check_pose(scene, board, captures, pose, far):
                    poses.append(pose)
                    break
            except trace.TraceError:
                continue
        else:
            raise SpecError(source, "captures", f"capture {k}: no pose in {MAX_PLACEMENT_ATTEMPTS} draws puts the "
                            "whole board in the frame; widen distance_mm, narrow tilt_deg or use a smaller board")
    return tuple(poses)


@functools.lru_cache(maxsize=16)
def poses(scene: Scene) -> tuple[Pose, ...]:
    """The poses of a board scene's captures (``scene.target``: a board with its ``captures``), drawn once per
    scene (``sample_poses``); ``SpecError`` naming ``captures`` when they cannot be."""
    try:
        return sample_poses(scene, scene.target, scene.target.captures, scene.source)
    except trace.TraceError as exc:
        raise SpecError(scene.source, "captures", f"a capture cannot be traced ({exc})") from None


# --------------------------------------------------------------------------- the [captures] section


def _range(t, key: str, default: tuple[float, float], lo: float, hi: float) -> tuple[float, float]:
    value = t.raw(key, list(default))
    if (not isinstance(value, list) or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
        raise t.error(key, f"must be [lo, hi], two numbers, got {value!r}")
    a, b = (float(v) for v in value)
    if not (math.isfinite(a) and math.isfinite(b) and lo <= a <= b <= hi):
        raise t.error(key, f"must satisfy {lo:g} <= lo <= hi <= {hi:g}, got {value!r}")
    return (a, b)


def _vector(t, key: str, value) -> tuple[float, float, float]:
    if (not isinstance(value, list) or len(value) != 3
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)
            or not all(math.isfinite(float(v)) and abs(float(v)) < 1e6 for v in value)):
        raise t.error(key, f"must be three finite numbers, got {value!r}")
    return tuple(float(v) for v in value)


def parse_captures(t) -> Captures:
    """``[captures]`` (a ``spec.SectionReader``): a count, a seed and ranges, or ``poses`` (a list of
    ``{ rvec = [..], tvec_mm = [..] }``), bounded."""
    poses_raw = t.raw("poses", None)
    in_frame_ = t.boolean("in_frame", True)
    margin = t.number("margin_px", 8.0)
    if not 0.0 <= margin <= 1e4:
        raise t.error("margin_px", f"must be in [0, 10000], got {margin:g}")
    if poses_raw is not None:
        if any(t.has(k) for k in ("count", "seed", "distance_mm", "tilt_deg", "roll_deg")):
            raise t.error("poses", "give either poses or count with its ranges, not both")
        if not isinstance(poses_raw, list) or not 1 <= len(poses_raw) <= MAX_CAPTURES:
            raise t.error("poses", f"must be a list of 1 to {MAX_CAPTURES} poses")
        poses = []
        for k, item in enumerate(poses_raw):
            key = f"poses[{k}]"
            if not isinstance(item, dict) or set(item) != {"rvec", "tvec_mm"}:
                raise t.error(key, "must be { rvec = [rx, ry, rz], tvec_mm = [x, y, z] }")
            poses.append(Pose(_vector(t, key + ".rvec", item["rvec"]), _vector(t, key + ".tvec_mm", item["tvec_mm"])))
        t.finish()
        return Captures(len(poses), in_frame=in_frame_, margin_px=margin, poses=tuple(poses))
    count = t.integer("count", required=True)
    if not 1 <= count <= MAX_CAPTURES:
        raise t.error("count", f"must be in [1, {MAX_CAPTURES}], got {count}")
    seed = t.integer("seed", 0)
    if not 0 <= seed < 2**63:
        raise t.error("seed", f"must be in [0, 2^63), got {seed}")
    distance = _range(t, "distance_mm", Captures.distance_mm, 1e-3, 1e6)
    if not distance[0] > 0:
        raise t.error("distance_mm", "must be > 0")
    tilt = _range(t, "tilt_deg", Captures.tilt_deg, 0.0, 80.0)
    roll = _range(t, "roll_deg", Captures.roll_deg, -180.0, 180.0)
    t.finish()
    return Captures(count, seed, distance, tilt, roll, in_frame_, margin)


def captures_section(captures: Captures, explicit: tuple[Pose, ...] | None = None) -> dict[str, Any]:
    """``[captures]`` resolved, every default filled in (``parse_captures`` reads it back); with ``explicit``:
    those poses instead of the count and the ranges."""
    if explicit is None and captures.poses:
        explicit = captures.poses
    if explicit is not None:
        return {"in_frame": captures.in_frame, "margin_px": captures.margin_px,
                "poses": [{"rvec": list(p.rvec), "tvec_mm": list(p.tvec_mm)} for p in explicit]}
    return {"count": captures.count, "seed": captures.seed, "distance_mm": list(captures.distance_mm),
            "tilt_deg": list(captures.tilt_deg), "roll_deg": list(captures.roll_deg),
            "in_frame": captures.in_frame, "margin_px": captures.margin_px}


def feature_truth_px(scene: Scene, board, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """The exact image (N, 2) px of each feature and the forward check's worst miss (N,) px: the point itself (a
    chessboard's corner), or for an area feature (a circle) the area centroid of its exact image, its outline
    traced at 256 points (each point checked)."""
    from .polygons import polygon_centroid

    outlines = board.feature_outlines_mm()
    points = board.object_points()
    if outlines is None:
        px = board_points_px(scene, points, pose)
        return px, forward_miss_px(scene, px, points, pose)
    n = len(outlines[0])
    ring = np.concatenate(outlines)
    traced = board_points_px(scene, ring, pose)
    miss = forward_miss_px(scene, traced, ring, pose).reshape(-1, n).max(axis=1)
    return np.array([polygon_centroid(traced[k * n:(k + 1) * n]) for k in range(len(outlines))]), miss


def capture_truth(scene: Scene) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per capture of a board scene: (object points (N, 3) mm, exact image (N, 2) px, forward-trace miss (N,) px)."""
    board = scene.target
    points = board.object_points()
    return [(points, *feature_truth_px(scene, board, pose)) for pose in poses(scene)]
