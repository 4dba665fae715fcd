"""``prismlab soak``: renders in one process, RSS after each, bit-identity; bad arguments refused."""
from __future__ import annotations

import json

import pytest

import small_scenes
from prismlab import cli

pytestmark = pytest.mark.blender


def test_soak_renders_n_times_and_reports_memory_per_render(tmp_path, capsys):
    scene = tmp_path / "plate.toml"
    scene.write_text(small_scenes.PLATE + "[render]\nsamples = 1\n")
    out = tmp_path / "soak"
    assert cli.main(["soak", str(scene), "--renders", "3", "--resolution", "60", "50", "--out", str(out)]) == 0
    data = json.loads((out / "soak.json").read_text())
    assert data["format"] == "prismlab-soak/1" and data["renders"] == 3 and len(data["rows"]) == 3
    assert all(r["rss_mb"] > 10 for r in data["rows"])
    assert data["growth_mb_per_render"] is not None and abs(data["growth_mb_per_render"]) < 50
    assert data["bit_identical"] is True
    assert "MB per render" in (out / "soak.md").read_text()
    assert "| 3 |" in capsys.readouterr().out
    # Refused in one line, nothing written: too few renders, a non-empty folder without --force.
    assert cli.main(["soak", str(scene), "--renders", "1", "--out", str(tmp_path / "x")]) == 2
    assert cli.main(["soak", str(scene), "--renders", "2", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-2].startswith("prismlab: error: --renders") and "not empty" in err[-1]
    assert not (tmp_path / "x").exists()
