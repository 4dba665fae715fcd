"""Washer's (1957) analytic model of prism effect, camera tipping and tangential distortion.

Each function is one numbered equation of F. E. Washer, "Prism effect, camera
tipping and tangential distortion", Photogrammetric Engineering 23 (1957),
named in the paper's terms; exact forms sit beside the first-order ones.
Angles are in radians, lengths in mm.

``f`` in Eqs. (1)-(13) is the distance from the lens to the image plane: the
focal length for targets at infinity (collimators), the image distance v of a
copying camera.  ``beta`` is the angle of the target from the axis, taken
positive (the paper's convention); side 1 of the prism equations is the
apex side of the principal section, where the images move outward, side 2 the
base side.  See ``docs/model.md`` for the misprints corrected here.
"""
from __future__ import annotations

import math

ARCMIN = math.pi / (180.0 * 60.0)
"""One minute of arc in radians."""


# --------------------------------------------------------------------------- camera tipping


def D_T1(f: float, eps_T: float, beta: float) -> float:
    """Eq. (1): distortion at +beta from tipping the camera by eps_T (first order in eps_T, with its square)."""
    return -f * eps_T * math.tan(beta) ** 2 + f * eps_T**2 * math.tan(beta) / math.cos(beta) ** 2


def D_T2(f: float, eps_T: float, beta: float) -> float:
    """Eq. (2): distortion at -beta (beta taken positive) from tipping the camera by eps_T."""
    return f * eps_T * math.tan(beta) ** 2 + f * eps_T**2 * math.tan(beta) / math.cos(beta) ** 2


def D_T1_exact(f: float, eps_T: float, beta: float) -> float:
    """Exact form of Eq. (1): r = f[tan(beta - eps_T) + tan eps_T] from the moved central image, D = r - f tan beta."""
    return f * (math.tan(beta - eps_T) + math.tan(eps_T)) - f * math.tan(beta)


def D_T2_exact(f: float, eps_T: float, beta: float) -> float:
    """Exact form of Eq. (2): r = f[tan(beta + eps_T) - tan eps_T], D = r - f tan beta."""
    return f * (math.tan(beta + eps_T) - math.tan(eps_T)) - f * math.tan(beta)


def D_T_half_difference(f: float, eps_T: float, beta: float) -> float:
    """Eq. (3) corrected: (D_T1 - D_T2)/2 = -f eps_T tan^2 beta.

    As printed, Eq. (3) reads D_T1 - D_T2 = -f eps_T tan^2 beta, but Eqs. (1)
    and (2) give twice that; the half-difference is what the paper uses: its
    f eps_T = 0.135, 0.146, 0.162 mm at beta = 30, 37.5, 45 deg follow only
    from setting this equal to Eq. (6).
    """
    return -f * eps_T * math.tan(beta) ** 2


# --------------------------------------------------------------------------- prism effect


def eps_0(alpha: float, n: float) -> float:
    """Eq. (7) at beta = 0: the thin prism's axial deviation alpha (n - 1)."""
    return alpha * (n - 1.0)


def eps_P(alpha: float, n: float, beta: float) -> float:
    """Eq. (7): deviation in the principal section, alpha [sqrt(n^2 - sin^2 beta)/cos beta - 1]."""
    return alpha * (math.sqrt(n * n - math.sin(beta) ** 2) / math.cos(beta) - 1.0)


def eps_ratio(n: float, beta: float) -> float:
    """Eq. (7) over its value at beta = 0: eps_P/eps_0 (Table 3's column eps_r/eps_0); independent of alpha."""
    return (math.sqrt(n * n - math.sin(beta) ** 2) / math.cos(beta) - 1.0) / (n - 1.0)


def eps_P_exact(alpha: float, n: float, beta: float) -> float:
    """Exact counterpart of Eq. (7): Snell's law at both faces of a prism of apex alpha.

    The face toward the lens is normal to the axis; the ray, in the principal
    section, comes from a target at ``beta`` (signed: positive on the apex
    side, negative on the base side), meets the inclined face first and leaves
    through the normal face.  Returns the deviation toward the base, i.e. how
    far the image moves toward the apex in angle: exit angle minus beta.
    """
    inside = alpha + math.asin(math.sin(beta - alpha) / n)
    return math.asin(n * math.sin(inside)) - beta


def D_P1(f: float, eps_P: float, eps_0: float, beta: float) -> float:
    """Eq. (4): distortion on the apex side, f eps_P/cos^2 beta (1 + eps_P tan beta) - f eps_0."""
    return f * eps_P / math.cos(beta) ** 2 * (1.0 + eps_P * math.tan(beta)) - f * eps_0


def D_P2(f: float, eps_P: float, eps_0: float, beta: float) -> float:
    """Eq. (5): distortion on the base side, -f eps_P/cos^2 beta (1 - eps_P tan beta) + f eps_0."""
    return -f * eps_P / math.cos(beta) ** 2 * (1.0 - eps_P * math.tan(beta)) + f * eps_0


def D_P1_exact(f: float, alpha: float, n: float, beta: float) -> float:
    """Exact form of Eq. (4): r = f tan(beta + eps) - f tan eps(0) with eps from ``eps_P_exact``; D = r - f tan beta."""
    e0 = eps_P_exact(alpha, n, 0.0)
    return f * math.tan(beta + eps_P_exact(alpha, n, beta)) - f * math.tan(e0) - f * math.tan(beta)


def D_P2_exact(f: float, alpha: float, n: float, beta: float) -> float:
    """Exact form of Eq. (5): r = f tan(beta - eps(-beta)) + f tan eps(0); D = r - f tan beta."""
    e0 = eps_P_exact(alpha, n, 0.0)
    return f * math.tan(beta - eps_P_exact(alpha, n, -beta)) + f * math.tan(e0) - f * math.tan(beta)


def D_P_half_difference(f: float, eps_P: float, eps_0: float, beta: float) -> float:
    """Eq. (6): (D_P1 - D_P2)/2 = f eps_0 [eps_P/(eps_0 cos^2 beta) - 1]."""
    return f * eps_0 * (eps_P / (eps_0 * math.cos(beta) ** 2) - 1.0)


# --------------------------------------------------------------------------- radial and tangential distortion


def eps_t(eps_r: float, beta: float) -> float:
    """Eq. (8): eps_t = eps_r cos beta, the deviation (parallel to the principal section) of a ray in the
    plane normal to it, from the deviation eps_r of a ray in the principal section at the same beta."""
    return eps_r * math.cos(beta)


def D_r(f: float, eps_r: float, eps_0: float, beta: float) -> float:
    """Eq. (9): radial asymmetric distortion in the principal section, f tan eps_r/cos^2 beta - f tan eps_0."""
    return f * math.tan(eps_r) / math.cos(beta) ** 2 - f * math.tan(eps_0)


def D_r_first_order(f: float, eps_P: float, eps_0: float, beta: float) -> float:
    """Eq. (10): f (eps_P/cos^2 beta - eps_0), Eq. (9) for small eps; identical with Eq. (6)."""
    return f * (eps_P / math.cos(beta) ** 2 - eps_0)


def D_t(f: float, eps_t: float, eps_0: float, beta: float) -> float:
    """Eq. (11) corrected: tangential distortion across the principal section, f tan eps_t/cos beta - f tan eps_0.

    As printed, Eq. (11) has eps_r in place of eps_t.  An image at field angle
    beta whose ray is turned by eps_t perpendicular to its meridian moves
    f tan eps_t/cos beta across it; with Eq. (8) that gives Eq. (12), and
    Table 4's D_t follows Eq. (12), not the printed (11).
    """
    return f * math.tan(eps_t) / math.cos(beta) - f * math.tan(eps_0)


def D_t_first_order(f: float, eps_r: float, eps_0: float) -> float:
    """Eqs. (12) and (13): D_t = f (eps_r - eps_0) = f (eps_P - eps_0) for small eps."""
    return f * (eps_r - eps_0)


def D_t0(D_t1: float, D_t2: float) -> float:
    """Eq. (14): D_t0 = sqrt(D_t1^2 + D_t2^2), the tangential distortion with the principal section
    on the test meridian from its two components with the section at 45 deg to both diameters."""
    return math.hypot(D_t1, D_t2)


def D_r0(D_r1: float, D_r2: float) -> float:
    """Eq. (15): D_r0 = sqrt(D_r1^2 + D_r2^2), likewise for the radial asymmetric distortion."""
    return math.hypot(D_r1, D_r2)


# --------------------------------------------------------------------------- inversions the paper uses


def f_tan_eps0_from_D_r(D_r: float, n: float, beta: float) -> float:
    """Eq. (6) solved for f eps_0 with tan eps_0 in place of eps_0 (Table 1's last column).

    D_r is the measured half-difference (D_P1 - D_P2)/2 at beta; eps_P/eps_0
    comes from Eq. (7), so the prism angle is not needed.
    """
    return D_r / (eps_ratio(n, beta) / math.cos(beta) ** 2 - 1.0)


def f_tan_eps0_from_D_t(D_t: float, n: float, beta: float) -> float:
    """Eq. (13) solved for f tan eps_0: the prism effect that gives tangential distortion D_t at beta (Table 7)."""
    return D_t / (eps_ratio(n, beta) - 1.0)


def eps_T_neutralizing(alpha: float, n: float, beta: float) -> float:
    """Camera tipping that neutralizes the prism at beta: Eq. (3), halved, equal and opposite to Eq. (6).

    f eps_T tan^2 beta = f (eps_P/cos^2 beta - eps_0), so eps_T =
    (eps_P/cos^2 beta - eps_0)/tan^2 beta (Fig. 1's upper curve; f eps_T is the
    separation of the point of symmetry from the principal point of
    autocollimation, Fig. 2).  At beta = 0 the limit alpha (3n/2 - 1/(2n) - 1).
    """
    if beta == 0.0:
        return alpha * (1.5 * n - 0.5 / n - 1.0)
    return (eps_P(alpha, n, beta) / math.cos(beta) ** 2 - eps_0(alpha, n)) / math.tan(beta) ** 2
