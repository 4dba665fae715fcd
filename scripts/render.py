"""Render the before/after exposures of a scene file: the same command as ``prismlab render``.

From a Blender 4.2+ binary:   blender -b -P scripts/render.py -- SCENE [--out DIR] [--force] [--samples N]
                                  [--resolution W H] [--seed S] [--verbose]
With the bpy wheel:           python scripts/render.py SCENE [options]

Exits 0 on success, 2 on bad input (one message naming the file or key).
"""
from __future__ import annotations

import sys
from pathlib import Path

try:
    import prismlab  # noqa: F401  (installed, e.g. `pip install -e .`)
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "addon"))

from prismlab.cli import main

if __name__ == "__main__":
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    sys.exit(main(["render", *args]))
