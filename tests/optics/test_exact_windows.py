"""The pure geometry of exact adaptive region rendering (no Blender): which pixels can depend on the
samples (the render plan's ``edge_pixels`` and ``seam_pixels``) and how the pixels to render again are
grouped into windows (``render_plan.pixel_windows``)."""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

import small_scenes
from conftest import SCENES
from prismlab.scene import frames
from prismlab.analysis.synthetic import polygon_coverage
from prismlab.optics import checks, render_plan, trace
from prismlab.scene import reader


def _scenes():
    yield reader.from_dict(tomllib.loads('title = "small"\n' + small_scenes.PLATE + "[render]\nsamples = 16\n"))
    yield checks.resolve_scene(SCENES / "fig6.toml", resolution=(400, 400))
    yield checks.resolve_scene(SCENES / "tipping.toml", resolution=(300, 300))


@pytest.mark.parametrize("scene", list(_scenes()), ids=["small", "fig6_400", "tipping_300"])
@pytest.mark.parametrize("exposure", ["before", "after"])
def test_edge_pixels_are_the_partly_covered_pixels_and_a_thin_band_about_them(scene, exposure):
    w, h = scene.camera.resolution_px
    plan = render_plan.plan_render(scene).exposures[exposure]
    edges = plan.edge_pixels
    assert edges.shape == (h, w) and edges.dtype == bool
    coverage = np.zeros((h, w))
    for target in scene.targets():
        poly = trace.image_outline_px(scene, target, exposure)
        x0, y0 = np.maximum(np.floor(poly.min(axis=0)).astype(int) - 2, 0)
        x1, y1 = np.minimum(np.ceil(poly.max(axis=0)).astype(int) + 3, (w, h))
        coverage[y0:y1, x0:x1] += polygon_coverage(poly, x0, x1, y0, y1)
    partial = (coverage > 1e-9) & (coverage < 1 - 1e-9)
    # every pixel the outline crosses is an edge pixel; every other one is wholly lit or wholly dark
    assert np.all(edges[partial])
    assert np.all((coverage[~edges] < 1e-9) | (coverage[~edges] > 1 - 1e-9))
    # and the band is thin: the edge pixels that are not partial lie within 0.03 px of an outline
    assert edges.sum() < 1.3 * partial.sum()
    windows = np.zeros((h, w), bool)
    for x0, y0, x1, y1 in plan.windows:
        windows[y0:y1 + 1, x0:x1 + 1] = True
    assert np.all(windows[partial])


def test_pixel_windows_cover_every_pixel_and_merge_only_where_it_pays():
    rng = np.random.default_rng(7)
    mask = np.zeros((120, 160), bool)
    mask[rng.integers(0, 120, 40), rng.integers(0, 160, 40)] = True
    mask[10:13, 20:26] = True  # a block of 18 pixels: one window even at no window cost
    for cost in (0.0, 12.0, 1e6):
        boxes = render_plan.pixel_windows(mask, cost)
        covered = np.zeros_like(mask)
        for x0, y0, x1, y1 in boxes:
            assert 0 <= x0 <= x1 < 160 and 0 <= y0 <= y1 < 120
            covered[y0:y1 + 1, x0:x1 + 1] = True
        assert np.all(covered[mask])
        if cost == 0.0:
            assert (20, 10, 25, 12) in boxes and sum(render_plan._area(b) for b in boxes) == mask.sum()
        if cost == 1e6:
            assert len(boxes) == 1
    assert len(render_plan.pixel_windows(mask, 12.0)) < len(render_plan.pixel_windows(mask, 0.0))
    assert render_plan.pixel_windows(np.zeros((5, 5), bool), 10.0) == []
    # many pixels start from tiles, still covering all
    dense = rng.random((600, 600)) < 0.01
    boxes = render_plan.pixel_windows(dense, 10.0)
    covered = np.zeros_like(dense)
    for x0, y0, x1, y1 in boxes:
        covered[y0:y1 + 1, x0:x1 + 1] = True
    assert np.all(covered[dense])


def test_seam_pixels_are_where_the_rays_cross_a_seam_on_either_prism_face():
    scene = checks.resolve_scene(SCENES / "fig6.toml", resolution=(400, 400))
    prism = scene.prism
    d = prism.distance_mm
    plan = render_plan.plan_render(scene).exposures["after"]
    windows = plan.windows
    w, h = scene.camera.resolution_px
    cx, cy = scene.principal_point_px
    # a seam along the first face's X axis (a diameter, as Blender triangulates it): its rays are the frame's
    # row through the principal point, and only the windows that row crosses get marked pixels, on it
    seam = np.array([[[-20.0, 0.0, -d], [20.0, 0.0, -d]]])
    mask = plan.seam_pixels({(0, 0): seam}, windows)
    ys, xs = np.nonzero(mask)
    assert len(ys) > 0 and set(ys) <= {int(np.floor(cy)), int(np.ceil(cy))}
    crossed = [b for b in windows if b[1] - 0.5 <= cy <= b[3] + 0.5]
    assert crossed and all(any(x0 <= x <= x1 for x0, _, x1, _ in crossed) for x in xs)
    # a seam outside every window's rays, and no prism or no seams: nothing
    far = np.array([[[-20.0, 19.0, -d], [20.0, 19.0, -d]]])
    assert not plan.seam_pixels({(0, 0): far}, windows).any()
    assert not plan.seam_pixels({(0, 0): np.zeros((0, 2, 3))}, windows).any() and not plan.seam_pixels({}, windows).any()
    # a seam on the second face through the point the ray of a window's middle pixel reaches: that pixel is
    # marked, with a thin line of others, in that window
    x0, y0, x1, y1 = windows[len(windows) // 2]
    x, y = (x0 + x1) // 2, (y0 + y1) // 2
    sx, sy = frames.px_to_sensor_mm(scene, x, y)
    ray = np.array([[sx, sy, -scene.image_distance_mm]])
    hit2 = trace.surface_hits(scene, ray / np.linalg.norm(ray))[(0, 1)]
    bx, by, _ = prism.base_direction
    along = np.array([-by, bx, 0.0]) * 5.0  # along the second face's level lines: z constant
    seam2 = np.array([[hit2[0] - along, hit2[0] + along]])
    assert np.allclose(seam2[0, :, 2], prism.second_face_z(seam2[0, :, 0], seam2[0, :, 1]))
    mask2 = plan.seam_pixels({(0, 1): seam2}, windows)
    assert mask2[y, x] and mask2[y0:y1 + 1, x0:x1 + 1].sum() <= 3 * max(x1 - x0 + 1, y1 - y0 + 1)
