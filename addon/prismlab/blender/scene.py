"""Build a validated scene as Blender objects and Cycles settings for one exposure.

Scale: 1 Blender unit = 1 m (scene mm x 0.001).  The Blender camera sits at
the origin, so its local frame (looking down -Z, +Y up, +X right) is the scene
frame of ``prismlab.spec``.  Everything goes into the collection ``prismlab``;
building again replaces it.

* Plate (``[plate]``): an opaque black mesh, square in X-Y, front face at
  Z = -u (back face at Z = -u - T when it has a thickness T), with real
  polygonal holes.  The mesh is a grid of square cells of side ``pitch_mm``
  aligned with the diagonals, so every hole sits at the centre of its own cell
  and shares the cell's corners with its neighbours (no T-junctions, no cracks);
  a blanked hole is a plain cell.  Each hole is a regular N-gon whose vertices
  lie at the minimax radius 2r / (1 + cos(pi/N)), so the outline departs from
  the true circle by at most r tan^2(pi/2N) on either side.  A uniform emitter
  (the backlight) larger than the plate sits behind it.
* Collimators (``[collimators]``): targets truly at infinity.  The World
  shader emits only for ray directions D within the angular radius rho of a
  target direction t, tested as |D - t| < 2 sin(rho/2) (a chord, well
  conditioned in float32 where a dot product near 1 is not).
* The prism (``after`` exposure only): a cylinder of the trace's aperture radius
  about the camera axis, cut by the two faces of ``prismlab.optics.trace``;
  Refraction BSDF (Glass BSDF with ``fresnel = true``); parented to the camera,
  so it tips with it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import bpy
import numpy as np
from mathutils import Matrix, Vector

from ..optics import trace
from ..spec import Scene, SpecError
from . import compat

COLLECTION = "prismlab"
MM = 1e-3  # Blender units (m) per scene mm
# Largest departure of a hole's polygon from its circle in the image, px.
HOLE_OUTLINE_TOLERANCE_PX = 0.001
PRISM_SEGMENTS = 256
MAX_BOUNCES = 8
SAMPLING_PATTERN = "TABULATED_SOBOL"


@dataclass(frozen=True)
class Built:
    """The objects of one built exposure."""

    camera: bpy.types.Object
    plate: bpy.types.Object | None
    backlight: bpy.types.Object | None
    prism: bpy.types.Object | None
    world: bpy.types.World
    hole_segments: int


# --------------------------------------------------------------------------- geometry (mm)


def hole_segments(scene: Scene) -> int:
    """Polygon segments N of each hole: ``render.hole_segments``, or the fewest (a multiple of 4)
    keeping the outline within HOLE_OUTLINE_TOLERANCE_PX of the circle in the image.

    Departure of the minimax N-gon: r tan^2(pi/2N), r the hole image's radius in
    pixels.  A pinhole images the plate (parallel to the sensor) without
    stretch, r = (d/2)(v/u)/p; the prism and the tipping stretch an image, and
    r is taken 1/cos^2(beta_max) larger to cover that (fig6's largest stretch
    through the 5-dioptre prism is 1.25, the margin 1.72).
    """
    if scene.render.hole_segments:
        return scene.render.hole_segments
    plate = scene.plate
    beta_max = max(math.radians(t.beta_deg) for t in scene.targets())
    r_px = (plate.hole_diameter_mm / 2.0) * scene.image_distance_mm / (
        scene.object_distance_mm * scene.camera.pixel_pitch_mm * math.cos(beta_max) ** 2
    )
    n = math.pi / (2.0 * math.atan(math.sqrt(HOLE_OUTLINE_TOLERANCE_PX / r_px)))
    return max(16, 4 * math.ceil(n / 4.0))


def _field_half_angle(scene: Scene) -> float:
    """Generous bound (rad) on the angle from the axis of any ray of the frame, in any exposure."""
    w, h = scene.camera.resolution_px
    half_diagonal = 0.5 * scene.camera.sensor_mm * math.hypot(1.0, h / w)
    angle = math.atan(half_diagonal / scene.image_distance_mm) + math.radians(scene.camera.tip_deg)
    if scene.prism is not None:
        angle += 2.0 * scene.prism.axial_deviation_rad
    return min(angle + math.radians(2.0), math.radians(85.0))


def plate_half_size_mm(scene: Scene) -> float:
    """Half side L of the square plate: covers the whole frame with margin."""
    plate = scene.plate
    diamond = math.sqrt(2.0) * (plate.holes_per_semidiagonal + 0.5) * plate.pitch_mm
    depth = scene.object_distance_mm + plate.thickness_mm
    return max(diamond + plate.pitch_mm, 1.5 * depth * math.tan(_field_half_angle(scene)))


def _oriented(face: list[int], xy: np.ndarray) -> list[int]:
    """``face`` wound counter-clockwise seen from +Z (its normal toward the camera)."""
    pts = xy[face]
    area = 0.5 * np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1])
    if abs(area) < 1e-12:
        raise ValueError("degenerate plate face")
    return face if area > 0 else face[::-1]


def plate_geometry(scene: Scene) -> tuple[np.ndarray, list[list[int]], list[np.ndarray]]:
    """The plate's front sheet in X-Y (mm): (vertices (V, 2), faces, hole rings as vertex-index arrays).

    Cells are squares of side p in the diagonal frame (s along IV, t along I):
    x = (s - t)/sqrt 2, y = (s + t)/sqrt 2.  Hole k of IV is cell (k, 0), of I
    cell (0, k), of III cell (-k, 0), of II cell (0, -k).
    """
    plate = scene.plate
    p = plate.pitch_mm
    n = plate.holes_per_semidiagonal
    segments = hole_segments(scene)
    r = plate.hole_diameter_mm / 2.0
    r_vertex = 2.0 * r / (1.0 + math.cos(math.pi / segments))
    if r_vertex >= 0.5 * p * (1.0 - 1e-6):
        raise SpecError(scene.source, "plate.hole_diameter_mm",
                        f"a hole of {plate.hole_diameter_mm:g} mm leaves no plate between holes {p:g} mm apart")
    st: list[tuple[float, float]] = []
    node: dict[tuple[int, int], int] = {}

    def grid(i: int, j: int) -> int:
        if (i, j) not in node:
            node[(i, j)] = len(st)
            st.append(((i - 0.5) * p, (j - 0.5) * p))
        return node[(i, j)]

    holes = set()
    for target in scene.targets():
        x, y, _ = target.position_mm
        holes.add((round((x + y) / math.sqrt(2.0) / p), round((y - x) / math.sqrt(2.0) / p)))
    faces: list[list[int]] = []
    rings: list[np.ndarray] = []
    quarter = segments // 4
    theta = 2.0 * math.pi * np.arange(segments) / segments
    for i in range(-n, n + 1):
        for j in range(-n, n + 1):
            corners = [grid(i + 1, j + 1), grid(i, j + 1), grid(i, j), grid(i + 1, j)]  # 45, 135, 225, 315 deg
            if (i, j) not in holes:
                faces.append([corners[2], corners[3], corners[0], corners[1]])
                continue
            first = len(st)
            st.extend(zip(i * p + r_vertex * np.cos(theta), j * p + r_vertex * np.sin(theta)))
            ring = np.arange(first, first + segments)
            rings.append(ring)
            for m in range(4):
                for k in range(m * quarter, (m + 1) * quarter):
                    faces.append([int(ring[k]), corners[m], int(ring[(k + 1) % segments])])
                faces.append([corners[m - 1], corners[m], int(ring[m * quarter])])
    big = plate_half_size_mm(scene)
    axis = [len(st) + q for q in range(4)]  # (L, 0), (0, L), (-L, 0), (0, -L) in X-Y
    outer = [len(st) + 4 + q for q in range(4)]  # (L, L), (-L, L), (-L, -L), (L, -L)
    xy = np.array(st).reshape(-1, 2) @ (np.array([[1.0, 1.0], [-1.0, 1.0]]) / math.sqrt(2.0))
    xy = np.vstack([xy, [[big, 0.0], [0.0, big], [-big, 0.0], [0.0, -big]],
                    [[big, big], [-big, big], [-big, -big], [big, -big]]])
    lo, hi = -n, n + 1
    sides = [  # the diamond's sides, each from one axis point of X-Y to the next, counter-clockwise
        [grid(hi, j) for j in range(lo, hi + 1)],
        [grid(i, hi) for i in range(hi, lo - 1, -1)],
        [grid(lo, j) for j in range(hi, lo - 1, -1)],
        [grid(i, lo) for i in range(lo, hi + 1)],
    ]
    for q, side in enumerate(sides):
        corner = outer[q]
        faces.append([corner, axis[q], side[0]])
        faces.extend([corner, a, b] for a, b in zip(side[:-1], side[1:]))
        faces.append([corner, side[-1], axis[(q + 1) % 4]])
    faces = [_oriented(f, xy) for f in faces]
    return xy, faces, rings


def plate_mesh(scene: Scene) -> tuple[np.ndarray, list[list[int]]]:
    """The plate as a mesh (mm): front sheet at Z = -u; with a thickness T also the back sheet
    at Z = -u - T, the hole walls and the rim."""
    xy, faces, rings = plate_geometry(scene)
    u = scene.object_distance_mm
    front = np.column_stack([xy, np.full(len(xy), -u)])
    thickness = scene.plate.thickness_mm
    if thickness == 0:
        return front, faces
    count = len(xy)
    back = np.column_stack([xy, np.full(count, -u - thickness)])
    out = faces + [[v + count for v in reversed(f)] for f in faces]
    rim = [count - 8 + q for q in (0, 4, 1, 5, 2, 6, 3, 7)]  # (L,0) (L,L) (0,L) (-L,L) ... counter-clockwise
    for loop in [*(list(map(int, ring)) for ring in rings), rim]:
        for a, b in zip(loop, loop[1:] + loop[:1]):
            out.append([a, b, b + count, a + count])
    return np.vstack([front, back]), out


def prism_mesh(scene: Scene) -> tuple[np.ndarray, list[list[int]], list[int]]:
    """The prism in the camera frame (mm): (vertices, faces, material index per face).

    First face Z = -d, second face Z = -(d + t) - (b . (X, Y)) tan(apex), both
    discs of the trace's aperture radius; every face normal points outward.
    Material 0 (glass) on the two faces, 1 (black) on the cylindrical side.
    """
    prism = scene.prism
    radius = trace.prism_aperture_radius_mm(scene)
    phi = 2.0 * math.pi * np.arange(PRISM_SEGMENTS) / PRISM_SEGMENTS
    x, y = radius * np.cos(phi), radius * np.sin(phi)
    front = np.column_stack([x, y, np.full(PRISM_SEGMENTS, -prism.distance_mm)])
    back = np.column_stack([x, y, trace.prism_second_face_z(prism, x, y)])
    m = PRISM_SEGMENTS
    faces = [list(range(m)), list(range(2 * m - 1, m - 1, -1))]
    faces += [[k, m + k, m + (k + 1) % m, (k + 1) % m] for k in range(m)]
    return np.vstack([front, back]), faces, [0, 0] + [1] * m


# --------------------------------------------------------------------------- bpy


def _clear_collection(bpy_scene: bpy.types.Scene) -> bpy.types.Collection:
    """An empty ``prismlab`` collection linked to the scene; the old one's objects and data removed."""
    old = bpy.data.collections.get(COLLECTION)
    if old is not None:
        for obj in list(old.all_objects):
            data = obj.data
            bpy.data.objects.remove(obj)
            if data is not None and data.users == 0:
                if isinstance(data, bpy.types.Mesh):
                    bpy.data.meshes.remove(data)
                elif isinstance(data, bpy.types.Camera):
                    bpy.data.cameras.remove(data)
        bpy.data.collections.remove(old)
    for mat in list(bpy.data.materials):
        if mat.name.startswith(COLLECTION + ".") and mat.users == 0:
            bpy.data.materials.remove(mat)
    coll = bpy.data.collections.new(COLLECTION)
    bpy_scene.collection.children.link(coll)
    return coll


def _material(name: str, kind: str, **inputs) -> bpy.types.Material:
    """A material of one shader node: 'emission', 'refraction' or 'glass'."""
    mat = bpy.data.materials.new(f"{COLLECTION}.{name}")
    mat.cycles.emission_sampling = "NONE"
    nodes = compat.node_tree(mat).nodes
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    shader = nodes.new({"emission": "ShaderNodeEmission", "refraction": "ShaderNodeBsdfRefraction",
                        "glass": "ShaderNodeBsdfGlass"}[kind])
    if kind != "emission":
        shader.distribution = "GGX"
        inputs.setdefault("Roughness", 0.0)
        inputs.setdefault("Color", (1.0, 1.0, 1.0, 1.0))
    for key, value in inputs.items():
        shader.inputs[key].default_value = value
    mat.node_tree.links.new(shader.outputs[0], out.inputs["Surface"])
    return mat


def _black() -> bpy.types.Material:
    """Opaque, black, non-reflecting: an emission of zero ends every path that meets it."""
    return _material("black", "emission", Color=(0.0, 0.0, 0.0, 1.0), Strength=0.0)


def _mesh_object(coll, name: str, verts_mm: np.ndarray, faces, materials, material_index=None):
    mesh = bpy.data.meshes.new(f"{COLLECTION}.{name}")
    mesh.from_pydata([tuple(v) for v in (np.asarray(verts_mm) * MM).tolist()], [], faces)
    mesh.shade_flat()
    for mat in materials:
        mesh.materials.append(mat)
    if material_index is not None:
        mesh.polygons.foreach_set("material_index", material_index)
    mesh.update()
    mesh.validate()
    obj = bpy.data.objects.new(f"{COLLECTION}.{name}", mesh)
    coll.objects.link(obj)
    return obj


def _camera(coll, scene: Scene, exposure: str) -> bpy.types.Object:
    cam = bpy.data.cameras.new(f"{COLLECTION}.camera")
    cam.type = "PERSP"
    cam.lens_unit = "MILLIMETERS"
    cam.lens = scene.image_distance_mm
    cam.sensor_fit = "HORIZONTAL"
    cam.sensor_width = scene.camera.sensor_mm
    cam.sensor_height = scene.camera.sensor_mm * scene.camera.height_px / scene.camera.width_px
    cam.shift_x = cam.shift_y = 0.0
    cam.dof.use_dof = False
    nearest = scene.prism.distance_mm if scene.prism is not None else scene.image_distance_mm
    cam.clip_start = min(1.0, nearest / 10.0) * MM
    far = scene.object_distance_mm or 0.0
    cam.clip_end = max(1.0, 4.0 * far * MM)
    obj = bpy.data.objects.new(f"{COLLECTION}.camera", cam)
    coll.objects.link(obj)
    tip = math.radians(scene.camera.tip_deg) if exposure == "after" else 0.0
    psi = math.radians(scene.camera.tip_azimuth_deg)
    obj.matrix_world = Matrix.Rotation(tip, 4, Vector((math.sin(psi), -math.cos(psi), 0.0)))
    return obj


def _world(scene: Scene) -> bpy.types.World:
    """Black, or (collimators) emitting ``backlight_strength`` only within each target's cone."""
    world = bpy.data.worlds.get(f"{COLLECTION}.world") or bpy.data.worlds.new(f"{COLLECTION}.world")
    world.cycles.sampling_method = "NONE"
    tree = compat.node_tree(world)
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputWorld")
    background = tree.nodes.new("ShaderNodeBackground")
    background.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    tree.links.new(background.outputs[0], out.inputs["Surface"])
    if scene.collimators is None:
        background.inputs["Strength"].default_value = 0.0
        return world
    rho = math.radians(scene.collimators.diameter_arcmin / 60.0) / 2.0
    chord = 2.0 * math.sin(rho / 2.0)
    coords = tree.nodes.new("ShaderNodeTexCoord")
    total = None
    for target in scene.targets():
        dist = tree.nodes.new("ShaderNodeVectorMath")
        dist.operation = "DISTANCE"
        tree.links.new(coords.outputs["Generated"], dist.inputs[0])
        dist.inputs[1].default_value = target.direction
        inside = tree.nodes.new("ShaderNodeMath")
        inside.operation = "LESS_THAN"
        tree.links.new(dist.outputs["Value"], inside.inputs[0])
        inside.inputs[1].default_value = chord
        if total is None:
            total = inside
        else:
            add = tree.nodes.new("ShaderNodeMath")
            add.operation = "ADD"
            tree.links.new(total.outputs[0], add.inputs[0])
            tree.links.new(inside.outputs[0], add.inputs[1])
            total = add
    scale = tree.nodes.new("ShaderNodeMath")
    scale.operation = "MULTIPLY"
    tree.links.new(total.outputs[0], scale.inputs[0])
    scale.inputs[1].default_value = scene.render.backlight_strength
    tree.links.new(scale.outputs[0], background.inputs["Strength"])
    return world


def configure_cycles(bpy_scene: bpy.types.Scene, scene: Scene) -> None:
    """Metrology settings: CPU, box filter of 1 px, fixed sample count and seed, no adaptive
    sampling, no denoiser, no clamping, no light-path filtering, linear 32-bit float EXR."""
    r = bpy_scene.render
    r.engine = "CYCLES"
    r.resolution_x, r.resolution_y = scene.camera.resolution_px
    r.resolution_percentage = 100
    r.pixel_aspect_x = r.pixel_aspect_y = 1.0
    r.use_border = False
    r.film_transparent = False
    r.use_motion_blur = False
    r.use_persistent_data = False
    r.use_compositing = False
    r.use_sequencer = False
    r.dither_intensity = 0.0
    r.threads_mode = "FIXED" if scene.render.threads else "AUTO"
    if scene.render.threads:
        r.threads = scene.render.threads
    for name in dir(r):
        if name.startswith("use_stamp"):
            setattr(r, name, False)
    r.use_file_extension = False
    img = r.image_settings
    img.file_format = "OPEN_EXR"
    img.color_mode = "RGB"
    img.color_depth = "32"
    img.exr_codec = "ZIP"
    img.use_preview = False
    c = bpy_scene.cycles
    c.device = "CPU"
    c.samples = scene.render.samples
    c.seed = scene.render.seed
    c.use_animated_seed = False
    c.sample_offset = 0
    c.use_sample_subset = False
    c.sampling_pattern = SAMPLING_PATTERN
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.use_preview_denoising = False
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    c.use_light_tree = False
    c.use_guiding = False
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.blur_glossy = 0.0
    c.caustics_reflective = True
    c.caustics_refractive = True
    c.max_bounces = MAX_BOUNCES
    c.transmission_bounces = MAX_BOUNCES
    c.glossy_bounces = MAX_BOUNCES
    c.transparent_max_bounces = MAX_BOUNCES
    c.min_light_bounces = MAX_BOUNCES
    c.min_transparent_bounces = MAX_BOUNCES
    c.diffuse_bounces = 0
    c.volume_bounces = 0
    c.film_exposure = 1.0
    bpy_scene.view_layers[0].cycles.denoising_store_passes = False
    v = bpy_scene.view_settings
    v.view_transform = "Standard"
    v.look = "None"
    v.exposure = 0.0
    v.gamma = 1.0
    v.use_curve_mapping = False
    bpy_scene.unit_settings.system = "METRIC"
    bpy_scene.unit_settings.scale_length = 1.0


def build(scene: Scene, exposure: str, bpy_scene: bpy.types.Scene | None = None) -> Built:
    """Build ``exposure`` ('before': no prism, no tipping; 'after': as written) of a checked scene."""
    if exposure not in trace.EXPOSURES:
        raise ValueError(f"exposure must be one of {trace.EXPOSURES}, got {exposure!r}")
    bpy_scene = bpy_scene or bpy.context.scene
    coll = _clear_collection(bpy_scene)
    camera = _camera(coll, scene, exposure)
    bpy_scene.camera = camera
    plate = backlight = prism = None
    segments = 0
    black = _black()
    if scene.plate is not None:
        segments = hole_segments(scene)
        plate = _mesh_object(coll, "plate", *plate_mesh(scene), [black])
        big = 1.2 * plate_half_size_mm(scene)
        z = -(scene.object_distance_mm + scene.plate.thickness_mm) * 1.1
        quad = np.array([[-big, -big, z], [big, -big, z], [big, big, z], [-big, big, z]])
        light = _material("backlight", "emission", Color=(1.0, 1.0, 1.0, 1.0),
                          Strength=scene.render.backlight_strength)
        backlight = _mesh_object(coll, "backlight", quad, [[0, 1, 2, 3]], [light])
    if exposure == "after" and scene.prism is not None:
        p = scene.prism
        if p.fresnel:
            glass = _material("prism_glass", "glass", IOR=p.refractive_index)
        else:
            glass = _material("prism_glass", "refraction", IOR=p.refractive_index)
        verts, faces, index = prism_mesh(scene)
        prism = _mesh_object(coll, "prism", verts, faces, [glass, black], index)
        prism.parent = camera
        prism.matrix_parent_inverse = Matrix.Identity(4)
    world = _world(scene)
    bpy_scene.world = world
    configure_cycles(bpy_scene, scene)
    return Built(camera, plate, backlight, prism, world, segments)
