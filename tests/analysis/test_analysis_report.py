"""``prismlab analyze`` end to end on synthetic render folders at the presets' full 2000 px.

The exposures are exact-area-coverage discs at the trace's centroid truth, so
every measured quantity must equal the exact one to the centroider's accuracy.
"""
from __future__ import annotations

import csv
import io
import json
import math
import shutil
from pathlib import Path

import pytest

from conftest import SCENES
from prismlab import cli
from prismlab.report import paper_values
from prismlab.analysis import synthetic
from prismlab.optics import checks, trace
from prismlab.report import analysis_report

OUTPUTS = ("measurements.csv", "distortion.csv", "table1.md", "table1.csv", "table2.md", "table2.csv",
           "summary.json", "double_exposure.png", "distortion.png")
PX_MM = 0.12  # pixel pitch of the presets


def _render(tmp_path_factory, name: str, drop_after=(), extra_after=()):
    scene = checks.load_scene(SCENES / f"{name}.toml")
    truth = trace.truth(scene)
    folder = tmp_path_factory.mktemp(name)
    after = [t.centroid_after for t in truth if t.target.label not in drop_after] + list(extra_after)
    synthetic.write_render_folder(folder, scene, [t.centroid_before for t in truth], after,
                                  scene_file=f"scenes/{name}.toml")
    return folder


@pytest.fixture(scope="module")
def fig6(tmp_path_factory):
    folder = _render(tmp_path_factory, "fig6")
    assert cli.main(["analyze", str(folder), "--strict"]) == 0
    return folder


@pytest.fixture(scope="module")
def fig9(tmp_path_factory):
    folder = _render(tmp_path_factory, "fig9", drop_after=("II-10",), extra_after=((1500.0, 400.0),))
    assert cli.main(["analyze", str(folder), "--no-figures"]) == 0  # its tests read the tables, not the PNGs
    return folder


def _csv(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(path.read_text())))


def _f(x: str) -> float:
    return float(x) if x else math.nan


def test_every_output_is_written_and_parses(fig6):
    for name in OUTPUTS:
        assert (fig6 / name).stat().st_size > 0, name
    assert (fig6 / "double_exposure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((fig6 / "summary.json").read_text())
    assert summary["pixel_convention"].startswith("OpenCV")
    assert sorted(summary["outputs"]) == sorted(OUTPUTS)


def test_measurements_agree_with_centroid_truth(fig6):
    rows = _csv(fig6 / "measurements.csv")
    assert len(rows) == 49
    assert list(rows[0]) == list(analysis_report.MEASUREMENT_COLUMNS)
    for r in rows:
        assert _f(r["err_before_px"]) <= 0.002 and _f(r["err_after_px"]) <= 0.002, r["label"]
        assert math.hypot(_f(r["x_after"]) - _f(r["x_true_after"]), _f(r["y_after"]) - _f(r["y_true_after"])) \
            == pytest.approx(_f(r["err_after_px"]), abs=1e-12)
    summary = json.loads((fig6 / "summary.json").read_text())
    assert summary["error_vs_centroid_truth_px"]["after"]["rms_px"] <= 0.0015
    assert summary["targets"] == {"in_layout": 49, "found_before": 49, "matched_after": 49,
                                  "missing_before": [], "missing_after": [], "outside_frame": []}


def test_distortion_measured_equals_exact(fig6):
    rows = _csv(fig6 / "distortion.csv")
    for r in rows:
        for q in ("r_m", "r_p", "D_r", "t", "D_t", "d_radial", "d_tangential"):
            # 0.002 px per position, four positions: 0.008 px = 0.001 mm
            assert _f(r[f"{q}_mm"]) == pytest.approx(_f(r[f"{q}_exact_mm"]), abs=0.001), (r["label"], q)
    by = {r["label"]: r for r in rows}
    # Fig. 6: radial asymmetric distortion along III-IV, tangential along I-II, the radial the larger.
    assert _f(by["IV-15"]["D_r_mm"]) > 7.0 and _f(by["III-15"]["D_r_mm"]) < -5.5
    assert abs(_f(by["IV-15"]["D_t_mm"])) < 0.001
    assert _f(by["I-15"]["D_t_mm"]) == pytest.approx(_f(by["II-15"]["D_t_mm"]), abs=0.001)
    assert 2.0 < _f(by["I-15"]["D_t_mm"]) < _f(by["IV-15"]["D_r_mm"])
    # Washer's formulas: same sign and within 15 % of the exact trace at beta = 35 deg.
    for label, q in (("IV-15", "D_r"), ("III-15", "D_r"), ("I-15", "D_t")):
        assert _f(by[label][f"{q}_washer_mm"]) == pytest.approx(_f(by[label][f"{q}_exact_mm"]), rel=0.15)


def test_table1_and_table2_beside_the_paper(fig6):
    t1 = {r["target"]: r for r in _csv(fig6 / "table1.csv")}
    assert [k for k in t1] == [f"III-{k}" for k in (18, 15, 12, 9, 6, 3)] + ["0"] + [f"IV-{k}" for k in (3, 6, 9, 12, 15, 18)]
    assert _f(t1["III-15"]["r_p_paper_mm"]) == paper_values.TABLE1["III-15"][1]
    assert _f(t1["IV-15"]["D_r_paper_mm"]) == paper_values.TABLE1["IV-15"][2]
    # D_r is the half-difference, signed by side, as the paper prints it.
    assert _f(t1["IV-12"]["D_r_mm"]) == pytest.approx(-_f(t1["III-12"]["D_r_mm"]))
    assert _f(t1["IV-12"]["D_r_mm"]) == pytest.approx((_f(t1["IV-12"]["r_p_mm"]) - _f(t1["III-12"]["r_p_mm"])) / 2)
    # The reproduction: r_p within 1.5 mm and f tan eps0 within 0.6 mm of the printed values.
    for k in (3, 6, 9, 12, 15):
        for side in ("III", "IV"):
            row = t1[f"{side}-{k}"]
            assert _f(row["r_p_mm"]) == pytest.approx(_f(row["r_p_paper_mm"]), abs=1.5)
        assert _f(t1[f"III-{k}"]["f_tan_eps0_mm"]) == pytest.approx(_f(t1[f"III-{k}"]["f_tan_eps0_paper_mm"]), abs=0.6)
    t2 = {r["target"]: r for r in _csv(fig6 / "table2.csv")}
    assert len(t2) == 37
    assert _f(t2["0"]["t_mm"]) == pytest.approx(paper_values.TABLE2["0"][1], abs=0.01)
    for label, paper in paper_values.TABLE2.items():
        assert _f(t2[label]["t_paper_mm"]) == paper[1]
        assert _f(t2[label]["D_t_mm"]) == pytest.approx(paper[2], abs=0.3)
    assert "Washer (1957), Table 1" in (fig6 / "table1.md").read_text()


def test_summary_estimates_the_prism(fig6):
    s = json.loads((fig6 / "summary.json").read_text())
    assert s["principal_section"]["base_azimuth_deg"] == pytest.approx(225.0, abs=0.01)
    assert s["principal_section"]["base_azimuth_from_eq15_deg"] == pytest.approx(225.0, abs=0.05)
    assert s["principal_section"]["azimuth_deg"] == pytest.approx(45.0, abs=0.01)
    f = s["f_tan_eps0_mm"]
    assert sorted(f["per_target"], key=int) == ["3", "6", "9", "12", "15", "18"]
    assert f["mean"] == pytest.approx(f["exact_trace_mean"], abs=0.01)
    assert f["washer_computed"] == pytest.approx(137.04 * 0.05, abs=0.01)
    assert s["eps0_deg"]["from_eq6"] == pytest.approx(math.degrees(math.atan(f["mean"] / s["image_distance_mm"])))
    assert s["central_image"]["separation_mm"] == pytest.approx(paper_values.TABLE2["0"][1], abs=0.01)


def test_fig9_both_rows_show_radial_and_tangential_distortion(fig9):
    rows = {r["label"]: r for r in _csv(fig9 / "distortion.csv")}
    for label in ("I-18", "II-18", "III-18", "IV-18"):
        r = rows[label]
        assert abs(_f(r["d_radial_mm"])) > 5.0 and abs(_f(r["d_tangential_mm"])) > 1.5, label
        for q in ("D_r", "D_t", "d_radial"):
            assert _f(r[f"{q}_mm"]) == pytest.approx(_f(r[f"{q}_exact_mm"]), abs=0.001)
    s = json.loads((fig9 / "summary.json").read_text())
    assert s["principal_section"]["base_azimuth_deg"] == pytest.approx(180.0, abs=0.01)
    assert s["principal_section"]["base_azimuth_from_eq15_deg"] == pytest.approx(180.0, abs=0.05)
    assert s["targets"]["missing_after"] == ["II-10"]
    assert s["extra_blobs_px"]["after"] == [[pytest.approx(1500.0, abs=0.01), pytest.approx(400.0, abs=0.01)]]
    assert s["f_tan_eps0_mm"]["mean"] == pytest.approx(s["f_tan_eps0_mm"]["exact_trace_mean"], abs=0.01)
    measured = {r["label"]: r for r in _csv(fig9 / "measurements.csv")}
    assert measured["II-10"]["x_after"] == "" and measured["II-10"]["err_after_px"] == ""
    assert "_paper" not in (fig9 / "table1.md").read_text()


def test_strict_fails_above_the_threshold_and_still_writes(fig6, tmp_path, capsys):
    folder = tmp_path / "fig6"  # a copy: the other tests keep the module's analysis (and its figures)
    shutil.copytree(fig6, folder)
    (folder / "summary.json").unlink()
    assert cli.main(["analyze", str(folder), "--strict", "--threshold", "0.0001", "--no-figures"]) == 2
    s = json.loads((folder / "summary.json").read_text())
    assert s["strict"] == {"threshold_rms_px": 0.0001, "checked": True, "passed": False}
    err = capsys.readouterr().err
    assert "warning: before: RMS error against the centroid truth" in err and "exceeds 0.0001 px" in err
    assert err.splitlines()[-1] == "prismlab: --strict: 2 warnings"


def test_every_csv_of_the_analyzer_has_the_uncertainty_columns(fig6):
    """Every measured number the analyzer writes has its uncertainty beside it: each position its sigma_x,
    sigma_y and rho_xy (measurements.csv), each derived number its standard uncertainty ``<q>_u_mm``
    (distortion.csv, table1.csv, table2.csv), finite and non-negative wherever the number is."""
    checked = 0
    for name in ("measurements.csv", "distortion.csv", "table1.csv", "table2.csv"):
        rows = _csv(fig6 / name)
        columns = list(rows[0])
        if name == "measurements.csv":
            pairs = [(f"{c}_{e}", f"sigma_{c}_{e}_px") for e in ("before", "after") for c in "xy"]
            pairs += [(f"x_{e}", f"rho_xy_{e}") for e in ("before", "after")]
        else:
            measured = [c for c in columns if c.endswith("_mm") and not c.endswith(("_u_mm", "_washer_mm", "_exact_mm"))
                        and "paper" not in c]
            assert measured, name
            pairs = [(c, c[:-len("_mm")] + "_u_mm") for c in measured]
        for value, u in pairs:
            assert u in columns, (name, u)
            assert u.startswith("rho") or max(float(r[u]) for r in rows if r[u]) > 0, (name, u)
            for r in rows:
                if r[value] not in ("", None):
                    assert r[u] not in ("", None), (name, u, r)
                    x = float(r[u])
                    assert math.isfinite(x) and (x >= 0 or u.startswith("rho")), (name, u, r[u])
                    assert not u.startswith("rho") or -1.0 <= x <= 1.0, (name, u, x)
                    checked += 1
    assert checked > 700
