"""A realistic sensor applied to a rendered irradiance image (Blender-free; docs/sweeps.md has the equations).

irradiance -> PSF (none | gaussian | airy, pixel-integrated, normalized, symmetric) -> electrons
(backlight level = ``fill`` x ``full_well_e``) -> Poisson shot noise -> Gaussian read noise -> DN
(gain = (2^bit_depth - 1 - offset_dn) / full_well_e, plus the black level ``offset_dn``) -> rounded and
clipped to [0, 2^bit_depth - 1].  Written as a 16-bit grey PNG holding the DN as they are (not rescaled).
The truth never changes: a symmetric PSF does not move an area centroid.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Mapping

import cv2
import numpy as np

from ..scene.errors import InputError

PSFS = ("none", "gaussian", "airy")
MAX_KERNEL_PX = 201          # the PSF kernel's side is bounded before any work
SUPERSAMPLE = 8              # sub-pixel samples per pixel side when integrating the PSF over a pixel
AIRY_RADIUS_ZEROS = 5        # the Airy kernel reaches out to its 5th dark ring
GAUSSIAN_RADIUS_SIGMA = 5.0  # the Gaussian kernel reaches out to 5 sigma


@dataclass(frozen=True)
class Sensor:
    """The sensor's parameters (the ``[sensor]`` table of a sweep file)."""

    psf: str = "none"
    psf_sigma_px: float = 0.7          # gaussian
    f_number: float = 8.0              # airy: first dark ring at 1.22 lambda N
    wavelength_nm: float = 550.0       # airy
    full_well_e: float = 20000.0
    fill: float = 0.8                  # the backlight level as a fraction of the full well
    read_noise_e: float = 5.0
    bit_depth: int = 12
    offset_dn: int | None = None       # black level; default 2^bit_depth / 64

    @property
    def black_level_dn(self) -> int:
        return (1 << self.bit_depth) // 64 if self.offset_dn is None else self.offset_dn

    @property
    def max_dn(self) -> int:
        return (1 << self.bit_depth) - 1

    @property
    def gain_dn_per_e(self) -> float:
        return (self.max_dn - self.black_level_dn) / self.full_well_e

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["offset_dn"] = self.black_level_dn
        out["gain_dn_per_e"] = self.gain_dn_per_e
        out["max_dn"] = self.max_dn
        return out


def parse_sensor(data: Mapping[str, Any], where: str) -> Sensor:
    """Validate a ``[sensor]`` table; ``where`` prefixes the error message (file and item)."""
    known = {f for f in Sensor.__dataclass_fields__}
    for key in data:
        if key not in known:
            raise InputError(f"{where}sensor.{key}: unknown key")
    d = Sensor()
    values: dict[str, Any] = {}

    def number(key: str, low: float, high: float, low_open: bool = False) -> None:
        if key not in data:
            return
        v = data[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(f"{where}sensor.{key}: must be a finite number, got {v!r}")
        if (v <= low if low_open else v < low) or v > high:
            raise InputError(f"{where}sensor.{key}: must be in {'(' if low_open else '['}{low:g}, {high:g}], got {v!r}")
        values[key] = float(v)

    psf = data.get("psf", d.psf)
    if psf not in PSFS:
        raise InputError(f"{where}sensor.psf: must be one of {', '.join(PSFS)}, got {psf!r}")
    values["psf"] = psf
    number("psf_sigma_px", 0.0, 20.0, low_open=True)
    number("f_number", 0.5, 64.0)
    number("wavelength_nm", 200.0, 2000.0)
    number("full_well_e", 1.0, 1e7)
    number("fill", 0.0, 1.0, low_open=True)
    number("read_noise_e", 0.0, 1e4)
    for key, low, high in (("bit_depth", 8, 16), ("offset_dn", 0, 65535)):
        if key in data:
            v = data[key]
            if isinstance(v, bool) or not isinstance(v, int) or not low <= v <= high:
                raise InputError(f"{where}sensor.{key}: must be a whole number in [{low}, {high}], got {v!r}")
            values[key] = v
    sensor = Sensor(**values)
    if sensor.black_level_dn >= sensor.max_dn:
        raise InputError(f"{where}sensor.offset_dn: must be below 2^bit_depth - 1 = {sensor.max_dn}")
    if sensor.psf != "none":
        side = kernel_side_px(sensor, pixel_pitch_mm=1e-3)
        if side > MAX_KERNEL_PX:
            raise InputError(f"{where}sensor.psf: the kernel would be {side} px wide (at most {MAX_KERNEL_PX})")
    return sensor


# --------------------------------------------------------------------------- PSF


def bessel_j1(x: np.ndarray) -> np.ndarray:
    """J1(x) = 1/(2 pi) integral over a period of cos(t - x sin t): the trapezoid rule is spectrally exact."""
    x = np.asarray(x, dtype=float)
    flat = np.ravel(x)
    n = max(64, int(np.max(np.abs(flat), initial=0.0)) + 64)
    t = (np.arange(n) + 0.5) * (2.0 * np.pi / n)
    out = np.empty(flat.shape)
    for i in range(0, flat.size, 16384):
        chunk = flat[i:i + 16384]
        out[i:i + 16384] = np.mean(np.cos(t[:, None] - chunk[None, :] * np.sin(t)[:, None]), axis=0)
    return out.reshape(x.shape)


def airy_first_zero_px(sensor: Sensor, pixel_pitch_mm: float) -> float:
    """Radius of the Airy pattern's first dark ring, 1.22 lambda N, in pixels."""
    return 1.2196698912665045 * sensor.wavelength_nm * 1e-6 * sensor.f_number / pixel_pitch_mm


def kernel_side_px(sensor: Sensor, pixel_pitch_mm: float) -> int:
    """The odd side of the PSF kernel."""
    if sensor.psf == "gaussian":
        radius = GAUSSIAN_RADIUS_SIGMA * sensor.psf_sigma_px
    elif sensor.psf == "airy":
        radius = AIRY_RADIUS_ZEROS * airy_first_zero_px(sensor, pixel_pitch_mm)
    else:
        return 1
    return 2 * int(math.ceil(radius + 0.5)) + 1


def psf_kernel(sensor: Sensor, pixel_pitch_mm: float) -> np.ndarray:
    """The PSF integrated over each pixel (SUPERSAMPLE^2 samples), normalized to sum 1; exactly symmetric
    under x -> -x, y -> -y and x <-> y."""
    side = kernel_side_px(sensor, pixel_pitch_mm)
    if side > MAX_KERNEL_PX:
        raise InputError(f"sensor.psf: the kernel would be {side} px wide at {pixel_pitch_mm} mm pixels "
                         f"(at most {MAX_KERNEL_PX})")
    if sensor.psf == "none":
        return np.ones((1, 1))
    half = side // 2
    sub = (np.arange(SUPERSAMPLE) + 0.5) / SUPERSAMPLE - 0.5
    u = (np.arange(-half, half + 1)[:, None] + sub[None, :]).ravel()  # sample offsets, symmetric about 0
    xx, yy = np.meshgrid(u, u)
    r = np.hypot(xx, yy)
    if sensor.psf == "gaussian":
        value = np.exp(-0.5 * (r / sensor.psf_sigma_px) ** 2)
    else:
        x = 3.8317059702075125 * r / airy_first_zero_px(sensor, pixel_pitch_mm)  # first zero of J1 at r0
        safe = np.where(x > 0, x, 1.0)
        value = np.where(x > 0, (2.0 * bessel_j1(safe) / safe) ** 2, 1.0)
    kernel = value.reshape(side, SUPERSAMPLE, side, SUPERSAMPLE).sum(axis=(1, 3))
    kernel = 0.25 * (kernel + kernel[::-1, :] + kernel[:, ::-1] + kernel[::-1, ::-1])
    q = kernel[:half + 1, :half + 1]
    q = 0.5 * (q + q.T)                        # exactly symmetric: mirror one quadrant
    top = np.hstack([q, q[:, -2::-1]])
    kernel = np.vstack([top, top[-2::-1, :]])
    return kernel / kernel.sum()


def blur(image: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """Linear convolution with zeros outside the frame (the plate is black there)."""
    if kernel.shape == (1, 1):
        return np.asarray(image, dtype=float) * float(kernel[0, 0])
    return cv2.filter2D(np.asarray(image, dtype=np.float64), cv2.CV_64F, kernel, borderType=cv2.BORDER_CONSTANT)


# --------------------------------------------------------------------------- noise and quantization


def expose(irradiance: np.ndarray, backlight: float, sensor: Sensor, pixel_pitch_mm: float,
           rng: np.random.Generator) -> np.ndarray:
    """The sensor image in DN (uint16) of an irradiance image whose fully lit level is ``backlight``."""
    if not backlight > 0:
        raise InputError(f"sensor: the backlight level must be > 0, got {backlight!r}")
    electrons = np.ascontiguousarray(blur(irradiance, psf_kernel(sensor, pixel_pitch_mm)))  # new: worked in place
    np.maximum(electrons, 0.0, out=electrons)
    electrons *= sensor.fill * sensor.full_well_e / backlight
    # Poisson draws only where the mean is not 0: numpy's generator returns 0 for a mean of 0 without drawing,
    # so the draws (and the stream after them) are those of the whole frame's; a plate is black but near its holes
    flat = electrons.reshape(-1)
    lit = np.flatnonzero(flat)
    flat[lit] = rng.poisson(flat[lit])
    if sensor.read_noise_e > 0:
        # Generator.normal(0, s) draws s * standard_normal() per pixel, from the same stream
        noise = rng.standard_normal(electrons.shape)
        noise *= sensor.read_noise_e
        electrons += noise
    electrons *= sensor.gain_dn_per_e
    electrons += sensor.black_level_dn
    np.rint(electrons, out=electrons)
    np.clip(electrons, 0, sensor.max_dn, out=electrons)
    return electrons.astype(np.uint16)


def png_bytes(dn: np.ndarray) -> bytes:
    """A 16-bit grey PNG of the DN, row 0 at the top (OpenCV pixels)."""
    ok, data = cv2.imencode(".png", np.ascontiguousarray(dn, dtype=np.uint16))
    if not ok:
        raise RuntimeError("OpenCV could not encode the PNG")
    return data.tobytes()


def exposure_rng(seed: int, item_index: int, exposure_index: int) -> np.random.Generator:
    """The noise generator of one exposure of one item: seeded by the sweep's seed, the item and the exposure."""
    return np.random.default_rng([int(seed), int(item_index), int(exposure_index), 0x5E45])
