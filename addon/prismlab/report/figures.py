"""Figs. 6/9 and 7 of the paper drawn from an analysis, as PNG bytes (matplotlib, Agg).

``double_exposure_png``: both exposures on one negative (lit holes dark), an
arrow from each undeviated image to its deviated image, and circles about the
undeviated central image through the undeviated images that lie at equal
distances on all four semi-diagonals.  ``distortion_png``: measured D_r as
crosses and D_t as circles against beta (negative on semi-diagonals III and I,
positive on IV and II), with Washer's curves (solid) and the exact trace's
(dashed); the left panel is Fig. 7 (D_r along III-IV, D_t along I-II), the
right one the two other components, which vanish when the principal section
lies along III-IV.
"""
from __future__ import annotations

import numpy as np

from ..analysis import distortion
from ..analysis.measure import Analysis
from .plots import png_bytes, pyplot

ARROW_COLOUR = "#c0392b"
CIRCLE_COLOUR = "#1f5fa8"


def _equal_radii_px(analysis: Analysis) -> list[float]:
    """Radii (px) of the undeviated images found at one target number on all four semi-diagonals."""
    before = analysis.before_positions()
    centre = np.array(before["0"])
    by_number: dict[str, list[float]] = {}
    for t in analysis.labels.targets:
        if t.label != "0" and t.label in before:
            by_number.setdefault(distortion.target_number(t), []).append(float(np.hypot(*(np.array(before[t.label]) - centre))))
    full = [np.mean(r) for r in by_number.values() if len(r) == 4]
    return sorted(full) if full else sorted(np.mean(r) for r in by_number.values() if len(r) >= 2)


def double_exposure_png(analysis: Analysis, mark: str = "") -> bytes:
    """Fig. 6 (or 9) as the paper draws it, from the two exposures; ``mark``: a note under the title."""
    before, after = analysis.folder.before.image, analysis.folder.after.image
    level = max(analysis.blobs_before.backlight, analysis.blobs_after.backlight)
    negative = 1.0 - np.clip((before + after) / level, 0.0, 1.0)
    b, a = analysis.before_positions(), analysis.after_positions()
    pts = np.array(list(b.values()) + list(a.values()))
    pad = 0.06 * float(np.ptp(pts, axis=0).max()) + 10.0
    (x0, y0), (x1, y1) = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 8))
    ax.imshow(negative, cmap="gray", vmin=0.0, vmax=1.0, interpolation="antialiased",
              extent=(-0.5, before.shape[1] - 0.5, before.shape[0] - 0.5, -0.5))
    centre = np.array(b["0"])
    for r in _equal_radii_px(analysis):
        ax.add_patch(plt.Circle(tuple(centre), r, fill=False, color=CIRCLE_COLOUR, lw=0.6))
    for label, start in b.items():
        if label in a:
            ax.annotate("", xy=a[label], xytext=start,
                        arrowprops={"arrowstyle": "->", "color": ARROW_COLOUR, "lw": 0.7, "shrinkA": 0, "shrinkB": 0})
    for s in ("I", "II", "III", "IV"):
        found = [t for t in analysis.labels.targets if t.semidiagonal == s and t.label in b]
        if found:
            outer = np.array(b[max(found, key=lambda t: t.beta_deg).label])
            ax.text(*(outer + 0.06 * (outer - centre)), s, ha="center", va="center", fontsize=12, color=CIRCLE_COLOUR)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y1, y0)
    ax.set_aspect("equal")
    ax.set_xlabel("x (px, OpenCV)")
    ax.set_ylabel("y (px, OpenCV)")
    title = f"Double exposure: {analysis.scene.title or analysis.folder.scene_file}"
    ax.set_title(f"{title}\n{mark}" if mark else title, fontsize=9, color="#b3261e" if mark else "black")
    fig.tight_layout()
    return png_bytes(fig)


def _signed_beta(t) -> float:
    """beta, negative on the first semi-diagonal of its row (III or I)."""
    return -t.beta_deg if t.semidiagonal in ("I", "III") else t.beta_deg


def _series(targets, values: dict[str, dict[str, float]], row: tuple[str, str], quantity: str):
    pts = sorted((_signed_beta(t), values[t.label][quantity]) for t in targets
                 if t.label in values and (t.semidiagonal in row or t.label == "0"))
    return np.array([p[0] for p in pts]), np.array([p[1] for p in pts])


def distortion_png(analysis: Analysis, mark: str = "", others: tuple = ()) -> bytes:
    """Fig. 7: measured D_r (x) and D_t (o) with Washer's (solid) and the exact (dashed) curves; ``others``:
    (label, model_curves of another scene) drawn dash-dotted (the exact trace of another prism); ``mark``: a note
    (the --quick mark) under the title."""
    curves = distortion.model_curves(analysis.scene)
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8), sharey=True)
    panels = (
        ("Fig. 7: D_r along III-IV, D_t along I-II", (("III", "IV"), "D_r", "x"), (("I", "II"), "D_t", "o")),
        ("The other components: D_t along III-IV, D_r along I-II", (("III", "IV"), "D_t", "o"), (("I", "II"), "D_r", "x")),
    )
    colours = {"D_r": "#c0392b", "D_t": "#1f5fa8"}
    for ax, (title, *series) in zip(axes, panels):
        for row, quantity, marker in series:
            name = f"{quantity} along {row[0]}-{row[1]}"
            for source, style in (("washer", "-"), ("exact", "--")):
                if source in curves:
                    probes, values = curves[source]
                    x, y = _series(probes, values, row, quantity)
                    ax.plot(x, y, style, color=colours[quantity], lw=1.0,
                            label=f"{name}: {'Washer' if source == 'washer' else 'exact trace'}")
            for other, (probes, values) in others:
                x, y = _series(probes, values, row, quantity)
                ax.plot(x, y, "-.", color=colours[quantity], lw=0.9, alpha=0.8, label=f"{name}: {other}")
            x, y = _series(analysis.labels.targets, analysis.measured, row, quantity)
            ax.plot(x, y, marker, color=colours[quantity], ms=6, mfc="none", label=f"{name}: measured")
        ax.axhline(0.0, color="0.6", lw=0.5)
        ax.axvline(0.0, color="0.6", lw=0.5)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("beta (deg): negative toward III / I, positive toward IV / II")
        ax.legend(fontsize=7, loc="upper left")
    axes[0].set_ylabel("distortion (mm on the image plane)")
    title = analysis.scene.title or analysis.folder.scene_file
    fig.suptitle(f"{title}\n{mark}" if mark else title, fontsize=9, color="#b3261e" if mark else "black")
    fig.tight_layout()
    return png_bytes(fig)
