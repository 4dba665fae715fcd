"""The edge pixels' sampling error of a render against exact coverage (a diagnostic: it uses the truth).

For each exposure: render / level - exact area coverage of the trace's outline polygons
(``synthetic.paint_outlines``), over the edge pixels (0 < c < 1) of every image's window; its RMS, mean,
and its RMS by the angle psi of the edge's normal from the nearest pixel axis (from the fitted
ellipse, edge pixels holding more than half a pixel of edge).  docs/analysis.md, "the levers measured".
Usage: python scripts/edge_noise.py DIR [DIR ...]
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from prismlab.analysis import coverage, fit, synthetic
from prismlab.analysis.blobs import find_blobs
from prismlab.analysis.inputs import load_render_folder

PSI_BINS_DEG = (0, 2, 5, 10, 20, 30, 45.0001)


def edge_errors(folder_path: Path, exposure: str):
    """(error, psi_deg, edge length) of every edge pixel of one exposure."""
    folder = load_render_folder(folder_path)
    image = getattr(folder, exposure).image
    blobs = find_blobs(image, exposure)
    first = fit.first_sample_weight(folder.record.get("render"))
    fits = fit.fit_ellipses(image, blobs, first_sample=first)
    level = float(np.median([f.level for f in fits]))
    exact = synthetic.paint_outlines(folder.scene, exposure, 1.0, 2048)
    p = np.array([(f.background, f.level, f.x, f.y, f.a11, f.a21, f.a22) for f in fits])
    half = np.full(len(fits), int(np.ceil(max(max(f.semi_axes_px) for f in fits))) + 3)
    xs, ys, vals, inside = fit._windows(image, blobs, half)
    _, jac = coverage.pixel_model(xs, ys, p)
    gx, gy = jac[..., 4], jac[..., 5]
    c = exact[ys.astype(int).clip(0, image.shape[0] - 1), xs.astype(int).clip(0, image.shape[1] - 1)]
    edge = inside & (c > 1e-9) & (c < 1 - 1e-9)
    psi = np.degrees(np.arctan2(np.minimum(abs(gx), abs(gy)), np.maximum(abs(gx), abs(gy))))
    length = np.hypot(gx, gy) / np.abs(p[:, 1:2])
    return (vals / level - c)[edge], psi[edge], length[edge]


def main(argv: list[str]) -> int:
    for d in argv:
        record = load_render_folder(Path(d)).record.get("render") or {}
        print(f"{d}: {record.get('sampling_pattern')}, {record.get('samples')} samples, seed {record.get('seed')}")
        for exposure in ("before", "after"):
            err, psi, length = edge_errors(Path(d), exposure)
            bins = []
            for lo, hi in zip(PSI_BINS_DEG[:-1], PSI_BINS_DEG[1:]):
                k = (psi >= lo) & (psi < hi) & (length > 0.5)
                bins.append(f"{lo:g}-{hi:.0f}: {np.sqrt(np.mean(err[k] ** 2)):.5f}" if k.any() else f"{lo:g}-{hi:.0f}: -")
            print(f"  {exposure}: {err.size} edge pixels, RMS {np.sqrt(np.mean(err ** 2)):.5f}, mean {err.mean():+.6f}; "
                  f"RMS by psi (deg): " + ", ".join(bins))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
