"""``trace.truth`` keeps the last scenes' truth by their geometry (issue 24: a sweep item's truth.csv and its
analysis trace one scene): the same geometry under another title, source or ``[render]`` is the kept truth;
another geometry is traced anew and differs."""
from __future__ import annotations

import dataclasses

from prismlab.optics import trace
from prismlab.scene import reader

from small_scenes import PLATE


def test_truth_is_kept_by_geometry():
    scene = reader.loads('title = "small"\n' + PLATE, "a.toml")
    first = trace.truth(scene)
    same = dataclasses.replace(scene, title="other", source="b.toml",
                               render=dataclasses.replace(scene.render, samples=7, threads=1))
    assert trace.truth(same) is first
    assert trace.truth(scene, 128) is not first  # another outline count is another truth
    moved = reader.with_changes(scene, {"prism.base_azimuth_deg": 20.0})
    other = trace.truth(moved)
    assert other is not first and other[1].centroid_after != first[1].centroid_after
    assert other[1].centroid_before == first[1].centroid_before  # the prism moves only the after exposure
    assert trace._truth(moved, 256) == other  # the kept truth is the traced one
    for k in range(trace.TRUTHS_KEPT + 1):  # at most TRUTHS_KEPT scenes are kept
        trace.truth(reader.with_changes(scene, {"prism.base_azimuth_deg": 30.0 + k}))
    assert len(trace._TRUTHS) == trace.TRUTHS_KEPT and trace.truth(scene) is not first


def test_outlines_and_edge_pixels_are_kept_by_exposure_geometry():
    """The render plan's outlines and edge pixels (issue 24: a worker renders item after item): the before
    exposure's are one for every prism and tipping, the after exposure's one per geometry; the kept ones are
    the traced ones, read-only."""
    import numpy as np

    from prismlab.optics import render_plan

    scene = reader.loads('title = "small"\n' + PLATE, "a.toml")
    seeded = dataclasses.replace(scene, render=dataclasses.replace(scene.render, seed=99, samples=3))
    turned = reader.with_changes(scene, {"prism.base_azimuth_deg": 40.0, "camera.tip_deg": 1.0})
    before = trace.exposure_outlines_px(scene, "before")
    assert trace.exposure_outlines_px(turned, "before") is before
    after = trace.exposure_outlines_px(scene, "after")
    assert trace.exposure_outlines_px(seeded, "after") is after
    assert trace.exposure_outlines_px(turned, "after") is not after
    fresh = trace.image_outlines_px(turned, turned.targets(), "after", 256)
    assert all(np.array_equal(a, b) for a, b in zip(trace.exposure_outlines_px(turned, "after"), fresh))
    assert not any(p.flags.writeable for p in before if p is not None)
    plan = render_plan.plan_render(seeded).exposures["after"]
    mask = plan.edge_pixels
    assert render_plan.plan_render(scene).exposures["after"].edge_pixels is mask and not mask.flags.writeable
    assert np.array_equal(mask, render_plan.edge_pixels(scene.camera.resolution_px, after))
    assert render_plan.plan_render(turned).exposures["before"].edge_pixels is \
        render_plan.plan_render(scene).exposures["before"].edge_pixels
