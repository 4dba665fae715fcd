"""A calibration board in Blender (every board kind: ``prismlab.optics.boards``): its planar mesh at the
capture's pose, white faces emitting ``backlight_strength``, black ones the shared black.

The board moves: ``objects`` adds it at ``ctx.pose`` (OpenCV's rvec, tvec_mm: camera-frame vertices
R p + t, turned into the scene (Blender camera) frame by (x, -y, -z)), nothing without a pose.
"""
from __future__ import annotations

from ...optics.boards import board_to_camera
from ...optics.captures import opencv_to_scene
from .base import Builder, BuildContext, material, mesh_object


class BoardBuilder(Builder):
    def objects(self, part, scene, ctx: BuildContext, index: int | None = None) -> None:
        if ctx.pose is None:
            return
        if "board_white" not in ctx.materials:
            ctx.materials["board_white"] = material("board_white", "emission", Color=(1.0, 1.0, 1.0, 1.0),
                                                    Strength=scene.render.backlight_strength)
        verts, faces, colours = part.mesh()
        cam = board_to_camera(verts, ctx.pose.rvec, ctx.pose.tvec_mm)
        faces = faces.tolist() if hasattr(faces, "tolist") else faces
        ctx.objects["board"] = mesh_object(ctx.collection, "board", opencv_to_scene(cam), faces,
                                           [ctx.materials["board_white"], ctx.black], colours.tolist())
