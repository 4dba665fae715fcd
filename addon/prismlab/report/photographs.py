"""Figs. 5, 6 and 9 as photographs: the rendered pixels themselves, drawn as the paper printed its negatives.

Fig. 5: the before exposure alone (the plate's holes, semi-diagonals I-IV
labelled).  Figs. 6 and 9: both exposures summed on one negative, an arrow
from each undeviated image to its deviated one (true length), and an enlarged
inset of the outermost pair of semi-diagonal IV with the two centroids marked.
Pixel coordinates follow OpenCV.
"""
from __future__ import annotations

import numpy as np

from ..analysis import synthetic
from .plots import png_bytes, pyplot
from .analysis_report import AnalysisResult

ARROW = "#c0392b"
LABEL = "#1f5fa8"


def _negative(image: np.ndarray, level: float) -> np.ndarray:
    return 1.0 - np.clip(image / level, 0.0, 1.0)


def _frame(ax, result: AnalysisResult, points: np.ndarray) -> None:
    pad = 0.13 * float(np.ptp(points, axis=0).max()) + 10.0  # room for the labels outside the outermost holes
    (x0, y0), (x1, y1) = points.min(axis=0) - pad, points.max(axis=0) + pad
    ax.set_xlim(x0, x1)
    ax.set_ylim(y1, y0)
    ax.set_aspect("equal")
    ax.set_xlabel("x (px, OpenCV)")
    ax.set_ylabel("y (px, OpenCV)")


def _labels(ax, result: AnalysisResult, positions: dict[str, tuple[float, float]], every: int = 0) -> None:
    """Each semi-diagonal's numeral beyond its outermost hole; hole numbers beside the holes, off the diagonal
    (the outermost only, or every ``every``-th)."""
    a = result.analysis
    centre = np.array(positions["0"])
    for s in ("I", "II", "III", "IV"):
        found = [t for t in a.labels.targets if t.semidiagonal == s and t.label in positions]
        if not found:
            continue
        outer = max(found, key=lambda t: t.beta_deg)
        p = np.array(positions[outer.label])
        ax.text(*(p + 0.075 * (p - centre)), s, ha="center", va="center", fontsize=13, color=LABEL)
        for t in found:
            k = int(t.label.split("-")[1])
            if t is outer or (every and k % every == 0):
                q = np.array(positions[t.label])
                out = q - centre
                side = np.array([-out[1], out[0]]) / max(np.linalg.norm(out), 1e-9)
                ax.text(*(q + side * 0.035 * np.linalg.norm(p - centre)), str(k), ha="center", va="center",
                        fontsize=7, color=LABEL)


def _show(ax, image: np.ndarray, level: float) -> None:
    ax.imshow(_negative(image, level), cmap="gray", vmin=0.0, vmax=1.0, interpolation="antialiased",
              extent=(-0.5, image.shape[1] - 0.5, image.shape[0] - 0.5, -0.5))


def _title(ax, text: str, mark: str) -> None:
    ax.set_title(f"{text}\n{mark}" if mark else text, fontsize=8, color="#b3261e" if mark else "black")


def fig5_png(result: AnalysisResult, mark: str = "") -> bytes:
    """Fig. 5: the target pattern before the prism, the before exposure's pixels as a negative."""
    plt = pyplot()
    a = result.analysis
    before = a.folder.before.image
    b = a.before_positions()
    fig, ax = plt.subplots(figsize=(7, 7.3))
    _show(ax, before, a.blobs_before.backlight)
    _labels(ax, result, b, every=3)
    _frame(ax, result, np.array(list(b.values())))
    _title(ax, "Fig. 5: the plate's holes before the prism\n(the before exposure's pixels as a negative; "
               "semi-diagonals I-IV, hole numbers)", mark)
    fig.tight_layout()
    return png_bytes(fig)


def negative_png(result: AnalysisResult, title: str, mark: str = "") -> bytes:
    """Figs. 6/9: both exposures' pixels on one negative, arrows, and an enlarged inset of an outer pair."""
    plt = pyplot()
    a = result.analysis
    before, after = a.folder.before.image, a.folder.after.image
    level = max(a.blobs_before.backlight, a.blobs_after.backlight)
    b, af = a.before_positions(), a.after_positions()
    fig, ax = plt.subplots(figsize=(8, 8))
    _show(ax, before + after, level)
    for label, start in b.items():
        if label in af:
            ax.annotate("", xy=af[label], xytext=start,
                        arrowprops={"arrowstyle": "->", "color": ARROW, "lw": 0.7, "shrinkA": 0, "shrinkB": 0})
    _labels(ax, result, b)
    _frame(ax, result, np.array(list(b.values()) + list(af.values())))
    outer = [t for t in a.labels.targets if t.semidiagonal == "IV" and t.label in b and t.label in af]
    if outer:
        t = max(outer, key=lambda t: t.beta_deg)
        p, q = np.array(b[t.label]), np.array(af[t.label])
        radius = synthetic.hole_image_radius_px(a.scene)
        half = 0.5 * float(np.linalg.norm(q - p)) + 2.0 * radius + 2.0
        mid = 0.5 * (p + q)
        inset = ax.inset_axes((0.36, 0.02, 0.28, 0.28))  # between the lower semi-diagonals III and II
        _show(inset, before + after, level)
        inset.annotate("", xy=tuple(q), xytext=tuple(p),
                       arrowprops={"arrowstyle": "->", "color": ARROW, "lw": 1.0, "shrinkA": 0, "shrinkB": 0})
        inset.plot(*p, "+", color=LABEL, ms=8)
        inset.plot(*q, "x", color=ARROW, ms=7)
        inset.set_xlim(mid[0] - half, mid[0] + half)
        inset.set_ylim(mid[1] + half, mid[1] - half)
        inset.set_xticks([])
        inset.set_yticks([])
        inset.set_title(f"{t.label} enlarged: + before, x after", fontsize=7)
        ax.indicate_inset_zoom(inset, edgecolor="0.4")
    _title(ax, title, mark)
    fig.tight_layout()
    return png_bytes(fig)
