"""Each geometry of a sweep kept on one worker (issue 24: a worker traces a geometry and builds its target once):
the throughput sweep's two prism azimuths on two workers, three items each; a geometry larger than its share
split; one worker: no preference; the items of one geometry submitted together."""
from __future__ import annotations

from pathlib import Path

from prismlab.studies.sweep import by_geometry, geometry_homes, load_sweep

SWEEPS = Path(__file__).resolve().parents[2] / "sweeps"


def test_each_geometry_has_one_home():
    items = list(load_sweep(SWEEPS / "throughput.toml").items)
    home = geometry_homes(items, ["tcp://b:2", "tcp://a:1"])
    by_worker: dict[str, list[str]] = {}
    for item in items:
        by_worker.setdefault(home[item.id][0], []).append(item.id)
    assert sorted(by_worker.values()) == [["0000", "0002", "0004"], ["0001", "0003", "0005"]]
    azimuths = {w: {i.varied["prism.base_azimuth_deg"] for i in items if i.id in ids} for w, ids in by_worker.items()}
    assert all(len(a) == 1 for a in azimuths.values())
    four = geometry_homes(items, [f"tcp://w:{k}" for k in range(4)])
    counts = sorted(list(four.values()).count([w]) for w in {v[0] for v in four.values()})
    assert counts == [1, 1, 2, 2] and geometry_homes(items, ["tcp://a:1"]) == {}
    assert [i.id for i in by_geometry(items)] == ["0000", "0002", "0004", "0001", "0003", "0005"]
