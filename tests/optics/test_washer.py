"""Washer's equations against the paper's own numbers, and the first-order forms against the exact ones."""
from __future__ import annotations

import math

import pytest

from prismlab.report import paper_values as pv
from prismlab.optics import washer as w

F = pv.EXAMPLE_FOCAL_MM
ALPHA = pv.EXAMPLE_ALPHA_ARCMIN * w.ARCMIN  # the paper's 3-minute prism
N = pv.EXAMPLE_N


def _rad(deg: float) -> float:
    return math.radians(deg)


def test_f_eps0_of_the_3_minute_prism_is_0_065_mm():
    assert w.eps_0(ALPHA, N) == pytest.approx(1.5 * w.ARCMIN, rel=1e-15)
    assert F * w.eps_0(ALPHA, N) == pytest.approx(pv.F_EPS0_MM, abs=0.0005)
    assert F * math.tan(w.eps_0(ALPHA, N)) == pytest.approx(0.065450, abs=5e-7)


@pytest.mark.parametrize("beta_deg, paper_f_eps_T",
                         [(beta, pv.FIG4_F_EPS_T_MM[k]) for k, beta in pv.FIG4_NEUTRALIZED_DEG.items()])
def test_point_of_symmetry_f_eps_T_neutralizing_the_prism(beta_deg, paper_f_eps_T):
    """Sec. 2.2: f eps_T = 0.135, 0.146, 0.162 mm; 45 deg gives 0.16253, which the paper printed as 0.162."""
    f_eps_T = F * w.eps_T_neutralizing(ALPHA, N, _rad(beta_deg))
    assert f_eps_T == pytest.approx(paper_f_eps_T, abs=0.0006)
    # Eq. (3) corrected (the half-difference) cancels Eq. (6) exactly at that beta
    beta = _rad(beta_deg)
    D_P = w.D_P_half_difference(F, w.eps_P(ALPHA, N, beta), w.eps_0(ALPHA, N), beta)
    assert w.D_T_half_difference(F, f_eps_T / F, beta) + D_P == pytest.approx(0.0, abs=1e-15)


def test_eq3_as_printed_would_double_the_tipping():
    """Halving the printed Eq. (3) as the text says gives f eps_T = 0.325 mm at 45 deg, not the paper's 0.162."""
    beta = _rad(45.0)
    D_P = w.D_P_half_difference(F, w.eps_P(ALPHA, N, beta), w.eps_0(ALPHA, N), beta)
    printed = 2.0 * D_P / math.tan(beta) ** 2  # (D_T1 - D_T2)/2 = -f eps_T tan^2 beta / 2 = -D_P
    assert printed == pytest.approx(0.325, abs=0.0005)
    eps_T = 1e-3
    assert (w.D_T1(F, eps_T, beta) - w.D_T2(F, eps_T, beta)) / 2 == pytest.approx(
        w.D_T_half_difference(F, eps_T, beta), rel=1e-12)


def test_eps_T_limit_at_the_axis():
    assert w.eps_T_neutralizing(ALPHA, N, 0.0) == pytest.approx(w.eps_T_neutralizing(ALPHA, N, 1e-4), rel=1e-7)
    assert w.eps_T_neutralizing(ALPHA, N, 0.0) / w.ARCMIN == pytest.approx(2.75, abs=1e-12)


# Table 3, column eps_r/eps_0 "determined with the aid of Eq. (7)".
TABLE3_EPS_R_OVER_EPS0 = {0: 1.0000, 5: 1.0064, 10: 1.0256, 15: 1.0592, 20: 1.1088, 25: 1.1760, 30: 1.2660,
                          35: 1.3836, 40: 1.5384, 45: 1.7412}
# Where the paper's arithmetic differs from Eq. (7) in the 4th decimal (Eq. (7): 1.0258, 1.1084, 1.3840, 1.7417).
TABLE3_SLIPS = {10, 20, 35, 45}


@pytest.mark.parametrize("beta_deg", sorted(TABLE3_EPS_R_OVER_EPS0))
def test_table3_eps_r_over_eps0_from_eq7(beta_deg):
    ours = round(w.eps_ratio(N, _rad(beta_deg)), 4)
    paper = TABLE3_EPS_R_OVER_EPS0[beta_deg]
    if beta_deg in TABLE3_SLIPS:
        assert ours != paper and abs(ours - paper) <= 0.00051
    else:
        assert ours == pytest.approx(paper, abs=1e-9)


def test_eps_ratio_is_eq7_over_its_axial_value():
    for beta_deg in (0.0, 20.0, 45.0):
        beta = _rad(beta_deg)
        assert w.eps_ratio(N, beta) == pytest.approx(w.eps_P(ALPHA, N, beta) / w.eps_0(ALPHA, N), rel=1e-13)


# Table 1: beta, r_p along III and IV (mm), the printed D_r and f tan eps_0.
TABLE1 = [  # target, beta, r_p III, r_p IV, D_r printed, f tan eps_0 printed
    (15, 35.1, 89.7, 104.0, 7.1, 6.6),
    (12, 29.4, 73.0, 81.6, 4.3, 6.6),
    (9, 22.9, 55.7, 60.3, 2.3, 6.1),
    (6, 15.7, 37.6, 39.6, 1.0, 6.7),
    (3, 8.0, 19.1, 19.6, 0.2, 6.6),
]


def test_table1_example_f_tan_eps0_from_D_r():
    """D = (104.0 - 89.7)/2 = 7.15 mm at 35.1 deg gives f tan eps_0 = 6.67 mm."""
    assert w.f_tan_eps0_from_D_r(7.15, N, _rad(35.1)) == pytest.approx(6.67, abs=0.005)


@pytest.mark.parametrize("row", TABLE1, ids=lambda r: f"target{r[0]}")
def test_table1_f_tan_eps0_from_its_D_r(row):
    target, beta_deg, r_III, r_IV, D_printed, paper = row
    D_half = (r_IV - r_III) / 2.0
    assert abs(D_half - D_printed) <= 0.05 + 1e-9  # the half-differences 7.15 and 0.25 are printed 7.1 and 0.2
    ours = w.f_tan_eps0_from_D_r(D_printed, N, _rad(beta_deg))
    if target in (15, 12, 6):
        assert round(ours, 1) == pytest.approx(paper, abs=1e-9)
    elif target == 9:
        # the paper's 6.1 does not follow from its D_r = 2.3 mm (it gives 6.58 mm)
        assert ours == pytest.approx(6.58, abs=0.005)
    else:
        # one significant digit of D_r (0.2 mm) cannot carry f tan eps_0: 0.2 gives 5.5 mm, 0.25 gives 6.9 mm
        assert ours == pytest.approx(5.48, abs=0.005)
        assert w.f_tan_eps0_from_D_r(D_half, N, _rad(beta_deg)) == pytest.approx(6.85, abs=0.005)


@pytest.mark.parametrize("beta_deg", [7.5, 22.5, 45.0])
def test_first_order_tipping_eqs_1_2_agree_with_the_exact_to_third_order(beta_deg):
    beta = _rad(beta_deg)
    residual = {}
    for eps_T in (1e-3, 5e-4):
        r1 = w.D_T1_exact(F, eps_T, beta) - w.D_T1(F, eps_T, beta)
        r2 = w.D_T2_exact(F, eps_T, beta) - w.D_T2(F, eps_T, beta)
        assert abs(r1) < 3.0 * F * eps_T**3 and abs(r2) < 3.0 * F * eps_T**3
        residual[eps_T] = r1
    assert residual[1e-3] / residual[5e-4] == pytest.approx(8.0, rel=0.05)


def test_exact_tipping_moves_the_central_image_by_f_tan_eps_T():
    """r is measured from the moved central image: at beta = 0 both sides give zero."""
    assert w.D_T1_exact(F, 1e-3, 0.0) == pytest.approx(0.0, abs=1e-15)
    assert w.D_T2_exact(F, 1e-3, 0.0) == pytest.approx(0.0, abs=1e-15)


def test_eq7_is_the_first_order_of_the_exact_prism_deviation():
    beta = _rad(45.0)
    sym, asym = {}, {}
    for alpha in (ALPHA, ALPHA / 2):
        plus, minus = w.eps_P_exact(alpha, N, beta), w.eps_P_exact(alpha, N, -beta)
        sym[alpha] = (plus + minus) / 2 - w.eps_P(alpha, N, beta)
        asym[alpha] = (plus - minus) / 2
        assert abs(sym[alpha]) < 1e-3 * w.eps_P(alpha, N, beta)
    # the part even in beta agrees to third order, the odd part is of second order
    assert sym[ALPHA] / sym[ALPHA / 2] == pytest.approx(8.0, rel=0.05)
    assert asym[ALPHA] / asym[ALPHA / 2] == pytest.approx(4.0, rel=0.05)
    # the ray that reaches the lens along the axis is deviated by asin(n sin a) - a
    axial = math.asin(N * math.sin(ALPHA)) - ALPHA
    assert w.eps_P_exact(ALPHA, N, -axial) == pytest.approx(axial, rel=1e-12)


@pytest.mark.parametrize("beta_deg", [15.0, 30.0, 45.0])
def test_prism_effect_eqs_4_5_6_against_the_exact_forms(beta_deg):
    beta = _rad(beta_deg)
    half = {}
    for alpha in (ALPHA, ALPHA / 2):
        e, e0 = w.eps_P(alpha, N, beta), w.eps_0(alpha, N)
        D1, D2 = w.D_P1(F, e, e0, beta), w.D_P2(F, e, e0, beta)
        # Eq. (6) is exactly the half-difference of Eqs. (4) and (5), and equals Eq. (10)
        assert (D1 - D2) / 2 == pytest.approx(w.D_P_half_difference(F, e, e0, beta), rel=1e-12)
        assert w.D_r_first_order(F, e, e0, beta) == pytest.approx(w.D_P_half_difference(F, e, e0, beta), rel=1e-12)
        # each side: second order in alpha (0.02 um at 45 deg for the 3' prism)
        assert abs(w.D_P1_exact(F, alpha, N, beta) - D1) < 0.2 * F * alpha**2
        assert abs(w.D_P2_exact(F, alpha, N, beta) - D2) < 0.2 * F * alpha**2
        half[alpha] = (w.D_P1_exact(F, alpha, N, beta) - w.D_P2_exact(F, alpha, N, beta)) / 2 \
            - w.D_P_half_difference(F, e, e0, beta)
    # the half-difference: third order (0.19 um at 45 deg for the 3' prism)
    assert abs(half[ALPHA]) < 2e-7
    assert half[ALPHA] / half[ALPHA / 2] == pytest.approx(8.0, rel=0.05)


def test_eq9_and_eq11_reduce_to_eq10_and_eq12():
    beta = _rad(45.0)
    e, e0 = w.eps_P(ALPHA, N, beta), w.eps_0(ALPHA, N)
    assert w.D_r(F, e, e0, beta) == pytest.approx(w.D_r_first_order(F, e, e0, beta), abs=1e-7)
    assert w.D_t(F, w.eps_t(e, beta), e0, beta) == pytest.approx(w.D_t_first_order(F, e, e0), abs=1e-8)


def test_eq11_as_printed_would_not_give_table4():
    """Printed (11), f tan eps_r/cos beta - f tan eps_0, gives 0.096 mm at 45 deg; Table 4 has 0.048 (Eq. 12)."""
    beta = _rad(45.0)
    e, e0 = w.eps_P(ALPHA, N, beta), w.eps_0(ALPHA, N)
    assert w.D_t(F, e, e0, beta) == pytest.approx(0.096, abs=0.0005)
    assert w.D_t(F, w.eps_t(e, beta), e0, beta) == pytest.approx(0.048, abs=0.001)


def test_eq8():
    assert w.eps_t(2.0, _rad(60.0)) == pytest.approx(1.0, rel=1e-12)


def test_eqs_14_15_quadrature():
    assert w.D_t0(0.03, 0.04) == pytest.approx(0.05, rel=1e-12)
    assert w.D_r0(0.1149, -0.1149) == pytest.approx(0.1625, abs=1e-4)


@pytest.mark.parametrize("beta_deg", [30.0, 37.5, 45.0])
def test_table7_inversion_recovers_f_tan_eps0(beta_deg):
    beta = _rad(beta_deg)
    e, e0 = w.eps_P(ALPHA, N, beta), w.eps_0(ALPHA, N)
    D_t = w.D_t_first_order(F, e, e0)
    assert w.f_tan_eps0_from_D_t(D_t, N, beta) == pytest.approx(F * e0, rel=1e-12)
    D_r = w.D_P_half_difference(F, e, e0, beta)
    assert w.f_tan_eps0_from_D_r(D_r, N, beta) == pytest.approx(F * e0, rel=1e-12)


def test_sec_4_3_tolerance_figures():
    """D_t = 0.030 mm at 45 deg: f tan eps_0 = 0.040 mm, D_r = 0.100 mm, point of symmetry 0.100 mm from the
    centre; D_t = 0.015 mm: 0.020 mm and 0.050 mm."""
    beta = _rad(45.0)
    for D_t, f_tan_eps0, f_eps_T in ((0.030, 0.040, 0.100), (0.015, 0.020, 0.050)):
        ours = w.f_tan_eps0_from_D_t(D_t, N, beta)
        assert ours == pytest.approx(f_tan_eps0, abs=0.0005)
        eps_0 = math.atan(ours / F)
        alpha = eps_0 / (N - 1.0)
        D_r = w.D_P_half_difference(F, w.eps_P(alpha, N, beta), eps_0, beta)
        assert D_r == pytest.approx(f_eps_T, abs=0.0006)
        assert F * w.eps_T_neutralizing(alpha, N, beta) == pytest.approx(f_eps_T, abs=0.0006)
