"""prismlab: synthetic photographs of Washer's 1957 prism-effect experiment.

Layers (lower never import higher): ``spec`` -> ``optics`` -> ``blender`` |
``analysis`` -> ``report`` -> ``cli``.  As a Blender extension this package's
``register``/``unregister`` add the "Prism Effect" sidebar panel; they import
``bpy`` only when Blender calls them.
"""
__version__ = "0.1.0"

from .scene import parts as _parts


def _builtin_parts() -> None:
    """The built-in part kinds, each module registering its own (docs/architecture.md, Parts): imported on
    the first look-up of a kind, so that ``import prismlab`` stays free of numpy."""
    from .optics import collimators, hole_plate, wedge  # noqa: F401


_parts.provide(_builtin_parts)


def register() -> None:
    from .blender import compat

    compat.require_blender()  # one line under Blender < 4.2, before numpy or the panel is imported
    from .blender import ui

    ui.register()


def unregister() -> None:
    from .blender import ui

    ui.unregister()
