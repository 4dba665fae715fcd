"""The thin prism in Blender: a cylinder of the clear aperture's radius about the camera axis, cut by the
two faces of ``prismlab.optics.wedge``; Refraction BSDF (Glass BSDF with ``fresnel = true``) on the faces,
black on the side; parented to the camera, so it tips with it."""
from __future__ import annotations

from mathutils import Matrix

from .base import Builder, BuildContext, material, mesh_object, triangle_seams_mm


class PrismBuilder(Builder):
    def objects(self, part, scene, ctx: BuildContext, index: int | None = None) -> None:
        kind = "glass" if part.fresnel else "refraction"
        glass = material("prism_glass", kind, IOR=part.refractive_index)
        verts, faces, materials = part.mesh(ctx.plan.apertures_mm[index])
        obj = mesh_object(ctx.collection, "prism", verts, faces, [glass, ctx.black], materials)
        obj.parent = ctx.camera
        obj.matrix_parent_inverse = Matrix.Identity(4)
        ctx.objects["prism"] = obj
        ctx.objects[f"optic.{index}"] = obj

    def seams_mm(self, part, obj) -> dict:
        """Polygon 0 is the first face (surface 0), polygon 1 the second (surface 1)."""
        return triangle_seams_mm(obj, {0: 0, 1: 1})
