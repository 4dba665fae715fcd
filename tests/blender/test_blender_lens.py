"""The lens element built in Blender through its builder (``BUILDERS["lens"]``): placement, smooth glass whose
vertex normals are the sphere's, and a render whose images sit where the exact trace through it puts them."""
from __future__ import annotations

import json

import numpy as np
import OpenEXR
import pytest

bpy = pytest.importorskip("bpy")

from prismlab.blender import builders, render  # noqa: E402
from prismlab.blender.builders.base import MM, black, material  # noqa: E402
from prismlab.blender.builders.lens import build_lens  # noqa: E402
from prismlab.optics import lens as L  # noqa: E402
from prismlab.optics import lens_mesh as M  # noqa: E402
from prismlab.optics import sphere as S  # noqa: E402
from prismlab.optics import trace  # noqa: E402

from small_scenes import CAMERA_AND_HOLES  # noqa: E402

pytestmark = pytest.mark.blender

SCENE = '\ntitle = "a 5 D element decentred 1 mm before a 50 mm lens"' + CAMERA_AND_HOLES + """[[optics]]
kind = "lens"
front_radius_mm = 200.0
back_radius_mm = -200.0
thickness_mm = 5.0
refractive_index = 1.5
clear_aperture_mm = 20.0
distance_mm = 10.0
decentre_x_mm = 1.0
mesh_rings = 24
mesh_segments = 180
[render]
samples = 16
"""


def test_lens_objects_normals_and_placement(fresh_blender):
    el = L.Lens(1000.0, -1000.0, 5.0, 1.5, 50.0, 5.0, -0.3, 0.2, 0.6, 45.0)
    coll = bpy.data.collections.new("prismlab")
    fresh_blender.collection.children.link(coll)
    camera = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
    coll.objects.link(camera)
    density = M.MeshDensity(40, 360)
    glass = material("lens_glass", "refraction", IOR=1.5)
    objects, seconds = build_lens(coll, el, camera, glass, black(), density)
    assert [o.parent for o in objects] == [camera] * 3 and seconds > 0
    bpy.context.view_layer.update()
    for surface, obj in enumerate(objects[:2]):
        mesh = obj.data
        assert mesh.normals_domain == "POINT"  # smooth: Cycles interpolates the vertex normals
        assert len(mesh.polygons) == density.triangles_per_cap
        co = np.zeros(len(mesh.vertices) * 3, np.float32)
        mesh.vertices.foreach_get("co", co)
        nrm = np.zeros_like(co)
        mesh.vertices.foreach_get("normal", nrm)
        co, nrm = co.reshape(-1, 3).astype(float) / MM, nrm.reshape(-1, 3).astype(float)
        zv, c = el.vertices()[surface]
        exact = S.sphere_normal(co, c)
        # glass normals point out of the element: the back cap toward +z, the front cap toward -z
        assert np.sign(nrm[0, 2]) == (1.0 if surface == 0 else -1.0)
        inner = slice(0, 1 + (density.rings - 1) * density.segments)
        sine = np.linalg.norm(np.cross(nrm, exact), axis=1)[inner]
        assert sine.max() < 1e-6  # float32: the angle-weighted normals are the sphere's to < 1e-6 rad
        # the vertex in the camera frame: the element's centre plus its turned axis
        world = np.array(obj.matrix_world)
        vertex = world[:3, 3] / MM
        np.testing.assert_allclose(vertex, el.centre_mm + el.rotation @ np.array([0.0, 0.0, zv]), atol=1e-6)
        np.testing.assert_allclose(world[:3, :3], el.rotation, atol=1e-7)


def test_a_plate_renders_through_the_element_where_its_exact_trace_puts_the_holes(tmp_path):
    """Built by the builders' table from ``[[optics]] kind = "lens"``; 16 samples of ~8 px holes: every centroid
    within 0.05 px of the exact image through the element, the decentred element's prism moving each by > 1 px."""
    assert isinstance(builders.builder("lens"), builders.lens.LensBuilder)
    path = tmp_path / "lens.toml"
    path.write_text(SCENE)
    out = render.render_exposures(path, tmp_path / "out")
    record = json.loads((out / "scene.json").read_text())
    assert record["scene"]["optics"][0]["kind"] == "lens"
    mesh = record["derived"]["optics"][0]
    assert (mesh["mesh_rings"], mesh["mesh_segments"]) == (24, 180)
    from prismlab.render_folder import read_scene_record

    scene, _ = read_scene_record(out / "scene.json")
    after = np.asarray(OpenEXR.File(str(out / "after.exr"), separate_channels=True).channels()["R"].pixels)
    to_after, to_before = [], []
    for exact in trace.truth(scene):
        measured = _centroid(after, exact.centroid_after)
        to_after.append(np.hypot(*np.subtract(measured, exact.centroid_after)))
        to_before.append(np.hypot(*np.subtract(measured, exact.centroid_before)))
    assert max(to_after) < 0.05 and min(to_before) > 1.0, (to_after, to_before)


def _centroid(image: np.ndarray, near: tuple[float, float], half: int = 8) -> tuple[float, float]:
    """Intensity centroid (OpenCV px) of ``image`` in the square of ``2 half + 1`` px about ``near``."""
    cx, cy = int(round(near[0])), int(round(near[1]))
    patch = image[cy - half:cy + half + 1, cx - half:cx + half + 1].astype(float)
    ys, xs = np.mgrid[cy - half:cy + half + 1, cx - half:cx + half + 1]
    return float((patch * xs).sum() / patch.sum()), float((patch * ys).sum() / patch.sum())
