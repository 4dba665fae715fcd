"""`prismlab model`: Tables 4, 6, 7 and Figs. 1-4 against the numbers printed in the paper."""
from __future__ import annotations

import csv
import io
import re

import pytest

from prismlab import cli
from prismlab.report import paper_values
from prismlab.report import model_tables as mt
from prismlab.scene.errors import InputError

# Table 4 as printed (paper_values.TABLE4): beta -> D_r, D_t, D_r/D_t, D_r/f tan eps_0, D_t/f tan eps_0.
PAPER_TABLE4 = paper_values.TABLE4
TABLE4_PRINTED = ("D_r_mm", "D_t_mm", "D_r_over_D_t", "D_r_over_f_tan_eps0", "D_t_over_f_tan_eps0")
TABLE4_UNIT = {"D_r_mm": 0.001, "D_t_mm": 0.001, "D_r_over_D_t": 0.01, "D_r_over_f_tan_eps0": 0.01,
               "D_t_over_f_tan_eps0": 0.01}
# Cells where our value differs from the paper's by a unit or more (docs/model.md):
# 22.5 deg: the paper's D_r = 0.021 does not follow from Eq. (9) (0.02194), and its ratios were computed from it;
# 45 deg: Eq. (9) gives 0.16253 and Eq. (12) 0.04854, just above the rounding boundaries; the paper has 0.162, 0.048.
TABLE4_DIFFERS = {
    (22.5, "D_r_mm"): 0.022, (22.5, "D_r_over_D_t"): 2.44, (22.5, "D_r_over_f_tan_eps0"): 0.34,
    (45.0, "D_r_mm"): 0.163, (45.0, "D_t_mm"): 0.049, (45.0, "D_r_over_D_t"): 3.33,
    (45.0, "D_r_over_f_tan_eps0"): 2.51, (45.0, "D_t_over_f_tan_eps0"): 0.75,
}


@pytest.fixture(scope="module")
def table4():
    return mt.model_table("table4")


def _rows(table):
    return [dict(zip(table.columns, row)) for row in table.rows]


def test_table4_columns(table4):
    assert table4.columns[:8] == ("beta_deg", "D_r_mm", "D_t_mm", "D_r_over_D_t", "D_r_over_f_tan_eps0",
                                  "D_t_over_f_tan_eps0", "D_r_exact_mm", "D_t_exact_mm")
    assert tuple(table4.column("beta_deg")) == (0.0, 7.5, 15.0, 22.5, 30.0, 37.5, 45.0)  # Table 4's rows


def test_table4_reproduces_the_paper(table4):
    differs = {}
    for row in _rows(table4):
        paper = dict(zip(TABLE4_PRINTED, PAPER_TABLE4[row["beta_deg"]]))
        for col in TABLE4_PRINTED:
            if paper[col] is None:
                assert row[col] is None
                continue
            off = abs(row[col] - paper[col]) / TABLE4_UNIT[col]
            if col in ("D_r_mm", "D_t_mm"):
                assert off < 1.0 + 1e-6, (row["beta_deg"], col, row[col], paper[col])
            if off > 1e-6:
                differs[(row["beta_deg"], col)] = row[col]
    assert differs == pytest.approx(TABLE4_DIFFERS, abs=1e-9)


def test_table4_ratio_columns_are_computed_the_papers_way():
    """The paper's own ratios follow from its printed D_r, D_t and 0.065 mm, by our procedure, at every row."""
    for beta, (D_r, D_t, *ratios) in PAPER_TABLE4.items():
        assert mt.paper_ratios(D_r, D_t) == tuple(ratios), beta


def test_table4_exact_trace_columns_round_like_the_model(table4):
    for row in _rows(table4):
        assert mt.round_half_up(row["D_r_exact_mm"], 3) == row["D_r_mm"]
        assert mt.round_half_up(row["D_t_exact_mm"], 3) == row["D_t_mm"]


def test_table4_unrounded_ratios(table4):
    row = _rows(table4)[1]  # 7.5 deg: 0.002/0.001 printed as 2.00, the model's ratio is 2.22
    assert row["D_r_over_D_t"] == 2.00
    assert row["D_r_over_D_t_model"] == pytest.approx(2.2202, abs=1e-4)


PAPER_TABLE6 = paper_values.TABLE6  # eps_0 (minutes): f tan eps_0 for f = 130, 150, 210 mm
TABLE6_DIFFERS = {(0.25, 130): 0.009, (0.50, 210): 0.031, (0.75, 210): 0.046, (1.50, 150): 0.065,
                  (1.50, 210): 0.092, (2.00, 130): 0.076, (2.50, 130): 0.095, (2.50, 210): 0.153,
                  (3.00, 150): 0.131}


def test_table6_within_one_unit():
    table = mt.model_table("table6")
    assert tuple(table.column("eps_0_arcmin")) == (0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0)  # Table 6's rows
    differs = {}
    for row in _rows(table):
        for f, paper in zip(paper_values.TABLE6_FOCAL_MM, PAPER_TABLE6[row["eps_0_arcmin"]]):
            ours = row[f"f_tan_eps0_f{f:g}_mm"]
            assert abs(ours - paper) < 0.001 + 1e-9
            assert abs(row[f"f_tan_eps0_f{f:g}_model_mm"] - paper) < 0.0011
            if abs(ours - paper) > 1e-9:
                differs[(row["eps_0_arcmin"], int(f))] = ours
    assert differs == pytest.approx(TABLE6_DIFFERS, abs=1e-9)


PAPER_TABLE7 = paper_values.TABLE7
TABLE7_COLUMNS = ("f_tan_eps0_30deg_mm", "f_tan_eps0_37_5deg_mm", "f_tan_eps0_45deg_mm")


def test_table7_the_papers_way_and_the_model():
    table = mt.model_table("table7")
    differs, model_off = {}, {}
    for row in _rows(table):
        for col, paper in zip(TABLE7_COLUMNS, PAPER_TABLE7[row["D_t_mm"]]):
            assert abs(row[col] - paper) < 0.001 + 1e-9
            if abs(row[col] - paper) > 1e-9:
                differs[(row["D_t_mm"], col)] = row[col]
            model_off[(row["D_t_mm"], col)] = abs(mt.round_half_up(row[col.replace("_mm", "_model_mm")], 3) - paper)
    assert differs == pytest.approx({(0.030, "f_tan_eps0_37_5deg_mm"): 0.065,
                                     (0.045, "f_tan_eps0_37_5deg_mm"): 0.098}, abs=1e-9)
    # the unrounded model: the paper's 30 deg column came from the rounded ratio 0.26 (model 0.266)
    assert max(model_off.values()) == pytest.approx(0.004, abs=1e-9)
    assert model_off[(0.045, "f_tan_eps0_30deg_mm")] == pytest.approx(0.004, abs=1e-9)
    assert all(v < 0.0015 for (_, col), v in model_off.items() if col != "f_tan_eps0_30deg_mm")


def test_fig1_eps_P_and_eps_T():
    rows = _rows(mt.model_table("fig1"))
    assert [r["beta_deg"] for r in rows] == [2.5 * i for i in range(19)]
    assert rows[0]["eps_P_arcmin"] == pytest.approx(1.5, abs=1e-12)
    # "becoming almost double eps_0 at beta = 45 deg"
    assert rows[-1]["eps_P_arcmin"] == pytest.approx(2.6125, abs=1e-4)
    for r in rows:
        assert r["eps_T_arcmin"] > r["eps_P_arcmin"]  # "eps_T is appreciably larger than eps_P"
        assert r["eps_P_exact_arcmin"] == pytest.approx(r["eps_P_arcmin"], abs=2e-5)
    eps_P = [r["eps_P_arcmin"] for r in rows]
    assert eps_P == sorted(eps_P)


def test_fig2_point_of_symmetry():
    rows = _rows(mt.model_table("fig2"))
    assert rows[0]["beta_deg"] == 7.5 and rows[-1]["beta_deg"] == 45.0
    by_beta = {r["beta_deg"]: r for r in rows}
    for k, beta in paper_values.FIG4_NEUTRALIZED_DEG.items():   # Sec. 2.3: 0.135, 0.146, 0.162 mm
        assert by_beta[beta]["f_eps_T_mm"] == pytest.approx(paper_values.FIG4_F_EPS_T_MM[k], abs=0.0006)
    for r in rows:
        assert mt.round_half_up(r["f_eps0_mm"], 3) == paper_values.F_EPS0_MM
        assert r["f_eps_T_mm"] > r["f_eps0_mm"]  # "the values of f eps_T are in all cases greater"


def test_fig3_compensation_at_45_degrees():
    rows = {r["beta_deg"]: r for r in _rows(mt.model_table("fig3"))}
    assert min(rows) == -45.0 and max(rows) == 45.0
    for suffix in ("_mm", "_exact_mm"):
        assert abs(rows[45.0]["D_T_minus_D_P" + suffix]) < 0.0003
        assert abs(rows[-45.0]["D_T_minus_D_P" + suffix]) < 0.0003
        for beta in (7.5, 15.0, 22.5, 30.0, 37.5):
            # "D_T greater than D_P" (in magnitude, on both sides of the diameter); "the difference is not great"
            assert 0 < rows[beta]["D_T_minus_D_P" + suffix] < 0.011
            assert 0 < -rows[-beta]["D_T_minus_D_P" + suffix] < 0.011
        assert rows[45.0]["D_P" + suffix] == pytest.approx(0.1627, abs=1e-4)
        assert rows[-45.0]["D_P" + suffix] == pytest.approx(-0.1624, abs=1e-4)


def test_fig4_curves_and_bar_graph():
    table = mt.model_table("fig4")
    rows = {r["beta_deg"]: r for r in _rows(table)}
    for suffix in ("_mm", "_exact_mm"):
        def worst(k):
            return max(abs(r[f"D_curve{k}{suffix}"]) for r in rows.values())
        # curves 3, 4, 5 neutralize at 30, 37.5, 45 deg
        for k, beta in ((3, 30.0), (4, 37.5), (5, 45.0)):
            assert abs(rows[beta][f"D_curve{k}{suffix}"]) < 0.001
            assert abs(rows[-beta][f"D_curve{k}{suffix}"]) < 0.001
        # curve 2 reduces curve 1's asymmetry; curves 3-5 are "markedly lower" than both
        assert worst(2) < 0.65 * worst(1)
        assert max(worst(3), worst(4), worst(5)) < 0.3 * worst(2)
        for k in range(1, 6):
            assert rows[0.0][f"D_curve{k}{suffix}"] == 0.0
    for r in rows.values():
        for k in range(1, 6):
            assert r[f"D_curve{k}_exact_mm"] == pytest.approx(r[f"D_curve{k}_mm"], abs=0.001)
    bar = re.findall(r"curve (\d) \([^)]*\): model (\d+\.\d+), exact (\d+\.\d+)", table.notes[-1])
    assert [int(k) for k, _, _ in bar] == [1, 2, 3, 4, 5]
    for (_, model, exact), paper in zip(bar, (0.0, *paper_values.FIG4_F_EPS_T_MM.values())):
        assert float(model) == pytest.approx(paper, abs=0.0006)
        assert float(exact) == pytest.approx(float(model), abs=1e-4)


def test_unknown_table_is_an_input_error():
    with pytest.raises(InputError, match="table5"):
        mt.model_table("table5")


def test_cli_model_table4_csv(capsys):
    assert cli.main(["model", "table4", "--format", "csv"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert [float(r["beta_deg"]) for r in rows] == [0.0, 7.5, 15.0, 22.5, 30.0, 37.5, 45.0]
    by_beta = {float(r["beta_deg"]): r for r in rows}
    assert float(by_beta[30.0]["D_r_mm"]) == 0.045
    assert float(by_beta[30.0]["D_t_over_f_tan_eps0"]) == 0.26
    assert by_beta[0.0]["D_r_over_D_t"] == ""
    assert float(by_beta[45.0]["D_t_exact_mm"]) == pytest.approx(0.048541, abs=1e-6)


def test_cli_model_markdown(capsys):
    assert cli.main(["model", "table7"]) == 0
    out = capsys.readouterr().out
    assert "| D_t_mm |" in out and "| 0.015 | 0.058 | 0.033 | 0.020 |" in out


def test_cli_model_help(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["model", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for name in ("table4", "table6", "table7", "fig1", "fig2", "fig3", "fig4", "--format"):
        assert name in out
