"""What every builder shares: the collection, materials, mesh objects and the ``Builder`` protocol.

Scale: 1 Blender unit = 1 m (scene mm x 0.001).  The Blender camera sits at the origin, so its local
frame (looking down -Z, +Y up, +X right) is the scene frame (``prismlab.scene.frames``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import bpy
import numpy as np

from .. import compat

COLLECTION = "prismlab"
MM = 1e-3  # Blender units (m) per scene mm


@dataclass
class BuildContext:
    """One exposure being built: its collection, camera, the render plan (``plan.apertures_mm``: the optics'
    clear apertures), the shared black material and what was built; for a moving target (a board) the
    capture's ``pose`` and the materials kept from one pose to the next."""

    collection: bpy.types.Collection
    camera: bpy.types.Object
    exposure: str
    plan: Any  # prismlab.optics.render_plan.RenderPlan
    black: bpy.types.Material
    objects: dict[str, bpy.types.Object] = field(default_factory=dict)
    facts: dict[str, Any] = field(default_factory=dict)  # what the render records (``hole_segments``)
    pose: Any = None  # prismlab.optics.captures.Pose of a moving target's capture
    materials: dict[str, bpy.types.Material] = field(default_factory=dict)
    posed: list[str] = field(default_factory=list)  # the objects' names of the pose built last


class Builder:
    """One part kind in Blender: its objects, and what it adds to the World (targets at infinity).

    ``KEEPS`` (a target's): its objects depend only on the part and the scene's ``target_key`` (not on the
    exposure, the optics, the tipping or the seed), so that a build may keep them from the last one."""

    KEEPS = False

    def objects(self, part, scene, ctx: BuildContext, index: int | None = None) -> None:
        """Add the part's objects to ``ctx`` (``index``: an optic's place in ``scene.optics``)."""

    def world(self, part, scene, tree: bpy.types.NodeTree, background: bpy.types.Node) -> None:
        """Light the World's ``background`` node (black by default) through ``tree``."""

    def seams_mm(self, part, obj: bpy.types.Object) -> dict[int, np.ndarray]:
        """An optic's seams: {surface index: edges (S, 2, 3) between the triangles Cycles renders of it}, mm."""
        return {}


def material(name: str, kind: str, **inputs) -> bpy.types.Material:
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


def black() -> bpy.types.Material:
    """Opaque, black, non-reflecting: an emission of zero ends every path that meets it."""
    return material("black", "emission", Color=(0.0, 0.0, 0.0, 1.0), Strength=0.0)


def mesh_object(coll, name: str, verts_mm: np.ndarray, faces, materials, material_index=None):
    """A flat-shaded mesh object from vertices in mm, linked to ``coll``."""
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


def triangle_seams_mm(obj: bpy.types.Object, polygons: dict[int, int]) -> dict[int, np.ndarray]:
    """{surface: edges (S, 2, 3)} between the triangles Cycles renders of ``obj``'s polygons
    (``polygons``: polygon index -> surface index), in its own frame, mm; the polygons' outlines are no seams."""
    mesh = obj.data
    mesh.calc_loop_triangles()
    outline = {tuple(sorted(e.vertices)) for e in mesh.edges}
    seams: dict[int, set] = {s: set() for s in polygons.values()}
    for tri in mesh.loop_triangles:
        if tri.polygon_index in polygons:
            v = list(tri.vertices)
            seams[polygons[tri.polygon_index]] |= {tuple(sorted((v[i], v[(i + 1) % 3]))) for i in range(3)} - outline
    co = np.array([vertex.co for vertex in mesh.vertices], float) / MM
    return {s: np.array([[co[a], co[b]] for a, b in sorted(edges)]).reshape(-1, 2, 3) for s, edges in seams.items()}
