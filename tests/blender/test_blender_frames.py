"""A frame the user types, rendered and analyzed: ``prismlab render fig6 --resolution 400 300`` (and 200 150)
photographs every target inside the frame, names the two left out once, and ``prismlab analyze`` finds and
matches every target photographed; a frame with nothing measurable is refused before anything is written."""
from __future__ import annotations

import json

import pytest

from prismlab import cli

pytestmark = pytest.mark.blender


@pytest.mark.parametrize("w, h", [(400, 300), (200, 150)])
def test_fig6_in_a_4_3_frame_renders_and_every_target_in_it_is_measured(w, h, tmp_path, capsys):
    out = tmp_path / "fig6"
    assert cli.main(["render", "fig6", "--resolution", str(w), str(h), "--samples", "16", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    note = f"note: 2 targets fall outside the {w} x {h} px frame and are not photographed: I-18, IV-18"
    assert err.splitlines().count(note) == 1
    assert cli.main(["analyze", str(out), "--no-figures", "--threshold", "1"]) == 0
    printed = capsys.readouterr()
    assert "warning" not in printed.err
    summary = json.loads((out / "summary.json").read_text())
    targets = summary["targets"]
    assert (targets["in_layout"], targets["found_before"], targets["matched_after"]) == (47, 47, 47)
    assert targets["missing_before"] == targets["missing_after"] == []
    assert targets["outside_frame"] == ["I-18", "IV-18"]
    record = json.loads((out / "scene.json").read_text())
    assert record["scene"]["camera"]["outside_frame"] == ["I-18", "IV-18"]
    assert record["scene"]["camera"]["resolution_px"] == [w, h]


def test_a_frame_with_nothing_measurable_is_refused_naming_the_preset(tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["render", "fig6", "--resolution", "400", "8", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("prismlab: error: preset fig6: --resolution 400 8: nothing measurable remains")
    assert "site-packages" not in err and "/presets/" not in err
    assert not out.exists()
