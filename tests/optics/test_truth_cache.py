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
