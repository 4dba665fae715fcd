"""Hole images in one exposure: detection and sub-pixel intensity centroids.

Detection thresholds the radiance at a fraction of the backlight level and
takes 8-connected components.  Each component's position is the
background-subtracted intensity centroid over a window that holds the whole
hole image (its bounding box grown by ``WINDOW_MARGIN_PX``), restricted to the
pixels nearer to this component than to any other.  The weight is the pixel
value itself, clipped to [0, backlight]: no threshold inside the window, so
for pixels that record their exact lit area the estimate is the unbiased area
centroid of the hole image, which is what the centroid truth is.
"""
from __future__ import annotations

import math

from dataclasses import dataclass, field

import cv2
import numpy as np

from ..scene.errors import InputError

DETECTION_FRACTION = 0.3       # of the backlight level
WINDOW_MARGIN_PX = 3
SATURATED_FRACTION = 0.25      # more lit pixels than this: not a dark plate with holes
SPIKE_RATIO = 0.1              # a pixel brighter than 10x all its neighbours is a firefly


@dataclass(frozen=True)
class Blob:
    """One hole image: intensity centroid (OpenCV px), lit area (px, in units of the backlight) and, once
    measured, the position's covariance (var x, cov xy, var y; px^2) and, for a centroid, its estimated
    pixelisation error (px), a known bias not corrected: its square is part of the covariance."""

    x: float
    y: float
    area_px: float
    cov_px: tuple[float, float, float] | None = field(default=None, compare=False)
    bias_px: tuple[float, float] | None = field(default=None, compare=False)


@dataclass(frozen=True)
class BlobSet:
    """The hole images of one exposure, and the components left out because they touch the frame edge."""

    blobs: tuple[Blob, ...]
    backlight: float
    at_edge: tuple[tuple[float, float], ...]
    windows: tuple["CentroidWindow", ...] = field(default=(), compare=False, repr=False)

    def positions(self) -> np.ndarray:
        return np.array([(b.x, b.y) for b in self.blobs], dtype=float).reshape(-1, 2)


@dataclass(frozen=True)
class CentroidWindow:
    """The pixels a centroid was taken over: rows ya:yb, columns xa:xb, the blob's own pixels among them
    (None: all), the background subtracted and the border pixels it was the median of."""

    xa: int
    xb: int
    ya: int
    yb: int
    mine: np.ndarray | None
    background: float
    ring_pixels: int


# Above this fraction of positive pixels the whole-image dilation is the cheaper way to the same maximum.
SPARSE_FRACTION = 0.05


def _spike_free_max(image: np.ndarray, positive: tuple[np.ndarray, np.ndarray] | None = None) -> float:
    """The brightest pixel that is not an isolated spike (much brighter than all 8 neighbours).

    Looked for among the positive pixels (``positive``: their rows and columns,
    ``np.nonzero(image > 0)``) and their neighbours only where they are few (a
    render is mostly exact zeros), as the whole-image dilation below would find
    it; the whole image when they are many (a sensor image's noise) or when no
    positive pixel qualifies.
    """
    ys, xs = np.nonzero(image > 0) if positive is None else positive
    if 0 < len(ys) <= SPARSE_FRACTION * image.size:
        h, w = image.shape
        neighbours = np.full(len(ys), -np.inf, np.float32)
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dy or dx:
                    y, x = ys + dy, xs + dx
                    inside = (y >= 0) & (y < h) & (x >= 0) & (x < w)
                    value = np.full(len(ys), -np.inf, np.float32)
                    value[inside] = image[y[inside], x[inside]].astype(np.float32)
                    np.maximum(neighbours, value, out=neighbours)
        values = image[ys, xs]
        ok = neighbours >= SPIKE_RATIO * values
        if np.any(ok):
            return float(values[ok].max())
    kernel = np.ones((3, 3), np.uint8)
    kernel[1, 1] = 0
    neighbours = cv2.dilate(image.astype(np.float32), kernel)
    ok = neighbours >= SPIKE_RATIO * image
    return float(image[ok].max()) if np.any(ok) else 0.0


def find_blobs(image: np.ndarray, source: str) -> BlobSet:
    """Every hole image of ``image``; ``source`` names the file in error messages.

    Refuses an image with nothing lit (empty) or with more than
    ``SATURATED_FRACTION`` of its pixels lit (saturated or overexposed).
    """
    positive = np.nonzero(image > 0)
    top = _spike_free_max(image, positive)
    if not top > 0:
        raise InputError(f"{source}: empty image (no lit pixels)")
    # the lit pixels are among the positive ones (the threshold is positive): set from those alone
    over = image[positive] > DETECTION_FRACTION * top
    lit = np.zeros(image.shape, np.uint8)
    lit[positive[0][over], positive[1][over]] = 1
    fraction = float(np.count_nonzero(over)) / lit.size
    if fraction > SATURATED_FRACTION:
        raise InputError(
            f"{source}: saturated image ({100 * fraction:.0f} % of the pixels are lit; "
            "expected a dark plate with small hole images)"
        )
    count, labels, stats, _ = cv2.connectedComponentsWithStats(lit, connectivity=8)
    if count <= 1:
        raise InputError(f"{source}: empty image (no hole images found)")
    owner = _territories(labels, stats, count)

    peaks = np.array([_component_peak(image, labels, stats, i) for i in range(1, count)])
    interior = stats[1:, cv2.CC_STAT_WIDTH] >= 5
    backlight = float(np.median(peaks[interior])) if np.any(interior) else float(np.median(peaks))
    backlight = min(backlight, top)

    h, w = image.shape
    blobs, at_edge, windows = [], [], []
    for i in range(1, count):
        x0, y0, bw, bh, _ = stats[i]
        if x0 == 0 or y0 == 0 or x0 + bw == w or y0 + bh == h:
            at_edge.append((float(x0 + (bw - 1) / 2), float(y0 + (bh - 1) / 2)))
            continue
        found = _centroid(image, owner, i, (x0, y0, bw, bh), backlight)
        if found is not None:
            blobs.append(found[0])
            windows.append(found[1])
    return BlobSet(tuple(blobs), backlight, tuple(at_edge), tuple(windows))


def _territories(labels: np.ndarray, stats: np.ndarray, count: int) -> np.ndarray | None:
    """The nearest component of every pixel (each window keeps only its own component's territory), or
    None when every component's window is all its own.

    The transform's chamfer distance (3 x 3 mask, DIST_L2) is at least 0.955 of
    the Euclidean.  When, for every window, the largest chamfer distance of a
    window pixel to its own component (measured in the window) is less than 0.95
    of the Euclidean gap to any other component's bounding box, less one pixel,
    the transform would give the window's component everywhere in it: it is skipped.
    """
    m = WINDOW_MARGIN_PX
    h, w = labels.shape
    left, top = stats[1:, cv2.CC_STAT_LEFT], stats[1:, cv2.CC_STAT_TOP]
    right = left + stats[1:, cv2.CC_STAT_WIDTH] - 1
    bottom = top + stats[1:, cv2.CC_STAT_HEIGHT] - 1
    x0, y0 = np.maximum(left - m, 0), np.maximum(top - m, 0)
    x1, y1 = np.minimum(right + m, w - 1), np.minimum(bottom + m, h - 1)
    # Euclidean gap between window i and the bounding box of component j (0 where they overlap)
    gx = np.maximum(0, np.maximum(left[None, :] - x1[:, None], x0[:, None] - right[None, :]))
    gy = np.maximum(0, np.maximum(top[None, :] - y1[:, None], y0[:, None] - bottom[None, :]))
    gap = np.hypot(gx, gy)
    np.fill_diagonal(gap, np.inf)
    isolated = True
    for i in range(count - 1):
        crop = labels[y0[i]:y1[i] + 1, x0[i]:x1[i] + 1] != i + 1
        own = float(cv2.distanceTransform(crop.astype(np.uint8), cv2.DIST_L2, 3).max())
        if not own + 1.0 < 0.95 * gap[i].min():
            isolated = False
            break
    if isolated:
        return None
    _, territory = cv2.distanceTransformWithLabels(
        (labels == 0).astype(np.uint8), cv2.DIST_L2, 3, labelType=cv2.DIST_LABEL_CCOMP
    )
    # distanceTransformWithLabels numbers the zero-pixel regions (our components) itself.
    component_of_region = np.zeros(int(territory.max()) + 1, dtype=np.int64)
    seeds = labels > 0
    component_of_region[territory[seeds]] = labels[seeds]
    return component_of_region[territory]


def _component_peak(image: np.ndarray, labels: np.ndarray, stats: np.ndarray, i: int) -> float:
    x0, y0, bw, bh, _ = stats[i]
    window = (slice(y0, y0 + bh), slice(x0, x0 + bw))
    return float(image[window][labels[window] == i].max())


def _centroid(image: np.ndarray, owner: np.ndarray | None, i: int, box: tuple[int, int, int, int],
              backlight: float) -> tuple[Blob, CentroidWindow] | None:
    """Background-subtracted intensity centroid of component ``i`` over its window, and the window."""
    x0, y0, bw, bh = (int(v) for v in box)
    m = WINDOW_MARGIN_PX
    h, w = image.shape
    xa, xb = max(x0 - m, 0), min(x0 + bw + m, w)
    ya, yb = max(y0 - m, 0), min(y0 + bh + m, h)
    win = image[ya:yb, xa:xb]
    mine = np.ones(win.shape, bool) if owner is None else owner[ya:yb, xa:xb] == i
    ring = np.ones(win.shape, bool)
    ring[1:-1, 1:-1] = False
    ring &= mine
    background = float(np.median(win[ring])) if np.any(ring) else 0.0
    weight = np.where(mine, np.clip(win - background, 0.0, backlight - background), 0.0)
    total = float(weight.sum())
    if not total > 0:
        return None
    ys, xs = np.mgrid[ya:yb, xa:xb]
    cx = float((weight * xs).sum() / total)
    cy = float((weight * ys).sum() / total)
    window = CentroidWindow(xa, xb, ya, yb, None if owner is None else mine, background, int(ring.sum()))
    return Blob(cx, cy, total / (backlight - background)), window


_ERF = np.frompyfunc(math.erf, 1, 1)


def _clipped_moments(mean: np.ndarray, var: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """E[max(X, 0)] - max(mean, 0) and Var(max(X, 0)) for X ~ N(mean, var): a pixel whose noise the clip at
    zero cuts off in part (the clip's bias and the noise that survives it)."""
    sd = np.sqrt(np.maximum(var, 1e-300))
    a = mean / sd
    cdf = 0.5 * (1.0 + _ERF(a / math.sqrt(2.0)).astype(float))
    pdf = np.exp(-0.5 * a * a) / math.sqrt(2.0 * math.pi)
    m1 = mean * cdf + sd * pdf
    m2 = (mean * mean + var) * cdf + mean * sd * pdf
    return m1 - np.maximum(mean, 0.0), np.clip(m2 - m1 * m1, 0.0, var)


def centroid_covariance(image: np.ndarray, blob: Blob, window: CentroidWindow, backlight: float,
                        expected: np.ndarray, variance: np.ndarray) -> tuple[float, float, float]:
    """The centroid's covariance (var x, cov xy, var y; px^2) by propagating the window's pixel noise:
    ``expected`` pixel values and their ``variance`` (arrays of the window's shape; the fit's model and
    noise model, ``fit.measure_targets``).

    c = sum(w x) / sum(w), w = clip(v - b, 0, backlight - b): each weight moves c by (x - c) / sum(w)
    per unit, and its variance is that of the clipped noisy pixel (a Gaussian cut at 0 or at the top,
    from the expected value: half a background pixel's noise survives the clip, with less variance than
    it had); the clip's mean shift of the weights (background noise made positive) moves c by a bias,
    added as its square.  The background b (the median of the window's border, variance pi/2 times the border's mean
    variance over its pixel count) moves every weight above zero: dc/db = -sum over w > 0 of (x - c) / sum(w)."""
    win = image[window.ya:window.yb, window.xa:window.xb].astype(float)
    mine = np.ones(win.shape, bool) if window.mine is None else window.mine
    b = window.background
    top = backlight - b
    w = np.where(mine, np.clip(win - b, 0.0, top), 0.0)
    total = float(w.sum())
    ys, xs = np.mgrid[window.ya:window.yb, window.xa:window.xb]
    dx, dy = (xs - blob.x) / total, (ys - blob.y) / total
    mean = expected - b
    noisy = mine & (variance > 0)
    var = np.zeros(win.shape)
    shift = np.zeros(win.shape)
    m, v = mean[noisy], variance[noisy]
    low, high = _clipped_moments(m, v), _clipped_moments(top - m, v)
    lower = m < 0.5 * top
    var[noisy] = np.where(lower, low[1], high[1])
    shift[noisy] = np.where(lower, low[0], -high[0])
    # the clip's bias of the weights moves the centroid by a known amount: counted as its square
    bx, by = float((dx * shift).sum()), float((dy * shift).sum())
    sxx, sxy, syy = float((dx * dx * var).sum()), float((dx * dy * var).sum()), float((dy * dy * var).sum())
    sxx, sxy, syy = sxx + bx * bx, sxy + bx * by, syy + by * by
    ring = np.ones(win.shape, bool)
    ring[1:-1, 1:-1] = False
    ring &= mine
    if window.ring_pixels and np.any(ring):
        var_b = 0.5 * math.pi * float(np.mean(variance[ring])) / window.ring_pixels
        lit = mine & (w > 0)
        gx, gy = -float(dx[lit].sum()), -float(dy[lit].sum())
        sxx, sxy, syy = sxx + gx * gx * var_b, sxy + gx * gy * var_b, syy + gy * gy * var_b
    return sxx, sxy, syy
