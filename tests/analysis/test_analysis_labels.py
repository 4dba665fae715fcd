"""Labelling the before exposure and matching the after exposure, on synthetic point sets.

The points are the exact trace's centroid truth, shuffled, with holes removed
and blobs added; the analyzer never sees the truth, only the points.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from conftest import SCENES
from prismlab.optics import wedge
from prismlab.analysis.blobs import Blob, BlobSet
from prismlab.analysis.labels import label_exposures
from prismlab.optics import checks, trace
from prismlab.scene.errors import InputError


def _blobs(points) -> BlobSet:
    return BlobSet(tuple(Blob(float(x), float(y), 140.0) for x, y in points), 1.0, ())


def _scene(name, **prism):
    scene = checks.load_scene(SCENES / f"{name}.toml")
    if prism:
        power = prism["power_prism_dioptres"]
        apex = math.degrees(wedge.apex_from_power(power, scene.prism.refractive_index))
        scene = dataclasses.replace(scene, optics=(dataclasses.replace(scene.prism, apex_deg=apex, **prism),))
    return scene


@pytest.fixture(scope="module")
def truths():
    return {name: (_scene(name), trace.truth(_scene(name))) for name in ("fig6", "fig9", "bench")}


def _run(scene, truth, drop_before=(), drop_after=(), extra_before=(), extra_after=(), seed=0):
    """Label shuffled point sets; returns {label: (before point, after point)} as the analyzer named them."""
    rng = np.random.default_rng(seed)
    before = [t.centroid_before for t in truth if t.target.label not in drop_before] + list(extra_before)
    after = [t.centroid_after for t in truth if t.target.label not in drop_before + drop_after] + list(extra_after)
    before = [before[i] for i in rng.permutation(len(before))]
    after = [after[i] for i in rng.permutation(len(after))]
    labels = label_exposures(scene, _blobs(before), _blobs(after), "before.exr", "after.exr")
    named = {k: (before[labels.before[k]], after[labels.after[k]] if k in labels.after else None) for k in labels.before}
    return labels, named


def _assert_correct(truth, named, missing=()):
    by_label = {t.target.label: t for t in truth}
    for label, (b, a) in named.items():
        assert b == by_label[label].centroid_before, label
        if label not in missing:
            assert a == by_label[label].centroid_after, label


@pytest.mark.parametrize("name", ["fig6", "fig9", "bench"])
def test_every_target_labelled_and_matched(truths, name):
    scene, truth = truths[name]
    labels, named = _run(scene, truth)
    assert set(named) == {t.target.label for t in truth}
    _assert_correct(truth, named)
    assert not labels.extra_before and not labels.extra_after
    assert labels.scale_px == pytest.approx(scene.focal_length_px, rel=1e-4)


def test_displacements_larger_than_the_hole_pitch(truths):
    # A 10-dioptre prism moves the central image by 2 hole pitches and IV-18 by 5.7.
    scene = _scene("fig6", power_prism_dioptres=10.0)
    scene = dataclasses.replace(scene, camera=dataclasses.replace(scene.camera, sensor_mm=300.0))
    truth = trace.truth(scene)
    pitch = scene.focal_length_px * scene.plate.pitch_mm / scene.object_distance_mm
    assert math.dist(truth[0].centroid_before, truth[0].centroid_after) > 1.9 * pitch
    assert max(math.dist(t.centroid_before, t.centroid_after) for t in truth) > 5 * pitch
    _, named = _run(scene, truth, seed=3)
    assert len(named) == len(truth)
    _assert_correct(truth, named)


def test_missing_holes_in_both_exposures(truths):
    scene, truth = truths["fig6"]
    drop = ("IV-3", "IV-6", "I-1", "II-7")
    labels, named = _run(scene, truth, drop_before=drop)
    assert set(labels.missing_before) == set(drop)
    _assert_correct(truth, named)
    assert len(named) == len(truth) - len(drop)


def test_a_hole_missing_only_after(truths):
    scene, truth = truths["fig9"]
    labels, named = _run(scene, truth, drop_after=("III-2", "IV-4", "I-2"))
    assert set(labels.missing_after) == {"III-2", "IV-4", "I-2"}
    _assert_correct(truth, named, missing=("III-2", "IV-4", "I-2"))


def test_extra_blobs_are_reported_not_named(truths):
    scene, truth = truths["fig6"]
    # One beside the centre, one between two rows, one on row I-II between two holes.
    centre = np.array(truth[0].centroid_before)
    on_row = (np.array(truth[1].centroid_before) + np.array(truth[2].centroid_before)) / 2
    extra = [tuple(centre + (9.0, 21.0)), (300.0, 1000.0), tuple(on_row)]
    labels, named = _run(scene, truth, extra_before=extra, extra_after=extra)
    _assert_correct(truth, named)
    assert len(named) == len(truth)
    assert len(labels.extra_before) == 3 and len(labels.extra_after) == 3


def test_an_after_exposure_of_another_pattern_is_refused(truths):
    scene, truth = truths["fig6"]
    rng = np.random.default_rng(5)
    before = [t.centroid_before for t in truth]
    after = [tuple(p) for p in rng.uniform(100, 1900, size=(len(truth), 2))]
    with pytest.raises(InputError, match="after.exr.*mismatched exposures"):
        label_exposures(scene, _blobs(before), _blobs(after), "before.exr", "after.exr")


def test_too_few_images_are_refused(truths):
    scene, truth = truths["fig6"]
    before = [t.centroid_before for t in truth[:4]]
    with pytest.raises(InputError, match="before.exr: too few hole images"):
        label_exposures(scene, _blobs(before), _blobs(before), "before.exr", "after.exr")


def test_an_exposure_at_another_scale_is_refused(truths):
    scene, truth = truths["fig6"]
    centre = np.array(truth[0].centroid_before)
    before = [tuple(centre + 1.3 * (np.array(t.centroid_before) - centre)) for t in truth]
    with pytest.raises(InputError, match="not of this scene"):
        label_exposures(scene, _blobs(before), _blobs(before), "before.exr", "after.exr")


def test_a_missing_central_image_is_refused_not_replaced(truths):
    scene, truth = truths["fig6"]
    with pytest.raises(InputError, match="before.exr: .*is the central image missing"):
        _run(scene, truth, drop_before=("0",))
    with pytest.raises(InputError, match="after.exr: .*is the deviated central image missing"):
        _run(scene, truth, drop_after=("0",))
