"""mrcal's formats, read and written without mrcal: the corners cache (``corners.vnl``) with the
``mrcal-calibrate-cameras`` command line that fits it, and the ``.cameramodel`` text of the OpenCV lens models.

corners.vnl is a vnlog: the legend ``# filename x y weight``, then one row per corner in the board's order
(mrcal's object points are row-major, x fastest, as OpenCV's), and ``filename - - -`` for a capture with no
detection; read with ``--corners-cache-has-weights``.  Pixels: mrcal's convention is OpenCV's (the centre of
the top-left pixel at (0, 0)).  A ``.cameramodel`` is a Python literal dict (``lensmodel``, ``intrinsics`` =
fx, fy, cx, cy, then the distortion in OpenCV's order, ``extrinsics``, ``imagersize``, optional
``optimization_inputs``); it is parsed with ``ast.literal_eval`` after the bounded reader.
"""
from __future__ import annotations

import ast
import shlex
from pathlib import Path

import numpy as np

from ..render_folder import image_name
from ..scene.errors import InputError
from ..scene.reader import Bounds, read_bytes
from .opencv_fit import COEFFICIENTS

CORNERS_VNL = "corners.vnl"
MRCAL_COMMAND = "mrcal-calibrate-cameras.sh"
CAMERAMODEL = Bounds("camera model", 64 << 20, 200_000, 64 << 20)
LENSMODELS = {
    "pinhole": "LENSMODEL_PINHOLE",
    "radial_tangential": "LENSMODEL_OPENCV5",
    "rational": "LENSMODEL_OPENCV8",
    "thin_prism": "LENSMODEL_OPENCV12",
}
"""prismlab's model -> mrcal's lens model (mrcal has no radial-only or tilted OpenCV model; its OPENCV12
frees k4..k6 beside s1..s4)."""
DISTORTION_COUNT = {"LENSMODEL_PINHOLE": 0, "LENSMODEL_OPENCV4": 4, "LENSMODEL_OPENCV5": 5,
                    "LENSMODEL_OPENCV8": 8, "LENSMODEL_OPENCV12": 12}


def corners_vnl(detections: list, count: int) -> str:
    """The corners cache of the detections (per capture (N, 2) px or None), weight 1 for every corner."""
    lines = ["# filename x y weight"]
    for k in range(count):
        d = detections[k] if k < len(detections) else None
        if d is None:
            lines.append(f"{image_name(k)} - - -")
            continue
        lines += [f"{image_name(k)} {float(x)!r} {float(y)!r} 1.0" for x, y in d]
    return "\n".join(lines) + "\n"


def mrcal_command(model: str, board, image_size: tuple[int, int], focal_px: float) -> str:
    """The ``mrcal-calibrate-cameras`` command line that fits ``corners.vnl`` (run in the captures folder):
    the board's spacing in metres, its corners per side, the imager's size, a focal length to start from."""
    if model not in LENSMODELS:
        raise InputError(f"--model {model}: mrcal has no such OpenCV lens model; use one of {', '.join(LENSMODELS)}")
    args = ["mrcal-calibrate-cameras", "--corners-cache", CORNERS_VNL, "--corners-cache-has-weights",
            "--lensmodel", LENSMODELS[model], "--focal", f"{focal_px:.6g}",
            "--imagersize", str(image_size[0]), str(image_size[1]),
            "--object-spacing", f"{board.square_mm / 1000.0:.9g}",
            "--object-width-n", str(board.cols), "--object-height-n", str(board.rows),
            "--outdir", ".", "captures/*.exr"]
    return " ".join(shlex.quote(a) for a in args)


def read_cameramodel(path: Path) -> tuple[str, np.ndarray, np.ndarray, tuple[int, int]]:
    """(lens model, K (3, 3), the 14 OpenCV coefficients, imager size) of a ``.cameramodel`` file."""
    data = read_bytes(path, CAMERAMODEL)
    try:
        model = ast.literal_eval(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, SyntaxError, MemoryError, RecursionError) as exc:
        raise InputError(f"{path}: not a camera model ({type(exc).__name__})") from None
    if not isinstance(model, dict):
        raise InputError(f"{path}: not a camera model (expected a dict)")
    lens = str(model.get("lensmodel", model.get("distortion_model", ""))).replace("DISTORTION", "LENSMODEL")
    if lens not in DISTORTION_COUNT:
        raise InputError(f"{path}: lens model {lens!r} is not one of {', '.join(DISTORTION_COUNT)}")
    try:
        intrinsics = np.array(model["intrinsics"], float).ravel()
        size = tuple(int(v) for v in model["imagersize"])
    except (KeyError, TypeError, ValueError):
        raise InputError(f"{path}: needs numeric 'intrinsics' and 'imagersize'") from None
    n = DISTORTION_COUNT[lens]
    if intrinsics.size != 4 + n or len(size) != 2 or not np.all(np.isfinite(intrinsics)):
        raise InputError(f"{path}: {lens} needs {4 + n} finite intrinsics, got {intrinsics.size}")
    fx, fy, cx, cy = intrinsics[:4]
    dist = np.zeros(len(COEFFICIENTS))
    dist[:n] = intrinsics[4:]
    return lens, np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]), dist, size
