"""Washer's thin prism in OpenCV's distortion model, to first order in the apex angle (docs/calibration.md).

A prism of apex alpha and index n, its first face normal to the axis and its base toward the unit
direction b (OpenCV normalized coordinates: x right, y down), before a pinhole, maps the undistorted
normalized point w (the object's direction) to the image point

    w' = w - alpha [sqrt(n^2 + (n^2 - 1) r^2) - 1] [b + w (w . b)],   r = |w|,

to first order in alpha and exactly in r.  Its r^0 part and the r^0 coefficient of the bracket times
w (w . b) are exactly a rotation of the camera by eps0 = alpha (n - 1) (a small rotation beta moves w by
beta + w (w . beta)), which calibration cannot tell from the board poses; what remains is

    w' - w = -alpha [a2 r^2 + a4 r^4 + ...] [b + w (w . b)],  a2 = (n^2 - 1)/(2n),  a4 = -(n^2 - 1)^2/(8 n^3).

In OpenCV's terms: s1 = -alpha a2 bx, s3 = -alpha a2 by (r^2 in a fixed direction), p1 = p2 = 0, and at r^4
s2 = -alpha (a4 + a2/2) bx, s4 = -alpha (a4 + a2/2) by (the r^2 w (w . b) term projected onto r^4 b over
directions; its remainder has no OpenCV term).  A rotation beta of the calibrated frame shows as a
principal point offset delta = beta and OpenCV's quadratic terms of w (w . beta): p2 = delta_x/2,
p1 = delta_y/2, s1 -= delta_x/2, s3 -= delta_y/2; so s1 + p2 and s3 + p1 do not depend on it.
"""
from __future__ import annotations

import math


def base_direction_opencv(base_azimuth_deg: float) -> tuple[float, float]:
    """The prism's base direction b in OpenCV normalized coordinates (y down) from its azimuth (scene, y up)."""
    phi = math.radians(base_azimuth_deg)
    return (math.cos(phi), -math.sin(phi))


def series_coefficients(n: float) -> tuple[float, float]:
    """(a2, a4): sqrt(n^2 + (n^2 - 1) r^2) = n + a2 r^2 + a4 r^4 + ..."""
    return (n * n - 1.0) / (2.0 * n), -((n * n - 1.0) ** 2) / (8.0 * n ** 3)


def predicted_coefficients(apex_rad: float, n: float, base_azimuth_deg: float,
                           principal_offset: tuple[float, float] = (0.0, 0.0)) -> dict[str, float]:
    """OpenCV's p1, p2, s1..s4 of the prism, first order in the apex, for a calibrated frame whose principal
    point lies ``principal_offset`` (normalized: (cx - cx0)/fx, (cy - cy0)/fy) from the true one; also
    ``s1_plus_p2``, ``s3_plus_p1`` (free of the offset) and ``eps0_rad``."""
    bx, by = base_direction_opencv(base_azimuth_deg)
    a2, a4 = series_coefficients(n)
    dx, dy = principal_offset
    s1, s3 = -apex_rad * a2 * bx, -apex_rad * a2 * by
    return {
        "p1": dy / 2.0, "p2": dx / 2.0,
        "s1": s1 - dx / 2.0, "s2": -apex_rad * (a4 + a2 / 2.0) * bx,
        "s3": s3 - dy / 2.0, "s4": -apex_rad * (a4 + a2 / 2.0) * by,
        "s1_plus_p2": s1, "s3_plus_p1": s3,
        "eps0_rad": apex_rad * (n - 1.0),
    }


def first_order_image(w, apex_rad: float, n: float, base_azimuth_deg: float):
    """The first-order mapping itself: image normalized points (N, 2) of undistorted ones ``w`` (N, 2)."""
    import numpy as np

    w = np.asarray(w, float)
    b = np.array(base_direction_opencv(base_azimuth_deg))
    r2 = np.sum(w * w, axis=1, keepdims=True)
    g = np.sqrt(n * n + (n * n - 1.0) * r2) - 1.0
    return w - apex_rad * g * (b[None, :] + w * (w @ b)[:, None])


FITTED = ("fx_scale", "fy_scale", "k1", "k2", "k3", "p1", "p2", "s1", "s2", "s3", "s4")


def fitted_coefficients(w, apex_rad: float, n: float, base_azimuth_deg: float,
                        principal_offset: tuple[float, float] = (0.0, 0.0)) -> dict[str, float]:
    """The first-order prism, rotation removed, fitted by OpenCV's thin-prism model (linear least squares in
    its terms: a focal scale per axis, k1..k3, p1, p2, s1..s4; the principal point held) over the
    undistorted normalized points ``w`` (N, 2) of the field the boards cover; then the offset's terms added
    as in ``predicted_coefficients``.  Where the field is not round the r^4 terms differ from the series'."""
    import numpy as np

    w = np.asarray(w, float)
    b = np.array(base_direction_opencv(base_azimuth_deg))
    x, y = w[:, 0], w[:, 1]
    r2 = x * x + y * y
    g = np.sqrt(n * n + (n * n - 1.0) * r2) - n
    delta = -apex_rad * g[:, None] * (b[None, :] + w * (w @ b)[:, None])
    zero = np.zeros_like(x)
    columns = [
        (x, zero), (zero, y),
        (x * r2, y * r2), (x * r2 ** 2, y * r2 ** 2), (x * r2 ** 3, y * r2 ** 3),
        (2 * x * y, r2 + 2 * y * y), (r2 + 2 * x * x, 2 * x * y),
        (r2, zero), (r2 * r2, zero), (zero, r2), (zero, r2 * r2),
    ]
    a = np.stack([np.r_[cx, cy] for cx, cy in columns], axis=1)
    scale = np.linalg.norm(a, axis=0)
    sol = np.linalg.lstsq(a / scale, np.r_[delta[:, 0], delta[:, 1]], rcond=None)[0] / scale
    out = dict(zip(FITTED, map(float, sol)))
    dx, dy = principal_offset
    out["p1"] += dy / 2.0
    out["p2"] += dx / 2.0
    out["s1"] -= dx / 2.0
    out["s3"] -= dy / 2.0
    out["s1_plus_p2"] = out["s1"] + out["p2"]
    out["s3_plus_p1"] = out["s3"] + out["p1"]
    return out
