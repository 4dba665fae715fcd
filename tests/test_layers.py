"""The layers hold: every module outside ``prismlab.blender`` imports with ``bpy`` blocked; only ``cli`` prints."""
from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import prismlab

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
    assert {"prismlab.optics.geometry", "prismlab.optics.checks", "prismlab.render_folder",
            "prismlab.cli", "prismlab.analysis.inputs", "prismlab.studies.sweep", "prismlab.report.paper",
            "prismlab.studies.bench", "prismlab.studies.peers", "prismlab.studies.soak"} <= set(result["modules"])
    assert result["failed"] == {}  # the entries that render import prismlab.blender only inside their functions
    assert result["blender_modules"] == []


def _writes_to_the_terminal(node: ast.AST) -> bool:
    """``print(...)``, ``sys.stdout.write(...)`` or ``sys.stderr.write(...)``."""
    if not isinstance(node, ast.Call):
        return False
    f = node.func
    if isinstance(f, ast.Name):
        return f.id == "print"
    return (isinstance(f, ast.Attribute) and f.attr in ("write", "flush") and isinstance(f.value, ast.Attribute)
            and f.value.attr in ("stdout", "stderr") and isinstance(f.value.value, ast.Name)
            and f.value.value.id == "sys")


def test_only_cli_prints():
    """Results are values: the package's functions return them and ``cli`` prints them; progress too is called
    back (``outputs.progress``: the render's, the sweep's, the report's) and shown by ``cli``."""
    package = Path(prismlab.__file__).parent
    printing = {}
    for path in sorted(package.rglob("*.py")):
        lines = sorted({n.lineno for n in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
                        if _writes_to_the_terminal(n)})
        if lines:
            printing[path.relative_to(package).as_posix()] = lines
    assert printing.pop("cli.py")
    assert printing == {}
