"""Where an exact region render's first, adaptive pass spends its samples (docs/bench.md, Peers).

    python scripts/window_samples.py [SCENE] [--exposure after] [--samples 384] [--resolution N]

Renders one exposure's windows as ``window_sampling="exact"``'s first pass does (Cycles' adaptive sampling
with the sample-count pass, ``blender.windows``), nothing written, and prints, over all its windows, the
pixel-samples taken by edge pixels (``ExposurePlan.edge_pixels``), by constant (off-edge) pixels that took
all samples or stopped between the first check and the last, and by those that stopped at the first check;
and how many of the constant pixels that went on are 3 x 3 neighbours of an edge pixel (Cycles' dilation)
or lie on a window's border.  Pixel coordinates follow OpenCV.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np


def _grown(mask: np.ndarray) -> np.ndarray:
    """``mask`` grown by the 3 x 3 neighbourhood."""
    padded, out = np.pad(mask, 1), np.zeros_like(mask)
    for dy in range(3):
        for dx in range(3):
            out |= padded[dy:dy + mask.shape[0], dx:dx + mask.shape[1]]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", nargs="?", default="scenes/fig6.toml")
    ap.add_argument("--exposure", default="after", choices=("before", "after"))
    ap.add_argument("--samples", type=int, default=384)
    ap.add_argument("--resolution", type=int)
    args = ap.parse_args()

    import bpy
    from prismlab.blender import windows
    from prismlab.blender.cycles import _Progress
    from prismlab.blender.scene import build
    from prismlab.optics import checks
    from prismlab.optics.render_plan import plan_render

    size = (args.resolution, args.resolution) if args.resolution else None
    scene = checks.resolve_scene(args.scene, args.samples, size, None, True)
    plan = plan_render(scene, "exact")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bs = bpy.context.scene
    build(scene, args.exposure, bs, plan, True)
    exposure = plan.exposures[args.exposure]
    S = args.samples
    first = min(16, S)  # Cycles' first convergence check (every 16 samples; ADAPTIVE_MIN_SAMPLES 4 rounds up to 16)
    rows = {"edge": [0, 0], "constant, all samples": [0, 0], "constant, stopped after the first check": [0, 0],
            "constant, stopped at the first check": [0, 0]}
    went_on = next_to_edge = on_border = 0
    with tempfile.TemporaryDirectory(prefix="prismlab-window-samples-") as tmp:
        bs.render.filepath = str(Path(tmp) / "frame.exr")
        with windows._window_settings(bs, "exact") as (layer, _):
            progress = _Progress(args.exposure, False, len(exposure.windows))
            for x0, y0, x1, y1 in exposure.windows:
                _, n = windows._render_window(exposure, (x0, y0, x1, y1), bs.render, Path(tmp) / "w.exr", progress,
                                              False, layer, S)
                edge = exposure.edge_pixels[y0:y1 + 1, x0:x1 + 1]
                for name, mask in (("edge", edge), ("constant, all samples", ~edge & (n == S)),
                                   ("constant, stopped after the first check", ~edge & (n > first) & (n < S)),
                                   ("constant, stopped at the first check", ~edge & (n == first))):
                    rows[name][0] += int(mask.sum())
                    rows[name][1] += int(n[mask].sum())
                on = ~edge & (n > first)
                border = np.zeros_like(edge)
                border[0] = border[-1] = border[:, 0] = border[:, -1] = True
                went_on += int(on.sum())
                next_to_edge += int((on & _grown(edge)).sum())
                on_border += int((on & border & ~_grown(edge)).sum())
    total = sum(s for _, s in rows.values())
    print(f"{args.scene}, {args.exposure}, {S} samples, {len(exposure.windows)} windows:")
    for name, (pixels, samples) in rows.items():
        print(f"  {name:42s} {pixels:7d} px {samples:10d} pixel-samples ({samples / total:.0%})")
    print(f"  constant pixels past the first check: {went_on}; next to an edge pixel: {next_to_edge}; "
          f"on a window's border, not next to one: {on_border}")


if __name__ == "__main__":
    main()
