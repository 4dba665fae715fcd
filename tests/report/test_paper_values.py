"""prismlab.report.paper_values: the paper's printed numbers agree with each other where the paper relates them."""
from __future__ import annotations

import math

import pytest

from prismlab.report import paper_values as pv


def test_table1_rows_are_symmetric_and_table2_d_t_is_t_minus_t0():
    assert [k for k in pv.TABLE1 if k.startswith("III")] == [f"III-{k}" for k in (18, 15, 12, 9, 6, 3)]
    for k in (3, 6, 9, 12, 15):
        iii, iv = pv.TABLE1[f"III-{k}"], pv.TABLE1[f"IV-{k}"]
        assert iii[0] == iv[0] and iii[2] == -iv[2]          # same beta; D_r signed by side
    t0 = pv.TABLE2["0"][1]
    assert t0 == pytest.approx(pv.CENTRAL_SEPARATION_MM, abs=0.05)
    for label, (beta, t, d_t) in pv.TABLE2.items():
        assert d_t == pytest.approx(t - t0, abs=1e-9), label
        if label != "0":
            mirror = ("II" if label.startswith("I-") else "I") + label[label.index("-"):]
            assert pv.TABLE2[mirror][0] == beta


def test_table3_ratio_columns_follow_from_its_eps_t_and_delta_from_its_ratios():
    eps_0 = pv.TABLE3[0][0]
    for beta, (eps_t, t_ratio, r_ratio, r_over_t, sec, delta) in pv.TABLE3.items():
        assert eps_t / eps_0 == pytest.approx(t_ratio, abs=6e-5), beta
        assert r_ratio / t_ratio == pytest.approx(r_over_t, abs=3e-4), beta
        true_sec = 1 / math.cos(math.radians(beta))
        if beta == 25:   # the misprint MISPRINTS names: 1.0134 for 1.1034
            assert sec == 1.0134 and round(true_sec, 4) == 1.1034
            assert "1.0134" in pv.MISPRINTS["Table 3, sec 25 deg"]
        else:
            assert sec == pytest.approx(true_sec, abs=6e-5), beta
        assert delta == pytest.approx(abs(r_over_t - round(true_sec, 4)), abs=1.1e-4), beta
        # Sec. 4.1's +-0.2 % holds for its own table except at 45 deg (0.27 %; the exact trace: 0.195 %)
        assert abs(r_over_t / true_sec - 1) <= (0.0027 if beta == 45 else pv.EQ8_MAX_DEPARTURE + 1e-4), beta


def test_table4_is_the_example_with_f_eps0():
    assert tuple(pv.TABLE4) == (0.0, 7.5, 15.0, 22.5, 30.0, 37.5, 45.0)
    assert pv.TABLE4[45.0][0] == pv.FIG3_F_EPS_T_MM == pv.FIG4_F_EPS_T_MM[5]   # D_P = D_T at 45 deg, tan^2 45 = 1
    assert pv.FIG4_F_EPS_T_MM[2] == pv.F_EPS0_MM
    assert pv.EXAMPLE_FOCAL_MM * math.tan(pv.EXAMPLE_ALPHA_ARCMIN / 2 / 60 * math.pi / 180) == pytest.approx(
        pv.F_EPS0_MM, abs=0.0005)   # thin prism of n = 1.5: eps_0 = alpha (n - 1) = alpha / 2


def test_table5_totals_and_the_counts_of_sec_4_3():
    totals = [sum(row[3 + k] for row in pv.TABLE5) for k in range(3)]
    assert totals == [8, 87, 18] and sum(totals) == 113
    for (lower, upper), nxt in zip(((r[1], r[2]) for r in pv.TABLE5), pv.TABLE5[1:]):
        assert lower < upper and nxt[1] == pytest.approx(upper + 0.001, abs=1e-9)
    assert pv.TABLE5[-1][2] == math.inf
    by_focal = dict(zip(pv.TABLE5_FOCAL_MM, totals))
    for (f, _, tol), text in pv.SEC43_COUNTS.items():
        assert f" of {by_focal[f]}" in text and tol in pv.D_T_TOLERANCES_MM


def test_tables_6_and_7_are_f_tan_eps0_to_a_thousandth():
    for eps0, row in pv.TABLE6.items():
        for f, printed in zip(pv.TABLE6_FOCAL_MM, row):
            assert f * math.tan(math.radians(eps0 / 60)) == pytest.approx(printed, abs=0.0011)
    # D_t is linear in f tan eps_0 at a given beta: each column of Table 7 is proportional to D_t
    for k in range(len(pv.TABLE7_BETAS_DEG)):
        base = pv.TABLE7[0.015][k]
        for d_t, row in pv.TABLE7.items():
            assert row[k] == pytest.approx(base * d_t / 0.015, abs=0.0015)
