"""Print the requirements of a Blender compatibility venv: ``python scripts/compat_requirements.py 4.2.23``.

pyproject.toml's dependencies and test extras, one a line, with its ``bpy`` pin
replaced by ``bpy==VERSION`` (``make compat`` installs them with constraints.txt
less its bpy line, then the project itself with ``--no-deps``).
"""
import sys
import tomllib
from pathlib import Path

project = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]
for requirement in [*project["dependencies"], *project["optional-dependencies"]["test"]]:
    print(f"bpy=={sys.argv[1]}" if requirement.startswith("bpy==") else requirement)
