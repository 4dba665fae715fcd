"""Render the before/after exposures of a scene file or preset: the same command as ``prismlab render``.

From a Blender 4.2+ binary:   blender -b --python-exit-code 2 -P scripts/render.py -- SCENE [--out DIR]
                                  [--force] [--samples N] [--resolution W H] [--seed S] [--full-frame] [--verbose]
With the bpy wheel:           python scripts/render.py SCENE [options]

SCENE is a scene file or a preset name (``prismlab scenes``).  Exits 0 on
success, 2 on bad input (one message naming the file or key) and on a Blender
older than 4.2 (checked before anything else is imported), 1 on any other
failure (with its traceback).  ``--python-exit-code 2`` makes the Blender binary
itself exit non-zero should Python fail before this script's own handling.
"""
import sys
import traceback
from pathlib import Path


def _run() -> int:
    try:
        import prismlab  # noqa: F401  (installed, e.g. `pip install -e .`)
    except ImportError:
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "addon"))
    from prismlab.blender.compat import BlenderVersionError, require_blender

    try:
        require_blender()
    except BlenderVersionError as exc:
        print(exc, file=sys.stderr)
        return 2
    from prismlab.cli import main

    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    return main(["render", *args])


if __name__ == "__main__":
    try:
        status = _run()
    except SystemExit as exc:  # argparse: --help (0) and usage errors (2)
        status = exc.code if isinstance(exc.code, int) else 1
    except BaseException:  # noqa: BLE001  any failure must reach the exit status, even under a Blender binary
        traceback.print_exc()
        status = 1
    sys.stdout.flush()
    sys.exit(status)
