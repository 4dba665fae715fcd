"""The checks of a scene before any render: geometry its file alone cannot tell, checked against the exact
trace (``check_scene``), and the scene with the command line's overrides, checked (``resolve_scene``)."""
from __future__ import annotations

import contextlib
import dataclasses
import math
import warnings
from pathlib import Path
from typing import Iterator

import numpy as np

from ..scene.errors import InputError, SpecError
from ..scene.frames import frame_extent_px
from ..scene.model import TIPPING_KEYS, Scene, Target
from ..scene.reader import load, with_changes
from . import derived, trace
from .polygons import polygon_area
from .trace import EXPOSURES, TraceError, VignettedError

# Margin kept between a target's image and the edge of the frame, px.
FRAME_MARGIN_PX = 2.0
# Smallest image of a target check_scene accepts: the diameter of a disc of its lit area, px.
MIN_IMAGE_DIAMETER_PX = 0.01
# Widest field check_scene accepts: the frame's full diagonal angle, degrees.
MAX_FIELD_DEG = 160.0


def check_scene(scene: Scene) -> None:
    """Geometry the scene file alone cannot tell: raise ``SpecError`` naming the key to change.

    Each optic checks itself against its clear aperture (the prism: in front of the plate, a positive
    thickness across its aperture); every target must be traceable in both exposures (a ray to it that
    reflects totally inside an optic names that optic) and lie in the frame.
    """
    with _tracing(scene):
        _check_scene(scene)


def targets_outside_frame(scene: Scene) -> tuple[str, ...]:
    """Labels of the targets whose image, in either exposure, is not wholly inside the frame (with
    ``FRAME_MARGIN_PX``); every other check of ``check_scene`` is made and refuses as there."""
    outside: list[str] = []
    with _tracing(scene):
        _check_scene(scene, outside)
    return tuple(outside)


def check_parts(scene: Scene) -> None:
    """The checks of ``check_scene`` that trace no target's image: the frame's field, each optic against its
    clear aperture, the target itself.  Cheap: a sweep makes them on every item before it traces any."""
    with _tracing(scene):
        _check_parts(scene)


def parts_ignore(scene: Scene) -> tuple[str, ...]:
    """The ``[camera]`` keys ``check_parts`` never reads of ``scene``: the camera's tipping
    (``model.TIPPING_KEYS``), but for a target that moves (a board's check reads it)."""
    return () if scene.target.MOVES else TIPPING_KEYS


@contextlib.contextmanager
def _tracing(scene: Scene) -> Iterator[None]:
    """Numpy's warnings off; an arithmetic failure of the trace refused naming the camera."""
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            yield
        except (ArithmeticError, OverflowError) as exc:
            raise SpecError(scene.source, "camera", f"the scene cannot be traced ({exc})") from None


def _check_parts(scene: Scene) -> None:
    w, h = scene.camera.resolution_px
    field = 2.0 * math.degrees(math.atan(0.5 * math.hypot(w, h) * scene.camera.pixel_pitch_mm / scene.image_distance_mm))
    if not field <= MAX_FIELD_DEG:
        raise SpecError(scene.source, "camera.sensor_mm",
                        f"the frame spans {field:.4g} degrees across its diagonal; at most {MAX_FIELD_DEG:g} are imaged")
    for i, optic in enumerate(scene.optics):
        optic.check(scene, i, derived.clear_aperture_radius_mm(scene, i))
    scene.target.check(scene)


def _check_scene(scene: Scene, outside: list[str] | None = None) -> None:
    """``check_scene``; with ``outside`` a target outside the frame is appended to it instead of refused."""
    _check_parts(scene)
    targets = scene.targets()
    try:  # all targets traced together; one by one only to name the target that cannot be traced
        outlines = {exposure: trace.image_outlines_px(scene, targets, exposure, 64) for exposure in EXPOSURES}
    except TraceError:
        outlines = None
    for k, target in enumerate(targets):
        for exposure in EXPOSURES:
            if not _check_target(scene, target, exposure, outlines[exposure][k] if outlines else None,
                                 outlines is None, outside is not None):
                outside.append(target.label)
                break


def _check_target(scene: Scene, target: Target, exposure: str, poly, trace_again: bool,
                  may_fall_outside: bool = False) -> bool:
    """One target's image in one exposure: traceable, not vignetted, large enough, inside the frame.
    False (``may_fall_outside``) where it falls outside the frame, instead of the refusal."""
    src = scene.source
    try:
        if trace_again:
            poly = trace.image_outline_px(scene, target, exposure, 64)
    except VignettedError as exc:
        raise scene.target.vignetted(scene, target, exposure, exc) from None
    except TraceError as exc:
        key = "camera"
        if scene.optics and exposure == "after":  # before has no optics
            key = scene.optic_key(0) if len(scene.optics) == 1 else "optics"
        raise SpecError(src, key, f"target {target.label} cannot be imaged in the {exposure} exposure: {exc}") from None
    if poly is None:  # a feature without area: its point must lie in the frame
        poly = np.array([trace.image_point_px(scene, target, exposure)])
    else:
        check_image_size(scene, target, exposure, poly)
    w, h = scene.camera.resolution_px
    (x_lo, x_hi), (y_lo, y_hi) = frame_extent_px(w, h)
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    m = FRAME_MARGIN_PX
    if lo[0] < x_lo + m or lo[1] < y_lo + m or hi[0] > x_hi - m or hi[1] > y_hi - m:
        if may_fall_outside:
            return False
        raise SpecError(
            src, "camera.sensor_mm",
            f"target {target.label} falls outside the frame in the {exposure} exposure "
            f"(its image spans x {lo[0]:.1f}..{hi[0]:.1f}, y {lo[1]:.1f}..{hi[1]:.1f} px of {w}x{h}); "
            "enlarge the sensor or remove the target",
        )
    return True


def check_image_size(scene: Scene, target: Target, exposure: str, poly: np.ndarray) -> None:
    """Refuse an image of ``target`` smaller than MIN_IMAGE_DIAMETER_PX, naming the target's ``SIZE_KEY``."""
    size = math.sqrt(4.0 * abs(polygon_area(poly)) / math.pi)
    if not size >= MIN_IMAGE_DIAMETER_PX:
        raise SpecError(scene.source, scene.target.SIZE_KEY,
                        f"target {target.label}'s image in the {exposure} exposure is {size:.3g} px across; "
                        f"at least {MIN_IMAGE_DIAMETER_PX:g} px are needed (a larger target, a finer pixel "
                        "or a smaller reduction)")


SCREEN_SIDE_POINTS = 8
"""Points along each side of the frame that ``frame_margin_screen`` traces forward."""
SCREEN_BATCH = 128
"""Scenes measured in one batch of arrays against the footprint's polygon (each scene's hull points x edges:
memory stays small)."""
SCREEN_LINES_BATCH = 2048
"""Scenes measured in one batch against the footprint's edge lines (hull points x edges, one product)."""
SCREEN_REFINED = 128
"""The scenes of a group whose estimate against the footprint's edge lines is lowest, measured again against
its polygon."""


def screen_order(scenes: list[Scene]) -> list[int]:
    """The scenes' indices, the lowest ``frame_margin_screen`` first (ties in order)."""
    margins = frame_margin_screen(scenes)
    return sorted(range(len(scenes)), key=lambda k: (margins[k], k))


def frame_margin_screen(scenes: list[Scene]) -> list[float]:
    """A cheap estimate per scene (px; negative: outside) of how far inside the frame's margin the targets'
    images lie in the worse exposure, for ordering ``check_scene``s, never instead of one: the frame's edge,
    inset by ``FRAME_MARGIN_PX``, traced forward to the targets' surfaces (one forward trace, no Newton solve),
    against the convex hull of the targets' outlines there; -inf where an edge ray cannot be traced.  Scenes
    that share their target and its distance (their frames, tipping and prisms may differ) are traced together (batches of
    arrays), their targets' hulls found once and each frame's untipped, optic-free before exposure once; each
    is first measured against the lines of the footprint's edges (exact for a convex footprint; one product of
    arrays), the ``SCREEN_REFINED`` lowest of a group then against the footprint's polygon itself."""
    margins = [-math.inf] * len(scenes)
    groups: dict = {}
    for k, scene in enumerate(scenes):
        try:
            camera = scene.camera  # what the targets' hulls depend on: the plate's distance, the targets
            key = (scene.target, camera.focal_length_mm, camera.reduction, camera.outside_frame,
                   tuple(type(optic) for optic in scene.optics))
            hash(key)
        except (TypeError, ValueError):
            key = ("alone", k)
        groups.setdefault(key, []).append(k)
    for ks in groups.values():
        group = [scenes[k] for k in ks]
        with _tracing(group[0]):
            try:
                hulls = _target_hulls(group[0])
                firsts = list({_frame_key(scene): scene for scene in reversed(group)}.values())[::-1]  # each frame's first
                before = dict(zip([_frame_key(scene) for scene in firsts], _screen(firsts, "before", hulls)))
                after = _screen(group, "after", hulls)
            except Exception:  # noqa: BLE001 - an estimate only: whatever it cannot trace, the full checks decide
                continue
        for k, scene, margin in zip(ks, group, after):
            margins[k] = min(before[_frame_key(scene)], float(margin))
    return margins


def _frame_key(scene: Scene) -> tuple:
    """What the rays through a scene's frame (untipped, before any optic) depend on."""
    return (scene.camera.resolution_px, scene.camera.sensor_mm, scene.image_distance_mm)


def _screen(scenes: list[Scene], exposure: str, hulls) -> np.ndarray:
    """``_exposure_margins`` of every scene: against the footprint's edge lines in batches, its
    ``SCREEN_REFINED`` lowest against its polygon."""
    margins = np.concatenate([_exposure_margins(scenes[i:i + SCREEN_LINES_BATCH], exposure, hulls, lines=True)
                              for i in range(0, len(scenes), SCREEN_LINES_BATCH)])
    lowest = np.argsort(margins, kind="stable")[:SCREEN_REFINED]
    for i in range(0, len(lowest), SCREEN_BATCH):
        some = lowest[i:i + SCREEN_BATCH]
        margins[some] = _exposure_margins([scenes[j] for j in some], exposure, hulls)
    return margins


def _target_hulls(scene: Scene) -> list[tuple[object, np.ndarray]]:
    """(object surface, convex hull of the targets' outline points on it) for every surface the targets use."""
    points: dict = {}
    for target in scene.targets():
        rims = scene.target.outline(scene, target, 16) or [scene.target.object_point(scene, target)]
        for xy, surface in rims:
            points.setdefault(surface, []).append(np.atleast_2d(xy))
    return [(surface, _hull(np.concatenate(xy))) for surface, xy in points.items()]


def _hull(points: np.ndarray) -> np.ndarray:
    """The convex hull's vertices (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(points, 12).tolist())))
    if len(pts) <= 2:
        return np.array(pts)

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(p)
        return out[:-1]
    return np.array(half(pts) + half(pts[::-1]))


def _edge_rays(scenes: list[Scene], exposure: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World-frame (origin, direction) (G, K, 3) of the rays through the inset frame's edge of scenes, and each
    edge's length in px (G,); each distinct frame's rays found once, each distinct frame and set of prisms
    traced once."""
    from ..scene.frames import px_to_sensor_mm
    from .wedge import Prism, faces

    frames: dict[tuple, int] = {}
    sensor, perimeter, rays = [], [], []
    for scene in scenes:
        key = _frame_key(scene)
        if key in frames:
            continue
        frames[key] = len(frames)
        w, h = scene.camera.resolution_px
        (x_lo, x_hi), (y_lo, y_hi) = frame_extent_px(w, h)
        m, k = FRAME_MARGIN_PX, SCREEN_SIDE_POINTS
        t = np.arange(k) / k
        a, b, c, d = x_lo + m, x_hi - m, y_lo + m, y_hi - m
        xs = np.concatenate([a + (b - a) * t, np.full(k, b), b - (b - a) * t, np.full(k, a)])
        ys = np.concatenate([np.full(k, c), c + (d - c) * t, np.full(k, d), d - (d - c) * t])
        sx, sy = px_to_sensor_mm(scene, xs, ys)
        sensor.append(np.column_stack([sx, sy]))
        perimeter.append(2.0 * ((b - a) + (d - c)))
        ray = np.column_stack([sx, sy, np.full(len(sx), -scene.image_distance_mm)])
        rays.append(ray / np.linalg.norm(ray, axis=1, keepdims=True))
    frame_of = np.array([frames[_frame_key(scene)] for scene in scenes])
    perimeter_px = np.array(perimeter)[frame_of]
    optics = [trace.optics_of(s, exposure) for s in scenes]
    rotations = trace.camera_rotations(np.array([s.camera.tip_deg for s in scenes]),
                                       np.array([s.camera.tip_azimuth_deg for s in scenes]), exposure)
    if not all(isinstance(optic, Prism) for o in optics for optic in o):
        out = [trace._forward(s, exposure, sensor[f]) for s, f in zip(scenes, frame_of)]
        return np.array([o for o, _ in out]), np.array([d for _, d in out]), perimeter_px
    chains = {chain: i for i, chain in enumerate(dict.fromkeys(zip(frame_of.tolist(), optics)))}  # each traced once
    which = np.array([chains[chain] for chain in zip(frame_of.tolist(), optics)])
    direction = np.array(rays)[[f for f, _ in chains]]
    origin = np.zeros_like(direction)
    for i in range(max((len(o) for _, o in chains), default=0)):  # each prism of every chain at once (the same count each)
        prisms = [o[i] for _, o in chains]
        n, front, thickness = (np.array([getattr(p, key) for p in prisms])[:, None, None]
                               for key in ("refractive_index", "distance_mm", "axial_thickness_mm"))
        normal2 = np.array([p.second_face_normal() for p in prisms])[:, None, :]
        origin, direction = faces(n, front, thickness, normal2, origin, direction)[-1]
    return (np.einsum("gkj,gij->gki", origin[which], rotations), np.einsum("gkj,gij->gki", direction[which], rotations),
            perimeter_px)


def _exposure_margins(scenes: list[Scene], exposure: str, hulls, lines: bool = False) -> np.ndarray:
    """The screen's estimate in one exposure, per scene: the least signed distance (object units, scaled to px
    by the footprint's perimeter against the frame's) of a hull point from the edge of the frame's footprint;
    ``lines``: from the lines of its edges (the least over edges of the hull's support along each inward
    normal: the distance itself for a convex footprint)."""
    origin, direction, perimeter_px = _edge_rays(scenes, exposure)
    worst = np.full(len(scenes), np.inf)
    for surface, hull in hulls:
        if isinstance(surface, trace.PlaneZ):
            edge = origin[..., :2] + (surface.z - origin[..., 2:3]) / direction[..., 2:3] * direction[..., :2]
        else:
            edge = direction[..., :2] / -direction[..., 2:3]
        nxt = np.roll(edge, -1, axis=1)
        seg = nxt - edge  # (G, E, 2)
        length = np.hypot(seg[..., 0], seg[..., 1])
        scale = perimeter_px / np.sum(length, axis=1)  # px per object unit
        if lines:
            turn = np.sign(np.sum(edge[..., 0] * nxt[..., 1] - nxt[..., 0] * edge[..., 1], axis=1))  # +1: CCW
            inward = np.stack([-seg[..., 1], seg[..., 0]], axis=-1) * (turn[:, None] / np.maximum(length, 1e-300))[..., None]
            support = np.einsum("gej,hj->geh", inward, hull).min(axis=2)  # (G, E)
            margin = np.min(support - np.sum(inward * edge, axis=-1), axis=1) * scale
        else:
            p = hull[None, :, None, :]  # (1, H, 1, 2) against edges (G, 1, E, 2)
            e0, e1, sg = edge[:, None], nxt[:, None], seg[:, None]
            rise = e1[..., 1] - e0[..., 1]
            crosses = ((e0[..., 1] > p[..., 1]) != (e1[..., 1] > p[..., 1])) & (
                p[..., 0] < e0[..., 0] + (p[..., 1] - e0[..., 1]) * sg[..., 0] / np.where(rise == 0, 1.0, rise))
            inside = np.count_nonzero(crosses, axis=2) % 2 == 1  # (G, H): the even-odd rule
            u = np.clip(np.sum((p - e0) * sg, axis=-1) / np.maximum(np.sum(sg * sg, axis=-1), 1e-300), 0.0, 1.0)
            gap = p - (e0 + u[..., None] * sg)
            dist = np.hypot(gap[..., 0], gap[..., 1]).min(axis=2)  # (G, H)
            margin = np.min(np.where(inside, dist, -dist), axis=1) * scale
        worst = np.minimum(worst, np.where(np.all(np.isfinite(edge), axis=(1, 2)) & np.isfinite(margin), margin, -np.inf))
    return worst


def load_scene(path: str | Path) -> Scene:
    """Read, validate and check a scene file; raises ``SpecError`` naming the file and key."""
    scene = load(path)
    check_scene(scene)
    return scene


def resolve_scene(
    scene_path: str | Path,
    samples: int | None = None,
    resolution: tuple[int, int] | None = None,
    seed: int | None = None,
    regions: bool | None = None,
) -> Scene:
    """Load a scene file, apply the command-line overrides and check its geometry.

    ``resolution`` replaces ``camera.resolution_px``; the sensor keeps its
    width, so the pixel pitch becomes sensor_mm / W, pixels stay square and the
    sensor's height follows the aspect ratio (H x the pitch); targets whose images
    then fall outside the frame are not photographed (``fit_frame``).
    ``regions`` replaces ``render.regions`` (None keeps the file's; unset there: regions
    wherever exact, ``Scene.render_regions``).
    """
    if samples is not None and (isinstance(samples, bool) or not isinstance(samples, int) or samples < 1):
        raise InputError(f"--samples: must be a whole number >= 1, got {samples!r}")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise InputError(f"--seed: must be a whole number >= 0, got {seed!r}")
    if resolution is not None and (
        len(resolution) != 2 or any(isinstance(v, bool) or not isinstance(v, int) or v < 8 for v in resolution)
    ):
        raise InputError(f"--resolution: must be two whole numbers W H, each >= 8, got {list(resolution)!r}")
    changes: dict[str, object] = {}
    if resolution is not None:
        changes["camera.resolution_px"] = list(resolution)
    if samples is not None:
        changes["render.samples"] = samples
    if seed is not None:
        changes["render.seed"] = seed
    if regions is not None:
        changes["render.regions"] = bool(regions)
    scene = with_changes(load(scene_path), changes)
    if resolution is not None:
        return fit_frame(scene, "--resolution")  # checked there
    check_scene(scene)
    return scene


MIN_PHOTOGRAPHED = 3
"""Targets a frame must hold, the centre among them, for anything to be measured (the analyzer finds the
pattern from its central image and the rows through it)."""


def fit_frame(scene: Scene, what: str = "the frame") -> Scene:
    """``scene`` with every target whose image falls outside its frame (in either exposure) not photographed
    (``camera.outside_frame``); refused, naming ``what`` (the option that set the frame), only when the
    centre or all but ``MIN_PHOTOGRAPHED - 1`` targets would be lost.  Every other check of ``check_scene``
    is made and refuses as there."""
    if scene.target.MOVES:  # a board's captures demand its every feature: checked as the file's own frame
        check_scene(scene)
        return scene
    layout = dataclasses.replace(scene, camera=dataclasses.replace(scene.camera, outside_frame=()))
    outside = targets_outside_frame(layout)
    kept = len(layout.targets()) - len(outside)
    if "0" in outside or kept < MIN_PHOTOGRAPHED:
        w, h = scene.camera.resolution_px
        lost = "the central target falls outside it" if "0" in outside else f"only {kept} of its targets fall inside it"
        raise SpecError(scene.source, "", f"{what} {w} {h}: nothing measurable remains in a {w} x {h} px frame "
                        f"({lost}; at least {MIN_PHOTOGRAPHED} and the centre are needed)")
    return dataclasses.replace(layout, camera=dataclasses.replace(layout.camera, outside_frame=outside))


def outside_note(scene: Scene) -> str | None:
    """The note a command prints once when a frame leaves targets out; None when it leaves none."""
    labels = scene.camera.outside_frame
    if not labels:
        return None
    w, h = scene.camera.resolution_px
    return (f"note: {len(labels)} target{'s' if len(labels) != 1 else ''} fall outside the {w} x {h} px frame and "
            f"{'are' if len(labels) != 1 else 'is'} not photographed: {', '.join(labels)}")
