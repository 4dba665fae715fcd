"""``prismlab analyze`` on small real Cycles renders (300 px, 16 samples) of fig6 and fig9.

At 300 px a hole image is 2 px across, so positions are good to a few
hundredths of a pixel only; what these tests hold is that every target is
found, named and matched correctly on real renders, with blanked holes, a
displacement of one hole pitch, and (fig9) the principal section at 45 deg to
both rows.
"""
from __future__ import annotations

import csv
import io
import json
import math

import pytest

from conftest import SCENES
from prismlab import cli

pytestmark = pytest.mark.blender


@pytest.fixture(scope="module", params=["fig6", "fig9"])
def rendered(request, tmp_path_factory):
    name = request.param
    out = tmp_path_factory.mktemp(f"render-{name}")
    assert cli.main(["render", str(SCENES / f"{name}.toml"), "--out", str(out), "--force",
                     "--resolution", "300", "300", "--samples", "16"]) == 0
    assert cli.main(["analyze", str(out)]) == 0
    return name, out


def test_every_target_found_named_and_matched(rendered):
    name, out = rendered
    rows = list(csv.DictReader(io.StringIO((out / "measurements.csv").read_text())))
    assert len(rows) == {"fig6": 49, "fig9": 37}[name]
    for r in rows:
        # Each image lies at its own target's truth (the holes are 8 px apart at 300 px).
        assert float(r["err_before_px"]) < 0.15 and float(r["err_after_px"]) < 0.15, r["label"]
    s = json.loads((out / "summary.json").read_text())
    assert s["targets"]["missing_before"] == [] and s["targets"]["missing_after"] == []
    assert s["extra_blobs_px"] == {"before": [], "after": []}
    assert s["error_vs_centroid_truth_px"]["after"]["rms_px"] < 0.08


def test_prism_estimated_from_the_render(rendered):
    name, out = rendered
    s = json.loads((out / "summary.json").read_text())
    base = {"fig6": 225.0, "fig9": 180.0}[name]
    assert s["principal_section"]["base_azimuth_deg"] == pytest.approx(base, abs=1.0)
    assert s["central_image"]["separation_mm"] == pytest.approx(s["central_image"]["separation_exact_mm"], abs=0.06)
    assert s["f_tan_eps0_mm"]["mean"] == pytest.approx(s["f_tan_eps0_mm"]["exact_trace_mean"], abs=0.5)
    rows = {r["label"]: r for r in csv.DictReader(io.StringIO((out / "distortion.csv").read_text()))}
    outer = {"fig6": ("IV-18", "I-18"), "fig9": ("IV-18", "I-18")}[name]
    for label in outer:
        for q in ("D_r", "D_t"):
            assert float(rows[label][f"{q}_mm"]) == pytest.approx(float(rows[label][f"{q}_exact_mm"]), abs=0.1)
    if name == "fig9":
        for label in ("I-18", "II-18", "III-18", "IV-18"):
            assert abs(float(rows[label]["D_t_mm"])) > 1.5 and abs(float(rows[label]["d_radial_mm"])) > 5.0
    assert math.isfinite(s["seconds"]["total"])
