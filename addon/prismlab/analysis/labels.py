"""Name the hole images of the before exposure and find each one's image in the after exposure.

Before (no prism): the pattern is a pinhole image of the plate, so it is found
from its own geometry.  The central image is the blob through which two lines
of blobs pass (the two rows); each row splits at the centre into two
semi-diagonals, named after the nominal semi-diagonal directions; along each,
a blob's distance from the centre is S tan(beta) with one scale S (px) common
to the whole image, found as the scale that puts the most blobs on open
targets of the layout.  The layout (pitch, number of holes, blanking,
collimator angles) only names images, never places them.

After: displacements can exceed the hole spacing, so there is no
nearest-neighbour search over the image.  Each after blob in turn is taken as
the deviated central image; outward in tan(beta), each named target's after
image is predicted from the central displacement plus a displacement relative
to it, a q + b q^2 in q = tan(beta), fitted to what is already matched on its
semi-diagonal (or, before anything is, on the opposite one), and the nearest
free after blob within 0.4 of the typical spacing (the median distance between
nearest before images) is taken.  The hypothesis with the best score (matches
less their squared misses in units of the tolerance) wins.  Each semi-diagonal
must keep at least half of its images in both exposures: a missing central
image is refused rather than replaced by a neighbour.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..scene import frames
from ..scene.model import SEMIDIAGONAL_UNIT, Scene, Target
from ..scene.errors import InputError
from .blobs import BlobSet

LINE_TOLERANCE = 0.15      # of the typical spacing: how far off a row a blob may lie
INDEX_TOLERANCE = 0.3      # of the grid step in tan(beta): how far from a target's place a blob may lie
MATCH_TOLERANCE = 0.4      # of the typical spacing: how far an after image may lie from its prediction
ROW_ANGLE_DEG = 30.0       # how far a row may turn from the nominal semi-diagonal
SCALE_TOLERANCE = 0.10     # measured px per unit tan(beta) vs the scene's v / p
MIN_FOUND_FRACTION = 0.5   # of the layout's targets, in each exposure


@dataclass(frozen=True)
class Labels:
    """Blob indices: ``before[label]`` and ``after[label]`` into the exposures' ``BlobSet``s."""

    targets: tuple[Target, ...]
    before: dict[str, int]
    after: dict[str, int]
    scale_px: float
    extra_before: tuple[int, ...]
    extra_after: tuple[int, ...]

    @property
    def missing_before(self) -> tuple[str, ...]:
        return tuple(t.label for t in self.targets if t.label not in self.before)

    @property
    def missing_after(self) -> tuple[str, ...]:
        return tuple(t.label for t in self.targets if t.label in self.before and t.label not in self.after)


def pixel_direction(semidiagonal: str) -> np.ndarray:
    """Unit vector of a semi-diagonal in OpenCV pixels (y down)."""
    return frames.up_to_down(*SEMIDIAGONAL_UNIT[semidiagonal])


def _grid(scene: Scene) -> np.ndarray:
    """tan(beta) of every place a target could be on a semi-diagonal (blanked or not), with 0."""
    return scene.target.tan_beta_places(scene)


def _grid_step(scene: Scene) -> float:
    return float(np.min(np.diff(_grid(scene))))


def _tan_beta(target: Target) -> float:
    return math.tan(math.radians(target.beta_deg))


def _central_target(scene: Scene) -> Target:
    for t in scene.targets():
        if t.label == "0":
            return t
    raise InputError(f"{scene.source}: the scene has no central target (collimator at 0 deg); "
                     "the analyzer measures every image from the central one")


def _spacing(points: np.ndarray) -> float:
    """Median nearest-neighbour distance."""
    return float(np.median(_nearest_other(points)))


def _two_lines(points: np.ndarray, c: int, tol: float) -> tuple[int, list[np.ndarray]]:
    """The two lines through point ``c`` that hold the most other points: (count, [members of each])."""
    others = np.array([j for j in range(len(points)) if j != c])
    rel = points[others] - points[c]
    dist = np.hypot(rel[:, 0], rel[:, 1])
    unit = rel / dist[:, None]
    # Distance of every point from the line through c and each other point.
    perp = np.abs(unit[:, None, 0] * rel[None, :, 1] - unit[:, None, 1] * rel[None, :, 0])
    on = perp < tol
    lines = []
    free = np.ones(len(others), bool)
    for _ in range(2):
        counts = (on & free[None, :]).sum(axis=1) * free
        if counts.max() == 0:
            break
        best = int(np.argmax(counts))
        members = on[best] & free
        lines.append(others[members])
        free &= ~members
    return sum(len(m) for m in lines), lines


def _find_centre(points: np.ndarray, scene: Scene, tol: float) -> tuple[int, list[np.ndarray]]:
    """The blob with the most others on two lines through it; ties go to the one nearest the principal point."""
    pp = np.array(scene.principal_point_px)
    best = None
    for c in range(len(points)):
        count, lines = _two_lines(points, c, tol)
        key = (count, -float(np.hypot(*(points[c] - pp))))
        if best is None or key > best[0]:
            best = (key, c, lines)
    return best[1], best[2]


def _semidiagonal_rays(points: np.ndarray, centre: np.ndarray, lines: list[np.ndarray]) -> dict[str, list[int]]:
    """Each row split at the centre into its two semi-diagonals, named after the nominal directions
    (within ROW_ANGLE_DEG; the first row to claim a name keeps it): {semi-diagonal: blob indices}."""
    rays: dict[str, list[int]] = {}
    cos_limit = math.cos(math.radians(ROW_ANGLE_DEG))
    for members in lines:
        rel = points[members] - centre
        _, _, vt = np.linalg.svd(rel, full_matrices=False)
        axis = vt[0]
        side = rel @ axis
        for sign in (1.0, -1.0):
            ray = members[side * sign > 0]
            if len(ray) == 0:
                continue
            direction = sign * axis
            name = max(SEMIDIAGONAL_UNIT, key=lambda s: float(pixel_direction(s) @ direction))
            if float(pixel_direction(name) @ direction) < cos_limit or name in rays:
                continue
            rays[name] = list(ray)
    return rays


def _name_by_scale(scene: Scene, targets: Sequence[Target], points: np.ndarray, centre: np.ndarray,
                   rays: dict[str, list[int]], source: str) -> tuple[dict[str, int], float]:
    """One scale S for the whole image, distance from the centre = S tan(beta): the row blobs named after
    the open targets nearest their distance / S, ({label: blob index}, S)."""
    by_semi = {s: [t for t in targets if t.semidiagonal == s] for s in SEMIDIAGONAL_UNIT}
    rho = {s: np.hypot(*(points[idx] - centre).T) for s, idx in rays.items()}
    # The two innermost blobs of each semi-diagonal, each taken as every target of it in turn.
    candidates = [
        r / _tan_beta(t) for s in rays for r in np.sort(rho[s])[:2] for t in by_semi[s] if _tan_beta(t) > 0
    ]
    if not candidates:
        raise InputError(f"{source}: no rows of hole images through a central image were found")
    step = _grid_step(scene)
    tan_betas_of = {s: np.array([_tan_beta(t) for t in by_semi[s]]) for s in rays if by_semi[s]}

    def assign(scale: float) -> tuple[dict[str, int], float]:
        """Name every row blob after the open target nearest its rho / scale: ({label: blob}, residual)."""
        chosen: dict[str, tuple[int, float]] = {}
        for s, idx in rays.items():
            if not by_semi[s]:
                continue
            tan_betas = tan_betas_of[s]
            ratio = rho[s] / scale
            nearest = np.argmin(np.abs(tan_betas[None, :] - ratio[:, None]), axis=1)
            misses = np.abs(tan_betas[nearest] - ratio) / step
            for j, k, miss in zip(idx, nearest.tolist(), misses.tolist()):
                label = by_semi[s][k].label
                if miss < INDEX_TOLERANCE and (label not in chosen or miss < chosen[label][1]):
                    chosen[label] = (int(j), miss)
        return {k: v[0] for k, v in chosen.items()}, float(sum(v[1] ** 2 for v in chosen.values()))

    best_scale, best_key = None, None
    for scale in candidates:
        found, residual = assign(scale)
        key = (len(found), -residual)
        if best_key is None or key > best_key:
            best_scale, best_key = scale, key
    found, _ = assign(best_scale)
    # Least-squares scale over the named blobs, then name again with it.
    pairs = [(float(np.hypot(*(points[j] - centre))), _tan_beta(t)) for t in targets if (j := found.get(t.label)) is not None]
    scale = sum(r * q for r, q in pairs) / sum(q * q for _, q in pairs)
    return assign(scale)[0], scale


def label_before(blobs: BlobSet, scene: Scene, source: str) -> tuple[dict[str, int], float, tuple[int, ...]]:
    """Labels of the before exposure's blobs: ({label: blob index}, scale S in px, extra blob indices)."""
    points = blobs.positions()
    targets = scene.targets()
    centre_target = _central_target(scene)
    need = max(3, math.ceil(MIN_FOUND_FRACTION * len(targets)))
    if len(points) < need:
        raise InputError(f"{source}: too few hole images: found {len(points)}, the scene has {len(targets)}")
    tol = LINE_TOLERANCE * _spacing(points)
    c, lines = _find_centre(points, scene, tol)
    rays = _semidiagonal_rays(points, points[c], lines)
    found, scale = _name_by_scale(scene, targets, points, points[c], rays, source)
    found[centre_target.label] = int(c)

    nominal = scene.focal_length_px
    if abs(scale / nominal - 1.0) > SCALE_TOLERANCE:
        raise InputError(
            f"{source}: the hole images are {scale:.1f} px per unit tan(beta) from the centre, but scene.json "
            f"implies {nominal:.1f} px: the exposure is not of this scene"
        )
    if len(found) < need:
        raise InputError(
            f"{source}: too few hole images could be named: {len(found)} of the scene's {len(targets)}"
        )
    _require_each_semidiagonal(targets, found, source, "hole images of semi-diagonal {s} were found along it "
                               "from the central image; is the central image missing?")
    extra = tuple(sorted(set(range(len(points))) - set(found.values())))
    return found, scale, extra


def _require_each_semidiagonal(targets: Sequence[Target], named: dict[str, int], source: str, what: str) -> None:
    """Refuse unless every semi-diagonal with two or more targets has at least MIN_FOUND_FRACTION of them named.

    ``what`` completes "only N of the M ..." and may name the semi-diagonal as ``{s}``.
    """
    for s in SEMIDIAGONAL_UNIT:
        layout = [t for t in targets if t.semidiagonal == s]
        kept = [t for t in layout if t.label in named]
        if len(layout) >= 2 and len(kept) < MIN_FOUND_FRACTION * len(layout):
            raise InputError(f"{source}: only {len(kept)} of the {len(layout)} " + what.format(s=s))


_OPPOSITE = {"I": "II", "II": "I", "III": "IV", "IV": "III"}


def _fit_relative(known: list[tuple[float, np.ndarray]]) -> np.ndarray | None:
    """Coefficients (a, b) per axis of delta(q) = a q + b q^2 through the last three matched points.

    ``delta`` is a displacement relative to the central image's, so it vanishes
    at q = 0; one point fixes b alone (the prism's distortion is even in the
    field to first order).  None without points.
    """
    if not known:
        return None
    last = known[-3:]
    q = np.array([k[0] for k in last])
    delta = np.array([k[1] for k in last])
    if len(last) == 1:
        return np.array([[0.0, 0.0], delta[0] / q[0] ** 2])
    design = np.column_stack([q, q * q])
    coeffs, *_ = np.linalg.lstsq(design, delta, rcond=None)
    return coeffs


def _nearest_other(points: np.ndarray) -> np.ndarray:
    """Distance from every point to its nearest other point."""
    d = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    return d.min(axis=1)


def _grow(
    targets: list[Target],
    before_pts: np.ndarray,
    after_pts: np.ndarray,
    before: dict[str, int],
    centre_after: int,
    tol: float,
    beat: float = -np.inf,
) -> tuple[dict[str, int] | None, float]:
    """Match ``targets`` (outward) from one hypothesis for the deviated central image: ({label: after index}, score).

    The score is the number of matches less the sum of each match's squared
    miss in units of its tolerance.  Each target adds at most 1: as soon as the
    score plus the targets left falls below ``beat`` (less a margin for
    rounding), the hypothesis cannot reach it, and (None, that bound) is returned.
    """
    d0 = after_pts[centre_after] - before_pts[before["0"]]
    known: dict[str, list[tuple[float, np.ndarray]]] = {s: [] for s in SEMIDIAGONAL_UNIT}
    fits: dict[str, np.ndarray | None] = {s: None for s in SEMIDIAGONAL_UNIT}  # _fit_relative(known[s]), kept
    free = np.ones(len(after_pts), bool)
    free[centre_after] = False
    matched = {"0": centre_after}
    score = 1.0
    for k, t in enumerate(targets):
        if score + (len(targets) - k) < beat - 1e-9:
            return None, score + (len(targets) - k)
        j_before = before[t.label]
        tan_beta = _tan_beta(t)
        # the displacement relative to the central image's at tan beta: from the semi-diagonal's own matches; with
        # none yet, from the opposite semi-diagonal's (the field is even to first order); else zero
        coeffs = fits[t.semidiagonal] if fits[t.semidiagonal] is not None else fits[_OPPOSITE[t.semidiagonal]]
        relative = np.zeros(2) if coeffs is None else coeffs[0] * tan_beta + coeffs[1] * tan_beta * tan_beta
        guess = before_pts[j_before] + d0 + relative
        dist = np.where(free, np.hypot(*(after_pts - guess).T), np.inf)
        j = int(np.argmin(dist))
        if dist[j] < tol:
            matched[t.label] = j
            free[j] = False
            score += 1.0 - (dist[j] / tol) ** 2
            known[t.semidiagonal].append((tan_beta, after_pts[j] - before_pts[j_before] - d0))
            fits[t.semidiagonal] = _fit_relative(known[t.semidiagonal])
    return matched, score


def match_after(scene: Scene, before_blobs: BlobSet, after_blobs: BlobSet, before: dict[str, int],
                source: str) -> tuple[dict[str, int], tuple[int, ...]]:
    """Each labelled before image's after image: ({label: after blob index}, extra after blob indices)."""
    before_pts = before_blobs.positions()
    after_pts = after_blobs.positions()
    if len(after_pts) == 0:
        raise InputError(f"{source}: no hole images found")
    tol = MATCH_TOLERANCE * _spacing(before_pts)
    outward = sorted((t for t in scene.targets() if t.label in before and t.label != "0"), key=_tan_beta)
    # The best hypothesis (the first of the highest score); tried in the order of how many targets land near
    # an after blob when displaced with it alone, so that the others stop early (_grow's beat).
    inner = np.array([before_pts[before[t.label]] for t in outward]).reshape(-1, 2)
    shifts = after_pts - before_pts[before["0"]]
    near = [int((np.hypot(*((inner + shift)[:, None, :] - after_pts[None, :, :]).transpose(2, 0, 1)).min(axis=1)
                 < tol).sum()) for shift in shifts]  # one (targets, blobs) array at a time: memory ~ T x C
    order = sorted(range(len(after_pts)), key=lambda c: -near[c])
    best, best_score, best_c = None, -np.inf, len(after_pts)
    for c in order:
        matched, score = _grow(outward, before_pts, after_pts, before, c, tol, best_score)
        if matched is not None and (score > best_score or (score == best_score and c < best_c)):
            best, best_score, best_c = matched, score, c
    need = max(3, math.ceil(MIN_FOUND_FRACTION * len(before)))
    if len(best) < need:
        raise InputError(
            f"{source}: only {len(best)} of the {len(before)} images named in the before exposure have an image "
            "here (mismatched exposures?)"
        )
    _require_each_semidiagonal(outward, best, source, "images of semi-diagonal {s} have an image here; "
                               "is the deviated central image missing?")
    extra = tuple(sorted(set(range(len(after_pts))) - set(best.values())))
    return best, extra


def label_exposures(scene: Scene, before_blobs: BlobSet, after_blobs: BlobSet, before_source: str,
                    after_source: str) -> Labels:
    """Label the before exposure, then match the after exposure to it."""
    before, scale, extra_before = label_before(before_blobs, scene, before_source)
    after, extra_after = match_after(scene, before_blobs, after_blobs, before, after_source)
    return Labels(scene.targets(), before, after, scale, extra_before, extra_after)
