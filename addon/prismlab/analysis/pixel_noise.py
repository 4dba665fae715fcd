"""The fit's pixel-noise model and the positions' covariances (docs/analysis.md, Uncertainty).

``noise_weights``: the fit's weights from a noise model fitted to its residuals; ``position_covariances``: each
fitted centre's covariance (the sandwich) and the exposure's ``NoiseModel``; ``window_variances`` and
``centroid_pixelisation``: the same model over the centroid's windows, and the centroid's pixelisation error.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from .coverage import pixel_model


def noise_weights(xs, ys, vals, mask, p, first_sample=0.0):
    """1 / (alpha * l + delta * l sin 2 psi + gamma * c (1 - c) + beta): l = |d C / d centre| (the ellipse's
    edge length in the pixel), psi the angle of the edge's normal from the nearest pixel axis, c the
    coverage; alpha, delta, gamma, beta >= 0 least squares on the squared residuals of the whole exposure
    (a renderer's edge pixels: an Owen-scrambled Sobol net integrates an edge along a pixel axis better
    than a diagonal one; binomial sampling; a sensor's noise on every pixel)."""
    model, jac = pixel_model(xs, ys, p, first_sample=first_sample)
    lev = p[:, 1:2]
    edge, edge_sin2psi, binomial, _, constant = _noise_terms(jac, p)
    k = mask.astype(bool)
    if not np.any(k):
        return np.ones(mask.shape)
    r2 = ((vals - model) ** 2 / np.maximum(lev**2, 1e-30))[k]
    terms = (edge, edge_sin2psi, binomial, constant)
    best = _nonnegative_fit(np.stack([t[k] for t in terms], axis=1), r2)
    if best is None:
        best = np.array([0.0, 0.0, 0.0, 1.0])
    floor = 1e-3 * max(float(best.max()), 1e-300)
    var = sum(b * t for b, t in zip(best[:3], terms)) + max(best[3], floor)
    return 1.0 / var


def _nonnegative_fit(basis: np.ndarray, target: np.ndarray) -> np.ndarray | None:
    """Non-negative least squares of ``target`` on the columns of ``basis`` by trying every subset of
    columns (the basis is small); None when no subset gives non-negative coefficients."""
    n = basis.shape[1]
    best, best_cost = None, math.inf
    for size in range(n, 0, -1):
        for active in itertools.combinations(range(n), size):
            sol = np.linalg.lstsq(basis[:, active], target, rcond=None)[0]
            if np.any(sol < 0):
                continue
            coef = np.zeros(n)
            coef[list(active)] = sol
            cost = float(np.sum((basis @ coef - target) ** 2))
            if cost < best_cost:
                best, best_cost = coef, cost
    return best


def _noise_terms(jac: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, ...]:
    """The noise model's terms at every pixel (``NOISE_TERMS``), from the model's Jacobian."""
    lev = p[:, 1:2]
    c = np.clip(jac[..., 1], 0.0, 1.0)
    gx, gy = jac[..., 2], jac[..., 3]
    g2 = gx * gx + gy * gy
    edge = np.sqrt(g2) / np.maximum(np.abs(lev), 1e-30)
    sin2psi = 2.0 * np.abs(gx * gy) / np.maximum(g2, 1e-300)
    return edge, edge * sin2psi, c * (1.0 - c), c, np.ones(jac.shape[:-1])


NOISE_TERMS = ("edge_length", "edge_length_sin2psi", "coverage_binomial", "coverage", "constant")
"""The uncertainty's pixel-noise model, in units of the level squared: the fit's weighting terms
(``noise_weights``) and a term in the coverage c (a sensor's shot noise, proportional to the signal)."""


@dataclass(frozen=True)
class NoiseModel:
    """An exposure's pixel noise: variance = level^2 * sum(coef_k * term_k) (``NOISE_TERMS``), fitted to the
    fit's leverage-corrected squared residuals (``position_covariances``)."""

    coef: tuple[float, ...]

    def variance(self, jac: np.ndarray, p: np.ndarray) -> np.ndarray:
        terms = _noise_terms(jac, p)
        return p[:, 1:2] ** 2 * sum(c * t for c, t in zip(self.coef, terms))

    def to_dict(self) -> dict:
        return dict(zip(NOISE_TERMS, self.coef))


def position_covariances(xs, ys, vals, weight, mask, p, first_sample=0.0):
    """Each fitted centre's covariance (n, 2, 2) px^2, and the exposure's ``NoiseModel``.

    The estimate's linear response to the pixels' noise is A = (J^T W J)^-1 J^T W (J the model's
    Jacobian, W the weights the fit used); its covariance is the sandwich A V A^T, V the pixels'
    variances from a noise model fitted (non-negative least squares over the exposure) to the squared
    residuals divided by 1 - h (h the pixel's leverage, w J (J^T W J)^-1 J^T: a fit absorbs part of
    its pixels' noise).  The sandwich holds for any weights, so the fit's own are kept."""
    model, jac = pixel_model(xs, ys, p, first_sample=first_sample)
    jw = jac * weight[..., None]
    normal = np.einsum("npi,npj->nij", jw, jac)
    inv = np.linalg.pinv(normal)
    lev = np.einsum("npi,nij,npj->np", jw, inv, jac)
    k = mask.astype(bool) & (weight > 0)
    r2 = ((vals - model) ** 2 / np.maximum(1.0 - lev, 0.05) / np.maximum(p[:, 1:2] ** 2, 1e-30))[k]
    terms = _noise_terms(jac, p)
    coef = _nonnegative_fit(np.stack([t[k] for t in terms], axis=1), r2) if np.any(k) else None
    noise = NoiseModel(tuple(float(c) for c in (coef if coef is not None else np.zeros(len(terms)))))
    var = noise.variance(jac, p)
    meat = np.einsum("npi,np,npj->nij", jw, var, jw)
    cov = inv @ meat @ inv
    return cov[:, 2:4, 2:4], noise


def window_variances(noise: NoiseModel, params: np.ndarray, windows, first_sample: float) -> list[np.ndarray]:
    """The expected pixel values (the fitted ellipse) and the noise model's pixel variances over every
    centroid window (``blobs.CentroidWindow``); one padded array pass."""
    if not windows:
        return []
    hs = [w.yb - w.ya for w in windows]
    ws = [w.xb - w.xa for w in windows]
    size = max(h * w for h, w in zip(hs, ws))
    xs = np.zeros((len(windows), size))
    ys = np.zeros((len(windows), size))
    for i, w in enumerate(windows):
        gy, gx = np.mgrid[w.ya:w.yb, w.xa:w.xb].astype(float)
        n = gx.size
        xs[i, :n], ys[i, :n] = gx.ravel(), gy.ravel()
        xs[i, n:], ys[i, n:] = gx.ravel()[0], gy.ravel()[0]
    model, jac = pixel_model(xs, ys, params[:len(windows)], first_sample=first_sample)
    var = noise.variance(jac, params[:len(windows)])
    return [(model[i, :h * w].reshape(h, w), var[i, :h * w].reshape(h, w)) for i, (h, w) in enumerate(zip(hs, ws))]


def centroid_pixelisation(params: np.ndarray, windows, first_sample: float) -> np.ndarray:
    """(n, 2): the intensity centroid's pixelisation error (px) of each blob, its centroid window's centroid
    of the fitted ellipse's expected image (Cycles' first sample included) less the ellipse's centre.

    The centroid of an exactly pixelised image is not its area centroid (docs/analysis.md: 0.001-0.013 px).
    That error is not random: it is fixed by the image's shape and its place within the pixels, which the
    measurement knows (the fitted ellipse: on exact-coverage images of aerial_150mm this gives each image's
    error, and so Table 4's, to 1e-6 px).  So it is an uncorrected known bias, propagated signed and shared by every image (``uncertainty.propagation``):
    mirror images of the pattern about a symmetry of the pixel grid have mirror errors, and a derived
    quantity sees the sum, not a per-image spread."""
    n = min(len(windows), len(params))
    out = np.zeros((len(windows), 2))
    if not n:
        return out
    hs = [w.yb - w.ya for w in windows[:n]]
    ws = [w.xb - w.xa for w in windows[:n]]
    size = max(h * w for h, w in zip(hs, ws))
    xs = np.zeros((n, size))
    ys = np.zeros((n, size))
    valid = np.zeros((n, size), bool)
    for i, w in enumerate(windows[:n]):
        gy, gx = np.mgrid[w.ya:w.yb, w.xa:w.xb].astype(float)
        m = gx.size
        xs[i, :m], ys[i, :m] = gx.ravel(), gy.ravel()
        valid[i, :m] = True if w.mine is None else w.mine.ravel()
    q = np.array(params[:n], dtype=float)
    q[:, 0], q[:, 1] = 0.0, 1.0
    model, _ = pixel_model(xs, ys, q, derivatives=False, first_sample=first_sample)
    wgt = np.clip(model, 0.0, 1.0) * valid
    total = np.maximum(wgt.sum(axis=1), 1e-300)
    out[:n, 0] = (wgt * xs).sum(axis=1) / total - q[:, 2]
    out[:n, 1] = (wgt * ys).sum(axis=1) / total - q[:, 3]
    return out
