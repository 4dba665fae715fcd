"""Hole images measured by a least-squares fit of an exactly pixelised ellipse.

Each image is modelled as ``background + level * C(pixel)``, C the exact area
of an ellipse inside the pixel square (closed form: unit disc against the
pixel's parallelogram in the disc's frame), with analytic derivatives
(boundary integrals).  All windows of an exposure are fitted at once
(Levenberg-Marquardt, vectorised over windows).  The fitted centre is the
ellipse's centre, which is its area centroid.  For a Cycles render of N samples the
model is Cycles' expected pixel, (1 - 1/N) C + (1/N) [pixel centre inside]: its
first sample goes through the pixel centre (``first_sample_weight``).  One entry
point, ``measure_targets(image, blobs, method, first_sample)``; equations and
measured bias: ``docs/analysis.md``.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np

from .blobs import Blob, BlobSet, centroid_covariance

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


# --------------------------------------------------------------------------- exact coverage


def _edge_terms(p: np.ndarray, q: np.ndarray):
    """For segments p -> q (..., 2) in the unit disc's frame: signed area of disc ∩ triangle(O, p, q)
    and the five arc integrals (cos, sin, cos^2, cos sin, sin^2 over the arcs the segment's outside
    parts subtend), which give the area's derivatives."""
    d = q - p
    a = np.sum(d * d, axis=-1)
    b = np.sum(p * d, axis=-1)
    c = np.sum(p * p, axis=-1) - 1.0
    disc = b * b - a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    safe_a = np.where(a > 0, a, 1.0)
    t1 = np.where(disc > 0, np.clip((-b - root) / safe_a, 0.0, 1.0), 0.0)
    t2 = np.where(disc > 0, np.clip((-b + root) / safe_a, 0.0, 1.0), 0.0)
    m1 = p + t1[..., None] * d
    m2 = p + t2[..., None] * d

    def cross(u, v):
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    area = 0.5 * cross(m1, m2)
    arcs = np.zeros(p.shape[:-1] + (5,))
    for u, v in ((p, m1), (m2, q)):
        delta = np.arctan2(cross(u, v), np.sum(u * v, axis=-1))
        area = area + 0.5 * delta
        phi0 = np.arctan2(u[..., 1], u[..., 0])
        phi1 = phi0 + delta
        s0, c0, s1, c1 = np.sin(phi0), np.cos(phi0), np.sin(phi1), np.cos(phi1)
        sin2 = 2.0 * (s1 * c1 - s0 * c0)
        arcs[..., 0] += s1 - s0                       # ∫ cos
        arcs[..., 1] += c0 - c1                       # ∫ sin
        arcs[..., 2] += 0.5 * delta + 0.25 * sin2     # ∫ cos²
        arcs[..., 3] += 0.5 * (s1 * s1 - s0 * s0)     # ∫ cos sin
        arcs[..., 4] += 0.5 * delta - 0.25 * sin2     # ∫ sin²
    return area, arcs


def ellipse_coverage(xs: np.ndarray, ys: np.ndarray, cx, cy, a11, a21, a22, derivatives: bool = False):
    """Exact area of the ellipse {c + A u : |u| <= 1}, A = [[a11, 0], [a21, a22]], inside each unit
    pixel square centred at (xs, ys) (OpenCV px; arrays broadcast).  With ``derivatives`` also
    d(area)/d(cx, cy, a11, a21, a22), stacked on a last axis of 5."""
    xs, ys, cx, cy, a11, a21, a22 = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (xs, ys, cx, cy, a11, a21, a22)))
    # Pixel corners counter-clockwise (x right, y down: a rotation-sense convention only) in the disc frame.
    ox, oy = xs - cx, ys - cy
    corners = []
    for dx, dy in ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)):
        ux = (ox + dx) / a11
        uy = (oy + dy - a21 * ux) / a22
        corners.append(np.stack([ux, uy], axis=-1))
    area = np.zeros(xs.shape)
    arcs = np.zeros(xs.shape + (5,))
    for k in range(4):
        ar, ac = _edge_terms(corners[k], corners[(k + 1) % 4])
        area += ar
        arcs += ac
    det = a11 * a22
    cover = det * area
    if not derivatives:
        return cover
    i_c, i_s, i_cc, i_cs, i_ss = (arcs[..., j] for j in range(5))
    grad = np.stack([
        a22 * i_c - a21 * i_s,      # d/d cx
        a11 * i_s,                  # d/d cy
        a22 * i_cc - a21 * i_cs,    # d/d a11
        a11 * i_cs,                 # d/d a21
        a11 * i_ss,                 # d/d a22
    ], axis=-1)
    return cover, grad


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


def _centre_inside(xs, ys, p):
    """1 where a window's pixel centre lies inside its ellipse, else 0."""
    ux = (xs - p[:, 2:3]) / p[:, 4:5]
    return (np.hypot(ux, (ys - p[:, 3:4] - p[:, 5:6] * ux) / p[:, 6:7]) < 1.0).astype(float)


def _model(xs, ys, p, derivatives=True, first_sample=0.0, centre_inside=None):
    """background + level * coverage for every window's pixels, and its Jacobian (n, pixels, 7);
    ``first_sample`` (w): the coverage is (1 - w) C + w [pixel centre inside] (``first_sample_weight``),
    the step term taken from ``centre_inside`` when given (held fixed while Levenberg-Marquardt iterates,
    so that the cost it minimises stays smooth), else from ``p``.

    Only pixels that can meet the ellipse's edge are computed in closed form: in the unit disc's
    frame a pixel lies within 0.71 / (smallest semi-axis) of its centre, so a pixel whose centre is
    further than that from the unit circle is wholly inside (coverage 1) or outside (0)."""
    bg, lev = p[:, 0:1], p[:, 1:2]
    cx, cy, a11, a21, a22 = (p[:, j:j + 1] for j in range(2, 7))
    ux = (xs - cx) / a11
    uy = (ys - cy - a21 * ux) / a22
    rho = np.hypot(ux, uy)
    smallest = np.linalg.svd(np.stack([np.stack([p[:, 4], np.zeros(len(p))], -1),
                                       np.stack([p[:, 5], p[:, 6]], -1)], 1), compute_uv=False)[:, -1:]
    reach = 0.7072 / np.maximum(smallest, 1e-12)
    band = np.abs(rho - 1.0) <= reach
    cov = (rho < 1.0).astype(float)
    grad = np.zeros(xs.shape + (5,))
    rows = np.nonzero(band)[0]
    c_b, g_b = ellipse_coverage(xs[band], ys[band], cx[rows, 0], cy[rows, 0], a11[rows, 0], a21[rows, 0],
                                a22[rows, 0], derivatives=True)
    if first_sample:
        step = cov.copy() if centre_inside is None else centre_inside
        cov[band] = c_b
        cov = (1.0 - first_sample) * cov + first_sample * step
    else:
        cov[band] = c_b
    grad[band] = (1.0 - first_sample) * g_b
    model = bg + lev * cov
    if not derivatives:
        return model, None
    jac = np.concatenate([np.ones(cov.shape + (1,)), cov[..., None], lev[..., None] * grad], axis=-1)
    return model, jac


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
        weight = mask * _noise_weights(xs, ys, vals, mask & conv[:, None], p, first_sample)
        p, iters2, conv = _levenberg_marquardt(xs, ys, vals, weight, p, first_sample)
        iters = iters + iters2
    model, _ = _model(xs, ys, p, derivatives=False, first_sample=first_sample)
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


def _noise_weights(xs, ys, vals, mask, p, first_sample=0.0):
    """1 / (alpha * l + delta * l sin 2 psi + gamma * c (1 - c) + beta): l = |d C / d centre| (the ellipse's
    edge length in the pixel), psi the angle of the edge's normal from the nearest pixel axis, c the
    coverage; alpha, delta, gamma, beta >= 0 least squares on the squared residuals of the whole exposure
    (a renderer's edge pixels: an Owen-scrambled Sobol net integrates an edge along a pixel axis better
    than a diagonal one; binomial sampling; a sensor's noise on every pixel)."""
    model, jac = _model(xs, ys, p, first_sample=first_sample)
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
(``_noise_weights``) and a term in the coverage c (a sensor's shot noise, proportional to the signal)."""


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
    model, jac = _model(xs, ys, p, first_sample=first_sample)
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


def _levenberg_marquardt(xs, ys, vals, weight, p, first_sample=0.0):
    n = p.shape[0]
    lam = np.full(n, 1e-3)
    centre = _centre_inside(xs, ys, p) if first_sample else None
    model, jac = _model(xs, ys, p, first_sample=first_sample, centre_inside=centre)
    res = vals - model
    cost = (weight * res**2).sum(axis=1)
    iters = np.zeros(n, dtype=int)
    done = np.zeros(n, dtype=bool)
    converged = np.zeros(n, dtype=bool)
    for _ in range(MAX_ITERATIONS):
        jw = jac * weight[..., None]
        jtj = np.einsum("npi,npj->nij", jw, jac)
        jtr = np.einsum("npi,np->ni", jw, res)
        diag = np.einsum("nii->ni", jtj)
        damped = jtj + (lam[:, None] * np.maximum(diag, 1e-12))[:, :, None] * np.eye(N_PARAMS)
        try:
            step = np.linalg.solve(damped, jtr[..., None])[..., 0]
        except np.linalg.LinAlgError:
            step = np.zeros_like(p)
            for i in range(n):
                step[i] = np.linalg.lstsq(damped[i], jtr[i], rcond=None)[0]
        step[done] = 0.0
        small = (np.max(np.abs(step[:, 2:]), axis=1) < STEP_TOLERANCE_PX) & (lam < 1.0) & ~done
        trial = p + step
        bad = (trial[:, 4] <= 0.05) | (trial[:, 6] <= 0.05) | ~np.all(np.isfinite(trial), axis=1)
        trial[bad] = p[bad]
        m_t, j_t = _model(xs, ys, trial, first_sample=first_sample, centre_inside=centre)
        r_t = vals - m_t
        c_t = (weight * r_t**2).sum(axis=1)
        better = (c_t <= cost) & ~bad & ~done
        p = np.where(better[:, None], trial, p)
        jac = np.where(better[:, None, None], j_t, jac)
        res = np.where(better[:, None], r_t, res)
        cost = np.where(better, c_t, cost)
        lam = np.where(better, np.maximum(lam / 3.0, 1e-9), lam * 4.0)
        iters += ~done
        converged |= small
        done |= small | (lam > 1e8)
        if np.all(done):
            break
    return p, iters, converged


# --------------------------------------------------------------------------- the entry point


def _window_variances(noise: NoiseModel, params: np.ndarray, windows, first_sample: float) -> list[np.ndarray]:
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
    model, jac = _model(xs, ys, params[:len(windows)], first_sample=first_sample)
    var = noise.variance(jac, params[:len(windows)])
    return [(model[i, :h * w].reshape(h, w), var[i, :h * w].reshape(h, w)) for i, (h, w) in enumerate(zip(hs, ws))]


def _centroid_pixelisation(params: np.ndarray, windows, first_sample: float) -> np.ndarray:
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
    model, _ = _model(xs, ys, q, derivatives=False, first_sample=first_sample)
    wgt = np.clip(model, 0.0, 1.0) * valid
    total = np.maximum(wgt.sum(axis=1), 1e-300)
    out[:n, 0] = (wgt * xs).sum(axis=1) / total - q[:, 2]
    out[:n, 1] = (wgt * ys).sum(axis=1) / total - q[:, 3]
    return out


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
    pixelisation error, ``_centroid_pixelisation``, which ``Blob.bias_px`` also gives signed, for the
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
    variances = dict(zip(need, _window_variances(noise, params[need], windows, first_sample)))
    pixelisation = dict(zip(need, _centroid_pixelisation(params[need], windows, first_sample)))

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
