"""Bias of the analyzer's two methods on exact-coverage ellipses: the grid of docs/analysis.md.

Hole-image diameters 4-40 px, stretch 1-1.3 (semi-axes s*d/2 and d/2), the long axis at 0, 30 and
45 deg, 5 x 5 sub-pixel phases; no rendering noise.  Usage: python scripts/fit_bias.py [--quick]
"""
from __future__ import annotations

import sys
import time

import numpy as np

from prismlab.analysis import synthetic
from prismlab.analysis.blobs import find_blobs
from prismlab.analysis.fit import measure_targets

DIAMETERS_PX = (4, 6, 8, 10, 13.4, 16, 20, 28, 40)
STRETCHES = (1.0, 1.1, 1.2, 1.3)
ANGLES_DEG = (0.0, 30.0, 45.0)
PHASES = np.arange(5) / 5.0


def ellipse_image(d_px: float, stretch: float, angle_deg: float, phases=PHASES):
    """One image with an ellipse at every (x, y) phase; returns the image and the exact centres."""
    return synthetic.ellipse_grid(d_px, stretch, angle_deg, phases, polygon_points=2048)


def errors(image, centres, method):
    blobs, _ = measure_targets(image, find_blobs(image, "synthetic"), method)
    found = blobs.positions()
    d = np.hypot(*(found[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
    assert len(found) == len(centres)
    return d.min(axis=1)


def grid(diameters=DIAMETERS_PX, stretches=STRETCHES, angles=ANGLES_DEG, phases=PHASES):
    rows = []
    for d in diameters:
        for s in stretches:
            for ang in (angles if s != 1.0 else (0.0,)):
                image, centres = ellipse_image(d, s, ang, phases)
                rows.append((d, s, ang, errors(image, centres, "centroid"), errors(image, centres, "fit")))
    return rows


def main(argv: list[str]) -> int:
    quick = "--quick" in argv
    start = time.process_time()
    rows = grid(diameters=(4, 13.4, 40) if quick else DIAMETERS_PX)
    print("| diameter px | centroid RMS / worst (px) | fit RMS / worst (px) |")
    print("|---:|---:|---:|")
    for d in sorted({r[0] for r in rows}):
        c = np.concatenate([r[3] for r in rows if r[0] == d])
        f = np.concatenate([r[4] for r in rows if r[0] == d])
        print(f"| {d:g} | {np.sqrt(np.mean(c**2)):.5f} / {c.max():.5f} | {np.sqrt(np.mean(f**2)):.1e} / {f.max():.1e} |")
    print("\n| stretch | centroid RMS / worst (px) | fit RMS / worst (px) |")
    print("|---:|---:|---:|")
    for s in STRETCHES:
        c = np.concatenate([r[3] for r in rows if r[1] == s])
        f = np.concatenate([r[4] for r in rows if r[1] == s])
        print(f"| {s:g} | {np.sqrt(np.mean(c**2)):.5f} / {c.max():.5f} | {np.sqrt(np.mean(f**2)):.1e} / {f.max():.1e} |")
    c = np.concatenate([r[3] for r in rows])
    f = np.concatenate([r[4] for r in rows])
    print(f"\nall {len(c)} images: centroid RMS {np.sqrt(np.mean(c**2)):.5f} worst {c.max():.5f} px; "
          f"fit RMS {np.sqrt(np.mean(f**2)):.1e} worst {f.max():.1e} px; {time.process_time() - start:.1f} CPU s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
