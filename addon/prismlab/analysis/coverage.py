"""The exact pixel coverage of an ellipse and the fit's model of a pixel.

``ellipse_coverage``: the area of the ellipse {c + A u : |u| <= 1} inside each unit pixel square, in closed
form (the unit disc against the pixel's parallelogram in the disc's frame), with its derivatives (boundary
integrals).  ``pixel_model``: background + level * coverage for windows of pixels (Cycles' pixel-centre first
sample included) and its Jacobian, what ``fit`` fits and ``pixel_noise`` weighs.  OpenCV pixels (centres at
integers, x right, y down); equations: ``docs/analysis.md``.
"""
from __future__ import annotations

import numpy as np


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


def centres_inside(xs, ys, p):
    """1 where a window's pixel centre lies inside its ellipse, else 0."""
    ux = (xs - p[:, 2:3]) / p[:, 4:5]
    return (np.hypot(ux, (ys - p[:, 3:4] - p[:, 5:6] * ux) / p[:, 6:7]) < 1.0).astype(float)


def pixel_model(xs, ys, p, derivatives=True, first_sample=0.0, centre_inside=None):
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
