"""Cycles traces a pixel's first sample through the pixel centre (the fit's model of a rendered pixel,
``analysis.fit.first_sample_weight``; docs/analysis.md): with one sample a render is exactly the image of
the pixel centres inside the exact outlines, with two every such pixel is at least half lit.  (A pixel
centre within about 5e-4 px of an outline may fall either way: Cycles maps the centre through its
filter table; at most 2 such pixels are allowed per exposure.)"""
from __future__ import annotations

import numpy as np
import pytest

from conftest import SCENES
from prismlab.render_folder import EXPOSURES
from prismlab import cli
from prismlab.analysis import fit
from prismlab.analysis.inputs import load_render_folder
from prismlab.optics import trace

pytestmark = pytest.mark.blender

SCENE = SCENES / "aerial_150mm.toml"


def _centres_inside(scene, exposure: str) -> np.ndarray:
    from matplotlib.path import Path as PolygonPath  # here: the pure run collects this module too

    w, h = scene.camera.resolution_px
    inside = np.zeros((h, w), dtype=bool)
    for target in scene.targets():
        poly = trace.image_outline_px(scene, target, exposure, 2048)
        x0, y0 = np.floor(poly.min(axis=0)).astype(int) - 1
        x1, y1 = np.ceil(poly.max(axis=0)).astype(int) + 2
        xs, ys = np.meshgrid(np.arange(x0, x1), np.arange(y0, y1))
        hit = PolygonPath(poly).contains_points(np.column_stack([xs.ravel(), ys.ravel()])).reshape(xs.shape)
        inside[y0:y1, x0:x1] |= hit
    return inside


@pytest.mark.parametrize("samples", [1, 2])
def test_first_sample_goes_through_the_pixel_centre(tmp_path, samples):
    out = tmp_path / f"s{samples}"
    assert cli.main(["render", str(SCENE), "--out", str(out), "--resolution", "800", "800",
                     "--samples", str(samples)]) == 0
    folder = load_render_folder(out)
    assert fit.first_sample_weight(folder.record["render"]) == 1 / samples
    for exposure in EXPOSURES:
        image = getattr(folder, exposure).image / folder.scene.render.backlight_strength
        centres = _centres_inside(folder.scene, exposure)
        assert centres.sum() > 100
        if samples == 1:
            assert np.all((np.abs(image) < 1e-6) | (np.abs(image - 1) < 1e-6))
            assert np.count_nonzero((image > 0.5) != centres) <= 2
        else:
            # The centre sample is one of the two: a pixel whose centre is lit has at least half.
            assert np.count_nonzero(image[centres] < 0.5 - 1e-6) + np.count_nonzero(image[~centres] > 0.5 + 1e-6) <= 2
            # ... and the other sample is not at the centre: edge pixels at one half.
            assert np.count_nonzero(np.abs(image - 0.5) < 1e-6) > 50
