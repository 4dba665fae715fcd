"""The lens element in Blender (kind "lens", ``prismlab.optics.lens``): two smooth-shaded glass caps and a
black rim, parented to the camera, so it tips with it.

Each cap is its own object whose origin is the cap's vertex, so that its
float32 vertices stay small along the axis (rounded in the element's frame
instead, z tilts the normals by up to 0.001 px at 0.05 mm pixels behind
f = 150 mm); the mesh is ``optics.lens_mesh.cap_grid``'s polar grid, whose rings
make Blender's angle-weighted vertex normals the sphere's own, and Cycles
interpolates them over each flat triangle (``optics.lens_mesh.MeshModel``).  Its
density is ``optics.lens_mesh.mesh_density`` (the scene's, or the first of the
ladder that moves no image by more than ``MESH_TOLERANCE_PX``).  The smooth caps
have no seams for the exact window sampling (``seams_mm`` is empty): every edge
is one, and a region render's leak check (``blender.windows._stopped_early``)
re-renders any window whose lit pixels disagree.
"""
from __future__ import annotations

import time

import bpy
import numpy as np
from mathutils import Matrix

from ...optics import lens as optics_lens
from ...optics import lens_mesh
from .base import MM, Builder, BuildContext, material


def _mesh(name: str, verts_mm: np.ndarray, tris: np.ndarray, smooth: bool) -> bpy.types.Mesh:
    """A triangle mesh from arrays (``foreach_set``: 10^5 triangles in a fraction of a second)."""
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(verts_mm))
    mesh.vertices.foreach_set("co", (np.asarray(verts_mm) * MM).astype(np.float32).ravel())
    mesh.loops.add(tris.size)
    mesh.loops.foreach_set("vertex_index", tris.astype(np.int32).ravel())
    mesh.polygons.add(len(tris))
    mesh.polygons.foreach_set("loop_start", np.arange(0, tris.size, 3, dtype=np.int32))
    mesh.update(calc_edges=True)
    mesh.validate()
    if smooth:
        mesh.shade_smooth()
    else:
        mesh.shade_flat()
    return mesh


def _placement(lens: optics_lens.Lens, offset_z_mm: float) -> Matrix:
    """Element frame shifted by ``offset_z_mm`` along its axis -> camera frame, in Blender units."""
    rot = lens.rotation
    centre = lens.centre_mm + rot @ np.array([0.0, 0.0, offset_z_mm])
    m = Matrix.Identity(4)
    for i in range(3):
        for j in range(3):
            m[i][j] = float(rot[i, j])
        m[i][3] = float(centre[i]) * MM
    return m


def build_lens(coll, lens: optics_lens.Lens, camera: bpy.types.Object, glass: bpy.types.Material,
               black: bpy.types.Material, density: lens_mesh.MeshDensity,
               prefix: str = "prismlab.lens") -> tuple[list[bpy.types.Object], float]:
    """The element's objects (back cap, front cap, rim) linked to ``coll`` and parented to ``camera``, and the
    wall seconds their meshes took."""
    start = time.perf_counter()
    objects = []
    for surface, name in ((0, "back"), (1, "front")):
        verts, tris = lens_mesh.cap_grid(lens, surface, density)
        zv = lens.vertices()[surface][0]
        if surface == 1:
            tris = tris[:, ::-1]  # the front cap's normals point out of the glass, toward -z
        mesh = _mesh(f"{prefix}.{name}", verts - np.array([0.0, 0.0, zv]), tris, smooth=True)
        mesh.materials.append(glass)
        objects.append((f"{prefix}.{name}", mesh, zv))
    verts, tris, kind = lens_mesh.lens_mesh(lens, density)
    rim = tris[kind == 1]
    used = np.unique(rim)
    index = np.full(len(verts), -1)
    index[used] = np.arange(len(used))
    mesh = _mesh(f"{prefix}.rim", verts[used], index[rim], smooth=False)
    mesh.materials.append(black)
    objects.append((f"{prefix}.rim", mesh, 0.0))
    out = []
    for name, mesh, zv in objects:
        obj = bpy.data.objects.new(name, mesh)
        coll.objects.link(obj)
        obj.parent = camera
        obj.matrix_parent_inverse = Matrix.Identity(4)
        obj.matrix_basis = _placement(lens, zv)
        out.append(obj)
    return out, time.perf_counter() - start


class LensBuilder(Builder):
    def objects(self, part, scene, ctx: BuildContext, index: int | None = None) -> None:
        density, worst = lens_mesh.mesh_density(scene, index)
        glass = material(f"lens_glass.{index}", "refraction", IOR=part.refractive_index)
        objects, seconds = build_lens(ctx.collection, part, ctx.camera, glass, ctx.black, density,
                                      prefix=f"prismlab.lens.{index}")
        for name, obj in zip(("back", "front", "rim"), objects):
            ctx.objects[f"optic.{index}.{name}"] = obj
        ctx.objects[f"optic.{index}"] = objects[0]
        ctx.facts[f"optic.{index}.mesh"] = {"rings": density.rings, "segments": density.segments,
                                            "worst_px": worst, "build_seconds": seconds}
