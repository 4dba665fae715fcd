"""Count the modules the scene path visits from ``blender/render.py``'s ``render_exposures`` (docs/architecture.md).

    python scripts/scene_path.py [--show]        (needs bpy; renders a tiny scene at 64 samples)

The scene path is every call of a prismlab function that takes the scene, one of its parts or its
render plan (or returns a scene), made while ``render_exposures`` renders a small plate scene with a
prism and a tipped camera (tests/small_scenes.py's PLATE, 64 samples, regions, exact window sampling).
Each distinct call edge (caller function -> callee function) is taken once, in the order first made,
and the path walked depth first:

* a *stop* is a call from one module into another;
* a *climb* is a return into a module that the path had left, that then calls again (the caller
  orchestrates: it asks a lower layer, gets the value back, and asks again);
* *modules* are the distinct modules visited, ``render`` included.

Plain properties (``scene.image_distance_mm``) are attributes, not stops; cached ones are computations.

and the number of calls into ``optics.trace`` from the render's side (``blender``, and the module that
prepares its windows and meshes: ``optics.render_plan``, before it ``optics.geometry``): how often the
render asks the truth.  Prints the numbers (and with ``--show`` the path).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "addon"))
sys.path.insert(0, str(ROOT / "tests"))


def _scene_like(value, kinds) -> bool:
    return isinstance(value, kinds)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--show", action="store_true", help="print the path")
    args = ap.parse_args(argv)
    import small_scenes

    import prismlab
    from prismlab.blender import render

    kinds = _scene_classes()
    package = Path(prismlab.__file__).parent
    edges: dict[tuple[str, str], None] = {}
    stack: list[str] = []
    calls: list[str] = []  # every prismlab function on the call stack
    entries = {"trace": 0}  # calls into optics.trace from the render's side

    def qualname(frame) -> str | None:
        path = Path(frame.f_code.co_filename)
        if package not in path.parents:
            return None
        module = ".".join(path.relative_to(package).with_suffix("").parts)
        return f"{module}:{frame.f_code.co_qualname}"

    def on_scene(frame) -> bool:
        owner = frame.f_locals.get("self")
        if owner is not None and _is_attribute(type(owner), frame.f_code):
            return False  # an attribute of the scene or a part, not a step of the path
        values = list(frame.f_locals.values())[: frame.f_code.co_argcount + frame.f_code.co_kwonlyargcount]
        return any(_scene_like(v, kinds) for v in values)

    def profile(frame, event, arg):
        if event == "call":
            name = qualname(frame)
            if name is None:
                return
            if (name.startswith("optics.trace:") and calls and calls[-1].split(":")[0] in RENDER_SIDE
                    or calls and calls[-1].startswith("blender.") and name.startswith("optics.trace:")):
                entries["trace"] += 1
            calls.append(name)
            if on_scene(frame) or name.endswith(":render_exposures"):
                caller = stack[-1] if stack else "<start>"
                edges.setdefault((caller, name), None)
                stack.append(name)
            else:
                stack.append(stack[-1] if stack else "<start>")  # not on the path: calls below it belong to the caller
        elif event == "return":
            name = qualname(frame)
            if name is None or not stack:
                return
            calls.pop()
            if isinstance(arg, kinds[0]) and not on_scene(frame):  # made the scene (a loader)
                caller = stack[-2] if len(stack) > 1 else "<start>"
                edges.setdefault((caller, name), None)
            stack.pop()

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "small.toml"
        path.write_text('title = "scene path"\n' + small_scenes.PLATE + "[render]\nsamples = 64\n")
        sys.setprofile(profile)
        try:
            render.render_exposures(path, Path(tmp) / "out")
        finally:
            sys.setprofile(None)
    stops, climbs, modules, walk = _walk(edges)
    if args.show:
        print("\n".join(walk))
    print(f"{stops} stops in {len(modules)} modules, {climbs} climbs back up; "
          f"the render's side called the trace {entries['trace']} times")
    return 0


RENDER_SIDE = ("optics.render_plan", "optics.geometry", "geometry")


def _is_attribute(cls: type, code) -> bool:
    """Whether ``code`` is the getter of a plain property of ``cls`` (an attribute such as
    ``scene.image_distance_mm``; a cached property is a computation, and a step)."""
    return any(isinstance(value, property) and value.fget.__code__ is code
               for klass in cls.__mro__ for value in vars(klass).values())


def _scene_classes() -> tuple[type, ...]:
    """The scene's classes: the scene, its camera and render settings, its parts, the render plan."""
    import importlib

    found = []  # the scene's class first
    for module, names in (("prismlab.scene.model", ("Scene", "Camera", "Render")),
                          ("prismlab.spec", ("Scene", "Camera", "Render", "Plate", "Collimators", "Prism")),
                          ("prismlab.scene.parts", ("Part",)),
                          ("prismlab.optics.render_plan", ("RenderPlan", "ExposurePlan"))):
        try:
            mod = importlib.import_module(module)
        except ImportError:
            continue
        found += [getattr(mod, n) for n in names if hasattr(mod, n)]
    return tuple(found)


def _walk(edges) -> tuple[int, int, set[str], list[str]]:
    """Depth first over the distinct call edges from render_exposures: (stops, climbs, modules, lines)."""
    children: dict[str, list[str]] = {}
    for caller, callee in edges:
        children.setdefault(caller, []).append(callee)
    root = next(callee for caller, callee in edges if callee.endswith(":render_exposures"))
    stops = climbs = 0
    modules = {root.split(":")[0]}
    lines = [root]
    seen = set()

    def visit(fn: str, depth: int) -> bool:
        """Walk below ``fn``; whether the path left its module."""
        nonlocal stops, climbs
        module = fn.split(":")[0]
        left = False
        for child in children.get(fn, []):
            if (fn, child) in seen:
                continue
            seen.add((fn, child))
            other = child.split(":")[0]
            if other != module:
                if left:
                    climbs += 1
                stops += 1
                modules.add(other)
                lines.append("  " * depth + f"-> {child}")
                visit(child, depth + 1)
                left = True
            else:
                left = visit(child, depth + 1) or left
        return left

    visit(root, 1)
    return stops, climbs, modules, lines


if __name__ == "__main__":
    sys.exit(main())
