"""Every difference between the supported Blender versions, in one place (Blender 4.2 LTS, 4.5 LTS, 5.0).

* ``require_blender``: the oldest supported Blender is 4.2 (extensions, ``Mesh.shade_flat``,
  Cycles' light tree and path guiding settings); older ones are refused with one line.
  This module imports nothing but ``bpy`` (lazily) and the standard library, and keeps to
  Python 3.7 syntax, so an old Blender's Python reaches the refusal instead of a traceback.
* ``node_tree``: before Blender 5.0 (4.2, 4.5) a new material or world has
  ``use_nodes = False`` and ``node_tree is None``; 5.0 always has a node tree (and deprecates
  ``use_nodes``).  Renders are bit-identical on 4.2, 4.5 and 5.0 with it.
* ``has_setting``: Cycles' ``use_sample_subset`` is not in 4.2 (4.5 and 5.0 have it; without it
  every sample is rendered, which is what ``False`` asks for); every other entry of
  ``prismlab.blender.settings.SETTINGS`` exists in all three.
* Blender 5.0's new World has a 0.05 grey background where 4.x's is black:
  ``scene._world`` always sets the background's strength itself, so nothing here.
"""
from __future__ import annotations

MIN_VERSION = (4, 2, 0)
"""The oldest Blender (``bpy.app.version``) prismlab runs on."""


class BlenderVersionError(RuntimeError):
    """The running Blender is older than MIN_VERSION."""


def version_problem(version) -> str | None:
    """The refusal for a ``bpy.app.version`` tuple older than MIN_VERSION, else None."""
    version = tuple(int(v) for v in version)
    if version >= MIN_VERSION:
        return None
    return "prismlab needs Blender {}.{} or newer (this is {})".format(
        MIN_VERSION[0], MIN_VERSION[1], ".".join(str(v) for v in version))


def require_blender() -> None:
    """Raise ``BlenderVersionError`` (one line) when the running Blender is older than MIN_VERSION."""
    import bpy

    problem = version_problem(bpy.app.version)
    if problem:
        raise BlenderVersionError(problem)


def node_tree(idblock):
    """The node tree of a material or world, switching its nodes on first where needed (4.2, 4.5)."""
    if idblock.node_tree is None:
        idblock.use_nodes = True
    return idblock.node_tree


# Entries of prismlab.blender.settings.SETTINGS that an older supported Blender lacks, and since which version
# they exist; absent, Blender behaves as the table's value asks.
NEWER_SETTINGS = {("cycles", "use_sample_subset"): (4, 5, 0)}


def has_setting(block_name, struct, name) -> bool:
    """Whether this Blender has setting ``name`` of ``struct`` (block ``block_name`` of the settings table);
    False only for the entries of NEWER_SETTINGS on an older Blender."""
    if (block_name, name) in NEWER_SETTINGS:
        return name in struct.bl_rna.properties
    return True


# Blender 5.0 chooses a multilayer file by ``ImageFormatSettings.media_type`` ('MULTI_LAYER_IMAGE', whose
# only file format is OPEN_EXR_MULTILAYER; 'IMAGE' for the others); 4.2 and 4.5 have no media_type and take
# file_format = 'OPEN_EXR_MULTILAYER'.  5.0 writes one part per pass, 4.x one part for all (read by
# ``exr.read_uncompressed`` alike).
IMAGE_FORMAT_KEYS = ("media_type", "file_format", "color_mode", "color_depth", "exr_codec")


def image_format(image_settings) -> dict:
    """The output format of ``image_settings``, for ``set_image_format`` to restore."""
    return {k: getattr(image_settings, k) for k in IMAGE_FORMAT_KEYS if k in image_settings.bl_rna.properties}


def set_image_format(image_settings, values) -> None:
    """Set ``image_settings`` to ``values`` (keys of IMAGE_FORMAT_KEYS; media_type ignored where absent)."""
    for key in IMAGE_FORMAT_KEYS:
        if key in values and key in image_settings.bl_rna.properties:
            setattr(image_settings, key, values[key])


def multilayer_exr(image_settings, codec: str = "NONE") -> None:
    """Make ``image_settings`` write a multilayer float32 OpenEXR (every render pass) with ``codec``."""
    if "media_type" in image_settings.bl_rna.properties:
        image_settings.media_type = "MULTI_LAYER_IMAGE"
    else:
        image_settings.file_format = "OPEN_EXR_MULTILAYER"
    image_settings.color_depth = "32"
    image_settings.exr_codec = codec
