"""The layers hold: every module outside ``prismlab.blender`` imports with ``bpy`` blocked."""
from __future__ import annotations

import json
import subprocess
import sys

PROBE = """
import importlib, json, pkgutil, sys
sys.modules["bpy"] = None
import prismlab
failed = {}
for info in pkgutil.walk_packages(prismlab.__path__, "prismlab."):
    if info.name.startswith("prismlab.blender") or info.name == "prismlab.__main__":
        continue
    try:
        importlib.import_module(info.name)
    except ImportError as exc:
        failed[info.name] = str(exc)
loaded = sorted(name for name in sys.modules if name.startswith("prismlab.blender."))
print(json.dumps({"failed": failed, "blender_modules": loaded,
                  "modules": sorted(n for n in sys.modules if n.startswith("prismlab."))}))
"""


def test_every_module_outside_blender_imports_without_bpy():
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=300, check=True)
    result = json.loads(done.stdout)
    assert {"prismlab.geometry", "prismlab.run", "prismlab.render_folder", "prismlab.cycles_settings",
            "prismlab.cli", "prismlab.analysis.inputs", "prismlab.sweep", "prismlab.report.paper",
            "prismlab.report.bench", "prismlab.report.peers", "prismlab.report.soak"} <= set(result["modules"])
    assert result["failed"] == {}  # the entries that render import prismlab.blender only inside their functions
    assert result["blender_modules"] == []
