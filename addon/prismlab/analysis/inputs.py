"""Read and check a render folder: ``before.exr``, ``after.exr`` and ``scene.json``.

Contract with the renderer: each EXR is a single-part flat OpenEXR image with
channels ``R``, ``G``, ``B`` stored as 32-bit FLOAT, linear radiance, row 0 at
the top; the plate is 0 and a fully lit hole pixel is the backlight value.
String header attributes ``prismlab:*`` describe the exposure.  ``scene.json``
(format ``prismlab-scene/1``) holds the resolved scene file under ``scene``.
Anything else is refused with one ``InputError`` naming the file.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import OpenEXR

from ..outputs.atomic import quiet_stderr
from ..scene import reader
from ..render_folder import SAME_IN_BOTH, read_scene_record
from ..render_folder import EXPOSURE_FILES, SCENE_FILE
from ..scene.errors import InputError
from ..scene.model import Scene

CHANNELS = ("R", "G", "B")
_EXR_MAGIC = b"\x76\x2f\x31\x01"


@dataclass(frozen=True)
class Exposure:
    """One exposure as measured: radiance (mean of R, G, B) and its ``prismlab:*`` header strings."""

    name: str
    path: Path
    image: np.ndarray
    header: dict[str, str]
    background: float = 0.0   # subtracted from a sensor image (PNG); EXRs have exact zeros
    noise: float = 0.0        # robust standard deviation of the background of a sensor image


@dataclass(frozen=True)
class RenderFolder:
    """A checked render folder."""

    path: Path
    scene: Scene
    record: dict[str, Any]
    before: Exposure
    after: Exposure

    @property
    def scene_file(self) -> str:
        return str(self.record.get("scene_file") or "")


def read_exposure(path: Path, name: str) -> Exposure:
    """Read one EXR; refuse a missing or unreadable file, wrong channels and non-finite pixels."""
    if not path.is_file():
        raise InputError(f"{path}: missing (the {name} exposure)")
    try:
        with path.open("rb") as fh:
            magic = fh.read(4)
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None
    if magic != _EXR_MAGIC:
        raise InputError(f"{path}: not an OpenEXR file")
    try:
        with quiet_stderr():  # the decoder prints its own lines for damaged files
            exr = OpenEXR.File(str(path), separate_channels=True)
    except Exception as exc:  # the bindings raise RuntimeError for damaged files
        raise InputError(f"{path}: unreadable OpenEXR file ({exc})") from None
    if len(exr.parts) != 1:
        raise InputError(f"{path}: has {len(exr.parts)} parts; expected a single-part image")
    header = exr.header()
    storage = header.get("type")
    if storage not in (OpenEXR.scanlineimage, OpenEXR.tiledimage):
        raise InputError(f"{path}: {storage} is not a flat image; expected a scanline image")
    channels = exr.channels()
    missing = [c for c in CHANNELS if c not in channels]
    if missing:
        raise InputError(
            f"{path}: missing channel(s) {', '.join(missing)}; has {', '.join(sorted(channels)) or 'none'}"
        )
    planes = []
    for c in CHANNELS:
        ch = channels[c]
        if ch.type() != OpenEXR.FLOAT:
            raise InputError(f"{path}: channel {c} is {ch.type().name}; expected 32-bit FLOAT")
        if ch.xSampling != 1 or ch.ySampling != 1:
            raise InputError(f"{path}: channel {c} is subsampled; expected full resolution")
        planes.append(ch.pixels)
    if all(np.array_equal(planes[0], p) for p in planes[1:]):
        # grey (a render): (x + x + x) / 3 is x exactly in float64 (3x needs 26 of its 53 bits)
        image = np.asarray(planes[0], dtype=np.float64)
    else:
        image = (np.asarray(planes[0], dtype=np.float64) + np.asarray(planes[1], dtype=np.float64)
                 + np.asarray(planes[2], dtype=np.float64)) / 3.0
    if image.ndim != 2 or min(image.shape) < 8:
        raise InputError(f"{path}: image of shape {image.shape} is too small")
    if not np.all(np.isfinite(image)):
        bad = int(np.count_nonzero(~np.isfinite(image)))
        raise InputError(f"{path}: {bad} pixel(s) are NaN or infinite")
    strings = {k: v for k, v in header.items() if k.startswith("prismlab:") and isinstance(v, str)}
    return Exposure(name, path, image, strings)


def _check_pair(folder: Path, scene: Scene, record: dict[str, Any], before: Exposure, after: Exposure) -> None:
    """Both exposures must be of this scene, of its size, the right way round and from one render."""
    w, h = scene.camera.resolution_px
    derived = record.get("derived")
    size = derived.get("image_size") if isinstance(derived, dict) else None
    if size is not None and size != [w, h]:
        raise InputError(f"{folder / SCENE_FILE}: derived.image_size {size} disagrees with camera.resolution_px {[w, h]}")
    for exp in (before, after):
        if exp.image.shape != (h, w):
            raise InputError(
                f"{exp.path}: image is {exp.image.shape[1]}x{exp.image.shape[0]} px; "
                f"scene.json says {w}x{h} px (mismatched exposures)"
            )
        said = exp.header.get("prismlab:exposure")
        if said is not None and said != exp.name:
            raise InputError(f"{exp.path}: header prismlab:exposure is {said!r}; expected {exp.name!r} (mismatched exposures)")
        stamped = exp.header.get("prismlab:scene")
        if stamped is not None:
            if reader.parse_json(stamped, f"{exp.path}: header prismlab:scene", reader.EXR_HEADER) != record["scene"]:
                raise InputError(f"{exp.path}: rendered from another scene than {SCENE_FILE} describes (mismatched exposures)")
    for key in SAME_IN_BOTH:
        if key in before.header and key in after.header and before.header[key] != after.header[key]:
            raise InputError(
                f"{after.path}: header {key} is {after.header[key]!r} but {before.path.name} has "
                f"{before.header[key]!r} (mismatched exposures)"
            )


def read_png_exposure(path: Path, name: str) -> Exposure:
    """Read a sensor image (8- or 16-bit grey PNG of DN); its background (the median) is estimated and
    subtracted, and its noise estimated (the standard deviation of the pixels within 5 robust sigma of it),
    instead of assuming zeros."""
    import cv2

    if not path.is_file():
        raise InputError(f"{path}: missing (the {name} exposure)")
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise InputError(f"{path}: not a readable PNG image")
    if raw.ndim == 3:
        raw = raw[..., :3].mean(axis=2)
    image = np.asarray(raw, dtype=np.float64)
    if image.ndim != 2 or min(image.shape) < 8:
        raise InputError(f"{path}: image of shape {image.shape} is too small")
    background = float(np.median(image))
    mad = 1.4826 * float(np.median(np.abs(image - background)))
    near = np.abs(image - background) <= 5.0 * max(mad, 1.0)  # the background's pixels, not the holes'
    noise = float(np.std(image[near]))
    return Exposure(name, path, image - background, {}, background, noise)


IMAGE_KINDS = ("exr", "png")


def load_render_folder(folder: Path, images: str = "exr") -> RenderFolder:
    """Read and check ``folder`` (``images``: the EXRs, or the sensor's PNGs beside them); raises
    ``InputError`` naming the offending file."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: not a folder")
    if images not in IMAGE_KINDS:
        raise InputError(f"--images: must be exr or png, got {images!r}")
    scene, record = read_scene_record(folder / SCENE_FILE)
    if images == "png":
        before = read_png_exposure(folder / "before.png", "before")
        after = read_png_exposure(folder / "after.png", "after")
        _check_pair(folder, scene, record, before, after)
        return RenderFolder(folder, scene, record, before, after)
    before = read_exposure(folder / EXPOSURE_FILES["before"], "before")
    after = read_exposure(folder / EXPOSURE_FILES["after"], "after")
    _check_pair(folder, scene, record, before, after)
    return RenderFolder(folder, scene, record, before, after)
