"""prismlab: synthetic photographs of Washer's 1957 prism-effect experiment.

``import prismlab`` gives the Python API (``prismlab.api``, docs/api.md): ``load_scene``, ``with_changes``,
``truth``, ``render``, ``analyze``, ..., imported on first use, so that importing the package stays cheap
and ``bpy``-free.  Layers (lower never import higher; docs/architecture.md): outputs -> scene -> optics ->
blender | analysis | imaging -> report -> studies -> api -> cli.  As a Blender extension this package's
``register``/``unregister`` add the "Prism Effect" sidebar panel; they import ``bpy`` only when Blender
calls them.
"""
__version__ = "0.1.0"

from .scene import parts as _parts


def _builtin_parts() -> None:
    """The built-in part kinds, each module registering its own (docs/architecture.md, Parts): imported on
    the first look-up of a kind, so that ``import prismlab`` stays free of numpy."""
    from .optics import charuco, chessboard, circle_grid, collimators, hole_plate, lens, wedge  # noqa: F401


_parts.provide(_builtin_parts)


_API = ("Analysis", "InputError", "Scene", "SpecError", "Truth", "analyze", "load_scene", "preset_names", "render",
        "truth", "truth_table", "with_changes", "write_analysis")


def __getattr__(name: str):
    """The API's names, from ``prismlab.api`` on first use."""
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'prismlab' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_API])


def register() -> None:
    from .blender import compat

    compat.require_blender()  # one line under Blender < 4.2, before numpy or the panel is imported
    from .blender import ui

    ui.register()


def unregister() -> None:
    from .blender import ui

    ui.unregister()
