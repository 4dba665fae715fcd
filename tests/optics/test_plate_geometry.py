"""The plate's front sheet (``hole_plate.plate_geometry``, no Blender): a crack-free mesh with exactly its
holes cut out, built in seconds even for hundreds of targets."""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

import small_scenes
from conftest import SCENES
from prismlab.optics import hole_plate, polygons
from prismlab.scene import reader


def _shoelace(polygons: np.ndarray) -> np.ndarray:
    """Signed areas of polygons (F, N, 2) of one vertex count: > 0 counter-clockwise."""
    x, y = polygons[..., 0], polygons[..., 1]
    return 0.5 * (x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y).sum(axis=1)


def _edges(faces: np.ndarray) -> np.ndarray:
    """The undirected edges (E, 2) of faces (F, N) of one vertex count, each as (lower, higher) vertex index."""
    pairs = np.stack([faces, np.roll(faces, -1, axis=1)], axis=-1).reshape(-1, 2)
    return np.sort(pairs, axis=1)


def _dense(n: int, pitch_mm: float, hole_mm: float):
    data = tomllib.loads((SCENES / "fig6.toml").read_text())
    data["plate"].update(holes_per_semidiagonal=n, pitch_mm=pitch_mm, hole_diameter_mm=hole_mm)
    data["plate"].pop("keep_every", None)
    return reader.from_dict(data)


@pytest.mark.parametrize("scene", [
    reader.from_dict(tomllib.loads('title = "small"\n' + small_scenes.PLATE + "[render]\nsamples = 4\n")),
    reader.from_dict(tomllib.loads((SCENES / "fig6.toml").read_text())),
    _dense(100, 2.286, 0.8),  # 401 targets
], ids=["small", "fig6", "401_targets"])
def test_plate_sheet_is_the_square_less_its_holes_without_cracks(scene):
    xy, faces, rings = hole_plate.plate_geometry(scene)
    assert len(rings) == len(scene.targets())
    by_length = {n: np.array([f for f in faces if len(f) == n]) for n in {len(f) for f in faces}}
    areas = np.concatenate([_shoelace(xy[f]) for f in by_length.values()])
    assert np.all(areas > 0)  # every face wound counter-clockwise seen from the camera
    big = hole_plate.plate_half_size_mm(scene)
    holes = sum(polygons.polygon_area(xy[r]) for r in rings)
    assert areas.sum() == pytest.approx((2 * big) ** 2 - holes, rel=1e-12)
    # every edge is shared by two faces but the plate's outline (8 edges) and the holes' rims (each once):
    # no T-junction, no crack for light to leak through
    edges, counts = np.unique(np.concatenate([_edges(f) for f in by_length.values()]), axis=0, return_counts=True)
    once = set(map(tuple, edges[counts == 1].tolist()))
    rims = set(map(tuple, np.concatenate([_edges(np.asarray(r)[None]) for r in rings]).tolist()))
    assert set(counts.tolist()) <= {1, 2} and rims <= once and len(once - rims) == 8
    # each hole's ring is centred on its target
    for ring, target in zip(sorted(rings, key=lambda r: tuple(np.round(xy[r].mean(axis=0), 6))),
                            sorted(scene.targets(), key=lambda t: tuple(np.round(t.position_mm[:2], 6)))):
        assert np.allclose(xy[ring].mean(axis=0), target.position_mm[:2], atol=1e-9)
