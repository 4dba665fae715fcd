"""The collimators in Blender: targets truly at infinity, in the World shader.

The World emits ``backlight_strength`` only for ray directions D within the angular radius rho of a
target direction t, tested as |D - t| < 2 sin(rho/2) (a chord, well conditioned in float32 where a dot
product near 1 is not).
"""
from __future__ import annotations

import math

from .base import Builder


class CollimatorsBuilder(Builder):
    def world(self, part, scene, tree, background) -> None:
        chord = 2.0 * math.sin(part.cone_radius_rad / 2.0)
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
