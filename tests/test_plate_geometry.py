"""The plate's front sheet (``geometry.plate_geometry``, no Blender): a crack-free mesh with exactly its
holes cut out, built in seconds even for hundreds of targets."""
from __future__ import annotations

import tomllib
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

import small_scenes
from prismlab import geometry, spec
from prismlab.optics import trace

SCENES = Path(__file__).parents[1] / "scenes"


def _dense(n: int, pitch_mm: float, hole_mm: float):
    data = tomllib.loads((SCENES / "fig6.toml").read_text())
    data["plate"].update(holes_per_semidiagonal=n, pitch_mm=pitch_mm, hole_diameter_mm=hole_mm)
    data["plate"].pop("keep_every", None)
    return spec.from_dict(data)


@pytest.mark.parametrize("scene", [
    spec.from_dict(tomllib.loads('title = "small"\n' + small_scenes.PLATE + "[render]\nsamples = 4\n")),
    spec.from_dict(tomllib.loads((SCENES / "fig6.toml").read_text())),
    _dense(100, 2.286, 0.8),  # 401 targets
], ids=["small", "fig6", "401_targets"])
def test_plate_sheet_is_the_square_less_its_holes_without_cracks(scene):
    xy, faces, rings = geometry.plate_geometry(scene)
    assert len(rings) == len(scene.targets())
    pts = [xy[f] for f in faces]
    areas = np.array([trace.polygon_area(p) for p in pts])
    assert np.all(areas > 0)  # every face wound counter-clockwise seen from the camera
    big = geometry.plate_half_size_mm(scene)
    holes = sum(trace.polygon_area(xy[r]) for r in rings)
    assert areas.sum() == pytest.approx((2 * big) ** 2 - holes, rel=1e-12)
    # every edge is shared by two faces but the plate's outline (8 edges) and the holes' rims (each once):
    # no T-junction, no crack for light to leak through
    edges = Counter(tuple(sorted((f[k], f[(k + 1) % len(f)]))) for f in faces for k in range(len(f)))
    once = {e for e, c in edges.items() if c == 1}
    rims = {tuple(sorted((int(r[k]), int(r[(k + 1) % len(r)])))) for r in rings for k in range(len(r))}
    assert set(edges.values()) <= {1, 2} and rims <= once and len(once - rims) == 8
    # each hole's ring is centred on its target
    for ring, target in zip(sorted(rings, key=lambda r: tuple(np.round(xy[r].mean(axis=0), 6))),
                            sorted(scene.targets(), key=lambda t: tuple(np.round(t.position_mm[:2], 6)))):
        assert np.allclose(xy[ring].mean(axis=0), target.position_mm[:2], atol=1e-9)
