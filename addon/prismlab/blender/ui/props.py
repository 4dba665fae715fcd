"""The Prism Effect properties (``Scene.prismlab``) and their conversion to and from a scene.

Blender stores float properties in 32 bits; values loaded from a file and not
edited are written back with their original 64-bit value.
"""
from __future__ import annotations

import json
import struct
from typing import Any

import bpy
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, IntProperty, IntVectorProperty,
                       StringProperty)

from ...scene.errors import SpecError
from ...scene.model import SEMIDIAGONALS, Render, Scene
from ...scene.reader import from_dict

PANEL_SOURCE = "Prism Effect panel"


def _float32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def _float64_of_property(value: float, loaded: Any) -> float:
    """The 64-bit value a 32-bit property stands for: the loaded one if unchanged, else the shortest decimal."""
    if isinstance(loaded, (int, float)) and not isinstance(loaded, bool) and _float32(loaded) == _float32(value):
        return float(loaded)
    for digits in range(6, 10):
        short = float(f"{value:.{digits}g}")
        if _float32(short) == _float32(value):
            return short
    return float(value)


class PRISMLAB_PG_scene(bpy.types.PropertyGroup):
    """One scene file's parameters (mm and degrees, as in the file)."""

    title: StringProperty(name="Title")
    scene_file: StringProperty(name="Scene file", subtype="FILE_PATH")
    loaded: StringProperty(name="Loaded scene", description="The last loaded scene, as JSON", options={"HIDDEN"})
    output_dir: StringProperty(name="Output folder", subtype="DIR_PATH",
                               description="Where Render exposures writes (empty: renders/<scene file stem>/)")
    force: BoolProperty(name="Overwrite", description="Write into a non-empty output folder")

    focal_length_mm: FloatProperty(name="Focal length (mm)", default=90.9, min=1e-3, precision=4)
    reduction: FloatProperty(name="Reduction", default=1.97, min=1e-3, precision=4,
                             description="Object distance u = f (1 + reduction)")
    sensor_mm: FloatProperty(name="Sensor width (mm)", default=240.0, min=1e-3, precision=4)
    resolution_px: IntVectorProperty(name="Resolution (px)", size=2, default=(2000, 2000), min=8)
    tip_deg: FloatProperty(name="Tip (deg)", default=0.0, min=0.0, max=44.999, precision=6)
    tip_azimuth_deg: FloatProperty(name="Tip azimuth (deg)", default=0.0, precision=4)

    targets: EnumProperty(name="Targets", items=[
        ("PLATE", "Plate", "A backlit plate with holes along its diagonals"),
        ("COLLIMATORS", "Collimators", "Targets at infinity along the semi-diagonals"),
    ])
    pitch_mm: FloatProperty(name="Pitch (mm)", default=12.7, min=1e-3, precision=4)
    holes_per_semidiagonal: IntProperty(name="Holes per semi-diagonal", default=18, min=1)
    hole_diameter_mm: FloatProperty(name="Hole diameter (mm)", default=3.175, min=1e-3, precision=4)
    thickness_mm: FloatProperty(name="Plate thickness (mm)", default=0.0, min=0.0, precision=4)
    keep_every_I: IntProperty(name="Keep every (I)", default=1, min=1)
    keep_every_II: IntProperty(name="Keep every (II)", default=1, min=1)
    keep_every_III: IntProperty(name="Keep every (III)", default=1, min=1)
    keep_every_IV: IntProperty(name="Keep every (IV)", default=1, min=1)
    angles_deg: StringProperty(name="Angles (deg)", default="0, 7.5, 15, 22.5, 30, 37.5, 45",
                               description="Collimator angles beta, comma separated")
    diameter_arcmin: FloatProperty(name="Diameter (arcmin)", default=20.0, min=1e-3, precision=4)
    use_I: BoolProperty(name="I", default=True)
    use_II: BoolProperty(name="II", default=True)
    use_III: BoolProperty(name="III", default=True)
    use_IV: BoolProperty(name="IV", default=True)

    use_prism: BoolProperty(name="Prism", default=True)
    prism_by: EnumProperty(name="Prism given by", items=[
        ("POWER", "Power", "Power in prism dioptres"),
        ("APEX", "Apex angle", "Apex angle in degrees"),
    ])
    power_prism_dioptres: FloatProperty(name="Power (prism dioptres)", default=5.0, min=1e-6, precision=4)
    apex_deg: FloatProperty(name="Apex (deg)", default=5.7, min=1e-6, precision=6)
    refractive_index: FloatProperty(name="Refractive index", default=1.5, min=1.0001, precision=4)
    base_azimuth_deg: FloatProperty(name="Base azimuth (deg)", default=225.0, precision=4)
    distance_mm: FloatProperty(name="Distance (mm)", default=14.0, min=1e-3, precision=4)
    axial_thickness_mm: FloatProperty(name="Axial thickness (mm)", default=4.0, min=1e-3, precision=4)
    fresnel: BoolProperty(name="Fresnel (glass)", default=False,
                          description="Glass BSDF with Fresnel reflections instead of a clean Refraction BSDF")

    samples: IntProperty(name="Samples", default=Render.samples, min=1)
    seed: IntProperty(name="Seed", default=Render.seed, min=0)
    threads: IntProperty(name="Threads", default=Render.threads, min=0, description="0 = all cores")
    backlight_strength: FloatProperty(name="Backlight", default=Render.backlight_strength, min=1e-6)
    hole_segments: IntProperty(name="Hole segments", default=Render.hole_segments, min=0,
                               description="0 = automatic")
    regions: EnumProperty(name="Frame", items=[
        ("AUTO", "Automatic", "Regions wherever exact: full frame with a Fresnel prism, else regions"),
        ("REGIONS", "Regions", "Render only a window about each target (pixels bit-identical to a full render)"),
        ("FULL", "Full frame", "Render the whole frame"),
    ])


def scene_dict(props: PRISMLAB_PG_scene) -> dict[str, Any]:
    """The properties as a scene-file dictionary (not yet validated)."""
    loaded = json.loads(props.loaded) if props.loaded else {}

    def number(table: str, key: str) -> float:
        return _float64_of_property(getattr(props, key), loaded.get(table, {}).get(key))

    data: dict[str, Any] = {}
    if props.title:
        data["title"] = props.title
    data["camera"] = {"focal_length_mm": number("camera", "focal_length_mm"),
                      "sensor_mm": number("camera", "sensor_mm"),
                      "resolution_px": list(props.resolution_px),
                      "tip_deg": number("camera", "tip_deg"),
                      "tip_azimuth_deg": number("camera", "tip_azimuth_deg")}
    if props.targets == "PLATE":
        data["camera"]["reduction"] = number("camera", "reduction")
        original = loaded.get("plate", {}).get("keep_every", {})
        keep = {s: getattr(props, f"keep_every_{s}") for s in SEMIDIAGONALS}
        data["plate"] = {"pitch_mm": number("plate", "pitch_mm"),
                         "holes_per_semidiagonal": props.holes_per_semidiagonal,
                         "hole_diameter_mm": number("plate", "hole_diameter_mm"),
                         "thickness_mm": number("plate", "thickness_mm"),
                         "keep_every": {s: k for s, k in keep.items() if k != 1 or s in original}}
    else:
        try:
            angles = [float(a) for a in props.angles_deg.replace(",", " ").split()]
        except ValueError:
            raise SpecError(PANEL_SOURCE, "collimators.angles_deg",
                                 f"must be numbers separated by commas, got {props.angles_deg!r}") from None
        data["collimators"] = {"angles_deg": angles,
                               "diameter_arcmin": number("collimators", "diameter_arcmin"),
                               "semidiagonals": [s for s in SEMIDIAGONALS if getattr(props, f"use_{s}")]}
    if props.use_prism:
        data["prism"] = {"refractive_index": number("prism", "refractive_index"),
                         "base_azimuth_deg": number("prism", "base_azimuth_deg"),
                         "distance_mm": number("prism", "distance_mm"),
                         "axial_thickness_mm": number("prism", "axial_thickness_mm"),
                         "fresnel": props.fresnel}
        given = "power_prism_dioptres" if props.prism_by == "POWER" else "apex_deg"
        data["prism"][given] = number("prism", given)
    if "optics" in loaded and not props.use_prism:  # [[optics]] the panel has no properties for: kept as loaded
        data["optics"] = loaded["optics"]
    data["render"] = {"samples": props.samples, "seed": props.seed, "threads": props.threads,
                      "backlight_strength": number("render", "backlight_strength"),
                      "hole_segments": props.hole_segments}
    if props.regions != "AUTO":
        data["render"]["regions"] = props.regions == "REGIONS"
    if "paper" in loaded and props.targets == "PLATE":  # a loaded figure of the paper stays one ([paper] figure)
        data["paper"] = dict(loaded["paper"])
    return data


def scene_from_props(props: PRISMLAB_PG_scene) -> Scene:
    """Validate the properties into a Scene (``SpecError`` names the key)."""
    return from_dict(scene_dict(props), PANEL_SOURCE)


def set_props(props: PRISMLAB_PG_scene, scene: Scene, path: str) -> None:
    """Fill the properties from a validated scene."""
    data = scene.to_dict()
    props.loaded = json.dumps(data)
    props.scene_file = path
    props.title = scene.title
    cam = scene.camera
    props.focal_length_mm, props.sensor_mm = cam.focal_length_mm, cam.sensor_mm
    props.resolution_px = cam.resolution_px
    props.tip_deg, props.tip_azimuth_deg = cam.tip_deg, cam.tip_azimuth_deg
    if scene.plate is not None:
        props.targets = "PLATE"
        props.reduction = cam.reduction
        plate = scene.plate
        props.pitch_mm, props.hole_diameter_mm, props.thickness_mm = (
            plate.pitch_mm, plate.hole_diameter_mm, plate.thickness_mm)
        props.holes_per_semidiagonal = plate.holes_per_semidiagonal
        keep = dict(plate.keep_every)
        for s in SEMIDIAGONALS:
            setattr(props, f"keep_every_{s}", keep.get(s, 1))
    else:
        props.targets = "COLLIMATORS"
        col = scene.collimators
        props.angles_deg = ", ".join(f"{a:g}" if float(f"{a:g}") == a else repr(a) for a in col.angles_deg)
        props.diameter_arcmin = col.diameter_arcmin
        for s in SEMIDIAGONALS:
            setattr(props, f"use_{s}", s in col.semidiagonals)
    props.use_prism = scene.prism is not None
    if scene.prism is not None:
        p = scene.prism
        props.refractive_index, props.base_azimuth_deg = p.refractive_index, p.base_azimuth_deg
        props.distance_mm, props.axial_thickness_mm, props.fresnel = p.distance_mm, p.axial_thickness_mm, p.fresnel
        props.apex_deg = p.apex_deg
        if p.power_prism_dioptres is not None:
            props.prism_by, props.power_prism_dioptres = "POWER", p.power_prism_dioptres
        else:
            props.prism_by = "APEX"
    r = scene.render
    props.samples, props.seed, props.threads = r.samples, r.seed, r.threads
    props.backlight_strength, props.hole_segments = r.backlight_strength, r.hole_segments
    props.regions = "AUTO" if r.regions is None else "REGIONS" if r.regions else "FULL"


CLASSES = (PRISMLAB_PG_scene,)
