"""Build a validated scene as Blender objects and Cycles settings for one exposure.

Scale: 1 Blender unit = 1 m (scene mm x 0.001).  The Blender camera sits at
the origin, so its local frame (looking down -Z, +Y up, +X right) is the scene
frame of ``prismlab.scene``.  Everything goes into the collection ``prismlab``;
building again replaces it.

* Plate (``[plate]``): an opaque black mesh, square in X-Y, front face at
  Z = -u (back face at Z = -u - T when it has a thickness T), with real
  polygonal holes.  The mesh is a grid of square cells of side ``pitch_mm``
  aligned with the diagonals, so every hole sits at the centre of its own cell
  and shares the cell's corners with its neighbours (no T-junctions, no cracks);
  a blanked hole is a plain cell.  Each hole is a regular N-gon whose vertices
  lie at the minimax radius 2r / (1 + cos(pi/N)), so the outline departs from
  the true circle by at most r tan^2(pi/2N) on either side.  A uniform emitter
  (the backlight) larger than the plate sits behind it.
* Collimators (``[collimators]``): targets truly at infinity.  The World
  shader emits only for ray directions D within the angular radius rho of a
  target direction t, tested as |D - t| < 2 sin(rho/2) (a chord, well
  conditioned in float32 where a dot product near 1 is not).
* The prism (``after`` exposure only): a cylinder of the trace's aperture radius
  about the camera axis, cut by the two faces of ``prismlab.optics.trace``;
  Refraction BSDF (Glass BSDF with ``fresnel = true``); parented to the camera,
  so it tips with it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import bpy
import numpy as np
from mathutils import Matrix, Vector

from .settings import SETTINGS
from ..scene.frames import blender_sensor_mm
from ..optics.geometry import backlight_quad_mm, camera_clip_m, hole_segments, plate_mesh, prism_mesh
from ..render_folder import EXPOSURES
from ..scene.model import Scene
from . import compat

COLLECTION = "prismlab"
MM = 1e-3  # Blender units (m) per scene mm


@dataclass(frozen=True)
class BuiltExposure:
    """The objects of one built exposure."""

    camera: bpy.types.Object
    plate: bpy.types.Object | None
    backlight: bpy.types.Object | None
    prism: bpy.types.Object | None
    world: bpy.types.World
    hole_segments: int


# --------------------------------------------------------------------------- bpy


def _clear_collection(bpy_scene: bpy.types.Scene) -> bpy.types.Collection:
    """An empty ``prismlab`` collection linked to the scene; the old one's objects and data removed."""
    old = bpy.data.collections.get(COLLECTION)
    if old is not None:
        for obj in list(old.all_objects):
            data = obj.data
            bpy.data.objects.remove(obj)
            if data is not None and data.users == 0:
                if isinstance(data, bpy.types.Mesh):
                    bpy.data.meshes.remove(data)
                elif isinstance(data, bpy.types.Camera):
                    bpy.data.cameras.remove(data)
        bpy.data.collections.remove(old)
    for mat in list(bpy.data.materials):
        if mat.name.startswith(COLLECTION + ".") and mat.users == 0:
            bpy.data.materials.remove(mat)
    coll = bpy.data.collections.new(COLLECTION)
    bpy_scene.collection.children.link(coll)
    return coll


def _material(name: str, kind: str, **inputs) -> bpy.types.Material:
    """A material of one shader node: 'emission', 'refraction' or 'glass'."""
    mat = bpy.data.materials.new(f"{COLLECTION}.{name}")
    mat.cycles.emission_sampling = "NONE"
    nodes = compat.node_tree(mat).nodes
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    shader = nodes.new({"emission": "ShaderNodeEmission", "refraction": "ShaderNodeBsdfRefraction",
                        "glass": "ShaderNodeBsdfGlass"}[kind])
    if kind != "emission":
        shader.distribution = "GGX"
        inputs.setdefault("Roughness", 0.0)
        inputs.setdefault("Color", (1.0, 1.0, 1.0, 1.0))
    for key, value in inputs.items():
        shader.inputs[key].default_value = value
    mat.node_tree.links.new(shader.outputs[0], out.inputs["Surface"])
    return mat


def _black() -> bpy.types.Material:
    """Opaque, black, non-reflecting: an emission of zero ends every path that meets it."""
    return _material("black", "emission", Color=(0.0, 0.0, 0.0, 1.0), Strength=0.0)


def _mesh_object(coll, name: str, verts_mm: np.ndarray, faces, materials, material_index=None):
    mesh = bpy.data.meshes.new(f"{COLLECTION}.{name}")
    mesh.from_pydata([tuple(v) for v in (np.asarray(verts_mm) * MM).tolist()], [], faces)
    mesh.shade_flat()
    for mat in materials:
        mesh.materials.append(mat)
    if material_index is not None:
        mesh.polygons.foreach_set("material_index", material_index)
    mesh.update()
    mesh.validate()
    obj = bpy.data.objects.new(f"{COLLECTION}.{name}", mesh)
    coll.objects.link(obj)
    return obj


def _camera(coll, scene: Scene, exposure: str) -> bpy.types.Object:
    cam = bpy.data.cameras.new(f"{COLLECTION}.camera")
    cam.type = "PERSP"
    cam.lens_unit = "MILLIMETERS"
    cam.lens = scene.image_distance_mm
    cam.sensor_fit = "HORIZONTAL"
    cam.sensor_width, cam.sensor_height = blender_sensor_mm(scene)
    cam.shift_x = cam.shift_y = 0.0
    cam.dof.use_dof = False
    cam.clip_start, cam.clip_end = camera_clip_m(scene)
    obj = bpy.data.objects.new(f"{COLLECTION}.camera", cam)
    coll.objects.link(obj)
    tip = math.radians(scene.camera.tip_deg) if exposure == "after" else 0.0
    psi = math.radians(scene.camera.tip_azimuth_deg)
    obj.matrix_world = Matrix.Rotation(tip, 4, Vector((math.sin(psi), -math.cos(psi), 0.0)))
    return obj


def _world(scene: Scene) -> bpy.types.World:
    """Black, or (collimators) emitting ``backlight_strength`` only within each target's cone."""
    world = bpy.data.worlds.get(f"{COLLECTION}.world") or bpy.data.worlds.new(f"{COLLECTION}.world")
    world.cycles.sampling_method = "NONE"
    tree = compat.node_tree(world)
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputWorld")
    background = tree.nodes.new("ShaderNodeBackground")
    background.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    tree.links.new(background.outputs[0], out.inputs["Surface"])
    if scene.collimators is None:
        background.inputs["Strength"].default_value = 0.0
        return world
    rho = math.radians(scene.collimators.diameter_arcmin / 60.0) / 2.0
    chord = 2.0 * math.sin(rho / 2.0)
    coords = tree.nodes.new("ShaderNodeTexCoord")
    total = None
    for target in scene.targets():
        dist = tree.nodes.new("ShaderNodeVectorMath")
        dist.operation = "DISTANCE"
        tree.links.new(coords.outputs["Generated"], dist.inputs[0])
        dist.inputs[1].default_value = target.direction
        inside = tree.nodes.new("ShaderNodeMath")
        inside.operation = "LESS_THAN"
        tree.links.new(dist.outputs["Value"], inside.inputs[0])
        inside.inputs[1].default_value = chord
        if total is None:
            total = inside
        else:
            add = tree.nodes.new("ShaderNodeMath")
            add.operation = "ADD"
            tree.links.new(total.outputs[0], add.inputs[0])
            tree.links.new(inside.outputs[0], add.inputs[1])
            total = add
    scale = tree.nodes.new("ShaderNodeMath")
    scale.operation = "MULTIPLY"
    tree.links.new(total.outputs[0], scale.inputs[0])
    scale.inputs[1].default_value = scene.render.backlight_strength
    tree.links.new(scale.outputs[0], background.inputs["Strength"])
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


def build(scene: Scene, exposure: str, bpy_scene: bpy.types.Scene | None = None) -> BuiltExposure:
    """Build ``exposure`` ('before': no prism, no tipping; 'after': as written) of a checked scene."""
    if exposure not in EXPOSURES:
        raise ValueError(f"exposure must be one of {EXPOSURES}, got {exposure!r}")
    bpy_scene = bpy_scene or bpy.context.scene
    coll = _clear_collection(bpy_scene)
    camera = _camera(coll, scene, exposure)
    bpy_scene.camera = camera
    plate = backlight = prism = None
    segments = 0
    black = _black()
    if scene.plate is not None:
        segments = hole_segments(scene)
        plate = _mesh_object(coll, "plate", *plate_mesh(scene), [black])
        quad = backlight_quad_mm(scene)
        light = _material("backlight", "emission", Color=(1.0, 1.0, 1.0, 1.0),
                          Strength=scene.render.backlight_strength)
        backlight = _mesh_object(coll, "backlight", quad, [[0, 1, 2, 3]], [light])
    if exposure == "after" and scene.prism is not None:
        p = scene.prism
        if p.fresnel:
            glass = _material("prism_glass", "glass", IOR=p.refractive_index)
        else:
            glass = _material("prism_glass", "refraction", IOR=p.refractive_index)
        verts, faces, index = prism_mesh(scene)
        prism = _mesh_object(coll, "prism", verts, faces, [glass, black], index)
        prism.parent = camera
        prism.matrix_parent_inverse = Matrix.Identity(4)
    world = _world(scene)
    bpy_scene.world = world
    configure_cycles(bpy_scene, scene)
    return BuiltExposure(camera, plate, backlight, prism, world, segments)
