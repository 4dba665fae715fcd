"""The scene as validated, immutable dataclasses, and the limits every scene file is checked against.

Units in files are mm and degrees; the contract is documented in
``docs/scene-format.md``.  Frame: the lens centre (front nodal point) is the
origin, the optical axis toward the targets is -Z, +X is right and +Y is up in
the rendered image.  A scene is a camera, one target and the optics from the lens
outward: parts, whose kinds (``prismlab.scene.parts``) live in ``prismlab.optics``.
``prismlab.scene.reader`` checks everything that follows from the file alone;
checks that need the exact ray trace (targets in the frame, prism covering the
field, total reflection off axis) live in ``prismlab.optics.checks`` and raise
the same ``SpecError``.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from . import frames
from .parts import KIND_KEY, OPTICS_SECTION, TARGET_SECTION, OpticPart, TargetPart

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
MAX_OPTICS = 16  # [[optics]] tables of a scene
MAX_COLLIMATOR_ANGLES = 100
MAX_HOLE_SEGMENTS = 4096
MAX_LENGTH_MM = 1e6  # every length: focal length, sensor, pitch, distances, thicknesses
MAX_REDUCTION = 1e4
MAX_REFRACTIVE_INDEX = 5.0
MAX_DIAMETER_ARCMIN = 600.0
MAX_AZIMUTH_DEG = 360.0  # an azimuth beyond one turn either way has no meaning (1e300 rendered)
BACKLIGHT_RANGE = (1e-3, 1e6)
TIPPING_KEYS = ("tip_deg", "tip_azimuth_deg")
"""``[camera]``'s keys of its tipping, which the before exposure (an untipped camera) never reads."""


def untipped(camera: dict[str, Any]) -> dict[str, Any]:
    """A ``[camera]`` section's dict without its tipping (``TIPPING_KEYS``): what a key of what an untipped
    camera sees is built from (the before exposure's trace, a target's Blender objects, its parts' check)."""
    return {k: v for k, v in camera.items() if k not in TIPPING_KEYS}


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

    def to_section(self) -> dict[str, Any]:
        """The resolved ``[camera]`` section (``Scene.to_dict``)."""
        cam = dict(vars(self))  # asdict's values: plain numbers and tuples of them, listed below
        cam["resolution_px"] = list(self.resolution_px)
        if self.reduction is None:
            del cam["reduction"]
        if self.outside_frame:
            cam["outside_frame"] = list(self.outside_frame)
        else:
            del cam["outside_frame"]
        return cam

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
class Render:
    """Cycles settings of the exposures; every key is optional in the file."""

    samples: int = 64
    seed: int = 0
    threads: int = 0
    backlight_strength: float = 1.0
    hole_segments: int = 0
    # render only a window about each target (prismlab.optics.render_plan.target_windows); None: wherever
    # exact, i.e. unless a part casts light outside them, such as a prism's Fresnel ghosts (Scene.render_regions)
    regions: bool | None = None

    def to_section(self) -> dict[str, Any]:
        """The resolved ``[render]`` section (``Scene.to_dict``)."""
        out = asdict(self)
        if self.regions is None:
            del out["regions"]
        return out


@dataclass(frozen=True)
class Target:
    """One feature of the target (``TargetPart.features``): a hole of the plate, a collimator.

    ``position_mm`` is the feature's centre (X, Y, Z) in world coordinates (a
    hole's on the plate); ``direction`` is the unit world direction of a
    feature at infinity (a collimator).  Exactly one of the two is set.
    ``index`` is the hole number k, or the position of the collimator angle in
    ``angles_deg``; ``semidiagonal`` and ``beta_deg`` name it in the paper's
    terms (its semi-diagonal and field angle).
    """

    label: str
    semidiagonal: str
    index: int
    beta_deg: float
    position_mm: tuple[float, float, float] | None = None
    direction: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class Scene:
    """A validated scene file: a camera, one target, the optics from the lens outward (``scene.parts``)."""

    camera: Camera
    target: TargetPart
    optics: tuple[OpticPart, ...] = ()
    render: Render = field(default_factory=Render)
    title: str = ""
    source: str = ""
    # ``[paper] figure``: the paper's figure this scene re-creates ("fig6", "fig9"), or "" for any other scene
    paper_figure: str = ""

    def part(self, kind: str):
        """The target if of ``kind``, else the first optic of ``kind``; None without one."""
        if self.target.KIND == kind:
            return self.target
        return next((o for o in self.optics if o.KIND == kind), None)

    # The paper's parts by name, for Washer's analysis (None where the scene has none).
    @property
    def plate(self):
        """The hole plate (``optics.hole_plate.Plate``), or None."""
        return self.part("plate")

    @property
    def collimators(self):
        """The collimator bank (``optics.collimators.Collimators``), or None."""
        return self.part("collimators")

    @property
    def prism(self):
        """The thin prism (``optics.wedge.Prism``), or None."""
        return self.part("prism")

    def optic_key(self, index: int) -> str:
        """The file section of ``optics[index]`` as messages name it: its own ("prism") or ``optics[i]``."""
        optic = self.optics[index]
        return optic.SECTION if len(self.optics) == 1 and optic.SECTION else f"{OPTICS_SECTION}[{index}]"

    @property
    def object_distance_mm(self) -> float | None:
        """u = f (1 + reduction): lens centre to the plate; None for targets at infinity."""
        if self._focused_at_infinity:
            return None
        return self.camera.focal_length_mm * (1.0 + self.camera.reduction)

    @property
    def image_distance_mm(self) -> float:
        """v = f (1 + 1/reduction), the pinhole's focal length; v = f for targets at infinity."""
        if self._focused_at_infinity:
            return self.camera.focal_length_mm
        return self.camera.focal_length_mm * (1.0 + 1.0 / self.camera.reduction)

    @property
    def _focused_at_infinity(self) -> bool:
        """v = f: a target at infinity, or a board (``TargetPart.AT_INFINITY``: no ``[camera] reduction``)."""
        return self.target.AT_INFINITY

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
        """Every feature photographed, the centre "0" first: the target's (``layout_targets``) less those
        outside the frame (``camera.outside_frame``)."""
        outside = self.camera.outside_frame
        return tuple(t for t in self.layout_targets() if t.label not in outside) if outside else self.layout_targets()

    def layout_targets(self) -> tuple[Target, ...]:
        """Every feature of the target: the centre "0" first (``TargetPart.features``)."""
        return self.target.features(self)

    def to_dict(self) -> dict[str, Any]:
        """The resolved scene file (every default filled in), TOML/JSON-ready."""
        out: dict[str, Any] = {}
        if self.title:
            out["title"] = self.title
        out["camera"] = self.camera.to_section()
        out.update(self.part_sections())
        out["render"] = self.render.to_section()
        if self.paper_figure:
            out["paper"] = {"figure": self.paper_figure}
        return out

    def part_sections(self) -> dict[str, Any]:
        """The target's and the optics' resolved file sections (as in ``to_dict``)."""
        return _part_sections(self.target, self.optics)

    @property
    def render_regions(self) -> bool:
        """Whether the exposures are region-rendered: ``[render] regions`` if given, else wherever
        region rendering is exact (no prism with Fresnel reflections, whose ghosts fall outside the windows)."""
        if self.render.regions is not None:
            return self.render.regions
        return all(part.regions_exact for part in (self.target, *self.optics))


def target_label(semidiagonal: str, position: int | float) -> str:
    """A target's label: its semi-diagonal and its hole number or collimator angle (``"I-3"``, ``"IV-22.5"``)."""
    return f"{semidiagonal}-{position:g}" if isinstance(position, float) else f"{semidiagonal}-{position}"


def _part_sections(target: TargetPart, optics: tuple[OpticPart, ...]) -> dict[str, Any]:
    """The parts' file sections: each in its own section where it has one (a single optic), else
    ``[target]`` and ``[[optics]]`` tables naming their ``kind``."""
    out: dict[str, Any] = {}
    if target.SECTION:
        own = target.to_section()
        out[target.SECTION] = {KIND_KEY: target.KIND, **own} if target.SHARED_SECTION else own
    else:
        out[TARGET_SECTION] = {KIND_KEY: target.KIND, **target.to_section()}
    out.update(target.companion_sections())
    if len(optics) == 1 and optics[0].SECTION:
        out[optics[0].SECTION] = optics[0].to_section()
    elif optics:
        out[OPTICS_SECTION] = [{KIND_KEY: optic.KIND, **optic.to_section()} for optic in optics]
    return out
