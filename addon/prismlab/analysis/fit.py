"""Hole images measured by a least-squares fit of an exactly pixelised ellipse.

Each image is modelled as ``background + level * C(pixel)``, C the exact area
of an ellipse inside the pixel square (closed form: unit disc against the
pixel's parallelogram in the disc's frame), with analytic derivatives
(boundary integrals).  All windows of an exposure are fitted at once
(Levenberg-Marquardt, vectorised over windows).  The fitted centre is the
ellipse's centre, which is its area centroid.  For a Cycles render of N samples the
model is Cycles' expected pixel, (1 - 1/N) C + (1/N) [pixel centre inside]: its
first sample goes through the pixel centre (``first_sample_weight``).  One entry
point, ``measure_targets(image, blobs, method, first_sample)``; the exact coverage and the pixel
model in ``coverage``, the noise model and covariances in ``pixel_noise``; equations and measured
bias: ``docs/analysis.md``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .blobs import Blob, BlobSet, centroid_covariance
from .coverage import centres_inside, pixel_model
from .pixel_noise import (NOISE_TERMS, NoiseModel, centroid_pixelisation, noise_weights, position_covariances,
                          window_variances)

METHODS = ("centroid", "fit")
DEFAULT_METHOD = "centroid"
WINDOW_MARGIN_PX = 3            # beyond the initial ellipse's bounding box
MAX_ITERATIONS = 40
STEP_TOLERANCE_PX = 1e-7        # converged when no centre or axis moves more than this
MAX_SHIFT_PX = 1.0              # a fit further than this from the centroid is not trusted
OVERLIT_FACTOR = 1.5            # pixels above this x backlight are spikes, left out of the fit
NEIGHBOURS = 8                  # nearest blobs that may share a window's pixels
N_PARAMS = 7                    # background, level, cx, cy, a11, a21, a22


@dataclass(frozen=True)
class EllipseFit:
    """One fitted image: centre (OpenCV px), A (ellipse = centre + A * unit disc), levels, residual."""

    x: float
    y: float
    a11: float
    a21: float
    a22: float
    level: float
    background: float
    rms_residual: float
    pixels: int
    iterations: int
    converged: bool
    cov_px: tuple[float, float, float] = (math.nan, math.nan, math.nan)   # var x, cov xy, var y of the centre

    @property
    def semi_axes_px(self) -> tuple[float, float]:
        s = np.linalg.svd(np.array([[self.a11, 0.0], [self.a21, self.a22]]), compute_uv=False)
        return float(s[0]), float(s[1])

    @property
    def area_px(self) -> float:
        return math.pi * self.a11 * self.a22


# --------------------------------------------------------------------------- windows


def _power_owner(xs, ys, centres, radii):
    """True where a window's pixel is nearer (power distance |p - c|^2 - r^2) to its own blob than
    to any of the ``NEIGHBOURS`` nearest other blobs."""
    n = len(centres)
    gap = np.hypot(*(centres[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
    k = min(NEIGHBOURS + 1, n)
    near = np.argsort(gap, axis=1, kind="stable")[:, :k]
    near[:, 0] = np.arange(n)          # the blob itself first (ties at zero distance)
    cx, cy, r = centres[near, 0], centres[near, 1], radii[near]
    d = (xs[:, :, None] - cx[:, None, :]) ** 2 + (ys[:, :, None] - cy[:, None, :]) ** 2 - r[:, None, :] ** 2
    return np.argmin(d, axis=-1) == 0


def _windows(image: np.ndarray, blobs: BlobSet, half: np.ndarray):
    """Square windows (padded to one size) about every blob: pixel coordinates, values, usable mask."""
    h, w = image.shape
    size = 2 * int(half.max()) + 1
    offs = np.arange(size) - size // 2
    cx = np.array([round(b.x) for b in blobs.blobs], dtype=int)
    cy = np.array([round(b.y) for b in blobs.blobs], dtype=int)
    gx = cx[:, None, None] + offs[None, None, :]
    gy = cy[:, None, None] + offs[None, :, None]
    gx, gy = np.broadcast_arrays(gx, gy)
    inside = (gx >= 0) & (gx < w) & (gy >= 0) & (gy < h)
    inside &= (np.abs(gx - cx[:, None, None]) <= half[:, None, None]) & (np.abs(gy - cy[:, None, None]) <= half[:, None, None])
    vals = image[np.clip(gy, 0, h - 1), np.clip(gx, 0, w - 1)].astype(float)
    n = len(blobs.blobs)
    return gx.reshape(n, -1).astype(float), gy.reshape(n, -1).astype(float), vals.reshape(n, -1), inside.reshape(n, -1)


def _initial(xs, ys, vals, mask, backlight):
    """Background, level, centre and A from the window's moments (a uniform ellipse has cov = A A^T / 4)."""
    n = xs.shape[0]
    p = np.zeros((n, N_PARAMS))
    for i in range(n):
        k = mask[i]
        x, y, v = xs[i][k], ys[i][k], vals[i][k]
        if x.size == 0:
            p[i] = (0.0, backlight, xs[i].mean(), ys[i].mean(), 0.5, 0.0, 0.5)
            continue
        edge = (x == x.min()) | (x == x.max()) | (y == y.min()) | (y == y.max())
        bg = float(np.median(v[edge])) if np.any(edge) else 0.0
        wgt = np.clip(v - bg, 0.0, None)
        tot = wgt.sum()
        if not tot > 0:     # nothing lit left (e.g. a lone spike): a tiny disc, which will not converge
            p[i] = (bg, backlight - bg, x.mean(), y.mean(), 0.5, 0.0, 0.5)
            continue
        mx, my = (wgt * x).sum() / tot, (wgt * y).sum() / tot
        sxx = (wgt * (x - mx) ** 2).sum() / tot - 1.0 / 12
        syy = (wgt * (y - my) ** 2).sum() / tot - 1.0 / 12
        sxy = (wgt * (x - mx) * (y - my)).sum() / tot
        cov = 4.0 * np.array([[sxx, sxy], [sxy, syy]])
        try:
            a = np.linalg.cholesky(cov)
        except np.linalg.LinAlgError:
            r = math.sqrt(max(tot / max(backlight - bg, 1e-30) / math.pi, 0.25))
            a = np.array([[r, 0.0], [0.0, r]])
        p[i] = (bg, backlight - bg, mx, my, a[0, 0], a[1, 0], a[1, 1])
    return p


def first_sample_weight(render: dict | None) -> float:
    """1/N for a Cycles render of N samples per pixel (``render``: scene.json's ``render`` record), else 0.

    Cycles traces a pixel's first sample through the pixel centre (``integrate_camera_sample``:
    ``rand_filter = (sample == 0) ? (0.5, 0.5) : path_rng_2D(..., PRNG_FILTER)``), so with a box filter
    the expected pixel is (1 - 1/N) x area coverage + 1/N x [centre inside]; docs/analysis.md."""
    render = render or {}
    samples = render.get("samples")
    if render.get("engine") != "CYCLES" or not isinstance(samples, int) or samples < 1:
        return 0.0
    return 1.0 / samples


def fit_ellipses(image: np.ndarray, blobs: BlobSet, weighted: bool = True,
                 first_sample: float = 0.0, with_noise: bool = False):
    """Fit every blob of ``blobs`` in ``image``; the results in the blobs' order (``first_sample``: the
    weight of the pixel-centre sample, ``first_sample_weight``), each with its centre's covariance
    (``position_covariances``).  ``with_noise``: (fits, the exposure's ``NoiseModel``, parameters (n, 7))."""
    if not blobs.blobs:
        return ([], NoiseModel((0.0,) * len(NOISE_TERMS)), np.zeros((0, N_PARAMS))) if with_noise else []
    image = np.asarray(image)
    centres = np.array([(b.x, b.y) for b in blobs.blobs], dtype=float)
    r_eq = np.sqrt(np.maximum(np.array([b.area_px for b in blobs.blobs]), 1.0) / math.pi)
    # Stage 1: a generous square for the moments (up to 2:1 stretch), owned by power distance.
    half0 = np.ceil(1.5 * r_eq + 2 + WINDOW_MARGIN_PX).astype(int)
    xs, ys, vals, mask = _windows(image, blobs, half0)
    mask &= _power_owner(xs, ys, centres, r_eq)
    overlit = vals > OVERLIT_FACTOR * blobs.backlight
    p = _initial(xs, ys, vals, mask & ~overlit, blobs.backlight)
    # Stage 2: the initial ellipse's bounding box plus the margin.
    ext_x = np.abs(p[:, 4]) + 0.5
    ext_y = np.hypot(p[:, 5], p[:, 6]) + 0.5
    half = np.ceil(np.maximum(ext_x, ext_y) + WINDOW_MARGIN_PX).astype(int)
    half = np.minimum(half, half0 + 2 * WINDOW_MARGIN_PX)
    shifted = replace(blobs, blobs=tuple(Blob(float(x), float(y), b.area_px) for (x, y), b in zip(p[:, 2:4], blobs.blobs)))
    xs, ys, vals, mask = _windows(image, shifted, half)
    mask &= _power_owner(xs, ys, centres, r_eq)
    mask &= ~(vals > OVERLIT_FACTOR * blobs.backlight)
    weight = mask.astype(float)
    p, iters, conv = _levenberg_marquardt(xs, ys, vals, weight, p, first_sample)
    if weighted:
        # Feasible generalised least squares: the pixels' noise variance modelled as alpha * (edge length
        # in the pixel) + delta * (its orientation term) + gamma * c (1 - c) + beta, fitted to the residuals.
        weight = mask * noise_weights(xs, ys, vals, mask & conv[:, None], p, first_sample)
        p, iters2, conv = _levenberg_marquardt(xs, ys, vals, weight, p, first_sample)
        iters = iters + iters2
    model, _ = pixel_model(xs, ys, p, derivatives=False, first_sample=first_sample)
    res = (vals - model) * mask
    npix = mask.sum(axis=1)
    rms = np.sqrt((res**2).sum(axis=1) / np.maximum(npix, 1))
    cov, noise = position_covariances(xs, ys, vals, weight, mask & conv[:, None], p, first_sample)
    fits = [
        EllipseFit(float(q[2]), float(q[3]), float(q[4]), float(q[5]), float(q[6]), float(q[1]), float(q[0]),
                   float(r), int(n), int(it), bool(c), (float(s[0, 0]), float(s[0, 1]), float(s[1, 1])))
        for q, r, n, it, c, s in zip(p, rms, npix, iters, conv, cov)
    ]
    return (fits, noise, p) if with_noise else fits


def _levenberg_marquardt(xs, ys, vals, weight, p, first_sample=0.0):
    """Levenberg-Marquardt on every window at once; each iteration computes only the windows not yet done
    (a window's step depends on its own pixels alone, so this is the same arithmetic as iterating all)."""
    n = p.shape[0]
    p = np.array(p, dtype=float)
    lam = np.full(n, 1e-3)
    centre = centres_inside(xs, ys, p) if first_sample else None
    model, jac = pixel_model(xs, ys, p, first_sample=first_sample, centre_inside=centre)
    res = vals - model
    cost = (weight * res**2).sum(axis=1)
    iters = np.zeros(n, dtype=int)
    done = np.zeros(n, dtype=bool)
    converged = np.zeros(n, dtype=bool)
    for _ in range(MAX_ITERATIONS):
        a = np.flatnonzero(~done)
        ja, wa, pa, la = jac[a], weight[a], p[a], lam[a]
        jw = ja * wa[..., None]
        jtj = np.einsum("npi,npj->nij", jw, ja)
        jtr = np.einsum("npi,np->ni", jw, res[a])
        diag = np.einsum("nii->ni", jtj)
        damped = jtj + (la[:, None] * np.maximum(diag, 1e-12))[:, :, None] * np.eye(N_PARAMS)
        try:
            step = np.linalg.solve(damped, jtr[..., None])[..., 0]
        except np.linalg.LinAlgError:
            step = np.zeros_like(pa)
            for i in range(len(a)):
                step[i] = np.linalg.lstsq(damped[i], jtr[i], rcond=None)[0]
        small = (np.max(np.abs(step[:, 2:]), axis=1) < STEP_TOLERANCE_PX) & (la < 1.0)
        trial = pa + step
        bad = (trial[:, 4] <= 0.05) | (trial[:, 6] <= 0.05) | ~np.all(np.isfinite(trial), axis=1)
        trial[bad] = pa[bad]
        m_t, j_t = pixel_model(xs[a], ys[a], trial, first_sample=first_sample,
                               centre_inside=None if centre is None else centre[a])
        r_t = vals[a] - m_t
        c_t = (wa * r_t**2).sum(axis=1)
        better = (c_t <= cost[a]) & ~bad
        b = a[better]
        p[b], jac[b], res[b], cost[b] = trial[better], j_t[better], r_t[better], c_t[better]
        lam[a] = np.where(better, np.maximum(la / 3.0, 1e-9), la * 4.0)
        iters[a] += 1
        converged[a] |= small
        done[a] |= small | (lam[a] > 1e8)
        if np.all(done):
            break
    return p, iters, converged


RENDER_FLOOR_PX = 0.0002
"""A Cycles render's position error that no pixel statistic shows (standard uncertainty per coordinate,
Type B): on aerial_150mm at 4800 x 4800 px and 2048 samples the fit's errors are 0.00030 / 0.00025 px RMS
(before / after) against its sampling noise's 0.00020, and the largest repeat at 512 samples on the same
images: a fixed error of the renders (docs/analysis.md, Uncertainty)."""


def measure_targets(image: np.ndarray, blobs: BlobSet, method: str = DEFAULT_METHOD,
                    first_sample: float = 0.0, floor_px: float = 0.0) -> tuple[BlobSet, dict]:
    """The blobs of ``image`` measured by ``method`` ("centroid": as found; "fit": fitted ellipses;
    ``first_sample``: the weight of Cycles' pixel-centre sample in the fit's model, ``first_sample_weight``),
    each with its position's covariance (``floor_px``: a Type B standard uncertainty added per coordinate,
    ``RENDER_FLOOR_PX`` for a Cycles render) (``Blob.cov_px``: the fit's by ``position_covariances``, the
    centroid's by ``blobs.centroid_covariance`` of the same pixel-noise model plus the square of its
    pixelisation error, ``centroid_pixelisation``, which ``Blob.bias_px`` also gives signed, for the
    propagation to share between images).

    Returns the blobs (same order, positions replaced for "fit") and a record of the method: for
    "fit", how many fits converged and which blobs fell back to their centroid (a fit that did not
    converge or moved more than ``MAX_SHIFT_PX`` from it); for both, the exposure's noise model.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    # The centroid's pixel noise from one unweighted pass of the fit (its residuals are all it needs).
    fits, noise, params = fit_ellipses(image, blobs, weighted=method == "fit", first_sample=first_sample,
                                       with_noise=True)
    floor = floor_px * floor_px
    fitted = [f.converged and math.hypot(f.x - b.x, f.y - b.y) <= MAX_SHIFT_PX for b, f in zip(blobs.blobs, fits)]
    # the centroid's covariance only where a centroid is the measurement (all of them, or the fit's fallbacks)
    need = [i for i in range(len(blobs.windows)) if method == "centroid" or not fitted[i]]
    windows = [blobs.windows[i] for i in need]
    variances = dict(zip(need, window_variances(noise, params[need], windows, first_sample)))
    pixelisation = dict(zip(need, centroid_pixelisation(params[need], windows, first_sample)))

    def centroid(i: int, b: Blob) -> Blob:
        if i not in variances:
            return b
        sxx, sxy, syy = centroid_covariance(image, b, blobs.windows[i], blobs.backlight, *variances[i])
        bx, by = (float(v) for v in pixelisation[i])
        return replace(b, cov_px=(sxx + bx * bx + floor, sxy + bx * by, syy + by * by + floor), bias_px=(bx, by))

    if method == "centroid":
        measured = tuple(centroid(i, b) for i, b in enumerate(blobs.blobs))
        return replace(blobs, blobs=measured), {"method": "centroid", "noise_model": noise.to_dict(),
                                                "floor_px": floor_px}
    out, fallback = [], []
    for i, (b, f) in enumerate(zip(blobs.blobs, fits)):
        if fitted[i]:
            out.append(Blob(f.x, f.y, f.area_px, (f.cov_px[0] + floor, f.cov_px[1], f.cov_px[2] + floor)))
        else:
            out.append(centroid(i, b))
            fallback.append([b.x, b.y])
    record = {
        "method": "fit",
        "first_sample_weight": first_sample,
        "fitted": len(fits) - len(fallback),
        "fallback_to_centroid_px": fallback,
        "rms_residual_median": float(np.median([f.rms_residual for f in fits])) if fits else None,
        "iterations_max": max((f.iterations for f in fits), default=0),
        "noise_model": noise.to_dict(),
        "floor_px": floor_px,
    }
    return replace(blobs, blobs=tuple(out)), record
