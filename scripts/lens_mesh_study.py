"""The lens element's mesh against its exact trace: renders at several mesh densities (docs/model.md).

    .venv/bin/python scripts/lens_mesh_study.py [--out DIR] [--resolution N] [--samples N]
                                                [--densities 4x32,25x180,50x360,100x720] [--plate]

For each density (rings x segments) ``decentered_lens`` is rendered (region
rendering, N x N px, the sensor keeps its 240 mm) and measured by the fit
method; the after exposure (through the element) is compared with the exact
trace, beside the before exposure (no element), the mesh model's largest
predicted image error (``optics.lens_mesh.mesh_error_rad`` on every target's image
rays) and what is left of the render's error once the model's predicted
shift of each target is taken off.  ``--plate`` adds the 49-target plate of
fig6 with the element in place of the prism, at the automatic density.  Prints
a Markdown table with the load average beside the times.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "addon"))

from prismlab.optics import lens_mesh as M  # noqa: E402
from prismlab.optics import sphere as S  # noqa: E402
from prismlab.optics import trace  # noqa: E402
from prismlab.outputs.atomic import write_text  # noqa: E402
from prismlab.report.photos import photograph  # noqa: E402
from prismlab.scene import frames  # noqa: E402
from prismlab.scene.presets import preset_path  # noqa: E402
from prismlab.scene.reader import dumps_toml, from_dict, load  # noqa: E402


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"{one:.1f} {five:.1f} {fifteen:.1f}"


def _predicted_px(scene, density) -> tuple[np.ndarray, float]:
    """The mesh model's shift of every target's after image (px, OpenCV) and its largest error over the outlines."""
    element = scene.part("lens")
    points = np.array(trace.image_points_px(scene, scene.targets(), "after"))
    outlines = trace.image_outlines_px(scene, scene.targets(), "after", 32)
    rays = []
    for px in (points, *outlines):
        sx, sy = frames.px_to_sensor_mm(scene, px[:, 0], px[:, 1])
        d = np.column_stack([sx, sy, np.full(len(sx), -scene.image_distance_mm)])
        rays.append(d / np.linalg.norm(d, axis=1, keepdims=True))
    worst = float(np.max(M.mesh_error_rad(element, density, np.vstack(rays[1:]), trace.refract))) * scene.focal_length_px
    d = rays[0]
    o = np.zeros_like(d)
    exact = S.trace_element(element, o, d, trace.refract)[2]
    meshed = S.trace_element(element, o, d, trace.refract, M.MeshModel(element, density).step)[2]
    shift_mm = -scene.image_distance_mm * (meshed[:, :2] / -meshed[:, 2:3] - exact[:, :2] / -exact[:, 2:3])
    return np.column_stack([shift_mm[:, 0], -shift_mm[:, 1]]) / scene.camera.pixel_pitch_mm, worst


def _build_seconds(scene, density) -> float:
    import bpy

    from prismlab.blender.builders.base import black, material
    from prismlab.blender.builders.lens import build_lens

    bpy.ops.wm.read_factory_settings(use_empty=True)
    coll = bpy.data.collections.new("study")
    bpy.context.scene.collection.children.link(coll)
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    coll.objects.link(camera)
    element = scene.part("lens")
    glass = material("lens_glass", "refraction", IOR=element.refractive_index)
    return build_lens(coll, element, camera, glass, black(), density)[1]


def _row(name: str, path: Path, out: Path, samples: int, resolution: int, density, method: str) -> str:
    start = time.perf_counter()
    result = photograph(path, out, True, samples, (resolution, resolution), pngs=False, method=method)
    wall = time.perf_counter() - start
    a = result.analysis
    scene = a.scene
    density = density or M.mesh_density(scene, scene.optics.index(scene.part("lens")))[0]
    shift, worst = _predicted_px(scene, density)
    by_label = {t.label: k for k, t in enumerate(scene.targets())}
    err = np.array([np.subtract(m.after, m.true_after) for m in a.targets if m.after is not None])
    model = np.array([shift[by_label[m.target.label]] for m in a.targets if m.after is not None])
    left = float(np.sqrt(np.mean(np.sum((err - model) ** 2, axis=1))))
    build = _build_seconds(scene, density)
    b, af = a.error("before"), a.error("after")
    return (f"| {name} | {density.rings} x {density.segments} | {2 * density.triangles_per_cap} | {build:.2f} | "
            f"{worst:.5f} | {b.rms_px:.5f} / {b.worst_px:.5f} | {af.rms_px:.5f} / {af.worst_px:.5f} | {left:.5f} | "
            f"{wall:.0f} | {_load()} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("renders/lens_mesh_study"))
    parser.add_argument("--resolution", type=int, default=4800)
    parser.add_argument("--samples", type=int, default=512)
    parser.add_argument("--densities", default="4x32,25x180,50x360,100x720")
    parser.add_argument("--plate", action="store_true")
    args = parser.parse_args(argv)
    lines = ["| scene | mesh | triangles | build s | model worst px | before RMS / worst px | after RMS / worst px "
             "| after less the model, RMS px | render + measure s (wall) | load |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    base = load(preset_path("decentered_lens")).to_dict()
    for item in args.densities.split(","):
        rings, segments = map(int, item.split("x"))
        data = {k: dict(v) if isinstance(v, dict) else v for k, v in base.items()}
        data["optics"] = [dict(base["optics"][0], mesh_rings=rings, mesh_segments=segments)]
        path = args.out / "scenes" / f"decentered_lens_{rings}x{segments}.toml"
        write_text(path, dumps_toml(from_dict(data, str(path))))
        lines.append(_row("decentered_lens", path, args.out / f"mesh_{rings}x{segments}", args.samples,
                          args.resolution, M.MeshDensity(rings, segments), "fit"))
        print(lines[-1], flush=True)
    if args.plate:
        data = load(preset_path("fig6")).to_dict()
        del data["prism"], data["paper"]
        data["optics"] = [dict(base["optics"][0])]
        data["title"] = "fig6's 49-target plate behind the decentred element"
        path = args.out / "scenes" / "plate_lens.toml"
        write_text(path, dumps_toml(from_dict(data, str(path))))
        lines.append(_row("fig6 plate", path, args.out / "plate", 256, 2000, None, "centroid"))
    text = "\n".join(lines) + "\n"
    write_text(args.out / "lens_mesh_study.md", text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
