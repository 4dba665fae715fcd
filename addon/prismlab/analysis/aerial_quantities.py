"""Washer's quantities measured from the photographs of a collimator bank (the aerial camera's half of the
paper: Table 4, Figs. 1-4, tipping, Table 3), from an ``Analysis`` of the photograph or from the exact trace's
image centroids beside it (``source``: "measured" or "exact").  Millimetres on the sensor, +X right, +Y up;
beta in degrees, > 0 on IV, the apex side; angles in radians.  The tables are ``report.aerial``'s."""
from __future__ import annotations

import math
from typing import Iterable

import numpy as np

from ..scene.model import SEMIDIAGONAL_UNIT, Target, target_label
from . import distortion
from .measure import Analysis

U_APEX = np.array(SEMIDIAGONAL_UNIT["IV"])
"""The unit vector toward the prism's apex (semi-diagonal IV) in the presets' collimator scenes."""


def quantities(analysis: Analysis, source: str) -> dict[str, dict[str, float]]:
    """Washer's quantities per label (mm) from the measured images or the exact trace's image centroids."""
    return analysis.measured if source == "measured" else analysis.exact


def label(semidiagonal: str, beta_deg: float) -> str:
    """The label of the collimator at ``beta_deg`` on ``semidiagonal`` ("0" at 0)."""
    return "0" if beta_deg == 0 else target_label(semidiagonal, beta_deg)


def betas(analysis: Analysis) -> list[float]:
    """The collimator angles of the photographed scene, sorted."""
    return sorted({t.beta_deg for t in analysis.scene.targets()})


def D_r_half(quantities: dict[str, dict[str, float]], beta_deg: float) -> float:
    """Table 4's D_r: half-difference of r_p - r_m along IV and III (the principal section)."""
    if beta_deg == 0:
        return 0.0
    return 0.5 * (quantities[label("IV", beta_deg)]["D_r"] - quantities[label("III", beta_deg)]["D_r"])


def D_t_across(quantities: dict[str, dict[str, float]], beta_deg: float) -> float:
    """Table 4's D_t: t(beta) - t(0) along I and II (across the principal section), their mean."""
    if beta_deg == 0:
        return 0.0
    return float(np.mean([quantities[label(s, beta_deg)]["D_t"] for s in ("I", "II")]))


def diameter_D(quantities: dict[str, dict[str, float]], signed_beta_deg: float) -> float:
    """r_p - r_m on the diameter III-IV at signed beta (> 0 on IV, the apex side)."""
    if signed_beta_deg == 0:
        return 0.0
    return quantities[label("IV" if signed_beta_deg > 0 else "III", abs(signed_beta_deg))]["D_r"]


def central_toward_apex_mm(analysis: Analysis, source: str) -> float:
    """The deviated central image from the undeviated one (the principal point of autocollimation), toward IV."""
    d = analysis.central_displacement_mm if source == "measured" else analysis.exact_central_displacement_mm
    return float(np.asarray(d) @ U_APEX)


def f_eps_T_fit(rows: list[tuple[float, float, float]]) -> float:
    """Eq. (3) with its 1/2 fitted over beta: (D_T1 - D_T2)/2 = -f eps_T tan^2 beta, least squares."""
    num = sum(-(d1 - d2) / 2.0 * math.tan(math.radians(b)) ** 2 for b, d1, d2 in rows)
    den = sum(math.tan(math.radians(b)) ** 4 for b, _, _ in rows)
    return num / den


def deviations_from_images(points: dict[str, tuple[float, float]], v: float,
                           targets: Iterable[Target]) -> dict[float, tuple[float, float]]:
    """beta deg -> (eps_r, eps_t) rad from the deviated images ``points`` (mm from the principal point, +X right,
    +Y up) of a collimator bank seen by a pinhole at ``v`` mm; the definitions of ``table3_deviations``
    (docs/model.md), for traced and measured images alike."""
    targets = tuple(targets)

    def direction(label: str) -> np.ndarray:
        d = np.array([*points[label], -v])
        return d / np.linalg.norm(d)

    def toward_apex(label: str) -> float:
        d = direction(label)
        return math.atan2(float(d[:2] @ U_APEX), -d[2])

    eps_0 = math.asin(float(direction("0")[:2] @ U_APEX))
    out = {0.0: (eps_0, eps_0)}
    for beta in sorted({t.beta_deg for t in targets if t.label != "0"}):
        eps_t = float(np.mean([math.asin(float(direction(target_label(s, beta))[:2] @ U_APEX)) for s in ("I", "II")]))
        eps_r = 0.5 * (toward_apex(target_label("IV", beta)) + toward_apex(target_label("III", beta)))
        out[beta] = (eps_r, eps_t)
    return out


def measured_deviations(analysis: Analysis) -> dict[float, tuple[float, float]]:
    """beta -> (eps_r, eps_t) rad from the measured deviated images, the undeviated central image (the
    principal point) as origin, the scene's focal length as the pinhole distance."""
    scene = analysis.scene
    origin = distortion.to_mm(scene, analysis.before_positions()["0"])
    points = {lbl: tuple(distortion.to_mm(scene, xy) - origin) for lbl, xy in analysis.after_positions().items()}
    return deviations_from_images(points, scene.image_distance_mm, scene.targets())
