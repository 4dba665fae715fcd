"""The layers hold, read from the import graph of the source (``ast``, every import: module level, inside
functions, under ``TYPE_CHECKING``, relative or absolute): a module imports only its own layer or lower
ones, the three siblings ``blender``, ``analysis`` and ``imaging`` never import each other, no two modules
import each other (directly or round a circle), only ``prismlab.blender`` imports ``bpy``, only ``cli``
prints.  The layer order is docs/architecture.md's."""
from __future__ import annotations

import ast
import functools
import json
import subprocess
import sys
from pathlib import Path


import pytest

import prismlab

PACKAGE = Path(prismlab.__file__).parent

# Lowest first; a module belongs to the first entry whose prefix names it (the longest prefix wins).
LAYERS = (
    ("errors", ("prismlab.scene.errors",)),
    ("outputs", ("prismlab.outputs",)),
    ("scene", ("prismlab.scene", "prismlab.render_folder")),
    ("optics", ("prismlab.optics",)),
    ("blender", ("prismlab.blender",)),
    ("analysis", ("prismlab.analysis",)),
    ("imaging", ("prismlab.imaging",)),
    ("report", ("prismlab.report",)),
    ("studies", ("prismlab.studies",)),
    ("api", ("prismlab.api",)),
    ("cli", ("prismlab.cli", "prismlab.__main__", "prismlab")),
)
SIBLINGS = {"blender", "analysis", "imaging"}  # one rank: none imports another
RANK = {"errors": 0, "outputs": 1, "scene": 2, "optics": 3, "blender": 4, "analysis": 4, "imaging": 4,
        "report": 5, "studies": 6, "api": 7, "cli": 8}
ROOT_NAMES_FOR_ALL = {"__version__"}  # the one name any layer may take from the package's __init__


def module_name(path: Path, package: Path = PACKAGE) -> str:
    parts = list(path.relative_to(package.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def layer_of(module: str) -> str:
    best = max(((prefix, name) for name, prefixes in LAYERS for prefix in prefixes
                if module == prefix or module.startswith(prefix + ".")), key=lambda pn: len(pn[0]))
    return best[1]


@functools.lru_cache(maxsize=None)
def _modules(package: Path) -> frozenset[str]:
    return frozenset(module_name(p, package) for p in package.rglob("*.py"))


def _parsed(path: Path) -> ast.Module:
    return _parsed_text(path.read_text(encoding="utf-8"))


@functools.lru_cache(maxsize=None)
def _parsed_text(text: str) -> ast.Module:
    """A module's tree, by its text: a copy of the package parses only the files that differ."""
    return ast.parse(text)


def imports_of(path: Path, package: Path = PACKAGE) -> list[tuple[int, str, str]]:
    """(line, imported prismlab module, the statement as written) of every import in ``path``; ``from X import
    y`` counts as an import of ``X.y`` when that is a module, else of ``X``."""
    return list(_imports_of(module_name(path, package), is_package(path), _modules(package),
                            path.read_text(encoding="utf-8")))


@functools.lru_cache(maxsize=None)
def _imports_of(me: str, package_init: bool, modules: frozenset[str], source: str) -> tuple[tuple[int, str, str], ...]:
    """``imports_of`` from everything it depends on (a copy of the package reads only the files that differ)."""
    base = me.split(".") if package_init else me.split(".")[:-1]
    found = []
    for node in ast.walk(_parsed_text(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "prismlab":
                    found.append((node.lineno, alias.name, f"import {alias.name}"))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                target = ".".join(base[: len(base) - node.level + 1] + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "prismlab":
                continue
            text = f"from {'.' * node.level}{node.module or ''} import {', '.join(a.name for a in node.names)}"
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                if sub in modules:
                    found.append((node.lineno, sub, text))
                elif not (target == "prismlab" and alias.name in ROOT_NAMES_FOR_ALL):
                    found.append((node.lineno, target, text))
    return tuple(found)


def back_imports(package: Path = PACKAGE) -> list[str]:
    """Every import that climbs: ``file:line: statement (layer -> higher layer)``."""
    bad = []
    for path in sorted(package.rglob("*.py")):
        me = module_name(path, package)
        mine = layer_of(me)
        for line, target, text in imports_of(path, package):
            theirs = layer_of(target)
            if theirs == mine:
                continue
            if RANK[theirs] > RANK[mine] or (theirs in SIBLINGS and mine in SIBLINGS):
                bad.append(f"{path.relative_to(package.parent)}:{line}: {text} ({mine} -> {theirs})")
    return bad


def circles(package: Path = PACKAGE) -> list[list[str]]:
    """The import circles between modules (strongly connected components of more than one module)."""
    graph = {module_name(p, package): {t for _, t, _ in imports_of(p, package)} for p in package.rglob("*.py")}
    for node, targets in graph.items():  # a module importing its own package's __init__ is no circle
        targets.discard(node)
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_every_module_has_a_layer():
    assert all(layer_of(module_name(p)) for p in PACKAGE.rglob("*.py"))


def test_no_module_imports_a_higher_layer():
    assert back_imports() == []


def test_no_import_circles():
    assert circles() == []


def test_a_planted_back_import_fails_naming_it(tmp_path):
    """The check itself can fail: a copy of the package where ``analysis.blobs`` imports ``report`` and
    ``scene.model`` imports ``optics.trace`` inside a function is refused with both imports named."""
    import shutil

    copy = tmp_path / "prismlab"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    blobs = copy / "analysis" / "blobs.py"
    blobs.write_text(blobs.read_text(encoding="utf-8") + "\nfrom ..report import figures\n", encoding="utf-8")
    model = copy / "scene" / "model.py"
    model.write_text(model.read_text(encoding="utf-8") + "\n\ndef _planted():\n    from prismlab.optics import trace\n",
                     encoding="utf-8")
    bad = back_imports(copy)
    assert len(bad) == 2
    assert bad[0].startswith("prismlab/analysis/blobs.py:") and "from ..report import figures (analysis -> report)" in bad[0]
    assert bad[1].startswith("prismlab/scene/model.py:") and "import trace (scene -> optics)" in bad[1]
    assert circles(copy) != []  # blobs -> figures -> ... -> blobs and model -> trace -> model


def _imports_bpy(path: Path) -> list[int]:
    lines = []
    for node in ast.walk(_parsed(path)):
        names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                 else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
        if any(n.split(".")[0] in ("bpy", "bmesh", "mathutils", "bpy_extras") for n in names):
            lines.append(node.lineno)
    return lines


def test_only_blender_imports_bpy():
    outside = {str(p.relative_to(PACKAGE)): _imports_bpy(p) for p in sorted(PACKAGE.rglob("*.py"))
               if not module_name(p).startswith("prismlab.blender")}
    assert {k: v for k, v in outside.items() if v} == {}
    assert _imports_bpy(PACKAGE / "blender" / "render.py")  # the check sees an import where there is one


PROBE = """
import importlib, json, pkgutil, sys
sys.modules["bpy"] = None
import pytest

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
    assert {"prismlab.optics.render_plan", "prismlab.optics.wedge", "prismlab.optics.hole_plate",
            "prismlab.optics.collimators", "prismlab.scene.parts", "prismlab.optics.checks", "prismlab.render_folder",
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
        lines = sorted({n.lineno for n in ast.walk(_parsed(path))
                        if _writes_to_the_terminal(n)})
        if lines:
            printing[path.relative_to(package).as_posix()] = lines
    cli = {name: printing.pop(name) for name in [n for n in printing if n.startswith("cli/")]}
    assert sorted(cli) == ["cli/__init__.py", "cli/commands.py", "cli/progress.py"]  # errors, values, progress
    assert printing == {}


@pytest.mark.parametrize("reader, writer, contract", [
    ("studies/score.py", "prismlab.studies.sweep", "prismlab.studies.sweep_folder"),
    ("analysis/inputs.py", "prismlab.blender.render", "prismlab.render_folder"),
])
def test_a_folder_is_read_through_its_contract_only(reader, writer, contract):
    """``score`` knows a sweep folder, ``analysis`` a render folder, only through the folder's contract module."""
    targets = {t for _, t, _ in imports_of(PACKAGE / reader)}
    assert contract in targets and not any(t == writer or t.startswith(writer + ".") for t in targets)
