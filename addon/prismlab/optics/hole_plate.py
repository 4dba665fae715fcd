"""The backlit hole plate (``[plate]``, kind "plate"): holes along the two diagonals of a square plate.

Frame (mm, the scene's): the plate's face toward the camera is the plane Z = -u, u = f (1 + reduction);
with a thickness T its back face is Z = -u - T.  Hole k of semi-diagonal S (unit vector S in X-Y,
``SEMIDIAGONAL_UNIT``) is centred at k pitch S; hole 0 is the centre.  Its features are the open holes;
a hole's outline is its front rim, and with a thickness also its back rim (the lit image is the
overlap of their images).  Its mesh is a grid of square cells of side ``pitch_mm`` along the diagonals,
each hole a regular N-gon at the centre of its cell (``plate_geometry``).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .polygons import minimax_segments, minimax_vertex_radius, polygon_area
from ..scene.errors import SpecError
from ..scene.model import (MAX_HOLES_PER_SEMIDIAGONAL, MAX_LENGTH_MM, SEMIDIAGONAL_UNIT, SEMIDIAGONALS, Target,
                           target_label)
from ..scene.parts import TargetPart, register
from ..scene.reader import at_most, positive
from ..scene.schema import section_schema
from .checks import check_image_size
from .derived import field_half_angle_rad
from .trace import PlaneZ, image_outline_px

# Largest departure of a hole's polygon from its circle in the image, px.
HOLE_OUTLINE_TOLERANCE_PX = 0.001


@register
@dataclass(frozen=True)
class Plate(TargetPart):
    """Backlit plate with holes along its two diagonals."""

    KIND: ClassVar[str] = "plate"
    SECTION: ClassVar[str | None] = "plate"
    SIZE_KEY: ClassVar[str] = "plate.hole_diameter_mm"
    WINDOW_SAMPLING: ClassVar[str] = "exact"

    pitch_mm: float
    holes_per_semidiagonal: int
    hole_diameter_mm: float
    thickness_mm: float = 0.0
    keep_every: tuple[tuple[str, int], ...] = ()

    def is_open(self, semidiagonal: str, index: int) -> bool:
        """True if hole ``index`` of ``semidiagonal`` is not blanked."""
        every = dict(self.keep_every).get(semidiagonal, 1)
        return index % every == 0

    # ------------------------------------------------------------------ the file section

    @classmethod
    def from_section(cls, t) -> "Plate":
        pitch = t.number("pitch_mm", required=True)
        positive(t, "pitch_mm", pitch)
        n = t.integer("holes_per_semidiagonal", required=True)
        if n < 1:
            raise t.error("holes_per_semidiagonal", f"must be >= 1, got {n}")
        at_most(t, "holes_per_semidiagonal", n, MAX_HOLES_PER_SEMIDIAGONAL)
        at_most(t, "pitch_mm", pitch, MAX_LENGTH_MM, " mm")
        d = t.number("hole_diameter_mm", required=True)
        positive(t, "hole_diameter_mm", d)
        if d >= pitch:
            raise t.error("hole_diameter_mm", f"holes overlap: diameter {d:g} mm >= pitch {pitch:g} mm")
        thickness = t.number("thickness_mm", 0.0)
        if thickness < 0:
            raise t.error("thickness_mm", f"must be >= 0, got {thickness:g}")
        at_most(t, "thickness_mm", thickness, MAX_LENGTH_MM, " mm")
        keep = t.raw("keep_every", {})
        if not isinstance(keep, dict):
            raise t.error("keep_every", "must be a table such as { III = 3, IV = 3 }")
        pairs = []
        for s, every in keep.items():
            if s not in SEMIDIAGONALS:
                raise t.error(f"keep_every.{s}", f"unknown semi-diagonal; use one of {', '.join(SEMIDIAGONALS)}")
            if isinstance(every, bool) or not isinstance(every, int) or every < 1:
                raise t.error(f"keep_every.{s}", f"must be a whole number >= 1, got {every!r}")
            pairs.append((s, every))
        t.finish()
        return cls(pitch, n, d, thickness, tuple(sorted(pairs, key=lambda p: SEMIDIAGONALS.index(p[0]))))

    @classmethod
    def section_schema(cls) -> dict[str, Any]:
        return section_schema(cls, {"keep_every": {
            "type": "object", "description": "on these semi-diagonals only holes whose number is a multiple stay open",
            "properties": {s: {"type": "integer", "minimum": 1} for s in SEMIDIAGONALS},
            "additionalProperties": False}})

    def to_section(self) -> dict[str, Any]:
        return {"pitch_mm": self.pitch_mm, "holes_per_semidiagonal": self.holes_per_semidiagonal,
                "hole_diameter_mm": self.hole_diameter_mm, "thickness_mm": self.thickness_mm,
                "keep_every": dict(self.keep_every)}

    # ------------------------------------------------------------------ features

    def features(self, scene) -> tuple[Target, ...]:
        """Every open hole: the centre '0' first, then I..IV outward."""
        u = scene.object_distance_mm
        targets = [Target("0", "0", 0, 0.0, position_mm=(0.0, 0.0, -u))]
        for s in SEMIDIAGONALS:
            sx, sy = SEMIDIAGONAL_UNIT[s]
            for k in range(1, self.holes_per_semidiagonal + 1):
                if not self.is_open(s, k):
                    continue
                r = k * self.pitch_mm
                targets.append(
                    Target(target_label(s, k), s, k, math.degrees(math.atan2(r, u)), position_mm=(r * sx, r * sy, -u))
                )
        return tuple(targets)

    def object_point(self, scene, feature: Target):
        return np.array(feature.position_mm[:2]), PlaneZ(feature.position_mm[2])

    def outline(self, scene, feature: Target, n: int):
        """The hole's front rim, and with a thickness its back rim."""
        theta = 2.0 * math.pi * np.arange(n) / n
        r = self.hole_diameter_mm / 2.0
        x0, y0, z0 = feature.position_mm
        rim = np.column_stack([x0 + r * np.cos(theta), y0 + r * np.sin(theta)])
        rims = [(rim, PlaneZ(z0))]
        if self.thickness_mm > 0:
            rims.append((rim, PlaneZ(z0 - self.thickness_mm)))
        return rims

    def vignetted(self, scene, feature: Target, exposure: str, exc: Exception) -> SpecError:
        """The walls of a thick plate hide a hole: name the thickness (unless a thin plate's image is too small)."""
        thin = dataclasses.replace(scene, target=dataclasses.replace(self, thickness_mm=0.0))
        check_image_size(thin, feature, exposure, image_outline_px(thin, feature, exposure, 64))
        return SpecError(scene.source, "plate.thickness_mm",
                         f"target {feature.label} cannot be imaged in the {exposure} exposure: {exc}; "
                         "use a thinner plate or wider holes")

    def tan_beta_places(self, scene) -> np.ndarray:
        """tan(beta) of every place a hole could be on a semi-diagonal (blanked or not), with 0."""
        k = np.arange(self.holes_per_semidiagonal + 1)
        return k * self.pitch_mm / scene.object_distance_mm

    def image_radius_px(self, scene) -> float:
        """Radius of a hole's pinhole image: (d/2)(v/u)/p."""
        return self.hole_diameter_mm / 2.0 * scene.image_distance_mm / scene.object_distance_mm / \
            scene.camera.pixel_pitch_mm


# --------------------------------------------------------------------------- the mesh (mm)


def hole_segments(scene) -> int:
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
    plate = scene.target
    beta_max = max(math.radians(t.beta_deg) for t in scene.targets())
    r_px = (plate.hole_diameter_mm / 2.0) * scene.image_distance_mm / (
        scene.object_distance_mm * scene.camera.pixel_pitch_mm * math.cos(beta_max) ** 2
    )
    n = minimax_segments(r_px, HOLE_OUTLINE_TOLERANCE_PX)
    return max(16, 4 * math.ceil(n / 4.0))


def plate_half_size_mm(scene) -> float:
    """Half side L of the square plate: covers the whole frame with margin."""
    plate = scene.target
    diamond = math.sqrt(2.0) * (plate.holes_per_semidiagonal + 0.5) * plate.pitch_mm
    depth = scene.object_distance_mm + plate.thickness_mm
    return max(diamond + plate.pitch_mm, 1.5 * depth * math.tan(field_half_angle_rad(scene)))


def _oriented(face: list[int], xy: np.ndarray) -> list[int]:
    """``face`` wound counter-clockwise seen from +Z (its normal toward the camera)."""
    area = polygon_area(xy[face])
    if abs(area) < 1e-12:
        raise ValueError("degenerate plate face")
    return face if area > 0 else face[::-1]


def _oriented_all(faces: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """``_oriented`` of every row of ``faces`` (F, k), at once."""
    pts = xy[faces]
    area = 0.5 * np.sum(pts[:, :, 0] * np.roll(pts[:, :, 1], -1, axis=1) - np.roll(pts[:, :, 0], -1, axis=1) * pts[:, :, 1],
                        axis=1)
    if np.any(np.abs(area) < 1e-12):
        raise ValueError("degenerate plate face")
    return np.where((area > 0)[:, None], faces, faces[:, ::-1])


@dataclass(frozen=True)
class _Grid:
    """The plate's cells (i, j) from -n to n, i outer and j inner, and the vertices they add, in the
    diagonal frame (s along IV, t along I; ``st``, mm)."""

    n: int
    ci: np.ndarray
    cj: np.ndarray
    is_hole: np.ndarray
    node: np.ndarray  # vertex index of grid node (a, b) at [a + n, b + n]
    st: np.ndarray
    ring_start: np.ndarray  # first vertex of each hole's ring
    corners: np.ndarray  # each cell's corner vertices at 45, 135, 225, 315 deg


def _grid(scene, segments: int, r_vertex: float) -> _Grid:
    """Cells (i, j), i outer and j inner from -n to n, each in turn adds the grid nodes it is the first to
    use -- (i + 1, j + 1) always, (i, j + 1) on the first row i = -n, (i, j) at the first cell, (i + 1, j)
    on the first column j = -n, in that order -- and then, if it holds a hole, the hole's ring."""
    p, n = scene.target.pitch_mm, scene.target.holes_per_semidiagonal
    holes = set()
    for target in scene.targets():
        x, y, _ = target.position_mm
        holes.add((round((x + y) / math.sqrt(2.0) / p), round((y - x) / math.sqrt(2.0) / p)))
    side = 2 * n + 1
    ci, cj = (g.ravel() for g in np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), indexing="ij"))
    is_hole = np.array([(i, j) in holes for i, j in zip(ci.tolist(), cj.tolist())], bool) if holes else \
        np.zeros(side * side, bool)
    first_row, first_col = ci == -n, cj == -n
    new_c0 = np.ones(side * side, np.int64)
    new_c1, new_c2, new_c3 = first_row.astype(np.int64), (first_row & first_col).astype(np.int64), first_col.astype(np.int64)
    added = new_c0 + new_c1 + new_c2 + new_c3 + segments * is_hole
    start = np.concatenate([[0], np.cumsum(added)[:-1]])
    node = np.full((side + 1, side + 1), -1, np.int64)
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
    theta = 2.0 * math.pi * np.arange(segments) / segments
    for r, i, j in zip(ring_start.tolist(), ci[is_hole].tolist(), cj[is_hole].tolist()):
        st[r:r + segments, 0] = i * p + r_vertex * np.cos(theta)
        st[r:r + segments, 1] = j * p + r_vertex * np.sin(theta)
    corners = np.stack([node[ci + 1 + n, cj + 1 + n], node[ci + n, cj + 1 + n], node[ci + n, cj + n],
                        node[ci + 1 + n, cj + n]], axis=1)
    return _Grid(n, ci, cj, is_hole, node, st, ring_start, corners)


def _cell_faces(grid: _Grid, segments: int, xy: np.ndarray) -> list[list[int]]:
    """The cells' faces in cell order: a plain cell is one quad (corners 2, 3, 0, 1); a hole's cell is a fan
    from each corner m to its quarter of the ring, and a triangle joining corner m - 1, corner m and the
    quarter's first ring vertex."""
    quads = _oriented_all(grid.corners[~grid.is_hole][:, [2, 3, 0, 1]], xy).tolist()
    quarter = segments // 4
    fan = np.arange(segments)
    hole_faces = []
    for r, c in zip(grid.ring_start.tolist(), grid.corners[grid.is_hole]):
        ring = r + fan
        tris = []
        for m in range(4):
            ks = np.arange(m * quarter, (m + 1) * quarter)
            tris.append(np.column_stack([ring[ks], np.full(quarter, c[m]), ring[(ks + 1) % segments]]))
            tris.append(np.array([[c[m - 1], c[m], ring[m * quarter]]]))
        hole_faces.append(_oriented_all(np.vstack(tris), xy).tolist())
    faces: list[list[int]] = []
    plain_before = np.cumsum(~grid.is_hole)[grid.is_hole] - 1  # plain cells before each hole's cell, less one
    done = 0
    for upto, tris in zip(plain_before.tolist(), hole_faces):
        faces.extend(quads[done:upto + 1])
        done = upto + 1
        faces.extend(tris)
    faces.extend(quads[done:])
    return faces


def _frame_faces(grid: _Grid, xy: np.ndarray, count: int) -> list[list[int]]:
    """Fans from the plate's four outer corners (vertices ``count + 4 ..``) to the diamond's sides, each
    side from one axis point (vertices ``count ..``) of X-Y to the next, counter-clockwise."""
    n = grid.n
    lo, hi = -n, n + 1

    def node(i: int, j: int) -> int:
        return int(grid.node[i + n, j + n])

    sides = [
        [node(hi, j) for j in range(lo, hi + 1)],
        [node(i, hi) for i in range(hi, lo - 1, -1)],
        [node(lo, j) for j in range(hi, lo - 1, -1)],
        [node(i, lo) for i in range(lo, hi + 1)],
    ]
    axis = [count + q for q in range(4)]  # (L, 0), (0, L), (-L, 0), (0, -L) in X-Y
    outer = [count + 4 + q for q in range(4)]  # (L, L), (-L, L), (-L, -L), (L, -L)
    frame: list[list[int]] = []
    for q, edge in enumerate(sides):
        corner = outer[q]
        frame.append([corner, axis[q], edge[0]])
        frame.extend([corner, a, b] for a, b in zip(edge[:-1], edge[1:]))
        frame.append([corner, edge[-1], axis[(q + 1) % 4]])
    return [_oriented(f, xy) for f in frame]


def plate_geometry(scene) -> tuple[np.ndarray, list[list[int]], list[np.ndarray]]:
    """The plate's front sheet in X-Y (mm): (vertices (V, 2), faces, hole rings as vertex-index arrays).

    Cells are squares of side p in the diagonal frame (s along IV, t along I):
    x = (s - t)/sqrt 2, y = (s + t)/sqrt 2.  Hole k of IV is cell (k, 0), of I
    cell (0, k), of III cell (-k, 0), of II cell (0, -k).
    """
    plate = scene.target
    p = plate.pitch_mm
    segments = hole_segments(scene)
    r_vertex = minimax_vertex_radius(plate.hole_diameter_mm / 2.0, segments)
    if r_vertex >= 0.5 * p * (1.0 - 1e-6):
        raise SpecError(scene.source, "plate.hole_diameter_mm",
                        f"a hole of {plate.hole_diameter_mm:g} mm leaves no plate between holes {p:g} mm apart")
    grid = _grid(scene, segments, r_vertex)
    big = plate_half_size_mm(scene)
    count = len(grid.st)
    xy = grid.st @ (np.array([[1.0, 1.0], [-1.0, 1.0]]) / math.sqrt(2.0))
    xy = np.vstack([xy, [[big, 0.0], [0.0, big], [-big, 0.0], [0.0, -big]],
                    [[big, big], [-big, big], [-big, -big], [big, -big]]])
    faces = _cell_faces(grid, segments, xy) + _frame_faces(grid, xy, count)
    rings = [np.arange(r, r + segments) for r in grid.ring_start.tolist()]
    return xy, faces, rings


def plate_mesh(scene) -> tuple[np.ndarray, list[list[int]]]:
    """The plate as a mesh (mm): front sheet at Z = -u; with a thickness T also the back sheet
    at Z = -u - T, the hole walls and the rim."""
    xy, faces, rings = plate_geometry(scene)
    u = scene.object_distance_mm
    front = np.column_stack([xy, np.full(len(xy), -u)])
    thickness = scene.target.thickness_mm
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


def backlight_quad_mm(scene) -> np.ndarray:
    """The backlight behind the plate (mm): a square 1.2 times the plate's side, 10 % beyond its back face."""
    big = 1.2 * plate_half_size_mm(scene)
    z = -(scene.object_distance_mm + scene.target.thickness_mm) * 1.1
    return np.array([[-big, -big, z], [big, -big, z], [big, big, z], [-big, big, z]])
