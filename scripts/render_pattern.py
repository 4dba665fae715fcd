"""Experiment: ``prismlab render`` with another Cycles sampling pattern (scene.json records it).

The patterns measured in docs/analysis.md ("the levers measured"): TABULATED_SOBOL (the default),
BLUE_NOISE, and SOBOL_BURLEY, BLUE_NOISE_FIRST, BLUE_NOISE_ROUND, which Blender offers only with the
developer "Cycles debug" preference (set here).  With the bpy wheel:
  python scripts/render_pattern.py PATTERN SCENE [prismlab render options]
"""
import sys

import bpy

from prismlab.blender import settings
from prismlab.blender import scene as blender_scene
from prismlab.cli import main

_configure = blender_scene.configure_cycles


def _configure_with_debug_patterns(*args, **kwargs):
    prefs = bpy.context.preferences        # reset by the render's read_factory_settings, so set here
    prefs.view.show_developer_ui = True
    prefs.experimental.use_cycles_debug = True
    _configure(*args, **kwargs)


if __name__ == "__main__":
    settings.SETTINGS["cycles"]["sampling_pattern"] = sys.argv[1]
    blender_scene.configure_cycles = _configure_with_debug_patterns
    sys.exit(main(["render", *sys.argv[2:]]))
