"""The distortion of a lens element measured as a calibration laboratory would: footnote 1, Secs. 3 and 5.

Data: the before images (the bare pinhole camera: the undistorted points) and
the after images (through the element) of every matched target, OpenCV px,
from any source (measured, or the exact trace's centroids): one definition for
both.  Each fit is least squares over all targets' image positions (Gauss-Newton
on a numerical Jacobian) and returns its residual vectors.

* ``fit_radial``: the ideal lens alone, a focal length f' and radial distortion
  k1, k2, k3 about the principal point (the before central image): what is left is
  the asymmetric distortion.
* ``fit_thin_prism``: Washer's model, the ideal lens behind a thin prism of
  index 1.5 (first face normal to the axis): f', k1, k2, k3, the prism's axial
  deviation eps_0 and the azimuth of its base; the principal section is the
  meridian through the base.
* ``fit_brown_conrady``: OpenCV's radial-tangential model (``opencv_fit.project``):
  f', the principal point, k1, k2, k3 and the decentering p1, p2 (OpenCV's frame,
  y down).
* ``turn_distortion``: Sec. 3, per negative: the equivalent focal length from
  the images at the smallest beta, the symmetric distortion about it, and the
  asymmetric distortion (D(IV) - D(III))/2 over the diameter III-IV.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..optics.trace import refract
from ..scene import frames
from ..scene.model import Scene
from .opencv_fit import project

PRISM_INDEX = 1.5  # Washer's thin prism (Sec. 2, Table 4)
_ITERATIONS = 40


@dataclass(frozen=True)
class Fit:
    """One model fitted: its parameters (paper's names, units in the names), residuals (N, 2) in px."""

    model: str
    parameters: dict[str, float]
    labels: tuple[str, ...]
    residuals_px: np.ndarray = field(repr=False)
    solution: tuple[float, ...] = ()     # the fitted parameter vector, a ``start`` for a nearby fit

    @property
    def rms_px(self) -> float:
        return float(np.sqrt(np.mean(np.sum(self.residuals_px ** 2, axis=1))))

    @property
    def worst_px(self) -> float:
        return float(np.max(np.hypot(*self.residuals_px.T)))


def gauss_newton(residual, x0: np.ndarray, scale: np.ndarray, iterations: int = _ITERATIONS) -> np.ndarray:
    """Minimise |residual(x)|^2 from x0; ``scale`` the size of a step in each parameter for the Jacobian."""
    x = np.array(x0, float)
    for _ in range(iterations):
        r = residual(x)
        jac = np.column_stack([(residual(x + h * e) - residual(x - h * e)) / (2 * h)
                               for h, e in zip(scale, np.eye(len(x)))])
        step = np.linalg.lstsq(jac, -r, rcond=None)[0]
        x = x + step
        if np.all(np.abs(step) < 1e-9 * scale):
            break
    return x


def _directions(scene: Scene, before_px: np.ndarray) -> np.ndarray:
    """Unit outward directions (scene frame) of the targets, from their before (pinhole) images."""
    sx, sy = frames.px_to_sensor_mm(scene, before_px[:, 0], before_px[:, 1])
    d = np.column_stack([sx, sy, np.full(len(sx), -scene.image_distance_mm)])
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _radial_image_px(scene: Scene, d: np.ndarray, f_mm: float, k1: float, k2: float, k3: float) -> np.ndarray:
    """The ideal lens of focal length f_mm with radial distortion about the principal point: outward rays -> px."""
    x, y = d[:, 0] / -d[:, 2], d[:, 1] / -d[:, 2]
    r2 = x * x + y * y
    g = f_mm * (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3)))
    return np.column_stack(frames.sensor_mm_to_px(scene, g * x, g * y))


def thin_prism_inward(d: np.ndarray, alpha_rad: float, base_azimuth_rad: float, n: float = PRISM_INDEX) -> np.ndarray:
    """Outward directions inside the camera of the rays that leave a thin prism along ``d`` (reversed Snell)."""
    b = np.array([math.cos(base_azimuth_rad), math.sin(base_azimuth_rad), 0.0])
    second = np.array([b[0] * math.tan(alpha_rad), b[1] * math.tan(alpha_rad), 1.0])
    second /= np.linalg.norm(second)
    inward = refract(refract(-d, second, 1.0, n), np.array([0.0, 0.0, 1.0]), n, 1.0)
    return -inward


def _start(start, x0: np.ndarray) -> tuple[np.ndarray, int]:
    """The first guess and the iterations: a nearby fit's ``solution`` converges in a few (the uncertainty's
    variants, positions moved by one standard deviation)."""
    return (np.array(start, float), START_ITERATIONS) if start else (x0, _ITERATIONS)


START_ITERATIONS = 4


def fit_radial(scene: Scene, labels, before_px: np.ndarray, after_px: np.ndarray, start=None) -> Fit:
    """The ideal lens alone: f', k1, k2, k3 about the principal point (``start``: a nearby fit's solution)."""
    d = _directions(scene, before_px)
    f0 = scene.image_distance_mm

    def residual(x):
        return (_radial_image_px(scene, d, *x) - after_px).ravel()

    x0, iterations = _start(start, np.array([f0, 0.0, 0.0, 0.0]))
    x = gauss_newton(residual, x0, np.array([1e-3 * f0, 1e-4, 1e-4, 1e-4]), iterations)
    return Fit("radial", {"f_mm": x[0], "k1": x[1], "k2": x[2], "k3": x[3]}, tuple(labels),
               residual(x).reshape(-1, 2), tuple(map(float, x)))


def fit_thin_prism(scene: Scene, labels, before_px: np.ndarray, after_px: np.ndarray, start=None) -> Fit:
    """Washer's lens: the ideal lens (f', k1, k2, k3) behind a thin prism (eps_0, base azimuth) of index 1.5."""
    d = _directions(scene, before_px)
    f0 = scene.image_distance_mm
    centre = np.asarray(frames.px_to_sensor_mm(scene, *after_px[0])) - np.asarray(frames.px_to_sensor_mm(scene, *before_px[0]))
    # start: the central image's shift; a prism moves the images toward its apex, away from the base
    shift = math.hypot(*centre) / f0
    base0 = math.atan2(-centre[1], -centre[0])

    def image(x):
        alpha = abs(x[4])
        base = x[5] + (math.pi if x[4] < 0 else 0.0)
        return _radial_image_px(scene, thin_prism_inward(d, alpha, base), *x[:4])

    def residual(x):
        return (image(x) - after_px).ravel()

    x0 = np.array([f0, 0.0, 0.0, 0.0, max(shift, 1e-7) / (PRISM_INDEX - 1), base0])
    x0, iterations = _start(start, x0)
    x = gauss_newton(residual, x0, np.array([1e-3 * f0, 1e-4, 1e-4, 1e-4, 1e-6, 1e-4]), iterations)
    alpha = abs(x[4])
    base = (x[5] + (math.pi if x[4] < 0 else 0.0)) % (2 * math.pi)
    eps0 = math.asin(PRISM_INDEX * math.sin(alpha)) - alpha
    params = {"f_mm": x[0], "k1": x[1], "k2": x[2], "k3": x[3], "apex_rad": alpha, "eps0_rad": eps0,
              "eps0_arcmin": math.degrees(eps0) * 60.0, "f_tan_eps0_mm": x[0] * math.tan(eps0),
              "prism_dioptres": 100.0 * math.tan(eps0), "base_azimuth_deg": math.degrees(base),
              "principal_section_azimuth_deg": math.degrees(base) % 180.0}
    return Fit("thin_prism", params, tuple(labels), residual(x).reshape(-1, 2), tuple(map(float, x)))


def fit_brown_conrady(scene: Scene, labels, before_px: np.ndarray, after_px: np.ndarray, start=None) -> Fit:
    """OpenCV's radial-tangential model: f' (fx = fy), the principal point, k1, k2, k3, p1, p2 (OpenCV's frame)."""
    (fx, _, cx0), (_, fy, cy0), _ = scene.camera_matrix
    normalized = np.column_stack(frames.px_to_normalized(before_px[:, 0], before_px[:, 1], fx, fy, cx0, cy0))
    pitch = scene.camera.pixel_pitch_mm

    def residual(x):
        dist = np.array([x[3], x[4], x[6], x[7], x[5]])  # OpenCV's order k1 k2 p1 p2 k3
        return (project(normalized, x[0], x[0], x[1], x[2], dist) - after_px).ravel()

    x0, iterations = _start(start, np.array([fx, cx0, cy0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    x = gauss_newton(residual, x0, np.array([1e-3 * fx, 1e-2, 1e-2, 1e-4, 1e-4, 1e-4, 1e-6, 1e-6]), iterations)
    params = {"f_mm": x[0] * pitch, "cx_px": x[1], "cy_px": x[2], "k1": x[3], "k2": x[4], "k3": x[5],
              "p1": x[6], "p2": x[7]}
    return Fit("brown_conrady", params, tuple(labels), residual(x).reshape(-1, 2), tuple(map(float, x)))


FITS = {"radial": fit_radial, "thin_prism": fit_thin_prism, "brown_conrady": fit_brown_conrady}


# --------------------------------------------------------------------------- Sec. 3: a negative's EFL and distortion


@dataclass(frozen=True)
class TurnDistortion:
    """One negative, as Sec. 3 measured it: the equivalent focal length, the symmetric distortion
    D(beta) = mean r - EFL tan beta over the bank's semi-diagonals, and the asymmetric (D(IV) - D(III))/2,
    in mm, r from the central image."""

    efl_mm: float
    betas_deg: tuple[float, ...]
    symmetric_mm: tuple[float, ...]
    asymmetric_mm: tuple[float, ...]


def turn_distortion(scene: Scene, after_px: dict[str, tuple[float, float]]) -> TurnDistortion:
    """``TurnDistortion`` of a collimator negative from its images (label -> OpenCV px)."""
    centre = np.asarray(frames.px_to_sensor_mm(scene, *after_px["0"]))
    betas = sorted({t.beta_deg for t in scene.targets() if t.beta_deg > 0})

    def r(semidiagonal: str, beta: float) -> float:
        return float(np.hypot(*(np.asarray(frames.px_to_sensor_mm(scene, *after_px[f"{semidiagonal}-{beta:g}"]))
                                - centre)))

    semis = scene.collimators.semidiagonals
    first = betas[0]
    efl = float(np.mean([r(s, first) for s in semis])) / math.tan(math.radians(first))
    sym = tuple(float(np.mean([r(s, b) for s in semis])) - efl * math.tan(math.radians(b)) for b in betas)
    asym = tuple(0.5 * (r("IV", b) - r("III", b)) for b in betas)
    return TurnDistortion(efl, tuple(betas), sym, asym)
