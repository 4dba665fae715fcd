"""Parts compose in Blender: the tests' toy optic (``toy_parts.FlatPlate``) gets a builder registered from here
and renders; the rendered hole images sit where the exact trace through it puts them, not where they would
be without it."""
from __future__ import annotations

import json

import numpy as np
import OpenEXR
import pytest

pytestmark = pytest.mark.blender
bpy = pytest.importorskip("bpy")

import toy_parts  # noqa: E402  (after bpy: the builders import it)
from prismlab.blender import builders, render  # noqa: E402
from prismlab.blender.builders.base import Builder, material, mesh_object, triangle_seams_mm  # noqa: E402
from prismlab.optics import trace  # noqa: E402


class FlatPlateBuilder(Builder):
    """Refraction BSDF on both faces, black on the side, parented to the camera."""

    def objects(self, part, scene, ctx, index=None):
        glass = material("toy_glass", "refraction", IOR=part.refractive_index)
        verts, faces, materials = part.mesh(ctx.plan.apertures_mm[index])
        obj = mesh_object(ctx.collection, "toy_flat_plate", verts, faces, [glass, ctx.black], materials)
        obj.parent = ctx.camera
        ctx.objects[f"optic.{index}"] = obj

    def seams_mm(self, part, obj):
        return triangle_seams_mm(obj, {0: 0, 1: 1})


def test_a_toy_optic_renders_where_the_exact_trace_puts_its_images(tmp_path):
    path = tmp_path / "toy.toml"
    path.write_text(toy_parts.SCENE + "[render]\nsamples = 16\n")
    with toy_parts.registered():
        builders.register(toy_parts.KIND, FlatPlateBuilder())
        try:
            out = render.render_exposures(path, tmp_path / "out")
            scene, _ = _scene_of(out)
        finally:
            builders.unregister(toy_parts.KIND)
        record = json.loads((out / "scene.json").read_text())
        assert record["scene"]["optics"][0]["kind"] == toy_parts.KIND
        truth = {t.target.label: t for t in trace.truth(scene)}
        after = np.asarray(OpenEXR.File(str(out / "after.exr"), separate_channels=True).channels()["R"].pixels)
        to_after, to_before = [], []
        for target in scene.targets():
            exact = truth[target.label]
            measured = _centroid(after, exact.centroid_after)
            to_after.append(np.hypot(*np.subtract(measured, exact.centroid_after)))
            to_before.append(np.hypot(*np.subtract(measured, exact.centroid_before)))
    # 16 samples of ~8 px holes: every pixel centroid within 0.05 px of the exact image through the plate, and
    # every off-axis one more than 0.3 px from where it would be without the plate
    assert max(to_after) < 0.05 and min(to_before[1:]) > 0.3, (to_after, to_before)


def _scene_of(out):
    from prismlab.render_folder import read_scene_record

    return read_scene_record(out / "scene.json")


def _centroid(image: np.ndarray, near: tuple[float, float], half: int = 8) -> tuple[float, float]:
    """Intensity centroid (OpenCV px) of ``image`` in the square of ``2 half + 1`` px about ``near``."""
    cx, cy = int(round(near[0])), int(round(near[1]))
    patch = image[cy - half:cy + half + 1, cx - half:cx + half + 1].astype(float)
    ys, xs = np.mgrid[cy - half:cy + half + 1, cx - half:cx + half + 1]
    return float((patch * xs).sum() / patch.sum()), float((patch * ys).sum() / patch.sum())
