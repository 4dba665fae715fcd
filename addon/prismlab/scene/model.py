"""The scene as validated, immutable dataclasses, and the limits every scene file is checked against.

Units in files are mm and degrees; the contract is documented in
``docs/scene-format.md``.  Frame: the lens centre (front nodal point) is the
origin, the optical axis toward the targets is -Z, +X is right and +Y is up in
the rendered image.  ``prismlab.scene.reader`` checks everything that follows from the file
alone; checks that need the exact ray trace (targets in the frame, prism
covering the field, total reflection off axis) live in
``prismlab.optics.trace.check_scene`` and raise the same ``SpecError``.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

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
# measured beside the paper's Tables 1 and 2 (``prismlab.report.paper_values``).
PAPER_FIGURES = ("fig6", "fig9")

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
MAX_AZIMUTH_DEG = 360.0  # an azimuth beyond one turn either way has no meaning (1e300 rendered)
BACKLIGHT_RANGE = (1e-3, 1e6)


@dataclass(frozen=True)
class Camera:
    """The copying camera: a pinhole at the lens centre."""

    focal_length_mm: float
    sensor_mm: float
    resolution_px: tuple[int, int]
    reduction: float | None = None
    tip_deg: float = 0.0
    tip_azimuth_deg: float = 0.0
    # labels of targets not photographed because their images fall outside this frame (set by
    # optics.checks.fit_frame for a frame the user typed; their holes are not cut, nothing expects them)
    outside_frame: tuple[str, ...] = ()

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
    # render only a window about each target (prismlab.optics.geometry.target_windows); None: wherever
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
        """Every target photographed: the layout's (``layout_targets``) less those outside the frame."""
        outside = self.camera.outside_frame
        return tuple(t for t in self.layout_targets() if t.label not in outside) if outside else self.layout_targets()

    def layout_targets(self) -> tuple[Target, ...]:
        """Every open target of the layout: the centre '0' first, then I..IV outward."""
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
        if self.camera.outside_frame:
            cam["outside_frame"] = list(self.camera.outside_frame)
        else:
            del cam["outside_frame"]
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


def target_label(semidiagonal: str, position: int | float) -> str:
    """A target's label: its semi-diagonal and its hole number or collimator angle (``"I-3"``, ``"IV-22.5"``)."""
    return f"{semidiagonal}-{position:g}" if isinstance(position, float) else f"{semidiagonal}-{position}"


def _plate_targets(plate: Plate, u: float) -> tuple[Target, ...]:
    targets = [Target("0", "0", 0, 0.0, position_mm=(0.0, 0.0, -u))]
    for s in SEMIDIAGONALS:
        sx, sy = SEMIDIAGONAL_UNIT[s]
        for k in range(1, plate.holes_per_semidiagonal + 1):
            if not plate.is_open(s, k):
                continue
            r = k * plate.pitch_mm
            targets.append(
                Target(target_label(s, k), s, k, math.degrees(math.atan2(r, u)), position_mm=(r * sx, r * sy, -u))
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
                    target_label(s, beta),
                    s,
                    i,
                    beta,
                    direction=(math.sin(b) * sx, math.sin(b) * sy, -math.cos(b)),
                )
            )
    return tuple(targets)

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
