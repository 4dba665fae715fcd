"""Build a validated scene as Blender objects and Cycles settings for one exposure.

Scale: 1 Blender unit = 1 m (scene mm x 0.001).  The Blender camera sits at
the origin, so its local frame (looking down -Z, +Y up, +X right) is the scene
frame of ``prismlab.scene.frames``.  Everything goes into the collection
``prismlab``; building again replaces it.  The camera is built here; the
target and each optic of the exposure by its kind's builder
(``prismlab.blender.builders``: the hole plate, the collimators in the World,
the prism parented to the camera); the World is black unless the target
lights it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import bpy
from mathutils import Matrix, Vector

from ..optics.render_plan import RenderPlan, plan_render
from ..render_folder import EXPOSURES
from ..scene.frames import blender_sensor_mm
from ..scene import parts
from ..scene.model import Scene, untipped
from . import builders, compat
from .settings import SETTINGS
from .builders.base import COLLECTION, MM, BuildContext, black

@dataclass(frozen=True)
class BuiltExposure:
    """The objects of one built exposure: the camera, the parts' objects by name ("plate", "backlight",
    "prism", "optic.0", ...), the World, and what the builders recorded (``facts``: "hole_segments")."""

    camera: bpy.types.Object
    objects: dict
    world: bpy.types.World
    facts: dict
    context: BuildContext | None = None  # what the builders built it with (``place_target``)

    @property
    def plate(self) -> bpy.types.Object | None:
        return self.objects.get("plate")

    @property
    def backlight(self) -> bpy.types.Object | None:
        return self.objects.get("backlight")

    @property
    def prism(self) -> bpy.types.Object | None:
        return self.objects.get("prism")

    @property
    def hole_segments(self) -> int:
        """Polygon segments of each hole (0 without a plate)."""
        return self.facts.get("hole_segments", 0)

    def optic(self, index: int) -> bpy.types.Object | None:
        """The Blender object of ``scene.optics[index]`` (built in the after exposure only)."""
        return self.objects.get(f"optic.{index}")


# --------------------------------------------------------------------------- bpy


KEPT = "prismlab_kept"  # the collection's custom property naming the target's objects a build kept (``build``)


def _clear_collection(bpy_scene: bpy.types.Scene, keep: dict | None = None) -> bpy.types.Collection:
    """An empty ``prismlab`` collection linked to the scene; the old one's objects and data removed, but for
    the objects named in ``keep`` (``_kept_target``), which stay in it."""
    old = bpy.data.collections.get(COLLECTION)
    kept = set((keep or {}).get("objects", {}).values())
    if old is not None:
        for obj in list(old.all_objects):
            if obj.name in kept:
                continue
            data = obj.data
            bpy.data.objects.remove(obj)
            if data is not None and data.users == 0:
                if isinstance(data, bpy.types.Mesh):
                    bpy.data.meshes.remove(data)
                elif isinstance(data, bpy.types.Camera):
                    bpy.data.cameras.remove(data)
        if not kept:
            bpy.data.collections.remove(old)
    for mat in list(bpy.data.materials):
        if mat.name.startswith(COLLECTION + ".") and mat.users == 0:
            bpy.data.materials.remove(mat)
    if kept:
        return old
    coll = bpy.data.collections.new(COLLECTION)
    bpy_scene.collection.children.link(coll)
    return coll


def target_key(scene: Scene) -> str:
    """What a target's objects are built from, as a key: the scene file but its title, its optics, camera
    tipping and the render's seed, samples and threads (``Builder.KEEPS``: such a target's objects depend on
    nothing else, in either exposure)."""
    import hashlib
    import json

    data = {k: v for k, v in scene.to_dict().items() if k not in ("title", "paper", parts.OPTICS_SECTION,
                                                                   *parts.own_sections(parts.OPTIC))}
    data["camera"] = untipped(data["camera"])
    data["render"] = {k: v for k, v in data["render"].items() if k not in ("seed", "samples", "threads")}
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=repr).encode()).hexdigest()


def _kept_target(bpy_scene: bpy.types.Scene, key: str | None) -> dict | None:
    """The record of the target's objects kept in the ``prismlab`` collection by an earlier ``build`` of a
    target of ``key`` (its objects' and shared black material's names, the builder's facts), when they are all
    still there; else None."""
    import json

    coll = bpy.data.collections.get(COLLECTION)
    if key is None or coll is None or coll.name not in bpy_scene.collection.children:
        return None
    try:
        record = json.loads(coll.get(KEPT, "{}"))
    except ValueError:
        return None
    if record.get("key") != key or bpy.data.materials.get(record.get("black", "")) is None:
        return None
    if not all(coll.objects.get(name) is not None for name in record["objects"].values()):
        return None
    return record


def _camera(coll, scene: Scene, exposure: str, clip_m: tuple[float, float]) -> bpy.types.Object:
    cam = bpy.data.cameras.new(f"{COLLECTION}.camera")
    cam.type = "PERSP"
    cam.lens_unit = "MILLIMETERS"
    cam.lens = scene.image_distance_mm
    cam.sensor_fit = "HORIZONTAL"
    cam.sensor_width, cam.sensor_height = blender_sensor_mm(scene)
    cam.shift_x = cam.shift_y = 0.0
    cam.dof.use_dof = False
    cam.clip_start, cam.clip_end = clip_m
    obj = bpy.data.objects.new(f"{COLLECTION}.camera", cam)
    coll.objects.link(obj)
    tip = math.radians(scene.camera.tip_deg) if exposure == "after" else 0.0
    psi = math.radians(scene.camera.tip_azimuth_deg)
    obj.matrix_world = Matrix.Rotation(tip, 4, Vector((math.sin(psi), -math.cos(psi), 0.0)))
    return obj


def _world(scene: Scene) -> bpy.types.World:
    """Black, unless the target lights it (collimators: ``builders.collimators``)."""
    world = bpy.data.worlds.get(f"{COLLECTION}.world") or bpy.data.worlds.new(f"{COLLECTION}.world")
    world.cycles.sampling_method = "NONE"
    tree = compat.node_tree(world)
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputWorld")
    background = tree.nodes.new("ShaderNodeBackground")
    background.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    tree.links.new(background.outputs[0], out.inputs["Surface"])
    background.inputs["Strength"].default_value = 0.0
    builders.builder(scene.target.KIND).world(scene.target, scene, tree, background)
    return world


def configure_cycles(bpy_scene: bpy.types.Scene, scene: Scene) -> None:
    """Apply ``prismlab.blender.settings.SETTINGS`` and the scene's resolution, samples, seed and threads."""
    blocks = {
        "render": bpy_scene.render,
        "image_settings": bpy_scene.render.image_settings,
        "cycles": bpy_scene.cycles,
        "view_layer_cycles": bpy_scene.view_layers[0].cycles,
        "view_settings": bpy_scene.view_settings,
        "unit_settings": bpy_scene.unit_settings,
    }
    for block, values in SETTINGS.items():
        for name, value in values.items():
            if compat.has_setting(block, blocks[block], name):
                setattr(blocks[block], name, value)
    r = bpy_scene.render
    r.resolution_x, r.resolution_y = scene.camera.resolution_px
    r.threads_mode = "FIXED" if scene.render.threads else "AUTO"
    if scene.render.threads:
        r.threads = scene.render.threads
    for name in dir(r):
        if name.startswith("use_stamp"):
            setattr(r, name, False)
    c = bpy_scene.cycles
    c.samples = scene.render.samples
    c.seed = scene.render.seed


def build(scene: Scene, exposure: str, bpy_scene: bpy.types.Scene | None = None,
          plan: RenderPlan | None = None, keep: bool = False) -> BuiltExposure:
    """Build ``exposure`` ('before': no optics, no tipping; 'after': as written) of a checked scene, with its
    render plan (made here when not given).  With ``keep``, a target whose builder ``KEEPS`` its objects
    keeps those an earlier build (with ``keep``) made of the same target (``target_key``) instead of
    building them again: the camera and the optics are built anew, the rest of the collection removed."""
    if exposure not in EXPOSURES:
        raise ValueError(f"exposure must be one of {EXPOSURES}, got {exposure!r}")
    plan = plan or plan_render(scene, "plain")  # its meshes and camera only: any sampling
    optics = plan.exposures[exposure].optics
    bpy_scene = bpy_scene or bpy.context.scene
    target = builders.builder(scene.target.KIND)
    key = target_key(scene) if keep and target.KEEPS else None
    kept = _kept_target(bpy_scene, key)
    coll = _clear_collection(bpy_scene, kept)
    coll.pop(KEPT, None)
    camera = _camera(coll, scene, exposure, plan.clip_m)
    bpy_scene.camera = camera
    ctx = BuildContext(coll, camera, exposure, plan, bpy.data.materials[kept["black"]] if kept else black())
    if kept:
        ctx.objects.update({part: coll.objects[name] for part, name in kept["objects"].items()})
        ctx.facts.update(kept["facts"])
    else:
        target.objects(scene.target, scene, ctx)
    if key is not None:
        import json

        coll[KEPT] = json.dumps({"key": key, "objects": {part: obj.name for part, obj in ctx.objects.items()},
                                 "facts": ctx.facts, "black": ctx.black.name})
    for index, optic in enumerate(optics):
        builders.builder(optic.KIND).objects(optic, scene, ctx, index)
    world = _world(scene)
    bpy_scene.world = world
    configure_cycles(bpy_scene, scene)
    return BuiltExposure(camera, ctx.objects, world, ctx.facts, ctx)


def place_target(scene: Scene, built: BuiltExposure, pose) -> list[bpy.types.Object]:
    """A moving target (a board, ``TargetPart.MOVES``) at one capture's ``pose`` in a built exposure, by its
    kind's builder; the objects of the pose before are removed first.  Returns the target's objects."""
    ctx = built.context
    for name in ctx.posed:
        obj = ctx.objects.pop(name)
        data = obj.data
        bpy.data.objects.remove(obj)
        if isinstance(data, bpy.types.Mesh) and data.users == 0:
            bpy.data.meshes.remove(data)
    ctx.pose = pose
    before = set(ctx.objects)
    builders.builder(scene.target.KIND).objects(scene.target, scene, ctx)
    ctx.posed = [name for name in ctx.objects if name not in before]
    return [ctx.objects[name] for name in ctx.posed]


def seams_mm(scene: Scene, built: BuiltExposure) -> dict[tuple[int, int], object]:
    """{(optic i, surface k): edges (S, 2, 3) between the triangles Cycles renders of it, camera frame, mm}
    of every optic built (``builders.Builder.seams_mm``)."""
    out = {}
    for index, optic in enumerate(scene.optics):
        obj = built.optic(index)
        if obj is not None:
            for k, seams in builders.builder(optic.KIND).seams_mm(optic, obj).items():
                out[(index, k)] = seams
    return out
