"""The analyzer's speed-ups change no result: the truth traced for all targets at once equals the truth
target by target, the blobs' skipped distance transform gives the centroids the transform gives, and
``prismlab analyze --no-figures`` writes the same tables without the figures."""
from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from conftest import SCENES
from prismlab.render_folder import EXPOSURES
from prismlab import cli
from prismlab.analysis import blobs, synthetic
from prismlab.optics import checks, trace
from prismlab.scene import reader


def test_truth_of_all_targets_at_once_equals_the_truth_target_by_target():
    for name in ("fig6", "fig9", "bench"):
        scene = checks.load_scene(SCENES / f"{name}.toml")
        together = trace.truth(scene, outline_points=64)
        for t in together[::7]:
            for exposure in EXPOSURES:
                point = trace.image_point_px(scene, t.target, exposure)
                centroid = trace.image_centroid_px(scene, t.target, exposure, 64)
                mine = (getattr(t, f"point_{exposure}"), getattr(t, f"centroid_{exposure}"))
                for a, b in zip(mine, (point, centroid)):
                    assert math.dist(a, b) < 1e-9, (name, t.target.label, exposure)


def test_image_points_of_many_targets_at_once_equal_them_one_by_one():
    """``trace.image_points_px`` (the Fig. 7 model curves' 161 probes per exposure, solved together)."""
    from prismlab.analysis import distortion

    for name in ("fig6", "tipping", "aerial_150mm"):
        scene = checks.load_scene(SCENES / f"{name}.toml")
        probes = distortion._probe_targets(scene, 40)[::3]
        for exposure in EXPOSURES:
            together = trace.image_points_px(scene, probes, exposure)
            assert len(together) == len(probes)
            for target, point in zip(probes, together):
                assert math.dist(point, trace.image_point_px(scene, target, exposure)) < 1e-9, (name, target.label)
    with pytest.raises(ValueError, match="exposure must be one of"):
        trace.image_points_px(scene, probes, "during")


def _with_transform(image: np.ndarray) -> blobs.BlobSet:
    """find_blobs with the full-frame distance transform forced (as before the speed-up)."""
    original = blobs._territories

    def forced(labels, stats, count):
        _, territory = cv2.distanceTransformWithLabels(
            (labels == 0).astype(np.uint8), cv2.DIST_L2, 3, labelType=cv2.DIST_LABEL_CCOMP)
        region = np.zeros(int(territory.max()) + 1, dtype=np.int64)
        seeds = labels > 0
        region[territory[seeds]] = labels[seeds]
        return region[territory]

    blobs._territories = forced
    try:
        return blobs.find_blobs(image, "forced")
    finally:
        blobs._territories = original


def test_skipping_the_distance_transform_changes_no_centroid():
    # far apart: the transform is skipped; 7 px apart: it must run
    for spacing, skipped in ((40.0, True), (11.0, False)):
        centres = [(30.0 + spacing * i + 0.3 * i, 40.0 + 0.17 * i) for i in range(4)]
        image = synthetic.paint_discs((100, 200), centres, 4.0, 1.0)
        count, labels, stats, _ = cv2.connectedComponentsWithStats((image > 0.3).astype(np.uint8), connectivity=8)
        assert (blobs._territories(labels, stats, count) is None) is skipped
        assert blobs.find_blobs(image, "fast") == _with_transform(image)


def test_no_figures_writes_the_same_tables_and_no_pngs(tmp_path):
    data = reader.load(SCENES / "fig6.toml").to_dict()
    data["camera"]["resolution_px"] = [600, 600]  # the preset's 2000 px would only make the test slower
    scene = reader.from_dict(data, source="fig6-600")
    checks.check_scene(scene)
    truth = trace.truth(scene)
    folders = []
    for name, flags in (("with", []), ("without", ["--no-figures"])):
        folder = synthetic.write_render_folder(tmp_path / name, scene, [t.centroid_before for t in truth],
                                               [t.centroid_after for t in truth], scene_file="scenes/fig6.toml")
        assert cli.main(["analyze", str(folder), *flags]) == 0
        folders.append(folder)
    with_, without = folders
    for name in ("measurements.csv", "distortion.csv", "table1.csv", "table2.csv"):  # the .md name the folder
        assert (with_ / name).read_text() == (without / name).read_text(), name
    assert (with_ / "distortion.png").is_file() and not (without / "distortion.png").exists()
    assert not (without / "double_exposure.png").exists()
    a, b = (json.loads((f / "summary.json").read_text()) for f in folders)
    assert a["seconds"]["figures"] > 0 and b["seconds"]["figures"] is None
    assert "distortion.png" in a["outputs"] and "distortion.png" not in b["outputs"]
    assert a["error_vs_centroid_truth_px"] == b["error_vs_centroid_truth_px"]
