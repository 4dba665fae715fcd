"""One small builder per part kind, registered in one table (kubric's one builder per asset type).

``BUILDERS[kind]`` turns a part of that kind (``prismlab.scene.parts``) into Blender objects; adding a kind
is a new module here and one line in the table (or ``register`` from outside, as the tests' toy part does).
"""
from __future__ import annotations

from .base import Builder
from .board import BoardBuilder
from .collimators import CollimatorsBuilder
from .hole_plate import PlateBuilder
from .lens import LensBuilder
from .wedge import PrismBuilder

BUILDERS: dict[str, Builder] = {
    "plate": PlateBuilder(),
    "collimators": CollimatorsBuilder(),
    "prism": PrismBuilder(),
    "lens": LensBuilder(),
    "chessboard": BoardBuilder(),
    "circles": BoardBuilder(),
    "charuco": BoardBuilder(),
}


def register(kind: str, builder: Builder) -> None:
    """Add the builder of a part kind."""
    BUILDERS[kind] = builder


def unregister(kind: str) -> None:
    BUILDERS.pop(kind, None)


def builder(kind: str) -> Builder:
    """The builder of ``kind``; ``KeyError`` naming it when it has none."""
    try:
        return BUILDERS[kind]
    except KeyError:
        raise KeyError(f"no Blender builder for part kind {kind!r} (prismlab.blender.builders.register)") from None
