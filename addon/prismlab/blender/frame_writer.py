"""The frame writer: a region render's frame of pasted windows saved as the exposure's EXR, the header this
Blender would write (``_save_frame``)."""
from __future__ import annotations

from pathlib import Path

import bpy
import numpy as np

from . import compat, exr
from .cycles import _quiet_stdout


def _save_frame(frame: np.ndarray, path: str, bpy_scene: bpy.types.Scene, verbose: bool) -> None:
    """Save ``frame`` (H, W, 3 or 4: R, G, B and an alpha left out) float32, OpenCV rows, to ``path`` as the
    scene's image format (single-part scanline EXR, R G B float32, ZIP) has it, with ``exr.write_rgb``:
    0.03-0.1 CPU s for fig6's 4-MP frame where Blender's ``Image.save_render`` took 0.3-0.55 s and pasting
    into a Blender image 0.06 s."""
    exr.write_rgb(path, frame[..., :3], _blender_exr_attributes(bpy_scene, verbose))


_EXR_ATTRIBUTES: dict[str, list[tuple[str, str, bytes]]] = {}


def _blender_exr_attributes(bpy_scene: bpy.types.Scene, verbose: bool) -> list[tuple[str, str, bytes]]:
    """The attributes (name, type, value) beyond the required ones that this Blender writes into an image of
    the scene's format and ``exr.stamp`` keeps (``exr.KEEP``; 5.0: ``colorInteropID``), learnt once per
    process from a 1 x 1 image saved by ``Image.save_render``, so that a region render's header is the
    full frame's on every supported Blender."""
    key = bpy.app.version_string
    if key not in _EXR_ATTRIBUTES:
        probe = Path(bpy_scene.render.filepath).with_name("prismlab-probe.exr")
        image = bpy.data.images.new("prismlab.probe", 1, 1, alpha=False, float_buffer=True)
        try:
            with _quiet_stdout(not verbose):
                image.save_render(str(probe), scene=bpy_scene)
            _, attrs, _ = exr.read_header(probe.read_bytes())
        finally:
            bpy.data.images.remove(image)
            probe.unlink(missing_ok=True)
        found = {name: value for name, _, value in attrs}
        if exr.channels(found["channels"]) != [("B", exr.FLOAT), ("G", exr.FLOAT), ("R", exr.FLOAT)] \
                or found["compression"] != bytes([exr.ZIP]):
            raise RuntimeError(f"the scene's image format is not the EXR a region render writes (R, G, B float32, "
                               f"ZIP): {compat.image_format(bpy_scene.render.image_settings)}")
        _EXR_ATTRIBUTES[key] = [a for a in attrs if a[0] in exr.KEEP]
    return _EXR_ATTRIBUTES[key]
