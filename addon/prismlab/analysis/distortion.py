"""Washer's distortion quantities from matched image positions, and what his formulas predict.

Everything is in mm on the image plane, +X right, +Y up (``frames.px_to_sensor_mm``).
C_b, C_a are the undeviated (before) and deviated (after) central images, P_b,
P_a a target's images; rows are the diameters I-II and III-IV, each with a
direction u from its first semi-diagonal to its second (measured from the
before images) and a normal n = u turned 90 deg counter-clockwise (toward IV
for I-II, toward I for III-IV).

* r_m = |P_b - C_b|, r_p = |P_a - C_a|, D_r = r_p - r_m (Table 1);
* t = (P_a - P_b) . n, D_t = t(beta) - t(0) with t(0) = (C_a - C_b) . n (Table 2);
* the displacement relative to the central image's, (P_a - P_b) - (C_a - C_b),
  resolved along the target's radius e_r = (P_b - C_b)/r_m (``d_radial``) and
  along n (``d_tangential``, identical with D_t);
* Eq. (6) with tan eps_0 for eps_0: f tan eps_0 from the half-difference
  H = (D_r(second) - D_r(first))/2 of the two images at one beta on a row, the
  two rows combined as vectors (Eq. (15)).

The functions take positions for any source (measured or centroid truth), so
measured and exact columns are computed by one definition.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..scene import frames
from ..optics import trace, washer
from ..render_folder import EXPOSURES
from ..scene.model import SEMIDIAGONAL_UNIT, Scene, Target

ROWS = (("I", "II"), ("III", "IV"))
QUANTITIES = ("r_m", "r_p", "D_r", "t", "D_t", "d_radial", "d_tangential")
MIN_ROW_COSINE = 0.5   # a single row gives f tan eps_0 only if within 60 deg of the principal section


def row_of(semidiagonal: str) -> tuple[str, str]:
    return next(r for r in ROWS if semidiagonal in r)


def _rot90(v: np.ndarray) -> np.ndarray:
    return np.array([-v[1], v[0]])


def to_mm(scene: Scene, xy: tuple[float, float]) -> np.ndarray:
    return np.array(frames.px_to_sensor_mm(scene, xy[0], xy[1]), dtype=float)


def row_directions(scene: Scene, targets: tuple[Target, ...], before_mm: dict[str, np.ndarray]) -> dict[tuple[str, str], np.ndarray]:
    """Unit direction of each row (first -> second semi-diagonal) fitted to its before images; nominal if empty."""
    centre = before_mm["0"]
    out = {}
    for row in ROWS:
        rel = [before_mm[t.label] - centre for t in targets if t.semidiagonal in row and t.label in before_mm]
        nominal = np.array(SEMIDIAGONAL_UNIT[row[1]])
        if len(rel) == 0:
            out[row] = nominal
            continue
        _, _, vt = np.linalg.svd(np.array(rel), full_matrices=False)
        axis = vt[0]
        out[row] = axis if axis @ nominal > 0 else -axis
    return out


def quantities(scene: Scene, targets: tuple[Target, ...], before: dict[str, tuple[float, float]],
               after: dict[str, tuple[float, float]]) -> dict[str, dict[str, float]]:
    """{label: {quantity: mm}} for every label with both images (the centre needs both)."""
    b = {k: to_mm(scene, v) for k, v in before.items()}
    a = {k: to_mm(scene, v) for k, v in after.items()}
    cb, ca = b["0"], a["0"]
    d0 = ca - cb
    dirs = row_directions(scene, targets, b)
    out: dict[str, dict[str, float]] = {}
    for target in targets:
        if target.label not in b or target.label not in a:
            continue
        if target.label == "0":
            sep = float(np.hypot(*d0))
            out["0"] = {"r_m": 0.0, "r_p": 0.0, "D_r": 0.0, "t": sep, "D_t": 0.0, "d_radial": 0.0, "d_tangential": 0.0}
            continue
        n = _rot90(dirs[row_of(target.semidiagonal)])
        pb, pa = b[target.label], a[target.label]
        r_m = float(np.hypot(*(pb - cb)))
        r_p = float(np.hypot(*(pa - ca)))
        rel = (pa - pb) - d0
        t_mm = float((pa - pb) @ n)
        out[target.label] = {
            "r_m": r_m,
            "r_p": r_p,
            "D_r": r_p - r_m,
            "t": t_mm,
            "D_t": t_mm - float(d0 @ n),
            "d_radial": float(rel @ ((pb - cb) / r_m)),
            "d_tangential": float(rel @ n),
        }
    return out


def quantities_array(scene: Scene, targets: tuple[Target, ...], labels: tuple[str, ...], before: np.ndarray,
                     after: np.ndarray) -> np.ndarray:
    """``quantities`` for many sets of positions at once (the uncertainty's variants): ``before``,
    ``after`` (V, N, 2) OpenCV px in the order of ``labels``, NaN where an image is missing; returns
    (V, N, len(QUANTITIES)) mm, NaN where ``quantities`` has no entry.  The same definitions, in
    arrays (tests/test_uncertainty.py checks them against ``quantities`` to 1e-12 mm)."""
    p = scene.camera.pixel_pitch_mm
    cx, cy = scene.principal_point_px

    def mm(arr):
        return np.stack([(arr[..., 0] - cx) * p, (cy - arr[..., 1]) * p], axis=-1)

    b, a = mm(np.asarray(before, float)), mm(np.asarray(after, float))
    index = {lab: i for i, lab in enumerate(labels)}
    c = index["0"]
    cb, ca = b[:, c], a[:, c]
    d0 = ca - cb
    out = np.full(b.shape[:2] + (len(QUANTITIES),), np.nan)
    by_label = {t.label: t for t in targets}
    normals = {}
    for row in ROWS:
        members = [index[t.label] for t in targets if t.semidiagonal in row and t.label in index]
        nominal = np.array(SEMIDIAGONAL_UNIT[row[1]])
        axis = np.broadcast_to(nominal, cb.shape).copy()
        if members:
            rel = b[:, members] - cb[:, None, :]
            rel = rel[:, np.all(np.isfinite(rel[0]), axis=-1)]   # the images found (every variant has the same)
            if rel.shape[1]:
                _, _, vt = np.linalg.svd(rel, full_matrices=False)
                fitted = vt[:, 0]
                axis = np.where((fitted @ nominal)[:, None] > 0, fitted, -fitted)
        normals[row] = np.stack([-axis[:, 1], axis[:, 0]], axis=-1)
    for lab, i in index.items():
        t = by_label.get(lab)
        if t is None:
            continue
        if lab == "0":
            out[:, i] = 0.0
            out[:, i, QUANTITIES.index("t")] = np.hypot(d0[:, 0], d0[:, 1])
            continue
        n = normals[row_of(t.semidiagonal)]
        pb, pa = b[:, i], a[:, i]
        rb, ra = pb - cb, pa - ca
        r_m = np.hypot(rb[:, 0], rb[:, 1])
        r_p = np.hypot(ra[:, 0], ra[:, 1])
        move = pa - pb
        rel = move - d0
        t_mm = np.sum(move * n, axis=-1)
        out[:, i] = np.stack([r_m, r_p, r_p - r_m, t_mm, t_mm - np.sum(d0 * n, axis=-1),
                              np.sum(rel * rb, axis=-1) / r_m, np.sum(rel * n, axis=-1)], axis=-1)
    return out


def quantities_dicts(labels: tuple[str, ...], values: np.ndarray) -> list[dict[str, dict[str, float]]]:
    """``quantities_array``'s (V, N, Q) as V dicts like ``quantities``'."""
    out = []
    for v in values:
        out.append({lab: dict(zip(QUANTITIES, map(float, row))) for lab, row in zip(labels, v)
                    if np.all(np.isfinite(row))})
    return out


def azimuth_deg(v: np.ndarray) -> float:
    """Azimuth of an image-plane vector (mm, +X right, +Y up), counted from +X toward +Y, in [0, 360)."""
    return math.degrees(math.atan2(v[1], v[0])) % 360.0


def central_displacement_mm(scene: Scene, before: dict[str, tuple[float, float]],
                            after: dict[str, tuple[float, float]]) -> np.ndarray:
    """C_a - C_b in mm (+X right, +Y up)."""
    return to_mm(scene, after["0"]) - to_mm(scene, before["0"])


def t_zero(scene: Scene, targets: tuple[Target, ...], before: dict[str, tuple[float, float]],
           after: dict[str, tuple[float, float]], row: tuple[str, str]) -> float:
    """t(0) of a row: the central images' separation across it, (C_a - C_b) . n."""
    b = {k: to_mm(scene, v) for k, v in before.items()}
    n = _rot90(row_directions(scene, targets, b)[row])
    return float(central_displacement_mm(scene, before, after) @ n)


# --------------------------------------------------------------------------- Eq. (6) and Eq. (15)


@dataclass(frozen=True)
class PairEstimate:
    """f tan eps_0 at one target number (one beta) from Eq. (6), the rows combined by Eq. (15)."""

    number: str
    beta_deg: float
    half_difference_mm: dict[tuple[str, str], float]
    asymmetry_mm: float
    f_tan_eps0_mm: float | None


def target_number(target: Target) -> str:
    """Table 1's "target number": the hole number k, or the collimator angle."""
    return target.label.split("-", 1)[1] if "-" in target.label else target.label


def pair_estimates(scene: Scene, targets: tuple[Target, ...], label_quantities: dict[str, dict[str, float]],
                   apex_azimuth_deg: float) -> list[PairEstimate]:
    """Half-differences at every target number with a complete pair on a row, and Eq. (6).

    On each row, H = (D_r(second) - D_r(first))/2 is the component along the
    row's direction of the radial asymmetry, which points toward the apex.
    With both rows, |H| = sqrt(H_1^2 + H_2^2) (Eq. (15), ``washer.D_r0``); with
    one, |H| = H/cos(theta) for a row at theta from the principal section
    (``apex_azimuth_deg``, as measured from the central images) if
    cos(theta) >= MIN_ROW_COSINE.  Then f tan eps_0 = |H| / [eps_P/(eps_0
    cos^2 beta) - 1] (``washer.f_tan_eps0_from_D_r``), None without a prism.
    """
    apex = np.array([math.cos(math.radians(apex_azimuth_deg)), math.sin(math.radians(apex_azimuth_deg))])
    by_number: dict[str, dict[str, Target]] = {}
    for t in targets:
        if t.label != "0" and t.label in label_quantities:
            by_number.setdefault(target_number(t), {})[t.semidiagonal] = t
    out = []
    for number, sides in by_number.items():
        halves = {}
        for row in ROWS:
            if row[0] in sides and row[1] in sides:
                halves[row] = (label_quantities[sides[row[1]].label]["D_r"] - label_quantities[sides[row[0]].label]["D_r"]) / 2.0
        if not halves:
            continue
        beta = math.radians(next(iter(sides.values())).beta_deg)
        if len(halves) == 2:
            asym = washer.D_r0(*halves.values())
        else:
            row, h = next(iter(halves.items()))
            cos = float(np.array(SEMIDIAGONAL_UNIT[row[1]]) @ apex)
            if abs(cos) < MIN_ROW_COSINE:
                continue
            asym = h / cos
        ftan = None if scene.prism is None else washer.f_tan_eps0_from_D_r(asym, scene.prism.refractive_index, beta)
        out.append(PairEstimate(number, math.degrees(beta), halves, asym, ftan))
    out.sort(key=lambda e: e.beta_deg)
    return out


def pair_arrays(scene: Scene, targets: tuple[Target, ...], labels: tuple[str, ...], values: np.ndarray,
                central_mm: np.ndarray) -> dict[str, dict[str, np.ndarray]]:
    """``pair_estimates`` for many variants at once: ``values`` from ``quantities_array``, ``central_mm``
    (V, 2) the central displacement C_a - C_b of each; number -> {"I-II" / "III-IV": H, "asymmetry",
    "f_tan_eps0"} arrays (V,) in mm, for the numbers ``pair_estimates`` gives."""
    index = {lab: i for i, lab in enumerate(labels)}
    j = QUANTITIES.index("D_r")
    apex = central_mm / np.maximum(np.hypot(central_mm[:, 0], central_mm[:, 1]), 1e-300)[:, None]
    by_number: dict[str, dict[str, Target]] = {}
    for t in targets:
        if t.label != "0" and t.label in index and np.all(np.isfinite(values[0, index[t.label]])):
            by_number.setdefault(target_number(t), {})[t.semidiagonal] = t
    out = {}
    for number, sides in by_number.items():
        halves = {}
        for row in ROWS:
            if row[0] in sides and row[1] in sides:
                halves[row] = (values[:, index[sides[row[1]].label], j] - values[:, index[sides[row[0]].label], j]) / 2.0
        if not halves:
            continue
        beta = math.radians(next(iter(sides.values())).beta_deg)
        if len(halves) == 2:
            h1, h2 = halves.values()
            asym = np.hypot(h1, h2)
        else:
            row, h = next(iter(halves.items()))
            cos = apex @ np.array(SEMIDIAGONAL_UNIT[row[1]])
            if abs(cos[0]) < MIN_ROW_COSINE:
                continue
            asym = h / cos
        entry = {"-".join(row): h for row, h in halves.items()}
        entry["asymmetry"] = asym
        if scene.prism is not None:
            entry["f_tan_eps0"] = asym / (washer.eps_ratio(scene.prism.refractive_index, beta) / math.cos(beta) ** 2 - 1.0)
        out[number] = entry
    return out


def asymmetry_azimuth_deg(estimates: list[PairEstimate]) -> float | None:
    """Azimuth of the radial asymmetry (toward the apex) from both rows' half-differences (Eq. (15)), deg."""
    total = np.zeros(2)
    for e in estimates:
        if len(e.half_difference_mm) == 2:
            for row, h in e.half_difference_mm.items():
                total += h * np.array(SEMIDIAGONAL_UNIT[row[1]])
    if not np.any(total):
        return None
    return azimuth_deg(total)


# --------------------------------------------------------------------------- Washer's predictions


def _snap(cos: float) -> float:
    """A cosine of what is meant to be a right angle, made exactly 0 (rows at 90 deg to the principal section)."""
    return 0.0 if abs(cos) < 1e-12 else cos


def washer_quantities(scene: Scene, targets: tuple[Target, ...]) -> dict[str, dict[str, float]] | None:
    """What Washer's formulas predict for every target; None without a prism or with camera tipping.

    f = v (the image distance), eps_0 = the prism's axial deviation, eps_P =
    eps_0 times Eq. (7)'s ratio.  On a radius at angle theta from the
    direction toward the apex, D_r = D_P1 cos(theta) (Eq. (4)) for
    cos(theta) >= 0 and D_P2 |cos(theta)| (Eq. (5)) otherwise; D_t = Eq. (11)
    (with Eq. (8)'s eps_t) times n . (toward the apex): the resolution into
    components of Sec. 4.2 (Eqs. (14), (15)).  r_m = f tan(beta), r_p = r_m + D_r,
    t = f tan(eps_0) (n . apex) + D_t.
    """
    prism = scene.prism
    if prism is None or scene.camera.tip_deg != 0.0:
        return None
    f = scene.image_distance_mm
    e0 = prism.axial_deviation_rad
    n_index = prism.refractive_index
    bx, by, _ = prism.base_direction
    apex = -np.array([bx, by])
    out = {"0": {"r_m": 0.0, "r_p": 0.0, "D_r": 0.0, "t": f * math.tan(e0), "D_t": 0.0,
                 "d_radial": 0.0, "d_tangential": 0.0}}
    for target in targets:
        if target.label == "0":
            continue
        beta = math.radians(target.beta_deg)
        e_p = e0 * washer.eps_ratio(n_index, beta)
        e_r = np.array(SEMIDIAGONAL_UNIT[target.semidiagonal])
        row = row_of(target.semidiagonal)
        normal = _rot90(np.array(SEMIDIAGONAL_UNIT[row[1]]))
        cos = _snap(float(e_r @ apex))
        if cos >= 0:
            d_r = washer.D_P1(f, e_p, e0, beta) * cos
        else:
            d_r = washer.D_P2(f, e_p, e0, beta) * -cos
        across = _snap(float(normal @ apex))
        d_t = washer.D_t(f, washer.eps_t(e_p, beta), e0, beta) * across
        r_m = f * math.tan(beta)
        out[target.label] = {"r_m": r_m, "r_p": r_m + d_r, "D_r": d_r, "t": f * math.tan(e0) * across + d_t,
                        "D_t": d_t, "d_radial": d_r, "d_tangential": d_t}
    return out


# --------------------------------------------------------------------------- continuous curves (Fig. 7)


def _probe_targets(scene: Scene, samples: int) -> tuple[Target, ...]:
    """The centre and ``samples`` probe targets per semi-diagonal, beta up to the scene's widest target."""
    beta_max = max(t.beta_deg for t in scene.targets())
    probes = [next(t for t in scene.targets() if t.label == "0")]
    for s, (sx, sy) in SEMIDIAGONAL_UNIT.items():
        for i, beta in enumerate(np.linspace(0.0, beta_max, samples + 1)[1:]):
            tb = math.tan(math.radians(beta))
            if scene.plate is not None:
                u = scene.object_distance_mm
                pos = (u * tb * sx, u * tb * sy, -u)
                probes.append(Target(f"{s}-probe{i}", s, i, float(beta), position_mm=pos))
            else:
                b = math.radians(beta)
                d = (math.sin(b) * sx, math.sin(b) * sy, -math.cos(b))
                probes.append(Target(f"{s}-probe{i}", s, i, float(beta), direction=d))
    return tuple(probes)


def model_curves(scene: Scene, samples: int = 40) -> dict[str, tuple[tuple[Target, ...], dict[str, dict[str, float]]]]:
    """Continuous exact-trace (point truth) and Washer curves: {"exact" | "washer": (probe targets, quantities)}."""
    probes = _probe_targets(scene, samples)
    before, after = ({t.label: xy for t, xy in zip(probes, trace.image_points_px(scene, probes, exposure))}
                     for exposure in EXPOSURES)
    out = {"exact": (probes, quantities(scene, probes, before, after))}
    predicted = washer_quantities(scene, probes)
    if predicted is not None:
        out["washer"] = (probes, predicted)
    return out
