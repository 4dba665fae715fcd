"""The "Prism Effect" sidebar of the 3D viewport: ``props`` (the scene's properties), ``ops`` (the operators
and the presets menu), ``panel`` (the panel), each with a ``CLASSES`` tuple registered here in one loop."""
from __future__ import annotations

import bpy
from bpy.props import PointerProperty

from . import ops, panel, props

CLASSES = (*props.CLASSES, *ops.CLASSES, *panel.CLASSES)
"""Every class of the panel, in registration order (properties first, the panel last)."""


def register() -> None:
    """Register the panel, operators and ``Scene.prismlab``; safe to call again."""
    unregister()
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.prismlab = PointerProperty(type=props.PRISMLAB_PG_scene)


def unregister() -> None:
    """Remove everything ``register`` added; safe when nothing is registered."""
    if hasattr(bpy.types.Scene, "prismlab"):
        del bpy.types.Scene.prismlab
    for cls in reversed(CLASSES):
        if cls.is_registered:
            bpy.utils.unregister_class(cls)
