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
from ..scene.model import Scene, Target
from ..scene.reader import load, with_changes
from . import trace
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
        optic.check(scene, i, trace.clear_aperture_radius_mm(scene, i))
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
