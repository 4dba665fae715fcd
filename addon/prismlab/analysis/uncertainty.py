"""Standard uncertainties of everything derived from measured image positions, with their correlations.

Every image position has a 2 x 2 covariance estimated from its own pixels (``fit.measure_targets``:
the fit's sandwich through its Jacobian, the centroid's linear propagation, both with the exposure's
fitted pixel-noise model). The pixels' noise is independent from image to image (disjoint pixels; the two
exposures, and separate renders, are taken to sample independently: not quite so for one seed's two
exposures of an image that moves by about a pixel, docs/analysis.md), so it is a set of independent
standard-normal sources, two per image: position = measured + L z, L L^T its noise covariance.  A
centroid's pixelisation error is no noise: fixed by each image's shape and place within the pixels
(``pixel_noise.centroid_pixelisation``), it is one more source shared by every image of the analysis, each moved
by its own signed error, so that a quantity takes the errors' sum (mirror images of a symmetric pattern
cancel theirs) and counts it as an uncorrected bias, in quadrature (RSSu: u^2 + b^2).

Any derived quantity q = g(positions) — r_p, D_r, t, D_t, the half-differences, f tan eps_0, Table 4,
the curves of Fig. 4, f eps_T, Table 3's ratios — gets its standard uncertainty by first-order
propagation over every source, u(q)^2 = sum_k (dq/dz_k)^2, the derivatives by central differences
of g itself at one standard deviation (g is smooth on that scale: 1e-3 px). The central image enters
every quantity, and the correlations it makes are exact: the sources are shared, not the uncertainties.
A quantity of several renders (a curve's central image against curve 1's) takes each render's sources,
their pixelisation errors summed signed.
The propagation never sees the truth. ``docs/analysis.md`` ("Uncertainty") has the proof of honesty.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Callable, Mapping, Sequence

import numpy as np

Position = tuple[float, float]
Covariance = tuple[float, float, float]           # var x, cov xy, var y (px^2)
COVERAGE_FACTOR = 2.0                              # U = k u, k = 2 (about 95 %)


def sigma_rho(cov: Covariance | None) -> tuple[float | None, float | None, float | None]:
    """(sigma_x, sigma_y, rho_xy) of a position's covariance; Nones when it has none."""
    if cov is None or not all(math.isfinite(c) for c in cov):
        return None, None, None
    sx, sy = math.sqrt(max(cov[0], 0.0)), math.sqrt(max(cov[2], 0.0))
    rho = cov[1] / (sx * sy) if sx > 0 and sy > 0 else 0.0
    return sx, sy, max(-1.0, min(1.0, rho))


def _factor(cov: Covariance) -> np.ndarray:
    """L with L L^T = the covariance (its eigen-decomposition: exact for a singular one too)."""
    m = np.array([[cov[0], cov[1]], [cov[1], cov[2]]], dtype=float)
    vals, vecs = np.linalg.eigh(m)
    return vecs * np.sqrt(np.maximum(vals, 0.0))


@dataclass(frozen=True)
class Variant:
    """The image positions of one analysis (OpenCV px) and the quantities derived from them
    (``distortion.quantities``' dict), as measured or moved along one noise source."""

    before: Mapping[str, Position]
    after: Mapping[str, Position]
    measured: Mapping[str, Mapping[str, float]]


@dataclass(frozen=True)
class Propagation:
    """One analysis' positions (``labels``; NaN where an image is missing) and their independent
    sources: ``moves[k]`` (2 exposures, N, 2) is source k's one-standard-deviation displacement of
    every position (one image's, along a column of its noise covariance's factor; the last ``shared``
    sources move every image at once: the centroids' pixelisation errors)."""

    labels: tuple[str, ...]
    before: np.ndarray
    after: np.ndarray
    moves: np.ndarray
    derive: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    shared: int = 0

    @property
    def sources(self) -> int:
        return len(self.moves)

    def stacked(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions (1 + 2K, N, 2): the measured ones, then moved by +1 and by -1 along each source."""
        k = self.sources
        base = np.stack([self.before, self.after])
        var = np.concatenate([base[None], base[None] + self.moves, base[None] - self.moves]) if k else base[None]
        return var[:, 0], var[:, 1]

    def u_of(self, values: np.ndarray) -> np.ndarray:
        """The standard uncertainty from values (1 + 2K, ...) computed on ``stacked`` positions."""
        k = self.sources
        values = np.asarray(values, float)
        g = (values[1:1 + k] - values[1 + k:]) / 2.0
        return np.sqrt(np.sum(g * g, axis=0))

    def gradients_of(self, values: np.ndarray) -> np.ndarray:
        k = self.sources
        values = np.asarray(values, float)
        return (values[1:1 + k] - values[1 + k:]) / 2.0

    @cached_property
    def variants(self) -> tuple[Variant, ...]:
        """Every stacked variant as dicts, with ``derive``'s quantities (label -> quantity -> value)."""
        b, a = self.stacked()
        q = self.derive(b, a) if self.derive else None
        out = []
        for v in range(len(b)):
            before = {lab: (float(x), float(y)) for lab, (x, y) in zip(self.labels, b[v]) if np.isfinite(x)}
            after = {lab: (float(x), float(y)) for lab, (x, y) in zip(self.labels, a[v]) if np.isfinite(x)}
            out.append(Variant(before, after, {} if q is None else q[v]))
        return tuple(out)

    def u(self, fn: Callable[[Variant], Any]) -> Any:
        """The standard uncertainty of fn(variant)'s value (elementwise for an array)."""
        out = self.u_of(np.array([np.asarray(fn(v), float) for v in self.variants]))
        return float(out) if out.ndim == 0 else out


def propagation(labels: Sequence[str], before: Mapping[str, Position], after: Mapping[str, Position],
                cov_before: Mapping[str, Covariance | None], cov_after: Mapping[str, Covariance | None],
                derive: Callable[[np.ndarray, np.ndarray], Any] | None = None,
                bias_before: Mapping[str, Position | None] | None = None,
                bias_after: Mapping[str, Position | None] | None = None) -> Propagation:
    """The positions' sources: two per image with a finite covariance, from its noise (the covariance less
    b b^T, b its known pixelisation error in ``bias_*``), and one shared by all images moving each by its
    b; ``derive(B, A)`` maps stacked positions (V, N, 2) to V dicts of derived quantities, for
    ``Propagation.variants``."""
    labels = tuple(labels)
    index = {lab: i for i, lab in enumerate(labels)}
    arrays = []
    for positions in (before, after):
        arr = np.full((len(labels), 2), np.nan)
        for lab, xy in positions.items():
            if lab in index:
                arr[index[lab]] = xy
        arrays.append(arr)
    moves = []
    shared = np.zeros((2, len(labels), 2))
    for e, (positions, covs, biases) in enumerate(((before, cov_before, bias_before or {}),
                                                   (after, cov_after, bias_after or {}))):
        for lab in positions:
            cov = covs.get(lab)
            if lab not in index or cov is None or not all(math.isfinite(c) for c in cov):
                continue
            b = biases.get(lab)
            if b is not None and all(math.isfinite(v) for v in b):
                shared[e, index[lab]] = b
                cov = (cov[0] - b[0] * b[0], cov[1] - b[0] * b[1], cov[2] - b[1] * b[1])
            for column in _factor(cov).T:
                if np.any(column):
                    m = np.zeros((2, len(labels), 2))
                    m[e, index[lab]] = column
                    moves.append(m)
    n_shared = int(np.any(shared))
    if n_shared:
        moves.append(shared)
    moves_arr = np.array(moves) if moves else np.zeros((0, 2, len(labels), 2))
    return Propagation(labels, arrays[0], arrays[1], moves_arr, derive, n_shared)


def joint_u(fn: Callable[[Sequence[Variant]], Any], props: Sequence[Propagation]) -> Any:
    """The standard uncertainty of a quantity of several analyses, fn(variants, one per analysis in
    order): each analysis' sources moved in turn, the others at their measured values; the shared
    sources (pixelisation errors, known biases) summed signed over the analyses before squaring."""
    base = [p.variants[0] for p in props]
    total = np.zeros(np.shape(fn(base)))
    bias = np.zeros(np.shape(total))
    for i, prop in enumerate(props):
        k = prop.sources
        for j in range(k):
            vp, vm = list(base), list(base)
            vp[i], vm[i] = prop.variants[1 + j], prop.variants[1 + k + j]
            g = (np.asarray(fn(vp), float) - np.asarray(fn(vm), float)) / 2.0
            if j >= k - prop.shared:
                bias = bias + g
            else:
                total = total + g * g
    out = np.sqrt(total + bias * bias)
    return float(out) if out.ndim == 0 else out


def expanded(u: float | None) -> float | None:
    """U = k u (k = 2)."""
    return None if u is None else COVERAGE_FACTOR * u


def plus_minus(value: float | None, u: float | None, scale: float = 1.0, places: int = 3) -> str:
    """'value ± U' with U = k u (k = 2), both times ``scale``, for a report's cell."""
    if value is None:
        return ""
    if u is None or not math.isfinite(u):
        return f"{value * scale:.{places}f}"
    return f"{value * scale:.{places}f} ± {COVERAGE_FACTOR * u * scale:.{places}f}"


def z_scores(measured: Sequence[float], exact: Sequence[float], u: Sequence[float]) -> np.ndarray:
    """Normalised errors (measured - exact) / u."""
    m, e, s = (np.asarray(v, float) for v in (measured, exact, u))
    return (m - e) / s


def coverage_stats(z: Sequence[float]) -> dict[str, float]:
    """The z-scores' count, standard deviation (about zero: the error's RMS in units of u), mean and the
    fraction within |z| <= 2."""
    z = np.asarray(z, float)
    z = z[np.isfinite(z)]
    if not z.size:
        return {"count": 0, "std": math.nan, "mean": math.nan, "within_2": math.nan}
    return {"count": int(z.size), "std": float(np.sqrt(np.mean(z * z))), "mean": float(np.mean(z)),
            "within_2": float(np.mean(np.abs(z) <= 2.0))}


def coverage_null(f: Sequence[float], noise_cov: np.ndarray, seeds: int, draws: int = 2000,
                  seed: int = 0) -> dict[str, Any]:
    """What the uncertainty model itself predicts for the pooled z of one kind over ``seeds`` independent
    analyses: each analysis' z = f + e, f its known-bias fractions (the same in every analysis; 0 for the fit)
    and e ~ N(0, ``noise_cov``), the noise part of z's correlation matrix within one analysis (the central
    images make it far from diagonal, so the z of one analysis are fewer independent draws than z).
    Returns the 5 %, 50 % and 95 % points over ``draws`` simulated studies of the RMS of z and of the share
    within |z| <= 2, and the draws' shares (for a tail probability of an observed share)."""
    f = np.asarray(f, float)
    cov = np.asarray(noise_cov, float)
    vals, vecs = np.linalg.eigh(cov)
    factor = vecs * np.sqrt(np.maximum(vals, 0.0))
    rng = np.random.default_rng(seed)
    rms, within = [], []
    chunk = max(1, 2_000_000 // max(1, len(f) * seeds))
    for start in range(0, draws, chunk):
        z = f[:, None] + factor @ rng.standard_normal((min(chunk, draws - start), len(f), seeds))
        rms.append(np.sqrt(np.mean(z * z, axis=(1, 2))))
        within.append(np.mean(np.abs(z) <= 2.0, axis=(1, 2)))
    rms, within = np.concatenate(rms), np.concatenate(within)
    points = (5, 50, 95)
    return {"rms": [float(v) for v in np.percentile(rms, points)],
            "within_2": [float(v) for v in np.percentile(within, points)], "within_2_draws": within}
