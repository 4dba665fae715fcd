"""Pure geometry of a scene, without Blender: the plate and prism meshes (mm) and the region windows (px).

``prismlab.blender.scene`` turns the meshes into Blender objects (its docstring describes them);
``prismlab.blender.render`` renders the windows.  Pixel coordinates follow OpenCV (``prismlab.frames``).
"""
from __future__ import annotations

import math

import numpy as np

from .frames import pixel_index
from .optics import trace
from .polygons import minimax_segments, minimax_vertex_radius, polygon_area
from .spec import Scene, SpecError

# Largest departure of a hole's polygon from its circle in the image, px.
HOLE_OUTLINE_TOLERANCE_PX = 0.001
PRISM_SEGMENTS = 256
# A window holds every pixel that a target's exact image outline, grown by this much, touches: the hole
# polygon departs from the traced circle by <= 0.001 px, Blender's float32 geometry by less; the plate
# outside is exactly 0.
REGION_TOLERANCE_PX = 0.01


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
    st: list[tuple[float, float]] = []
    node: dict[tuple[int, int], int] = {}

    def grid(i: int, j: int) -> int:
        if (i, j) not in node:
            node[(i, j)] = len(st)
            st.append(((i - 0.5) * p, (j - 0.5) * p))
        return node[(i, j)]

    holes = set()
    for target in scene.targets():
        x, y, _ = target.position_mm
        holes.add((round((x + y) / math.sqrt(2.0) / p), round((y - x) / math.sqrt(2.0) / p)))
    faces: list[list[int]] = []
    rings: list[np.ndarray] = []
    quarter = segments // 4
    theta = 2.0 * math.pi * np.arange(segments) / segments
    for i in range(-n, n + 1):
        for j in range(-n, n + 1):
            corners = [grid(i + 1, j + 1), grid(i, j + 1), grid(i, j), grid(i + 1, j)]  # 45, 135, 225, 315 deg
            if (i, j) not in holes:
                faces.append([corners[2], corners[3], corners[0], corners[1]])
                continue
            first = len(st)
            st.extend(zip(i * p + r_vertex * np.cos(theta), j * p + r_vertex * np.sin(theta)))
            ring = np.arange(first, first + segments)
            rings.append(ring)
            for m in range(4):
                for k in range(m * quarter, (m + 1) * quarter):
                    faces.append([int(ring[k]), corners[m], int(ring[(k + 1) % segments])])
                faces.append([corners[m - 1], corners[m], int(ring[m * quarter])])
    big = plate_half_size_mm(scene)
    axis = [len(st) + q for q in range(4)]  # (L, 0), (0, L), (-L, 0), (0, -L) in X-Y
    outer = [len(st) + 4 + q for q in range(4)]  # (L, L), (-L, L), (-L, -L), (L, -L)
    xy = np.array(st).reshape(-1, 2) @ (np.array([[1.0, 1.0], [-1.0, 1.0]]) / math.sqrt(2.0))
    xy = np.vstack([xy, [[big, 0.0], [0.0, big], [-big, 0.0], [0.0, -big]],
                    [[big, big], [-big, big], [-big, -big], [big, -big]]])
    lo, hi = -n, n + 1
    sides = [  # the diamond's sides, each from one axis point of X-Y to the next, counter-clockwise
        [grid(hi, j) for j in range(lo, hi + 1)],
        [grid(i, hi) for i in range(hi, lo - 1, -1)],
        [grid(lo, j) for j in range(hi, lo - 1, -1)],
        [grid(i, lo) for i in range(lo, hi + 1)],
    ]
    for q, side in enumerate(sides):
        corner = outer[q]
        faces.append([corner, axis[q], side[0]])
        faces.extend([corner, a, b] for a, b in zip(side[:-1], side[1:]))
        faces.append([corner, side[-1], axis[(q + 1) % 4]])
    faces = [_oriented(f, xy) for f in faces]
    return xy, faces, rings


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
    for poly in trace._outlines_px(scene, scene.targets(), exposure, 256):  # image_outline_px of each target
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
