"""OpenCV's models against prisms of increasing power (docs/calibration.md, "The sweep"): writes renders/gallery/calibration_sweep.png
and prints the table (Markdown).

    .venv/bin/python scripts/calibration_sweep.py [SCENE] [--out PNG]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from prismlab.outputs.atomic import write_bytes
from prismlab.scene.presets import scene_path
from prismlab.studies.calibration_sweep import run_sweep, sweep_png


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scene", nargs="?", default="calib_chessboard")
    p.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "renders" / "gallery" / "calibration_sweep.png"))
    args = p.parse_args()
    table = run_sweep(scene_path(args.scene))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    write_bytes(Path(args.out), sweep_png(table))
    sys.stdout.write(table.to_markdown())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
