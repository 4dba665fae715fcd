"""The post-warp peer's mapping and warps (``prismlab.imaging.postwarp``), without Blender.

The map must send every target's exact after image to its exact before image
(the trace's point truth), be the identity without prism and tipping, and the
warps of an exactly painted before image must put each hole where the exact
after centroid is, to the accuracy a warp of a point-sampled image allows.
"""
from __future__ import annotations

import time
import tomllib

import numpy as np

import small_scenes
from prismlab.imaging import postwarp
from prismlab.analysis import synthetic
from prismlab.analysis.blobs import find_blobs
from prismlab.optics import trace
from prismlab.scene import reader

PLATE = reader.from_dict(tomllib.loads(small_scenes.PLATE))
COLLIMATORS = reader.from_dict(tomllib.loads(small_scenes.COLLIMATORS + "[collimators]\nangles_deg = [0, 10]\n"
                                           "diameter_arcmin = 60.0\n"))


def test_the_map_takes_each_target_from_its_after_image_to_its_before_image():
    for scene in (PLATE, COLLIMATORS):
        for t in trace.truth(scene):
            bx, by = postwarp.after_to_before_px(scene, np.array(t.point_after[0]), np.array(t.point_after[1]))
            assert abs(float(bx) - t.point_before[0]) < 1e-7 and abs(float(by) - t.point_before[1]) < 1e-7, t.target.label


def test_without_prism_and_tipping_the_map_is_the_identity():
    data = tomllib.loads(small_scenes.PLATE)
    del data["prism"]
    data["camera"]["tip_deg"] = 0.0
    scene = reader.from_dict(data)
    map_x, map_y = postwarp.exact_maps(scene)
    h, w = map_x.shape
    assert (w, h) == tuple(scene.camera.resolution_px)
    ys, xs = np.mgrid[0:h, 0:w]
    assert np.max(np.abs(map_x - xs)) < 1e-3 and np.max(np.abs(map_y - ys)) < 1e-3


def _painted_before(scene):
    truth = trace.truth(scene)
    w, h = scene.camera.resolution_px
    image = synthetic.paint_discs((h, w), [t.centroid_before for t in truth], synthetic.hole_image_radius_px(scene))
    return image, truth


def test_warps_put_every_hole_near_its_exact_after_centroid():
    image, truth = _painted_before(PLATE)
    maps = postwarp.exact_maps(PLATE)
    warped = {m: postwarp.remap(image, maps, m) for m in ("linear", "lanczos4")}
    c0 = time.process_time()
    warped["area"], map_cpu, remap_cpu = postwarp.area_warp(PLATE, image)
    spent = time.process_time() - c0
    # the two CPU times split the call's own: the exact trace of 16 points per pixel costs ~20x the resampling
    assert 0 <= remap_cpu < map_cpu <= map_cpu + remap_cpu <= spent
    true_after = np.array([t.centroid_after for t in truth])
    for name, after in warped.items():
        assert after.dtype == np.float32 and after.shape == image.shape
        found = find_blobs(after.astype(np.float64), name).positions()
        assert len(found) == len(truth), name
        err = np.min(np.hypot(*(found[:, None, :] - true_after[None, :, :]).transpose(2, 0, 1)), axis=1)
        # a warp resamples the area-integrated before image: good to a few hundredths of a pixel, not better
        assert np.sqrt(np.mean(err**2)) < 0.1, name
    # the warps differ from one another: they are not the same resampling
    assert not np.array_equal(warped["linear"], warped["lanczos4"])
    assert not np.array_equal(warped["linear"], warped["area"])


def test_an_unknown_warp_is_refused():
    image, _ = _painted_before(PLATE)
    try:
        postwarp.remap(image, postwarp.exact_maps(PLATE), "cubic")
    except ValueError as exc:
        assert "linear" in str(exc)
    else:
        raise AssertionError("an unknown warp was accepted")
