"""The hole plate in Blender: an opaque black mesh with real polygonal holes, and a backlight behind it.

The mesh (``prismlab.optics.hole_plate.plate_mesh``) is square in X-Y, its front face at Z = -u (back
face at Z = -u - T with a thickness T): a grid of square cells of side ``pitch_mm`` along the
diagonals, every hole at the centre of its own cell sharing the cell's corners with its neighbours (no
T-junctions, no cracks); a blanked hole is a plain cell.  Each hole is a regular N-gon whose vertices
lie at the minimax radius 2r / (1 + cos(pi/N)), so the outline departs from the true circle by at most
r tan^2(pi/2N) on either side.  A uniform emitter (the backlight) larger than the plate sits behind it.
"""
from __future__ import annotations

from ...optics.hole_plate import backlight_quad_mm, hole_segments, plate_mesh
from .base import Builder, BuildContext, material, mesh_object


class PlateBuilder(Builder):
    KEEPS = True  # the plate and its backlight: the same objects in both exposures and for any seed

    def objects(self, part, scene, ctx: BuildContext, index: int | None = None) -> None:
        ctx.facts["hole_segments"] = hole_segments(scene)
        ctx.objects["plate"] = mesh_object(ctx.collection, "plate", *plate_mesh(scene), [ctx.black])
        light = material("backlight", "emission", Color=(1.0, 1.0, 1.0, 1.0),
                         Strength=scene.render.backlight_strength)
        ctx.objects["backlight"] = mesh_object(ctx.collection, "backlight", backlight_quad_mm(scene),
                                               [[0, 1, 2, 3]], [light])
