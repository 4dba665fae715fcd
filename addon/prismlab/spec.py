"""The scene file (TOML) as validated, immutable dataclasses.

Units in files are mm and degrees; the contract is documented in
``docs/scene-format.md``.  Frame: the lens centre (front nodal point) is the
origin, the optical axis toward the targets is -Z, +X is right and +Y is up in
the rendered image.  This module checks everything that follows from the file
alone; checks that need the exact ray trace (targets in the frame, prism
covering the field, total reflection off axis) live in
``prismlab.optics.trace.check_scene`` and raise the same ``SpecError``.
"""
from __future__ import annotations

import math
import os
import re
import stat
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from . import frames

SEMIDIAGONALS = ("I", "II", "III", "IV")

# Unit vectors of the semi-diagonals in the X-Y plane (+X right, +Y up).
_R = 1.0 / math.sqrt(2.0)
SEMIDIAGONAL_UNIT = {
    "I": (-_R, +_R),
    "II": (+_R, -_R),
    "III": (-_R, -_R),
    "IV": (+_R, +_R),
}


# ``[paper] figure``: the figures of Washer (1957) a scene can declare it re-creates; a render of "fig6" is
# measured beside the paper's Tables 1 and 2 (``prismlab.paper_values``).
PAPER_FIGURES = ("fig6", "fig9")

# The render folder, the only meeting point of ``prismlab.blender`` (writes it) and ``prismlab.analysis`` (reads it).
SCENE_FORMAT = "prismlab-scene/1"
SCENE_FILE = "scene.json"
EXPOSURE_FILES = {"before": "before.exr", "after": "after.exr"}

# Upper limits checked before any work (docs/reliability.md): Blender's own ranges, and sizes
# that keep a render, the truth and the analysis within minutes and a few GiB.
MAX_RESOLUTION_PX = 65536  # Blender's largest image side
MAX_PIXELS = 1 << 27  # W x H: 134 Mpx, 1.6 GiB of float32 RGB per exposure
MAX_SAMPLES = 1 << 24  # Cycles' largest sample count (it clamps silently above)
MAX_SEED = (1 << 31) - 1  # Cycles' seed is a C int
MAX_THREADS = 1024  # Blender's largest thread count
MAX_HOLES_PER_SEMIDIAGONAL = 200
MAX_COLLIMATOR_ANGLES = 100
MAX_HOLE_SEGMENTS = 4096
MAX_LENGTH_MM = 1e6  # every length: focal length, sensor, pitch, distances, thicknesses
MAX_REDUCTION = 1e4
MAX_REFRACTIVE_INDEX = 5.0
MAX_DIAMETER_ARCMIN = 600.0
BACKLIGHT_RANGE = (1e-3, 1e6)
MAX_SCENE_FILE_BYTES = 1 << 20
MAX_SHOWN_CHARS = 200  # longer values and key names are shortened in messages


class InputError(ValueError):
    """Bad user input (scene file, arguments, images): the CLI prints it and exits 2."""


class SpecError(InputError):
    """Bad scene input: names the file and the key (``table.key``)."""

    def __init__(self, source: str, key: str, message: str):
        key, message = shorten(key, 64), shorten(message)
        self.source = source
        self.key = key
        self.message = message
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{key}: {message}" if key else f"{where}{message}")


def shorten(text: str, limit: int = MAX_SHOWN_CHARS) -> str:
    """``text`` fit for a one-line message: runs of more than 24 digits and text beyond ``limit`` cut."""
    text = re.sub(r"\d{25,}", lambda m: f"{m.group()[:12]}...({len(m.group())} digits)", str(text))
    text = " ".join(text.splitlines())
    return text if len(text) <= limit else text[: limit - 3] + "..."


@dataclass(frozen=True)
class Camera:
    """The copying camera: a pinhole at the lens centre."""

    focal_length_mm: float
    sensor_mm: float
    resolution_px: tuple[int, int]
    reduction: float | None = None
    tip_deg: float = 0.0
    tip_azimuth_deg: float = 0.0

    @property
    def width_px(self) -> int:
        return self.resolution_px[0]

    @property
    def height_px(self) -> int:
        return self.resolution_px[1]

    @property
    def pixel_pitch_mm(self) -> float:
        """Side of a square pixel on the sensor, p = sensor_mm / W."""
        return self.sensor_mm / self.resolution_px[0]


@dataclass(frozen=True)
class Plate:
    """Backlit plate with holes along its two diagonals."""

    pitch_mm: float
    holes_per_semidiagonal: int
    hole_diameter_mm: float
    thickness_mm: float = 0.0
    keep_every: tuple[tuple[str, int], ...] = ()

    def is_open(self, semidiagonal: str, index: int) -> bool:
        """True if hole ``index`` of ``semidiagonal`` is not blanked."""
        every = dict(self.keep_every).get(semidiagonal, 1)
        return index % every == 0


@dataclass(frozen=True)
class Collimators:
    """Targets at infinity, as in a multi-collimator camera calibrator."""

    angles_deg: tuple[float, ...]
    diameter_arcmin: float
    semidiagonals: tuple[str, ...] = SEMIDIAGONALS


@dataclass(frozen=True)
class Prism:
    """Thin refracting prism in front of the lens, in the camera frame."""

    refractive_index: float
    base_azimuth_deg: float
    distance_mm: float
    axial_thickness_mm: float
    apex_deg: float
    power_prism_dioptres: float | None = None
    fresnel: bool = False

    @property
    def apex_rad(self) -> float:
        return math.radians(self.apex_deg)

    @property
    def axial_deviation_rad(self) -> float:
        """Deviation of a ray along the axis: asin(n sin a) - a (first face normal to the axis)."""
        return math.asin(self.refractive_index * math.sin(self.apex_rad)) - self.apex_rad

    @property
    def base_direction(self) -> tuple[float, float, float]:
        """b = (cos phi, sin phi, 0): from the axis toward the base."""
        phi = math.radians(self.base_azimuth_deg)
        return (math.cos(phi), math.sin(phi), 0.0)


@dataclass(frozen=True)
class Render:
    """Cycles settings of the exposures; every key is optional in the file."""

    samples: int = 64
    seed: int = 0
    threads: int = 0
    backlight_strength: float = 1.0
    hole_segments: int = 0
    # render only a window about each target (prismlab.geometry.target_windows); None: wherever
    # exact, i.e. unless the prism has Fresnel reflections (Scene.render_regions)
    regions: bool | None = None


@dataclass(frozen=True)
class Target:
    """One target: a hole of the plate or a collimator.

    ``position_mm`` is the hole centre (X, Y, Z) on the plate in world
    coordinates; ``direction`` is the unit world direction of a collimator.
    Exactly one of the two is set.  ``index`` is the hole number k, or the
    position of the collimator angle in ``angles_deg``.
    """

    label: str
    semidiagonal: str
    index: int
    beta_deg: float
    position_mm: tuple[float, float, float] | None = None
    direction: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class Scene:
    """A validated scene file."""

    camera: Camera
    plate: Plate | None = None
    collimators: Collimators | None = None
    prism: Prism | None = None
    render: Render = field(default_factory=Render)
    title: str = ""
    source: str = ""
    # ``[paper] figure``: the paper's figure this scene re-creates ("fig6", "fig9"), or "" for any other scene
    paper_figure: str = ""

    @property
    def object_distance_mm(self) -> float | None:
        """u = f (1 + reduction): lens centre to the plate; None with collimators."""
        if self.plate is None:
            return None
        return self.camera.focal_length_mm * (1.0 + self.camera.reduction)

    @property
    def image_distance_mm(self) -> float:
        """v = f (1 + 1/reduction), the pinhole's focal length; v = f with collimators."""
        if self.plate is None:
            return self.camera.focal_length_mm
        return self.camera.focal_length_mm * (1.0 + 1.0 / self.camera.reduction)

    @property
    def focal_length_px(self) -> float:
        return self.image_distance_mm / self.camera.pixel_pitch_mm

    @property
    def principal_point_px(self) -> tuple[float, float]:
        """The frame's centre in OpenCV pixels (``frames.principal_point_px``)."""
        return frames.principal_point_px(*self.camera.resolution_px)

    @property
    def camera_matrix(self) -> tuple[tuple[float, float, float], ...]:
        """OpenCV K for the pinhole: fx = fy = v/p, (cx, cy) = ((W-1)/2, (H-1)/2).

        OpenCV's camera frame has y down and z forward, so a camera-frame
        direction (dx, dy, dz) of ours maps to (dx, -dy, -dz) of OpenCV's.
        """
        fpx = self.focal_length_px
        cx, cy = self.principal_point_px
        return ((fpx, 0.0, cx), (0.0, fpx, cy), (0.0, 0.0, 1.0))

    def targets(self) -> tuple[Target, ...]:
        """Every open target: the centre '0' first, then I..IV outward."""
        if self.plate is not None:
            return _plate_targets(self.plate, self.object_distance_mm)
        return _collimator_targets(self.collimators)

    def to_dict(self) -> dict[str, Any]:
        """The resolved scene file (every default filled in), TOML/JSON-ready."""
        out: dict[str, Any] = {}
        if self.title:
            out["title"] = self.title
        cam = asdict(self.camera)
        cam["resolution_px"] = list(self.camera.resolution_px)
        if self.camera.reduction is None:
            del cam["reduction"]
        out["camera"] = cam
        if self.plate is not None:
            plate = asdict(self.plate)
            plate["keep_every"] = dict(self.plate.keep_every)
            out["plate"] = plate
        if self.collimators is not None:
            col = asdict(self.collimators)
            col["angles_deg"] = list(self.collimators.angles_deg)
            col["semidiagonals"] = list(self.collimators.semidiagonals)
            out["collimators"] = col
        if self.prism is not None:
            prism = asdict(self.prism)
            if self.prism.power_prism_dioptres is None:
                del prism["power_prism_dioptres"]
            else:
                del prism["apex_deg"]
            out["prism"] = prism
        out["render"] = asdict(self.render)
        if self.render.regions is None:
            del out["render"]["regions"]
        if self.paper_figure:
            out["paper"] = {"figure": self.paper_figure}
        return out

    @property
    def render_regions(self) -> bool:
        """Whether the exposures are region-rendered: ``[render] regions`` if given, else wherever
        region rendering is exact (no prism with Fresnel reflections, whose ghosts fall outside the windows)."""
        if self.render.regions is not None:
            return self.render.regions
        return self.prism is None or not self.prism.fresnel


def _plate_targets(plate: Plate, u: float) -> tuple[Target, ...]:
    targets = [Target("0", "0", 0, 0.0, position_mm=(0.0, 0.0, -u))]
    for s in SEMIDIAGONALS:
        sx, sy = SEMIDIAGONAL_UNIT[s]
        for k in range(1, plate.holes_per_semidiagonal + 1):
            if not plate.is_open(s, k):
                continue
            r = k * plate.pitch_mm
            targets.append(
                Target(f"{s}-{k}", s, k, math.degrees(math.atan2(r, u)), position_mm=(r * sx, r * sy, -u))
            )
    return tuple(targets)


def _collimator_targets(col: Collimators) -> tuple[Target, ...]:
    targets = []
    if 0.0 in col.angles_deg:
        targets.append(Target("0", "0", col.angles_deg.index(0.0), 0.0, direction=(0.0, 0.0, -1.0)))
    for s in col.semidiagonals:
        sx, sy = SEMIDIAGONAL_UNIT[s]
        for i, beta in enumerate(col.angles_deg):
            if beta == 0.0:
                continue
            b = math.radians(beta)
            targets.append(
                Target(
                    f"{s}-{beta:g}",
                    s,
                    i,
                    beta,
                    direction=(math.sin(b) * sx, math.sin(b) * sy, -math.cos(b)),
                )
            )
    return tuple(targets)


# --------------------------------------------------------------------------- parsing


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_whole_number(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


class _SectionReader:
    """Reads one section (TOML table) of a scene file: typed values, ``section.key`` named on error, unknown keys
    refused by ``finish`` (not ``tables.Table``, which holds an output table)."""

    def __init__(self, source: str, name: str, data: Any):
        self.source = source
        self.name = name
        if not isinstance(data, dict):
            raise SpecError(source, name, "must be a table")
        self.data = data
        self.used: set[str] = set()

    def key(self, key: str) -> str:
        return f"{self.name}.{key}" if self.name else key

    def error(self, key: str, message: str) -> SpecError:
        return SpecError(self.source, self.key(key), message)

    def has(self, key: str) -> bool:
        return key in self.data

    def _get(self, key: str, required: bool) -> tuple[bool, Any]:
        """(present, value) of ``key``; a missing required key is an error."""
        self.used.add(key)
        if key not in self.data:
            if required:
                raise self.error(key, "is missing")
            return False, None
        return True, self.data[key]

    def _typed(self, key: str, default: Any, required: bool, accepts: Callable[[Any], bool], kind: str) -> Any:
        """The value of ``key`` if ``accepts`` it (else "must be ``kind``"), ``default`` if absent."""
        present, value = self._get(key, required)
        if not present:
            return default
        if not accepts(value):
            raise self.error(key, f"must be {kind}, got {value!r}")
        return value

    def number(self, key: str, default: float | None = None, *, required: bool = False) -> float | None:
        value = self._typed(key, None, required, _is_number, "a number")
        if value is None:  # absent (TOML has no null; a None present is refused as not a number)
            return default
        try:
            value = float(value)
        except OverflowError:
            raise self.error(key, f"is out of range, got {value!r}") from None
        if not math.isfinite(value):
            raise self.error(key, f"must be finite, got {value!r}")
        return float(value)

    def integer(self, key: str, default: int | None = None, *, required: bool = False) -> int | None:
        return self._typed(key, default, required, _is_whole_number, "a whole number")

    def boolean(self, key: str, default: bool) -> bool:
        return self._typed(key, default, False, lambda value: isinstance(value, bool), "true or false")

    def string(self, key: str, default: str) -> str:
        return self._typed(key, default, False, lambda value: isinstance(value, str), "a string")

    def raw(self, key: str, default: Any = None, *, required: bool = False) -> Any:
        present, value = self._get(key, required)
        return value if present else default

    def finish(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise self.error(unknown[0], "unknown key")


def _positive(t: _SectionReader, key: str, value: float | None) -> None:
    if value is not None and not value > 0:
        raise t.error(key, f"must be > 0, got {value:g}")


def _at_most(t: _SectionReader, key: str, value: float | None, limit: float, unit: str = "") -> None:
    if value is not None and value > limit:
        shown = str(value) if isinstance(value, int) else f"{value:g}"
        bound = str(limit) if isinstance(limit, int) else f"{limit:g}"
        raise t.error(key, f"must be <= {bound}{unit}, got {shown}")


def _parse_camera(t: _SectionReader, with_plate: bool) -> Camera:
    f = t.number("focal_length_mm", required=True)
    _positive(t, "focal_length_mm", f)
    sensor = t.number("sensor_mm", required=True)
    _positive(t, "sensor_mm", sensor)
    res = t.raw("resolution_px", required=True)
    if (
        not isinstance(res, list)
        or len(res) != 2
        or any(isinstance(v, bool) or not isinstance(v, int) or v < 8 for v in res)
    ):
        raise t.error("resolution_px", f"must be [W, H], two whole numbers >= 8, got {res!r}")
    if max(res) > MAX_RESOLUTION_PX or res[0] * res[1] > MAX_PIXELS:
        raise t.error("resolution_px", f"must be at most {MAX_RESOLUTION_PX} px a side and {MAX_PIXELS} px "
                      f"in all, got {res!r}")
    _at_most(t, "focal_length_mm", f, MAX_LENGTH_MM, " mm")
    _at_most(t, "sensor_mm", sensor, MAX_LENGTH_MM, " mm")
    if with_plate:
        reduction = t.number("reduction", required=True)
        _positive(t, "reduction", reduction)
        _at_most(t, "reduction", reduction, MAX_REDUCTION)
    else:
        if t.has("reduction"):
            t.used.add("reduction")
            raise t.error("reduction", "must be absent with [collimators] (targets at infinity)")
        reduction = None
    tip = t.number("tip_deg", 0.0)
    if not 0.0 <= tip < 45.0:
        raise t.error("tip_deg", f"must be in [0, 45), got {tip:g}")
    azimuth = t.number("tip_azimuth_deg", 0.0)
    t.finish()
    return Camera(f, sensor, (res[0], res[1]), reduction, tip, azimuth % 360.0)


def _parse_plate(t: _SectionReader) -> Plate:
    pitch = t.number("pitch_mm", required=True)
    _positive(t, "pitch_mm", pitch)
    n = t.integer("holes_per_semidiagonal", required=True)
    if n < 1:
        raise t.error("holes_per_semidiagonal", f"must be >= 1, got {n}")
    _at_most(t, "holes_per_semidiagonal", n, MAX_HOLES_PER_SEMIDIAGONAL)
    _at_most(t, "pitch_mm", pitch, MAX_LENGTH_MM, " mm")
    d = t.number("hole_diameter_mm", required=True)
    _positive(t, "hole_diameter_mm", d)
    if d >= pitch:
        raise t.error("hole_diameter_mm", f"holes overlap: diameter {d:g} mm >= pitch {pitch:g} mm")
    thickness = t.number("thickness_mm", 0.0)
    if thickness < 0:
        raise t.error("thickness_mm", f"must be >= 0, got {thickness:g}")
    _at_most(t, "thickness_mm", thickness, MAX_LENGTH_MM, " mm")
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
    return Plate(pitch, n, d, thickness, tuple(sorted(pairs, key=lambda p: SEMIDIAGONALS.index(p[0]))))


def _parse_collimators(t: _SectionReader) -> Collimators:
    angles = t.raw("angles_deg", required=True)
    if (
        not isinstance(angles, list)
        or not angles
        or any(isinstance(a, bool) or not isinstance(a, (int, float)) for a in angles)
    ):
        raise t.error("angles_deg", f"must be a non-empty list of numbers, got {angles!r}")
    if len(angles) > MAX_COLLIMATOR_ANGLES:
        raise t.error("angles_deg", f"must have at most {MAX_COLLIMATOR_ANGLES} angles, got {len(angles)}")
    if any(abs(a) > 1e300 for a in angles):
        raise t.error("angles_deg", "every angle must be in [0, 80) degrees")
    angles = [float(a) for a in angles]
    if any(not 0.0 <= a < 80.0 for a in angles):
        raise t.error("angles_deg", "every angle must be in [0, 80) degrees")
    if len(set(angles)) != len(angles):
        raise t.error("angles_deg", "angles must not repeat")
    diameter = t.number("diameter_arcmin", required=True)
    _positive(t, "diameter_arcmin", diameter)
    _at_most(t, "diameter_arcmin", diameter, MAX_DIAMETER_ARCMIN, "'")
    semis = t.raw("semidiagonals", list(SEMIDIAGONALS))
    if not isinstance(semis, list) or not semis or any(s not in SEMIDIAGONALS for s in semis):
        raise t.error("semidiagonals", f"must be a non-empty list of {', '.join(SEMIDIAGONALS)}, got {semis!r}")
    if len(set(semis)) != len(semis):
        raise t.error("semidiagonals", "semi-diagonals must not repeat")
    t.finish()
    col = Collimators(tuple(sorted(angles)), diameter, tuple(semis))
    closest = _closest_collimators(col)
    if closest is not None and closest[0] <= diameter / 60.0:
        gap, a, b = closest
        raise t.error(
            "diameter_arcmin",
            f"targets overlap: {a} and {b} are {60.0 * gap:g}' apart, not more than their diameter {diameter:g}'",
        )
    return col


def _closest_collimators(col: Collimators) -> tuple[float, str, str] | None:
    """(angle in degrees, label, label) of the two collimator targets nearest each other; None for one target."""
    targets = _collimator_targets(col)
    best = None
    for i, a in enumerate(targets):
        for b in targets[i + 1:]:
            (ax, ay, az), (bx, by, bz) = a.direction, b.direction
            cross = math.hypot(ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx)
            gap = math.degrees(math.atan2(cross, ax * bx + ay * by + az * bz))
            if best is None or gap < best[0]:
                best = (gap, a.label, b.label)
    return best


def apex_from_power(power_prism_dioptres: float, n: float) -> float:
    """Apex angle (rad) of the prism whose axial ray is deviated by atan(P/100).

    Solves asin(n sin a) - a = atan(P/100) (first face normal to the axis) by
    bisection; the deviation grows monotonically with a up to n sin a = 1.
    Returns None when no apex gives that deviation.
    """
    target = math.atan(power_prism_dioptres / 100.0)
    hi = math.asin(1.0 / n)
    if math.asin(min(1.0, n * math.sin(hi))) - hi <= target:
        return None
    lo = 0.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if math.asin(n * math.sin(mid)) - mid < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _parse_prism(t: _SectionReader) -> Prism:
    n = t.number("refractive_index", required=True)
    if not n > 1.0:
        raise t.error("refractive_index", f"must be > 1, got {n:g}")
    _at_most(t, "refractive_index", n, MAX_REFRACTIVE_INDEX)
    has_power, has_apex = t.has("power_prism_dioptres"), t.has("apex_deg")
    if has_power == has_apex:
        raise SpecError(t.source, t.name, "give exactly one of power_prism_dioptres and apex_deg")
    power = None
    if has_power:
        power = t.number("power_prism_dioptres")
        _positive(t, "power_prism_dioptres", power)
        apex = apex_from_power(power, n)
        if apex is None:
            raise t.error(
                "power_prism_dioptres",
                f"no prism of index {n:g} deviates the axial ray by {power:g} prism dioptres "
                "(it would reflect totally)",
            )
        apex_deg = math.degrees(apex)
    else:
        apex_deg = t.number("apex_deg")
        _positive(t, "apex_deg", apex_deg)
        if not apex_deg < 90.0:
            raise t.error("apex_deg", f"must be in (0, 90) degrees, got {apex_deg:g}")
        if n * math.sin(math.radians(apex_deg)) >= 1.0:
            raise t.error("apex_deg", "the axial ray reflects totally at the second face (n sin a >= 1)")
    azimuth = t.number("base_azimuth_deg", required=True)
    distance = t.number("distance_mm", required=True)
    _positive(t, "distance_mm", distance)
    _at_most(t, "distance_mm", distance, MAX_LENGTH_MM, " mm")
    thickness = t.number("axial_thickness_mm", required=True)
    _positive(t, "axial_thickness_mm", thickness)
    _at_most(t, "axial_thickness_mm", thickness, MAX_LENGTH_MM, " mm")
    fresnel = t.boolean("fresnel", False)
    t.finish()
    return Prism(n, azimuth % 360.0, distance, thickness, apex_deg, power, fresnel)


def _parse_render(t: _SectionReader) -> Render:
    d = Render()
    samples = t.integer("samples", d.samples)
    if samples < 1:
        raise t.error("samples", f"must be >= 1, got {samples}")
    _at_most(t, "samples", samples, MAX_SAMPLES)
    seed = t.integer("seed", d.seed)
    if seed < 0:
        raise t.error("seed", f"must be >= 0, got {seed}")
    _at_most(t, "seed", seed, MAX_SEED)
    threads = t.integer("threads", d.threads)
    if threads < 0:
        raise t.error("threads", f"must be >= 0 (0 = all cores), got {threads}")
    _at_most(t, "threads", threads, MAX_THREADS)
    strength = t.number("backlight_strength", d.backlight_strength)
    _positive(t, "backlight_strength", strength)
    if not BACKLIGHT_RANGE[0] <= strength <= BACKLIGHT_RANGE[1]:
        raise t.error("backlight_strength", f"must be in [{BACKLIGHT_RANGE[0]:g}, {BACKLIGHT_RANGE[1]:g}], "
                      f"got {strength:g}")
    segments = t.integer("hole_segments", d.hole_segments)
    if segments != 0 and (segments < 16 or segments % 4):
        raise t.error("hole_segments", f"must be 0 (automatic) or a multiple of 4 >= 16, got {segments}")
    _at_most(t, "hole_segments", segments, MAX_HOLE_SEGMENTS)
    regions = t.boolean("regions", d.regions)  # type: ignore[arg-type]  (None: automatic)
    t.finish()
    return Render(samples, seed, threads, strength, segments, regions)


def _parse_paper(t: _SectionReader, has_plate: bool) -> str:
    figure = t.string("figure", "")
    t.finish()
    if not t.has("figure"):
        raise t.error("figure", "is missing")
    if figure not in PAPER_FIGURES:
        raise t.error("figure", f"must be one of {', '.join(map(repr, PAPER_FIGURES))}, got {shorten(repr(figure))}")
    if not has_plate:
        raise t.error("figure", f"the paper's {figure} photographs the plate; this scene has [collimators]")
    return figure


def from_dict(data: Mapping[str, Any], source: str = "") -> Scene:
    """Validate a parsed scene file (or ``Scene.to_dict()``) into a ``Scene``."""
    top = _SectionReader(source, "", dict(data))
    title = top.string("title", "")
    has_plate, has_col = top.has("plate"), top.has("collimators")
    if has_plate == has_col:
        raise SpecError(source, "plate", "give exactly one of [plate] and [collimators]")
    camera = _parse_camera(_SectionReader(source, "camera", top.raw("camera", required=True)), has_plate)
    plate = _parse_plate(_SectionReader(source, "plate", top.raw("plate"))) if has_plate else None
    col = _parse_collimators(_SectionReader(source, "collimators", top.raw("collimators"))) if has_col else None
    prism = _parse_prism(_SectionReader(source, "prism", top.raw("prism"))) if top.has("prism") else None
    render = _parse_render(_SectionReader(source, "render", top.raw("render", {})))
    paper = _parse_paper(_SectionReader(source, "paper", top.raw("paper")), has_plate) if top.has("paper") else ""
    top.finish()
    return Scene(camera, plate, col, prism, render, title, source, paper)


def load(path: str | Path) -> Scene:
    """Read and validate a scene file; raises ``SpecError`` naming the file and key."""
    path = Path(path)
    data = read_regular_file(path, MAX_SCENE_FILE_BYTES, "scene file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError(str(path), "", f"not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(str(path), "", f"not valid TOML ({exc})") from None
    except RecursionError:
        raise SpecError(str(path), "", "not a usable TOML file (nested too deeply)") from None
    except (ValueError, MemoryError) as exc:  # e.g. an integer literal beyond Python's digit limit
        raise SpecError(str(path), "", f"not a usable TOML file ({exc})") from None
    return from_dict(data, str(path))


def read_regular_file(path: str | Path, max_bytes: int, what: str) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``; ``SpecError`` naming it otherwise.

    Opened without blocking, so a FIFO or a device is refused, never waited on.
    """
    path = str(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise SpecError(path, "", f"cannot read the {what} ({exc.strerror})") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise SpecError(path, "", f"cannot read the {what}: not a regular file")
        if info.st_size > max_bytes:
            raise SpecError(path, "", f"the {what} has {info.st_size} bytes; at most {max_bytes} are read")
        with os.fdopen(os.dup(fd), "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise SpecError(path, "", f"cannot read the {what} ({exc.strerror})") from None
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise SpecError(path, "", f"the {what} has more than {max_bytes} bytes")
    return data


def dumps_toml(scene: Scene) -> str:
    """Write a scene back as a TOML scene file (round-trips through ``load``)."""
    lines: list[str] = []
    data = scene.to_dict()
    if "title" in data:
        lines.append(f"title = {_toml_value(data.pop('title'))}")
        lines.append("")
    for table, values in data.items():
        lines.append(f"[{table}]")
        for key, value in values.items():
            lines.append(f"{key} = {_toml_value(value)}")
        lines.append("")
    return "\n".join(lines)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"cannot write {value!r} as TOML")
