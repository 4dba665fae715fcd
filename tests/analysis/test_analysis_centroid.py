"""The centroider on synthetic images with exact area coverage (numpy only, no Blender)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from prismlab.analysis import synthetic
from prismlab.analysis.blobs import find_blobs
from prismlab.scene.errors import InputError

# The hole image of scenes/fig6.toml at 2000 px: 3.175 mm x (v/u) / 0.12 mm = 13.4 px across.
FIG6_RADIUS_PX = 3.175 / 2 * (90.9 * (1 + 1 / 1.97)) / (90.9 * 2.97) / 0.12


def _grid_of_discs(rng, shape=(420, 420), step=52, radius=FIG6_RADIUS_PX, b=None, level=1.0):
    """Discs (or axis-aligned ellipses) at random sub-pixel offsets on a grid; returns (image, centres)."""
    image = np.zeros(shape)
    centres = []
    for gy in range(40, shape[0] - 40, step):
        for gx in range(40, shape[1] - 40, step):
            cx, cy = gx + rng.random(), gy + rng.random()
            synthetic.paint_ellipse(image, cx, cy, radius, b, level)
            centres.append((cx, cy))
    return image, np.array(centres)


def _errors(blobs, centres):
    found = blobs.positions()
    assert len(found) == len(centres)
    d = np.hypot(*(found[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
    return d.min(axis=1)


def test_exact_coverage_paints_the_exact_area():
    image = np.zeros((40, 40))
    synthetic.paint_ellipse(image, 19.37, 20.81, 6.7)
    assert image.sum() == pytest.approx(math.pi * 6.7**2, rel=1e-12)
    assert image.max() == pytest.approx(1.0) and image.min() >= 0.0
    image[:] = 0
    synthetic.paint_ellipse(image, 20.02, 19.5, 7.3, 4.1, level=2.5)
    assert image.sum() == pytest.approx(2.5 * math.pi * 7.3 * 4.1, rel=1e-12)
    # A pixel cut exactly in half by a vertical edge through its centre.
    assert float(synthetic.unit_disc_coverage(-0.5, 0.0, -0.01, 0.01)) == pytest.approx(0.01, rel=1e-9)


def test_centroid_of_subpixel_discs_within_0002_px():
    rng = np.random.default_rng(7)
    image, centres = _grid_of_discs(rng)
    err = _errors(find_blobs(image, "synthetic"), centres)
    assert err.max() <= 0.002
    assert np.sqrt(np.mean(err**2)) <= 0.0015


def test_centroid_of_subpixel_ellipses_within_0002_px():
    rng = np.random.default_rng(8)
    image, centres = _grid_of_discs(rng, radius=7.5, b=5.6)
    err = _errors(find_blobs(image, "synthetic"), centres)
    assert err.max() <= 0.002


def test_centroid_is_independent_of_the_backlight_level_and_a_flat_background():
    rng = np.random.default_rng(9)
    image, centres = _grid_of_discs(rng, level=3.7)
    blobs = find_blobs(image + 0.02, "synthetic")
    assert blobs.backlight == pytest.approx(3.72, abs=1e-9)
    assert _errors(blobs, centres).max() <= 0.002
    assert blobs.blobs[0].area_px == pytest.approx(math.pi * FIG6_RADIUS_PX**2, rel=1e-6)


def test_neighbouring_images_do_not_leak_into_each_others_windows():
    # Gaps of 3 px between the discs' edges: each window reaches into the neighbour's territory.
    image = np.zeros((60, 90))
    centres = np.array([(20.3, 30.1), (20.3 + 2 * FIG6_RADIUS_PX + 3.0, 30.4), (70.0, 30.0)])
    for cx, cy in centres:
        synthetic.paint_ellipse(image, cx, cy, FIG6_RADIUS_PX)
    assert _errors(find_blobs(image, "synthetic"), centres).max() <= 0.002


def test_a_firefly_does_not_set_the_detection_level():
    rng = np.random.default_rng(10)
    image, centres = _grid_of_discs(rng)
    image[5, 5] = 500.0
    blobs = find_blobs(image, "synthetic")
    assert blobs.backlight == pytest.approx(1.0)
    assert len(blobs.blobs) == len(centres) + 1


def test_images_cut_by_the_frame_edge_are_set_aside():
    image = np.zeros((60, 60))
    synthetic.paint_ellipse(image, 2.0, 30.0, FIG6_RADIUS_PX)
    synthetic.paint_ellipse(image, 30.0, 30.0, FIG6_RADIUS_PX)
    blobs = find_blobs(image, "synthetic")
    assert len(blobs.blobs) == 1 and len(blobs.at_edge) == 1


@pytest.mark.parametrize(
    "image, message",
    [
        (np.zeros((50, 50)), "empty image"),
        (np.ones((50, 50)), "saturated image"),
    ],
)
def test_empty_and_saturated_images_are_refused(image, message):
    with pytest.raises(InputError, match=message) as info:
        find_blobs(image, "somewhere/before.exr")
    assert "somewhere/before.exr" in str(info.value)
