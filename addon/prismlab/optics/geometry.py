"""Pure geometry of a scene, without Blender: the plate and prism meshes (mm) and the region windows (px).

``prismlab.blender.scene`` turns the meshes into Blender objects (its docstring describes them);
``prismlab.blender.render`` renders the windows.  Pixel coordinates follow OpenCV (``prismlab.scene.frames``).
"""
from __future__ import annotations

import functools
import math

import numpy as np

from ..scene.frames import pixel_index, px_to_sensor_mm
from . import trace
from .polygons import minimax_segments, minimax_vertex_radius, polygon_area
from ..scene.model import Scene
from ..scene.errors import SpecError

# Largest departure of a hole's polygon from its circle in the image, px.
HOLE_OUTLINE_TOLERANCE_PX = 0.001
PRISM_SEGMENTS = 256
# A window holds every pixel that a target's exact image outline, grown by this much, touches: the hole
# polygon departs from the traced circle by <= 0.001 px, Blender's float32 geometry by less; the plate
# outside is exactly 0.
REGION_TOLERANCE_PX = 0.01
# pixel_windows starts from at most this many windows (bounding boxes of square tiles when there are more pixels)
MAX_START_WINDOWS = 400


def hole_segments(scene: Scene) -> int:
    """Polygon segments N of each hole: ``render.hole_segments``, or the fewest (a multiple of 4)
    keeping the outline within HOLE_OUTLINE_TOLERANCE_PX of the circle in the image.

    Departure of the minimax N-gon: r tan^2(pi/2N), r the hole image's radius in
    pixels.  A pinhole images the plate (parallel to the sensor) without
    stretch, r = (d/2)(v/u)/p; the prism and the tipping stretch an image, and
    r is taken 1/cos^2(beta_max) larger to cover that (fig6's largest stretch
    through the 5-dioptre prism is 1.25, the margin 1.72).
    """
    if scene.render.hole_segments:
        return scene.render.hole_segments
    plate = scene.plate
    beta_max = max(math.radians(t.beta_deg) for t in scene.targets())
    r_px = (plate.hole_diameter_mm / 2.0) * scene.image_distance_mm / (
        scene.object_distance_mm * scene.camera.pixel_pitch_mm * math.cos(beta_max) ** 2
    )
    n = minimax_segments(r_px, HOLE_OUTLINE_TOLERANCE_PX)
    return max(16, 4 * math.ceil(n / 4.0))


def _field_half_angle(scene: Scene) -> float:
    """Generous bound (rad) on the angle from the axis of any ray of the frame, in any exposure."""
    w, h = scene.camera.resolution_px
    half_diagonal = 0.5 * scene.camera.sensor_mm * math.hypot(1.0, h / w)
    angle = math.atan(half_diagonal / scene.image_distance_mm) + math.radians(scene.camera.tip_deg)
    if scene.prism is not None:
        angle += 2.0 * scene.prism.axial_deviation_rad
    return min(angle + math.radians(2.0), math.radians(85.0))


def plate_half_size_mm(scene: Scene) -> float:
    """Half side L of the square plate: covers the whole frame with margin."""
    plate = scene.plate
    diamond = math.sqrt(2.0) * (plate.holes_per_semidiagonal + 0.5) * plate.pitch_mm
    depth = scene.object_distance_mm + plate.thickness_mm
    return max(diamond + plate.pitch_mm, 1.5 * depth * math.tan(_field_half_angle(scene)))


def _oriented(face: list[int], xy: np.ndarray) -> list[int]:
    """``face`` wound counter-clockwise seen from +Z (its normal toward the camera)."""
    area = polygon_area(xy[face])
    if abs(area) < 1e-12:
        raise ValueError("degenerate plate face")
    return face if area > 0 else face[::-1]


def plate_geometry(scene: Scene) -> tuple[np.ndarray, list[list[int]], list[np.ndarray]]:
    """The plate's front sheet in X-Y (mm): (vertices (V, 2), faces, hole rings as vertex-index arrays).

    Cells are squares of side p in the diagonal frame (s along IV, t along I):
    x = (s - t)/sqrt 2, y = (s + t)/sqrt 2.  Hole k of IV is cell (k, 0), of I
    cell (0, k), of III cell (-k, 0), of II cell (0, -k).
    """
    plate = scene.plate
    p = plate.pitch_mm
    n = plate.holes_per_semidiagonal
    segments = hole_segments(scene)
    r = plate.hole_diameter_mm / 2.0
    r_vertex = minimax_vertex_radius(r, segments)
    if r_vertex >= 0.5 * p * (1.0 - 1e-6):
        raise SpecError(scene.source, "plate.hole_diameter_mm",
                        f"a hole of {plate.hole_diameter_mm:g} mm leaves no plate between holes {p:g} mm apart")
    holes = set()
    for target in scene.targets():
        x, y, _ = target.position_mm
        holes.add((round((x + y) / math.sqrt(2.0) / p), round((y - x) / math.sqrt(2.0) / p)))
    # Cells (i, j), i outer and j inner from -n to n, each in turn adds the grid nodes it is the first to
    # use -- (i + 1, j + 1) always, (i, j + 1) on the first row i = -n, (i, j) at the first cell, (i + 1, j)
    # on the first column j = -n, in that order -- and then, if it holds a hole, the hole's ring.
    side = 2 * n + 1
    ci, cj = (g.ravel() for g in np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), indexing="ij"))
    is_hole = np.array([(i, j) in holes for i, j in zip(ci.tolist(), cj.tolist())], bool) if holes else \
        np.zeros(side * side, bool)
    first_row, first_col = ci == -n, cj == -n
    new_c0 = np.ones(side * side, np.int64)
    new_c1, new_c2, new_c3 = first_row.astype(np.int64), (first_row & first_col).astype(np.int64), first_col.astype(np.int64)
    added = new_c0 + new_c1 + new_c2 + new_c3 + segments * is_hole
    start = np.concatenate([[0], np.cumsum(added)[:-1]])
    node = np.full((side + 1, side + 1), -1, np.int64)  # node (a, b) at [a + n, b + n]
    st = np.zeros((int(added.sum()), 2))

    def place(a: np.ndarray, b: np.ndarray, index: np.ndarray) -> None:
        node[a + n, b + n] = index
        st[index, 0] = (a - 0.5) * p
        st[index, 1] = (b - 0.5) * p

    place(ci + 1, cj + 1, start)
    k = start + 1
    place(ci[first_row], cj[first_row] + 1, k[first_row])
    k = k + new_c1
    both = first_row & first_col
    place(ci[both], cj[both], k[both])
    k = k + new_c2
    place(ci[first_col] + 1, cj[first_col], k[first_col])
    ring_start = (k + new_c3)[is_hole]
    quarter = segments // 4
    theta = 2.0 * math.pi * np.arange(segments) / segments
    rings = [np.arange(r, r + segments) for r in ring_start.tolist()]
    hi_, hj_ = ci[is_hole], cj[is_hole]
    for r, i, j in zip(ring_start.tolist(), hi_.tolist(), hj_.tolist()):
        st[r:r + segments, 0] = i * p + r_vertex * np.cos(theta)
        st[r:r + segments, 1] = j * p + r_vertex * np.sin(theta)
    corners = np.stack([node[ci + 1 + n, cj + 1 + n], node[ci + n, cj + 1 + n], node[ci + n, cj + n],
                        node[ci + 1 + n, cj + n]], axis=1)  # 45, 135, 225, 315 deg
    lo, hi = -n, n + 1
    big = plate_half_size_mm(scene)
    count = len(st)
    axis = [count + q for q in range(4)]  # (L, 0), (0, L), (-L, 0), (0, -L) in X-Y
    outer = [count + 4 + q for q in range(4)]  # (L, L), (-L, L), (-L, -L), (L, -L)
    xy = st @ (np.array([[1.0, 1.0], [-1.0, 1.0]]) / math.sqrt(2.0))
    xy = np.vstack([xy, [[big, 0.0], [0.0, big], [-big, 0.0], [0.0, -big]],
                    [[big, big], [-big, big], [-big, -big], [big, -big]]])
    # A plain cell is one quad (corners 2, 3, 0, 1); a hole's cell is a fan from each corner m to its
    # quarter of the ring, and a triangle joining corner m - 1, corner m and the quarter's first ring vertex.
    quads = _oriented_all(corners[~is_hole][:, [2, 3, 0, 1]], xy).tolist()
    fan = np.arange(segments)
    hole_faces = []
    for r, c in zip(ring_start.tolist(), corners[is_hole]):
        ring = r + fan
        tris = []
        for m in range(4):
            ks = np.arange(m * quarter, (m + 1) * quarter)
            tris.append(np.column_stack([ring[ks], np.full(quarter, c[m]), ring[(ks + 1) % segments]]))
            tris.append(np.array([[c[m - 1], c[m], ring[m * quarter]]]))
        hole_faces.append(_oriented_all(np.vstack(tris), xy).tolist())
    faces: list[list[int]] = []
    plain_before = np.cumsum(~is_hole)[is_hole] - 1  # plain cells before each hole's cell, less one
    done = 0
    for upto, tris in zip(plain_before.tolist(), hole_faces):
        faces.extend(quads[done:upto + 1])
        done = upto + 1
        faces.extend(tris)
    faces.extend(quads[done:])

    def grid(i: int, j: int) -> int:
        return int(node[i + n, j + n])

    sides = [  # the diamond's sides, each from one axis point of X-Y to the next, counter-clockwise
        [grid(hi, j) for j in range(lo, hi + 1)],
        [grid(i, hi) for i in range(hi, lo - 1, -1)],
        [grid(lo, j) for j in range(hi, lo - 1, -1)],
        [grid(i, lo) for i in range(lo, hi + 1)],
    ]
    frame: list[list[int]] = []
    for q, edge in enumerate(sides):
        corner = outer[q]
        frame.append([corner, axis[q], edge[0]])
        frame.extend([corner, a, b] for a, b in zip(edge[:-1], edge[1:]))
        frame.append([corner, edge[-1], axis[(q + 1) % 4]])
    faces.extend(_oriented(f, xy) for f in frame)
    return xy, faces, rings


def _oriented_all(faces: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """``_oriented`` of every row of ``faces`` (F, k), at once."""
    pts = xy[faces]
    area = 0.5 * np.sum(pts[:, :, 0] * np.roll(pts[:, :, 1], -1, axis=1) - np.roll(pts[:, :, 0], -1, axis=1) * pts[:, :, 1],
                        axis=1)
    if np.any(np.abs(area) < 1e-12):
        raise ValueError("degenerate plate face")
    return np.where((area > 0)[:, None], faces, faces[:, ::-1])


def plate_mesh(scene: Scene) -> tuple[np.ndarray, list[list[int]]]:
    """The plate as a mesh (mm): front sheet at Z = -u; with a thickness T also the back sheet
    at Z = -u - T, the hole walls and the rim."""
    xy, faces, rings = plate_geometry(scene)
    u = scene.object_distance_mm
    front = np.column_stack([xy, np.full(len(xy), -u)])
    thickness = scene.plate.thickness_mm
    if thickness == 0:
        return front, faces
    count = len(xy)
    back = np.column_stack([xy, np.full(count, -u - thickness)])
    out = faces + [[v + count for v in reversed(f)] for f in faces]
    rim = [count - 8 + q for q in (0, 4, 1, 5, 2, 6, 3, 7)]  # (L,0) (L,L) (0,L) (-L,L) ... counter-clockwise
    for loop in [*(list(map(int, ring)) for ring in rings), rim]:
        for a, b in zip(loop, loop[1:] + loop[:1]):
            out.append([a, b, b + count, a + count])
    return np.vstack([front, back]), out


def backlight_quad_mm(scene: Scene) -> np.ndarray:
    """The backlight behind the plate (mm): a square 1.2 times the plate's side, 10 % beyond its back face."""
    big = 1.2 * plate_half_size_mm(scene)
    z = -(scene.object_distance_mm + scene.plate.thickness_mm) * 1.1
    return np.array([[-big, -big, z], [big, -big, z], [big, big, z], [-big, big, z]])


def camera_clip_m(scene: Scene) -> tuple[float, float]:
    """The camera's clip range (m): from a tenth of the nearest surface (prism or image distance, at most
    1 mm) to four times the plate's distance (at least 1 m); bpy 5.0's default 0.1 m cuts a near prism."""
    nearest = scene.prism.distance_mm if scene.prism is not None else scene.image_distance_mm
    far = scene.object_distance_mm or 0.0
    return min(1.0, nearest / 10.0) * 1e-3, max(1.0, 4.0 * far * 1e-3)


def prism_mesh(scene: Scene) -> tuple[np.ndarray, list[list[int]], list[int]]:
    """The prism in the camera frame (mm): (vertices, faces, material index per face).

    First face Z = -d, second face Z = -(d + t) - (b . (X, Y)) tan(apex), both
    discs of the trace's aperture radius; every face normal points outward.
    Material 0 (glass) on the two faces, 1 (black) on the cylindrical side.
    """
    prism = scene.prism
    radius = trace.prism_aperture_radius_mm(scene)
    phi = 2.0 * math.pi * np.arange(PRISM_SEGMENTS) / PRISM_SEGMENTS
    x, y = radius * np.cos(phi), radius * np.sin(phi)
    front = np.column_stack([x, y, np.full(PRISM_SEGMENTS, -prism.distance_mm)])
    back = np.column_stack([x, y, trace.prism_second_face_z(prism, x, y)])
    m = PRISM_SEGMENTS
    faces = [list(range(m)), list(range(2 * m - 1, m - 1, -1))]
    faces += [[k, m + k, m + (k + 1) % m, (k + 1) % m] for k in range(m)]
    return np.vstack([front, back]), faces, [0, 0] + [1] * m


def target_windows(scene: Scene, exposure: str) -> list[tuple[int, int, int, int]]:
    """The pixel windows (x0, y0, x1, y1), inclusive, OpenCV, of a region render of ``exposure``.

    Each is the bounding box of the pixels that the target's exact image outline
    (``trace.image_outline_px``), grown by REGION_TOLERANCE_PX, touches, clipped
    to the frame.  Two windows sharing a pixel are merged into
    their bounding box when it has no more pixels than the two (a chain of
    diagonal neighbours would otherwise grow into one window over most of the
    frame); windows left overlapping render their shared pixels twice, identically.
    Sorted top to bottom, left to right.
    """
    w, h = scene.camera.resolution_px
    boxes = []
    for poly in _outlines_px(scene, exposure):  # image_outline_px of each target
        (x0, y0) = pixel_index(poly.min(axis=0) - REGION_TOLERANCE_PX)
        (x1, y1) = pixel_index(poly.max(axis=0) + REGION_TOLERANCE_PX)
        boxes.append((max(0, int(x0)), max(0, int(y0)), min(w - 1, int(x1)), min(h - 1, int(y1))))
    merged = True
    while merged:
        merged = False
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                a, b = boxes[i], boxes[j]
                box = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
                if _overlap(a, b) and _area(box) <= _area(a) + _area(b):
                    boxes[i] = box
                    del boxes[j]
                    merged = True
                    break
            if merged:
                break
    return sorted(boxes, key=lambda box: (box[1], box[0]))


def _overlap(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> bool:
    """Whether two inclusive pixel windows share a pixel."""
    return a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]


def _area(box: tuple[int, int, int, int]) -> int:
    """Pixels of an inclusive pixel window."""
    return (box[2] - box[0] + 1) * (box[3] - box[1] + 1)


@functools.lru_cache(maxsize=4)
def _outlines_px(scene: Scene, exposure: str) -> tuple[np.ndarray, ...]:
    """``trace.image_outline_px`` of every target (256 points), as the windows and edge pixels take them
    (kept for the last few scenes: a region render asks twice per exposure)."""
    return tuple(trace.image_outlines_px(scene, scene.targets(), exposure, 256))


def edge_pixels(scene: Scene, exposure: str) -> np.ndarray:
    """(H, W) bool, OpenCV rows: the pixels whose square comes within REGION_TOLERANCE_PX of some
    target's exact image outline (the polygons ``target_windows`` takes).

    Every other pixel lies wholly inside an outline or wholly outside all of
    them, both by more than the tolerance: every sample of it sees the
    backlight, or every sample the black plate, so its value does not depend
    on the samples.  Conservative: the outline's edges are taken at points at
    most ``step`` apart, and a pixel is marked when a point lies within the
    tolerance plus half a step of its square (in each axis).
    """
    w, h = scene.camera.resolution_px
    mask = np.zeros((h, w), bool)
    step = 0.02
    margin = REGION_TOLERANCE_PX + step / 2.0
    for poly in _outlines_px(scene, exposure):
        a = poly
        b = np.roll(poly, -1, axis=0)
        pieces = np.maximum(1, np.ceil(np.hypot(*(b - a).T) / step).astype(int))
        t = np.concatenate([np.arange(k) / k for k in pieces])
        start = np.repeat(a, pieces, axis=0)
        points = start + (np.repeat(b, pieces, axis=0) - start) * t[:, None]
        for sx, sy in ((-1, -1), (-1, 1), (1, -1), (1, 1)):
            # the pixels holding x - margin and x + margin (pixel i covers [i - 0.5, i + 0.5]): margin < 0.5
            x = np.floor(points[:, 0] + sx * margin + 0.5).astype(int)
            y = np.floor(points[:, 1] + sy * margin + 0.5).astype(int)
            keep = (x >= 0) & (x < w) & (y >= 0) & (y < h)
            mask[y[keep], x[keep]] = True
    return mask


def pixel_windows(mask: np.ndarray, window_cost_px: float) -> list[tuple[int, int, int, int]]:
    """Inclusive windows (x0, y0, x1, y1), OpenCV, covering every True pixel of ``mask`` (H, W).

    Starting from one window per pixel, the two windows whose bounding box
    costs least beyond their own pixels are merged while that box has no more
    pixels than the two plus ``window_cost_px`` (what one more window costs,
    in pixels: a Cycles render's fixed cost over a pixel's); windows the new
    box contains are dropped.  Sorted top to bottom, left to right.
    """
    ys, xs = np.nonzero(mask)
    tile = 1  # many pixels: start from the bounding boxes of the pixels in square tiles (a few hundred)
    while len(np.unique((ys // tile) * (mask.shape[1] // tile + 1) + xs // tile)) > MAX_START_WINDOWS:
        tile *= 2
    key = np.unique((ys // tile) * (mask.shape[1] // tile + 1) + xs // tile, return_inverse=True)[1]
    boxes = np.zeros((key.max() + 1 if len(key) else 0, 4), np.int64)
    boxes[:, :2] = np.iinfo(np.int64).max
    np.minimum.at(boxes[:, 0], key, xs)
    np.minimum.at(boxes[:, 1], key, ys)
    np.maximum.at(boxes[:, 2], key, xs)
    np.maximum.at(boxes[:, 3], key, ys)
    while len(boxes) > 1:
        x0 = np.minimum.outer(boxes[:, 0], boxes[:, 0])
        y0 = np.minimum.outer(boxes[:, 1], boxes[:, 1])
        x1 = np.maximum.outer(boxes[:, 2], boxes[:, 2])
        y1 = np.maximum.outer(boxes[:, 3], boxes[:, 3])
        area = (boxes[:, 2] - boxes[:, 0] + 1) * (boxes[:, 3] - boxes[:, 1] + 1)
        excess = (x1 - x0 + 1) * (y1 - y0 + 1) - area[:, None] - area[None, :]
        np.fill_diagonal(excess, np.iinfo(np.int64).max)
        i, j = np.unravel_index(np.argmin(excess), excess.shape)
        if excess[i, j] > window_cost_px:
            break
        box = np.array([x0[i, j], y0[i, j], x1[i, j], y1[i, j]])
        inside = ((boxes[:, 0] >= box[0]) & (boxes[:, 1] >= box[1])
                  & (boxes[:, 2] <= box[2]) & (boxes[:, 3] <= box[3]))
        boxes = np.vstack([boxes[~inside], box])
    return sorted((tuple(int(v) for v in b) for b in boxes), key=lambda b: (b[1], b[0]))


def seam_pixels(scene: Scene, seams_mm: np.ndarray, windows: list[tuple[int, int, int, int]]) -> np.ndarray:
    """(H, W) bool: the pixels of ``windows`` whose camera rays cross one of ``seams_mm`` (S, 2, 3): segments
    on the prism's two faces, in the camera frame (mm), such as the edges between a face's triangles.

    Near the camera a pixel's rays meet a face on a tiny patch, and float32
    ray-triangle tests let about 1e-3 of them through a seam unrefracted
    (``blender.render._stopped_early``).  Each pixel's four corners are traced
    to both faces (pinhole at the origin, refracted at the first face); a
    pixel is marked when its corners come within REGION_TOLERANCE_PX of its
    footprint (or lie on both sides) of a seam on that face (``trace._through_prism``
    traces them).  All False without a prism or seams.
    """
    w, h = scene.camera.resolution_px
    mask = np.zeros((h, w), bool)
    prism = scene.prism
    seams_mm = np.asarray(seams_mm, float).reshape(-1, 2, 3)
    if prism is None or not len(seams_mm):
        return mask
    v, d = scene.image_distance_mm, prism.distance_mm
    on_first = np.isclose(seams_mm[:, :, 2], -d, atol=1e-6 * max(1.0, d)).all(axis=1)
    normal2 = trace._second_face_normal(prism)
    for x0, y0, x1, y1 in windows:
        gx, gy = np.meshgrid(np.arange(x0, x1 + 2) - 0.5, np.arange(y0, y1 + 2) - 0.5)
        sx, sy = px_to_sensor_mm(scene, gx, gy)
        ray = np.stack([sx, sy, np.full_like(sx, -v)], axis=-1).reshape(-1, 3)
        hit1, hit2, _, _ = trace._through_prism(prism, ray / np.linalg.norm(ray, axis=1, keepdims=True))
        hit1, hit2 = hit1.reshape(*gx.shape, 3), hit2.reshape(*gx.shape, 3)
        near = np.zeros((y1 - y0 + 1, x1 - x0 + 1), bool)
        for hits, seams in ((hit1, seams_mm[on_first]), (hit2, seams_mm[~on_first])):
            corners = np.stack([hits[:-1, :-1], hits[:-1, 1:], hits[1:, :-1], hits[1:, 1:]])  # (4, h, w, 3)
            size = np.linalg.norm(hits[1:, 1:] - hits[:-1, :-1], axis=-1) / math.sqrt(2.0)  # a pixel's side, mm
            margin = REGION_TOLERANCE_PX * size
            for a, b in _seams_near(seams, hits, 2.0 * float(size.max())):
                along = (b - a) / np.linalg.norm(b - a)
                face_normal = np.array([0.0, 0.0, 1.0]) if hits is hit1 else normal2
                across = np.cross(along, face_normal)
                across /= np.linalg.norm(across)
                off = (corners - a) @ across
                pos = (corners - a) @ along
                crosses = (off.min(axis=0) <= margin) & (off.max(axis=0) >= -margin)
                within = (pos.max(axis=0) >= -margin) & (pos.min(axis=0) <= np.linalg.norm(b - a) + margin)
                near |= crosses & within
        mask[y0:y1 + 1, x0:x1 + 1] |= near
    return mask


def _seams_near(seams: np.ndarray, hits: np.ndarray, pad: float) -> np.ndarray:
    """The seams (S, 2, 3) whose X-Y projection passes within about ``pad`` of the X-Y box of ``hits``."""
    if not len(seams):
        return seams
    lo = hits[..., :2].reshape(-1, 2).min(axis=0) - pad
    hi = hits[..., :2].reshape(-1, 2).max(axis=0) + pad
    a, b = seams[:, 0, :2], seams[:, 1, :2]
    overlap = (np.minimum(a, b) <= hi).all(axis=1) & (np.maximum(a, b) >= lo).all(axis=1)
    box = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [lo[0], hi[1]], [hi[0], hi[1]]])
    direction = b - a
    side = direction[:, None, 0] * (box[None, :, 1] - a[:, None, 1]) - direction[:, None, 1] * (box[None, :, 0] - a[:, None, 0])
    straddles = (side.min(axis=1) <= 0) & (side.max(axis=1) >= 0)
    return seams[overlap & straddles]
