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

from dataclasses import dataclass

import cv2
import numpy as np

from ..scene.errors import InputError

DETECTION_FRACTION = 0.3       # of the backlight level
WINDOW_MARGIN_PX = 3
SATURATED_FRACTION = 0.25      # more lit pixels than this: not a dark plate with holes
SPIKE_RATIO = 0.1              # a pixel brighter than 10x all its neighbours is a firefly


@dataclass(frozen=True)
class Blob:
    """One hole image: intensity centroid (OpenCV px) and lit area (px, in units of the backlight)."""

    x: float
    y: float
    area_px: float


@dataclass(frozen=True)
class BlobSet:
    """The hole images of one exposure, and the components left out because they touch the frame edge."""

    blobs: tuple[Blob, ...]
    backlight: float
    at_edge: tuple[tuple[float, float], ...]

    def positions(self) -> np.ndarray:
        return np.array([(b.x, b.y) for b in self.blobs], dtype=float).reshape(-1, 2)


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
    blobs, at_edge = [], []
    for i in range(1, count):
        x0, y0, bw, bh, _ = stats[i]
        if x0 == 0 or y0 == 0 or x0 + bw == w or y0 + bh == h:
            at_edge.append((float(x0 + (bw - 1) / 2), float(y0 + (bh - 1) / 2)))
            continue
        blob = _centroid(image, owner, i, (x0, y0, bw, bh), backlight)
        if blob is not None:
            blobs.append(blob)
    return BlobSet(tuple(blobs), backlight, tuple(at_edge))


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


def _centroid(image: np.ndarray, owner: np.ndarray | None, i: int, box: tuple[int, int, int, int], backlight: float) -> Blob | None:
    """Background-subtracted intensity centroid of component ``i`` over its window."""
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
    return Blob(cx, cy, total / (backlight - background))
