"""The lens element built in Blender: placement, closed glass, and vertex normals that are the sphere's."""
from __future__ import annotations

import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from prismlab.blender import scene as builder  # noqa: E402
from prismlab.blender.builders.lens import build_lens  # noqa: E402
from prismlab.optics import lens as L  # noqa: E402

pytestmark = pytest.mark.blender


def test_lens_objects_normals_and_placement(fresh_blender):
    el = L.Lens(1000.0, -1000.0, 5.0, 1.5, 50.0, 5.0, -0.3, 0.2, 0.6, 45.0)
    coll = bpy.data.collections.new("prismlab")
    fresh_blender.collection.children.link(coll)
    camera = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
    coll.objects.link(camera)
    density = L.MeshDensity(40, 360)
    glass = builder._material("lens_glass", "refraction", IOR=1.5)
    objects, seconds = build_lens(coll, el, camera, glass, builder._black(), density)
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
        co, nrm = co.reshape(-1, 3).astype(float) / builder.MM, nrm.reshape(-1, 3).astype(float)
        zv, c = el.surfaces()[surface]
        exact = L.sphere_normal(co, c)
        # glass normals point out of the element: the back cap toward +z, the front cap toward -z
        assert np.sign(nrm[0, 2]) == (1.0 if surface == 0 else -1.0)
        inner = slice(0, 1 + (density.rings - 1) * density.segments)
        sine = np.linalg.norm(np.cross(nrm, exact), axis=1)[inner]
        assert sine.max() < 1e-6  # float32: the angle-weighted normals are the sphere's to < 1e-6 rad
        # the vertex in the camera frame: the element's centre plus its turned axis
        world = np.array(obj.matrix_world)
        vertex = world[:3, 3] / builder.MM
        np.testing.assert_allclose(vertex, el.centre_mm + el.rotation @ np.array([0.0, 0.0, zv]), atol=1e-6)
        np.testing.assert_allclose(world[:3, :3], el.rotation, atol=1e-7)
