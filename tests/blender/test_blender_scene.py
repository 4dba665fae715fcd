"""The Blender scene built headlessly, checked against the spec: holes, prism, camera, settings."""
from __future__ import annotations

import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")  # collected without Blender too: -m "not blender" then deselects it by its marker
import bmesh  # noqa: E402  (bpy first: it makes bmesh and mathutils importable)
from bpy_extras.object_utils import world_to_camera_view  # noqa: E402
from mathutils import Vector  # noqa: E402

import small_scenes
from prismlab.blender import settings
from prismlab.scene import frames
from prismlab.optics import checks, hole_plate
from prismlab.blender import compat
from prismlab.blender import scene as builder
from prismlab.optics import derived, trace
from prismlab.scene import errors, model, reader

pytestmark = pytest.mark.blender

PLATE_SCENE = 'title = "small plate"\n' + small_scenes.PLATE.replace(
    "keep_every", "thickness_mm = {thickness}\nkeep_every").replace("{ III = 3 }", "{{ III = 3 }}")

COLLIMATOR_SCENE = """
[camera]
focal_length_mm = 50.0
sensor_mm = 24.0
resolution_px = [240, 240]
[collimators]
angles_deg = [0, 5, 10]
diameter_arcmin = 60.0
semidiagonals = ["I", "IV"]
"""

MM = builder.MM


def _scene(text: str) -> model.Scene:
    import tomllib

    scene = reader.from_dict(tomllib.loads(text), "test")
    checks.check_scene(scene)
    return scene


@pytest.fixture(scope="module")
def plate_scene():
    return _scene(PLATE_SCENE.format(thickness=0.0))


def _hole_loops(obj) -> list[np.ndarray]:
    """Vertex loops (m) of the plate's inner boundaries, from the mesh alone."""
    bm = bmesh.new()
    bm.from_mesh(obj.data)
    boundary = [e for e in bm.edges if len(e.link_faces) == 1]
    neighbours: dict[int, list[int]] = {}
    for e in boundary:
        a, b = (v.index for v in e.verts)
        neighbours.setdefault(a, []).append(b)
        neighbours.setdefault(b, []).append(a)
    coords = np.array([tuple(v.co) for v in bm.verts])
    bm.free()
    loops, seen = [], set()
    for start in neighbours:
        if start in seen:
            continue
        loop, prev, cur = [start], None, start
        seen.add(start)
        while True:
            nxt = next(n for n in neighbours[cur] if n != prev)
            if nxt == start:
                break
            loop.append(nxt)
            seen.add(nxt)
            prev, cur = cur, nxt
        loops.append(coords[loop])
    outer = max(loops, key=lambda pts: np.ptp(pts[:, 0]))
    return [pts for pts in loops if pts is not outer]


def test_plate_holes_are_circles_at_the_spec_positions(fresh_blender, plate_scene):
    built = builder.build(plate_scene, "before", fresh_blender)
    loops = _hole_loops(built.plate)
    targets = plate_scene.targets()
    assert len(loops) == len(targets) == 1 + 3 + 3 + 1 + 3  # III keeps only hole 3
    n = built.hole_segments
    r = plate_scene.plate.hole_diameter_mm / 2
    centres = []
    for pts in loops:
        assert len(pts) == n and n % 4 == 0
        centre = pts.mean(axis=0) / MM
        radii = np.hypot(*(pts[:, :2] / MM - centre[:2]).T)
        # vertices on the minimax radius 2r / (1 + cos(pi/N)): edges' midpoints fall as far inside
        assert np.allclose(radii, 2 * r / (1 + math.cos(math.pi / n)), atol=1e-5)
        assert np.allclose(pts[:, 2] / MM, -plate_scene.object_distance_mm, atol=1e-5)
        centres.append(centre)
    for t in targets:
        nearest = min(np.linalg.norm(np.array(c) - t.position_mm) for c in centres)
        assert nearest < 1e-5, t.label
    # the polygon departs from the circle by less than 0.001 px in the image (largest stretch at the edge)
    beta = max(math.radians(t.beta_deg) for t in targets)
    r_px = r * plate_scene.image_distance_mm / (plate_scene.object_distance_mm * plate_scene.camera.pixel_pitch_mm)
    assert r_px / math.cos(beta) ** 2 * math.tan(math.pi / (2 * n)) ** 2 <= hole_plate.HOLE_OUTLINE_TOLERANCE_PX


def test_plate_faces_the_camera_and_covers_the_frame(fresh_blender, plate_scene):
    built = builder.build(plate_scene, "after", fresh_blender)
    mesh = built.plate.data
    normals = np.array([tuple(p.normal) for p in mesh.polygons])
    assert np.all(normals[:, 2] > 0.999999)
    half = hole_plate.plate_half_size_mm(plate_scene)
    w, h = plate_scene.camera.resolution_px
    # the frame's corner rays in the tipped, prism-deviated exposure land well inside the plate
    for x, y in ((-0.5, -0.5), (w - 0.5, -0.5), (-0.5, h - 0.5), (w - 0.5, h - 0.5)):
        xs, ys = frames.px_to_sensor_mm(plate_scene, x, y)
        origin, d = trace._forward(plate_scene, "after", np.array([[xs, ys]]))
        hit = trace.PlaneZ(-plate_scene.object_distance_mm).land(origin, d)[0]
        assert max(abs(hit)) < 0.8 * half
    light = built.backlight.matrix_world @ built.backlight.data.vertices[0].co
    assert light.z < -plate_scene.object_distance_mm * MM
    assert abs(light.x) > half * MM


def test_thick_plate_has_back_sheet_and_hole_walls(fresh_blender):
    thick = _scene(PLATE_SCENE.format(thickness=0.5))
    built = builder.build(thick, "before", fresh_blender)
    z = np.array([v.co.z for v in built.plate.data.vertices]) / MM
    u = thick.object_distance_mm
    assert set(np.round(z, 4)) == {round(-u, 4), round(-u - 0.5, 4)}
    bm = bmesh.new()
    bm.from_mesh(built.plate.data)
    assert all(len(e.link_faces) == 2 for e in bm.edges)  # closed: no light leaks round an edge
    bm.free()


def test_prism_apex_azimuth_and_faces_from_the_mesh(fresh_blender, plate_scene):
    built = builder.build(plate_scene, "after", fresh_blender)
    prism = plate_scene.prism
    mesh = built.prism.data
    faces = [p for p in mesh.polygons if p.material_index == 0]
    assert len(faces) == 2
    front, back = sorted(faces, key=lambda p: -p.center.z)
    n1, n2 = np.array(front.normal), np.array(back.normal)
    assert n1 == pytest.approx([0, 0, 1], abs=1e-7)
    apex = math.degrees(math.acos(-float(n1 @ n2)))
    assert apex == pytest.approx(prism.apex_deg, abs=1e-4)
    # the outward normal of the second face leans away from the base: -(b tan a, 1)
    assert math.degrees(math.atan2(-n2[1], -n2[0])) % 360 == pytest.approx(prism.base_azimuth_deg, abs=1e-3)
    z_front = np.array([mesh.vertices[i].co.z for i in front.vertices]) / MM
    assert z_front == pytest.approx(-prism.distance_mm, abs=1e-5)
    xy = np.array([tuple(mesh.vertices[i].co)[:2] for i in back.vertices]) / MM
    z_back = np.array([mesh.vertices[i].co.z for i in back.vertices]) / MM
    assert z_back == pytest.approx(prism.second_face_z(xy[:, 0], xy[:, 1]), abs=1e-5)
    assert np.hypot(*xy.T) == pytest.approx(derived.prism_aperture_radius_mm(plate_scene), rel=1e-6)
    middle = (np.array(front.center) + np.array(back.center)) / 2
    for p in mesh.polygons:  # every normal outward: away from the prism's middle
        assert (np.array(p.center) - middle) @ np.array(p.normal) > 0
    mat = mesh.materials[0]
    node = next(n for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeBsdfRefraction")
    assert node.inputs["IOR"].default_value == pytest.approx(prism.refractive_index, rel=1e-7)
    assert node.inputs["Roughness"].default_value == 0.0


def test_prism_tips_with_the_camera(fresh_blender, plate_scene):
    built = builder.build(plate_scene, "after", fresh_blender)
    rot = np.array(built.camera.matrix_world.to_3x3())
    assert rot == pytest.approx(trace.camera_rotation(plate_scene, "after"), abs=1e-7)
    assert built.prism.parent is built.camera
    fresh_blender.view_layers[0].update()
    assert np.array(built.prism.matrix_world) == pytest.approx(np.array(built.camera.matrix_world), abs=1e-7)


def test_before_exposure_has_no_prism_and_no_tipping(fresh_blender, plate_scene):
    built = builder.build(plate_scene, "before", fresh_blender)
    assert built.prism is None
    assert np.array(built.camera.matrix_world) == pytest.approx(np.eye(4), abs=1e-12)


def test_camera_intrinsics_project_holes_onto_the_trace_truth(fresh_blender, plate_scene):
    built = builder.build(plate_scene, "before", fresh_blender)
    cam = built.camera.data
    w, h = plate_scene.camera.resolution_px
    assert cam.lens == pytest.approx(plate_scene.image_distance_mm, rel=1e-7)
    assert cam.sensor_width == pytest.approx(plate_scene.camera.sensor_mm, rel=1e-7)
    assert cam.sensor_fit == "HORIZONTAL" and cam.type == "PERSP"
    assert (fresh_blender.render.resolution_x, fresh_blender.render.resolution_y, fresh_blender.render.resolution_percentage) == (w, h, 100)
    fx = cam.lens / cam.sensor_width * w
    assert fx == pytest.approx(plate_scene.camera_matrix[0][0], rel=1e-6)
    assert cam.clip_start < plate_scene.prism.distance_mm * MM
    assert cam.clip_end > plate_scene.object_distance_mm * MM * 1.2
    # Blender's normalised view coordinates (origin bottom-left of the frame) -> OpenCV pixels
    for t in plate_scene.targets():
        ndc = world_to_camera_view(fresh_blender, built.camera, Vector(t.position_mm) * MM)
        x, y = ndc.x * w - 0.5, (1.0 - ndc.y) * h - 0.5
        assert (x, y) == pytest.approx(trace.image_point_px(plate_scene, t, "before"), abs=2e-4)


def test_rebuilding_replaces_the_collection(fresh_blender, plate_scene):
    builder.build(plate_scene, "after", fresh_blender)
    counts = (len(bpy.data.objects), len(bpy.data.meshes), len(bpy.data.materials), len(bpy.data.cameras))
    builder.build(plate_scene, "after", fresh_blender)
    assert (len(bpy.data.objects), len(bpy.data.meshes), len(bpy.data.materials), len(bpy.data.cameras)) == counts
    assert [c.name for c in fresh_blender.collection.children] == [builder.COLLECTION]
    names = sorted(o.name for o in bpy.data.collections[builder.COLLECTION].objects)
    assert names == ["prismlab.backlight", "prismlab.camera", "prismlab.plate", "prismlab.prism"]


def test_cycles_settings_for_metrology(fresh_blender, plate_scene):
    builder.build(plate_scene, "after", fresh_blender)
    c, r = fresh_blender.cycles, fresh_blender.render
    assert r.engine == "CYCLES" and c.device == "CPU"
    assert (c.samples, c.seed, c.use_animated_seed) == (plate_scene.render.samples, plate_scene.render.seed, False)
    assert not c.use_adaptive_sampling and not c.use_denoising and not c.use_preview_denoising
    assert (c.pixel_filter_type, c.filter_width) == ("BOX", 1.0)
    assert c.sample_clamp_direct == 0 and c.sample_clamp_indirect == 0 and c.blur_glossy == 0
    assert c.transmission_bounces >= 2 and c.max_bounces >= 2
    assert fresh_blender.view_settings.view_transform == "Standard" and fresh_blender.view_settings.look == "None"
    assert (r.image_settings.file_format, r.image_settings.color_depth, r.image_settings.exr_codec) == (
        "OPEN_EXR", "32", "ZIP")
    background = next(n for n in fresh_blender.world.node_tree.nodes if n.bl_idname == "ShaderNodeBackground")
    assert background.inputs["Strength"].default_value == 0.0 and not background.inputs["Strength"].is_linked


def test_the_settings_table_is_what_blender_holds_and_what_scene_json_records(fresh_blender, plate_scene):
    built = builder.build(plate_scene, "after", fresh_blender)
    blocks = {"render": fresh_blender.render, "image_settings": fresh_blender.render.image_settings, "cycles": fresh_blender.cycles,
              "view_layer_cycles": fresh_blender.view_layers[0].cycles, "view_settings": fresh_blender.view_settings,
              "unit_settings": fresh_blender.unit_settings}
    present = {(block, name) for block, values in settings.SETTINGS.items() for name in values
               if compat.has_setting(block, blocks[block], name)}
    held = {(block, name): getattr(blocks[block], name) for block, name in present}
    assert held == {(block, name): value for block, values in settings.SETTINGS.items()
                    for name, value in values.items() if (block, name) in present}
    # only the entries compat names as newer may be missing, and only on an older Blender
    missing = {(b, n) for b, v in settings.SETTINGS.items() for n in v} - present
    assert missing <= set(compat.NEWER_SETTINGS)
    assert all(bpy.app.version < compat.NEWER_SETTINGS[key] for key in missing)
    record = settings.render_settings(plate_scene, built.hole_segments)
    c = fresh_blender.cycles
    assert (record["engine"], record["device"], record["pixel_filter"], record["filter_width_px"]) == (
        fresh_blender.render.engine, c.device, c.pixel_filter_type, c.filter_width)
    assert (record["sampling_pattern"], record["max_bounces"], record["diffuse_bounces"]) == (
        c.sampling_pattern, c.max_bounces, c.diffuse_bounces)
    assert (record["adaptive_sampling"], record["denoising"], record["view_transform"]) == (
        c.use_adaptive_sampling, c.use_denoising, fresh_blender.view_settings.view_transform)
    assert record["clamping"] is bool(c.sample_clamp_direct or c.sample_clamp_indirect) is False
    assert record["exr"] == "single-part scanline, channels R G B float32, ZIP (lossless)"


def test_collimator_world_has_one_cone_per_target(fresh_blender):
    scene = _scene(COLLIMATOR_SCENE)
    built = builder.build(scene, "after", fresh_blender)
    assert built.plate is None and built.backlight is None and built.prism is None
    nodes = fresh_blender.world.node_tree.nodes
    cones = [n for n in nodes if n.bl_idname == "ShaderNodeVectorMath" and n.operation == "DISTANCE"]
    assert len(cones) == len(scene.targets()) == 5
    directions = sorted(tuple(n.inputs[1].default_value) for n in cones)
    # float32 node values: 1e-7 rad is 1e-4 px at this camera's 2e-3 rad per pixel
    assert np.array(directions) == pytest.approx(np.array(sorted(t.direction for t in scene.targets())), abs=1e-7)
    chord = [n.inputs[1].default_value for n in nodes if n.bl_idname == "ShaderNodeMath" and n.operation == "LESS_THAN"]
    rho = math.radians(60.0 / 60.0) / 2
    assert chord == pytest.approx([2 * math.sin(rho / 2)] * 5, rel=1e-6)


def test_build_refuses_an_unknown_exposure(fresh_blender, plate_scene):
    with pytest.raises(ValueError, match="exposure"):
        builder.build(plate_scene, "during", fresh_blender)


def test_hole_too_close_to_the_pitch_is_refused(fresh_blender):
    import tomllib

    data = tomllib.loads(PLATE_SCENE.format(thickness=0.0))
    data["plate"]["hole_diameter_mm"] = 3.99999
    data["render"] = {"hole_segments": 16}
    scene = reader.from_dict(data, "test")
    with pytest.raises(errors.SpecError, match="plate.hole_diameter_mm"):
        builder.build(scene, "before", fresh_blender)
