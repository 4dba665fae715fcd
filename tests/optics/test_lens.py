"""The lens element's exact trace against the paraxial thick-lens formulas and Prentice's rule; its mesh."""
import math

import numpy as np
import pytest

from prismlab.optics import lens as L
from prismlab.optics import lens_mesh as M
from prismlab.optics import sphere as S
from prismlab.optics.trace import refract

SHAPES = [  # (R1, R2, t, n): biconvex, plano-convex both ways, positive and negative meniscus, biconcave
    (500.0, -500.0, 5.0, 1.5), (300.0, 0.0, 4.0, 1.6), (0.0, -300.0, 4.0, 1.6),
    (200.0, 400.0, 6.0, 1.52), (400.0, 200.0, 3.0, 1.7), (-400.0, 400.0, 2.0, 1.5),
]


def _element(r1, r2, t, n, **kw):
    return L.Lens(r1, r2, t, n, 60.0, 20.0, **kw)


def _collimated(lens, h):
    """A ray parallel to the axis at height h from the camera side, traced outward: (exit point, direction)."""
    _, o, d = S.trace_element(lens, np.array([[h, 0.0, 0.0]]), np.array([[0.0, 0.0, -1.0]]), refract)
    return o[0], d[0]


@pytest.mark.parametrize("shape", SHAPES)
def test_paraxial_focal_length_and_focal_distance(shape):
    r1, r2, t, n = shape
    lens = _element(r1, r2, t, n)
    c1, c2 = lens.curvatures
    f = 1.0 / ((n - 1) * (c1 - c2) + (n - 1) ** 2 * t * c1 * c2 / n)
    assert lens.focal_length_mm == pytest.approx(f, rel=1e-12)
    h = 1e-3
    o, d = _collimated(lens, h)
    slope = d[0] / -d[2]
    assert -h / slope == pytest.approx(f, rel=1e-6)
    # the focus beyond the front vertex (light reversed: it enters at the back surface, c_in = -c2)
    z_focus = o[2] + (0.0 - o[0]) / slope * -1.0  # where the exit ray meets the axis (z decreasing outward)
    front_vertex_z = -(lens.distance_mm + t)
    ffd = front_vertex_z - z_focus
    assert ffd == pytest.approx(f * (1.0 - (n - 1.0) * t * (-c2) / n), rel=1e-5)


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("azimuth_deg", [0.0, 135.0, 225.0, 300.0])
def test_prentice_rule(shape, azimuth_deg):
    """A ray along the camera's axis through the decentred element is deviated by P = c F (c in cm, F in D),
    base toward the optical centre of a positive element."""
    c = 0.25
    a = math.radians(azimuth_deg)
    lens = _element(*shape, decentre_x_mm=c * math.cos(a), decentre_y_mm=c * math.sin(a))
    _, _, d = S.trace_element(lens, np.zeros((1, 3)), np.array([[0.0, 0.0, -1.0]]), refract)
    d = d[0]
    deviation = math.atan2(math.hypot(d[0], d[1]), -d[2])
    assert 100.0 * math.tan(deviation) == pytest.approx(lens.prentice_prism_dioptres, rel=2e-3)
    toward = math.degrees(math.atan2(d[1], d[0])) % 360.0
    assert abs((toward - lens.prentice_base_azimuth_deg + 180.0) % 360.0 - 180.0) < 1e-6


def test_tilt_is_a_rotation_about_the_centre():
    """Turning the element by +a toward psi equals turning it by -a toward psi + 180; rotating the whole element
    about the axis rotates the traced rays."""
    shape = SHAPES[3]
    d = np.array([[0.2, 0.1, -1.0], [-0.3, 0.25, -1.0]])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = np.zeros_like(d)
    one = S.trace_element(_element(*shape, tilt_deg=0.6, tilt_azimuth_deg=30.0), o, d, refract)[2]
    other = S.trace_element(_element(*shape, tilt_deg=-0.6, tilt_azimuth_deg=210.0), o, d, refract)[2]
    np.testing.assert_allclose(one, other, atol=1e-14)
    turn = L.tilt_rotation(0.0, 0.0)
    np.testing.assert_allclose(turn, np.eye(3))
    q = math.radians(70.0)
    rz = np.array([[math.cos(q), -math.sin(q), 0.0], [math.sin(q), math.cos(q), 0.0], [0.0, 0.0, 1.0]])
    base = _element(*shape, decentre_x_mm=0.4, tilt_deg=0.6, tilt_azimuth_deg=10.0)
    turned = _element(*shape, decentre_x_mm=0.4 * math.cos(q), decentre_y_mm=0.4 * math.sin(q), tilt_deg=0.6,
                      tilt_azimuth_deg=80.0)
    np.testing.assert_allclose(S.trace_element(turned, o, d @ rz.T, refract)[2],
                               S.trace_element(base, o, d, refract)[2] @ rz.T, atol=1e-13)


def test_rays_outside_the_clear_aperture_are_lost():
    lens = _element(*SHAPES[0])
    d = np.array([[0.0, 0.0, -1.0], [math.sin(1.0), 0.0, -math.cos(1.0)]])
    _, _, out = S.trace_element(lens, np.zeros((2, 3)), d, refract)
    assert np.isfinite(out[0]).all() and np.isnan(out[1]).all()


def test_sag_and_edge_thickness():
    lens = _element(500.0, -500.0, 5.0, 1.5)
    a = lens.clear_aperture_mm / 2
    assert S.sag(1 / 500.0, a) == pytest.approx(500.0 - math.sqrt(500.0 ** 2 - a ** 2), rel=1e-12)
    assert lens.edge_thickness_mm() == pytest.approx(5.0 - 2 * (500.0 - math.sqrt(500.0 ** 2 - a ** 2)), rel=1e-12)


@pytest.mark.parametrize("curvature", [1 / 500.0, -1 / 250.0])
def test_ring_placement_makes_the_angle_weighted_normals_exact(curvature):
    """Blender's corner-angle-weighted vertex normals on the placed rings are the sphere's normals (to 1e-10 rad
    inside the rim); on evenly spaced rings they tilt by about (spacing x 2 pi/N)/4."""
    lens = L.Lens(1 / curvature, -500.0, 6.0, 1.5, 60.0, 20.0)
    density = M.MeshDensity(40, 180)
    verts, tris = M.cap_grid(lens, 1, density)
    zv, c = lens.vertices()[1]
    got = M.vertex_normals(verts, tris)
    exact = S.sphere_normal(verts - np.array([0.0, 0.0, zv]), c)
    exact *= np.sign(np.sum(exact * got, axis=1))[:, None]
    inner = slice(0, 1 + (density.rings - 1) * density.segments)
    error = np.linalg.norm(np.cross(got, exact), axis=1)  # sin of the angle
    assert error[inner].max() < 1e-10
    even = verts.copy()
    rho = 30.0 * np.repeat(np.arange(1, 41) / 40, 180)
    phi = np.tile(2 * np.pi * np.arange(180) / 180, 40)
    even[1:, 0], even[1:, 1] = rho * np.cos(phi), rho * np.sin(phi)
    even[1:, 2] = zv + S.sag(c, rho)
    tilt = np.linalg.norm(np.cross(M.vertex_normals(even, tris), S.sphere_normal(even - [0, 0, zv], c)), axis=1)
    assert np.median(tilt[inner]) > 0.3 * (30.0 / 40 * abs(c)) * (2 * np.pi / 180) / 4


def test_mesh_is_closed_and_outward():
    lens = _element(500.0, -500.0, 5.0, 1.5)
    verts, tris, material = M.lens_mesh(lens, M.MeshDensity(8, 24))
    edges = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert (counts == 2).all()
    p = verts[tris]
    volume = np.sum(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2]))) / 6.0
    a = lens.clear_aperture_mm / 2
    s = S.sag(1 / 500.0, a)
    caps = 2 * math.pi * s ** 2 * (3 * 500.0 - s) / 3  # two spherical caps on a cylinder of the edge thickness
    assert volume == pytest.approx(math.pi * a ** 2 * lens.edge_thickness_mm() + caps, rel=0.02)
    assert set(material) == {0, 1}


def test_mesh_model_error_falls_with_density():
    """The mesh as Cycles shades it deviates rays by less than 0.001 px (0.05 mm pixels at f = 150 mm) at
    100 x 720 on this strong element (R = 500 mm, 80 mm aperture), and the error of exact-arithmetic meshes falls about as the square of the spacing."""
    lens = L.Lens(500.0, -500.0, 5.0, 1.5, 80.0, 20.0)
    rng = np.random.default_rng(0)
    th, ph = rng.uniform(0, math.radians(45), 800), rng.uniform(0, 2 * np.pi, 800)
    d = np.column_stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), -np.cos(th)])
    o = np.zeros_like(d)
    exact = S.trace_element(lens, o, d, refract)[2]
    px_per_rad = 150.0 / 0.05

    def worst(density, float32=True):
        model = M.MeshModel(lens, density, float32)
        got = S.trace_element(lens, o, d, refract, model.step)[2]
        return float(np.max(np.linalg.norm(got - exact, axis=1))) * px_per_rad

    assert worst(M.DENSITY_LADDER[0]) < 0.002
    assert worst(M.DENSITY_LADDER[1]) < 0.001
    coarse, fine = worst(M.MeshDensity(25, 180), False), worst(M.MeshDensity(50, 360), False)
    assert 2.5 < coarse / fine < 6.0


SECTION = {"front_radius_mm": 1000.0, "back_radius_mm": -1000.0, "thickness_mm": 5.0, "refractive_index": 1.5,
           "clear_aperture_mm": 50.0, "distance_mm": 5.0}


def _parse(**changes):
    from prismlab.scene.reader import SectionReader

    data = {**SECTION, **changes}
    return L.Lens.from_section(SectionReader("s.toml", "optics[0]", {k: v for k, v in data.items() if v is not None}))


def test_section_parses_and_round_trips():
    lens = _parse(decentre_x_mm=-0.3, tilt_deg=-0.6, tilt_azimuth_deg=-315.0)
    assert lens.mesh is None and lens.tilt_azimuth_deg == 45.0 and lens.decentre_x_mm == -0.3
    assert _parse(**lens.to_section()) == lens
    assert _parse(mesh_rings=30, mesh_segments=120).mesh == M.MeshDensity(30, 120)


@pytest.mark.parametrize("changes, key, words", [
    ({"colour": 1}, "optics[0].colour", "unknown key"),
    ({"thickness_mm": None}, "optics[0].thickness_mm", "is missing"),
    ({"refractive_index": 1.0}, "optics[0].refractive_index", "must be > 1"),
    ({"front_radius_mm": 20.0}, "optics[0].front_radius_mm", "must exceed the clear aperture's radius"),
    ({"thickness_mm": 0.6}, "optics[0].thickness_mm", "the surfaces meet inside the clear aperture"),
    ({"tilt_deg": 45.0}, "optics[0].tilt_deg", "must be in (-45, 45)"),
    ({"mesh_rings": 30}, "optics[0].mesh_segments", "give both"),
    ({"mesh_rings": 1, "mesh_segments": 100}, "optics[0].mesh_rings", "must be 0 (automatic)"),
    ({"distance_mm": 2e6}, "optics[0].distance_mm", "must be within"),
])
def test_section_refusals_name_the_key(changes, key, words):
    from prismlab.scene.errors import SpecError

    with pytest.raises(SpecError) as err:
        _parse(**changes)
    assert err.value.key == key and words in err.value.message


def test_choose_density_meets_its_tolerance():
    lens = L.Lens(1000.0, -1000.0, 5.0, 1.5, 50.0, 5.0, -0.3, -0.3)
    th = np.radians(np.linspace(0, 45, 12))
    d = np.column_stack([np.sin(th) / math.sqrt(2), np.sin(th) / math.sqrt(2), -np.cos(th)])
    density, worst = M.choose_density(lens, d, 3000.0, refract)
    assert density == M.DENSITY_LADDER[0] and worst <= M.MESH_TOLERANCE_PX
    ladder = (M.MeshDensity(4, 32), M.MeshDensity(12, 96), M.MeshDensity(50, 360))
    density, worst = M.choose_density(lens, d, 3000.0, refract, ladder)  # 4 x 32 moves images by 0.025 px
    assert density == ladder[2] and worst <= M.MESH_TOLERANCE_PX


# --------------------------------------------------------------------------- the element as a scene's optic

BANK = """
title = "f = 150 mm behind a 1 D element decentred toward III"
[camera]
focal_length_mm = 150.0
sensor_mm = 240.0
resolution_px = [600, 600]
[collimators]
angles_deg = [0, 15, 30, 45]
diameter_arcmin = 20.0
[[optics]]
kind = "lens"
front_radius_mm = 1000.0
back_radius_mm = -1000.0
thickness_mm = 5.0
refractive_index = 1.5
clear_aperture_mm = 50.0
distance_mm = 5.0
decentre_x_mm = -0.30879
decentre_y_mm = -0.30879
"""


def test_a_scene_file_names_the_element_and_the_trace_refracts_through_it():
    """[[optics]] kind = "lens" is read, checked and round-trips; the central collimator's image moves by
    Prentice's prism P = c F times the camera's f (0.0654 mm), away from the equivalent prism's base (toward
    the optical centre at 225 deg): toward 45 deg, IV, as behind Table 4's prism."""
    from prismlab.optics import checks, trace
    from prismlab.optics.derived import derived_quantities
    from prismlab.scene.reader import dumps_toml, loads

    scene = loads(BANK, "bank.toml")
    checks.check_scene(scene)
    (lens,) = scene.optics
    assert isinstance(lens, L.Lens) and lens.decentre_x_mm == -0.30879
    assert loads(dumps_toml(scene), "bank.toml") == scene
    centre = scene.targets()[0]
    shift = np.subtract(trace.image_point_mm(scene, centre, "after"), trace.image_point_mm(scene, centre, "before"))
    # the deviation is Prentice's to 0.2 % (test_prentice_rule); the shift is f tan(eps) to 1 %
    assert math.hypot(*shift) == pytest.approx(150.0 * lens.prentice_prism_dioptres / 100.0, rel=0.01)
    assert math.degrees(math.atan2(shift[1], shift[0])) % 360.0 == pytest.approx(45.0, abs=1e-6)
    derived = derived_quantities(scene)["optics"][0]
    assert derived["kind"] == "lens" and derived["mesh_worst_px"] <= M.MESH_TOLERANCE_PX
    assert derived["prentice_prism_dioptres"] == pytest.approx(0.04363, rel=1e-3)


def test_the_clear_aperture_must_pass_the_frame_and_the_element_lies_before_the_plate():
    from prismlab.optics import checks
    from prismlab.scene.errors import SpecError
    from prismlab.scene.reader import loads

    with pytest.raises(SpecError) as err:
        checks.check_scene(loads(BANK.replace("clear_aperture_mm = 50.0", "clear_aperture_mm = 16.0"), "s"))
    assert err.value.key == "optics[0].clear_aperture_mm" and "make the clear aperture at least" in err.value.message
    plate = BANK.replace("[collimators]\nangles_deg = [0, 15, 30, 45]\ndiameter_arcmin = 20.0",
                         "[plate]\npitch_mm = 2.0\nholes_per_semidiagonal = 3\nhole_diameter_mm = 0.8")
    plate = plate.replace("focal_length_mm = 150.0", "focal_length_mm = 10.0\nreduction = 2.0").replace("240.0", "12.0")
    with pytest.raises(SpecError) as err:
        checks.check_scene(loads(plate, "s"))
    assert err.value.key == "optics[0].distance_mm" and "beyond the plate" in err.value.message


def test_surfaces_in_the_camera_frame_and_their_normals():
    """The part's trace step gives camera-frame hits on each sphere (|q - centre of curvature| = |R|), the
    sphere's normal there, and the same exit rays as ``trace_element``."""
    lens = L.Lens(400.0, -250.0, 6.0, 1.6, 60.0, 12.0, 0.5, -0.3, 0.6, 45.0)
    th = np.radians(np.linspace(0.0, 30.0, 7))
    d = np.column_stack([np.sin(th) * 0.6, np.sin(th) * 0.8, -np.cos(th)])
    steps = lens.surfaces(np.zeros_like(d), d)
    _, _, out = S.trace_element(lens, np.zeros_like(d), d, refract)
    np.testing.assert_allclose(steps[-1][1], out, atol=1e-15)
    for k, (points, _) in enumerate(steps):
        zv, c = lens.vertices()[k]
        centre = lens.centre_mm + lens.rotation @ np.array([0.0, 0.0, zv + 1.0 / c])
        np.testing.assert_allclose(np.linalg.norm(points - centre, axis=1), abs(1.0 / c), rtol=1e-12)
        normal = lens.surface_normal(k, points)
        radial = (points - centre) / abs(1.0 / c)
        np.testing.assert_allclose(np.abs(np.sum(normal * radial, axis=1)), 1.0, atol=1e-12)
    assert 0 < lens.front_mm < lens.distance_mm and lens.deviation_bound_rad > 0
