"""The exact trace against Washer's formulas, where the paper says they should agree."""
from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import SCENES
from prismlab.render_folder import EXPOSURES
from prismlab.report import paper_values
from prismlab.optics import checks, trace
from prismlab.optics import washer as w
from prismlab.report import model_tables as mt
from prismlab.scene import model, reader

U = {k: np.array(v) for k, v in model.SEMIDIAGONAL_UNIT.items()}
F = 150.0
ALPHA = 3.0 * w.ARCMIN
N = 1.5


def _scene(base_azimuth_deg=225.0, angles=(0, 15, 30, 45), prism=True, tip_deg=0.0, tip_azimuth_deg=0.0):
    data = {
        "camera": {"focal_length_mm": F, "sensor_mm": 240.0, "resolution_px": [2400, 2400],
                   "tip_deg": tip_deg, "tip_azimuth_deg": tip_azimuth_deg},
        "collimators": {"angles_deg": list(angles), "diameter_arcmin": 20.0},
    }
    if prism:
        data["prism"] = {"apex_deg": 0.05, "refractive_index": N, "base_azimuth_deg": base_azimuth_deg,
                         "distance_mm": 20.0, "axial_thickness_mm": 4.0}
    return reader.from_dict(data)


def _points(scene):
    """{(label, exposure): sensor point (mm)} for every target."""
    return {(t.label, e): np.array(trace.image_point_mm(scene, t, e))
            for t in scene.targets() for e in EXPOSURES}


def _label(semi, beta):
    return f"{semi}-{beta:g}"


def _radial(P, semi, beta):
    """r_p - r_m along a semi-diagonal: r_p from the deviated, r_m from the undeviated central image."""
    r_p = np.linalg.norm(P[(_label(semi, beta), "after")] - P[("0", "after")])
    r_m = np.linalg.norm(P[(_label(semi, beta), "before")] - P[("0", "before")])
    return r_p - r_m


def _tangential(P, semi, beta, across):
    """t(beta) - t(0): displacement along the unit vector ``across`` (perpendicular to the semi-diagonal)."""
    t = (P[(_label(semi, beta), "after")] - P[(_label(semi, beta), "before")]) @ across
    return t - (P[("0", "after")] - P[("0", "before")]) @ across


@pytest.fixture(scope="module")
def table4():
    return {row[0]: dict(zip(mt.TABLE4_COLUMNS, row)) for row in mt.model_table("table4").rows}


def test_table4_D_t_and_D_r_exact_vs_model(table4):
    """D_t within 0.01 um and D_r within 0.5 um (found: 2e-5 um and 0.15 um at 45 deg)."""
    for beta, row in table4.items():
        assert row["D_t_exact_mm"] == pytest.approx(row["D_t_model_mm"], abs=1e-5)
        assert row["D_r_exact_mm"] == pytest.approx(row["D_r_model_mm"], abs=5e-4)
    assert abs(table4[45.0]["D_t_exact_mm"] - table4[45.0]["D_t_model_mm"]) < 1e-7
    assert abs(table4[45.0]["D_r_exact_mm"] - table4[45.0]["D_r_model_mm"]) < 2e-7


@pytest.mark.parametrize("beta", [15, 30, 45])
def test_each_side_of_the_principal_section_vs_eqs_4_5(beta):
    """Side by side: the trace equals washer's exact thin-prism forms to 1e-9 mm and Eqs. (4)/(5) to 0.03 um."""
    P = _points(_scene())
    b = math.radians(beta)
    e, e0 = w.eps_P(ALPHA, N, b), w.eps_0(ALPHA, N)
    apex, base = _radial(P, "IV", beta), _radial(P, "III", beta)
    assert apex == pytest.approx(w.D_P1_exact(F, ALPHA, N, b), abs=1e-9)
    assert base == pytest.approx(w.D_P2_exact(F, ALPHA, N, b), abs=1e-9)
    assert apex == pytest.approx(w.D_P1(F, e, e0, b), abs=3e-5)
    assert base == pytest.approx(w.D_P2(F, e, e0, b), abs=3e-5)
    # the central image moves f tan eps_0 toward the apex (IV)
    assert (P[("0", "after")] - P[("0", "before")]) @ U["IV"] == pytest.approx(F * math.tan(e0), abs=1e-7)


@pytest.mark.parametrize("beta", [15, 30, 45])
def test_tipped_camera_vs_exact_tipping(beta):
    """A camera tipped toward IV by eps_T: side IV follows D_T1_exact, side III D_T2_exact."""
    eps_T = w.eps_T_neutralizing(ALPHA, N, math.radians(45.0))
    P = _points(_scene(prism=False, tip_deg=math.degrees(eps_T), tip_azimuth_deg=45.0))
    b = math.radians(beta)
    assert _radial(P, "IV", beta) == pytest.approx(w.D_T1_exact(F, eps_T, b), abs=1e-9)
    assert _radial(P, "III", beta) == pytest.approx(w.D_T2_exact(F, eps_T, b), abs=1e-9)
    assert _radial(P, "IV", beta) == pytest.approx(w.D_T1(F, eps_T, b), abs=1e-6)


def test_eqs_14_15_principal_section_at_45_degrees_to_both_diameters():
    """Fig. 9: with the principal section at 45 deg, D_t0^2 = D_t1^2 + D_t2^2 and D_r0^2 = D_r1^2 + D_r2^2."""
    on = _points(_scene(225.0))     # principal section along III-IV (Fig. 6)
    off = _points(_scene(180.0))    # principal section horizontal (Fig. 9)
    across_I = np.array([-U["I"][1], U["I"][0]])
    across_IV = np.array([-U["IV"][1], U["IV"][0]])
    for beta in (15, 30, 45):
        D_r0 = (_radial(on, "IV", beta) - _radial(on, "III", beta)) / 2
        D_t0 = _tangential(on, "I", beta, across_I)
        D_r1 = (_radial(off, "IV", beta) - _radial(off, "III", beta)) / 2
        D_r2 = (_radial(off, "I", beta) - _radial(off, "II", beta)) / 2
        D_t1 = _tangential(off, "I", beta, across_I)
        D_t2 = _tangential(off, "IV", beta, across_IV)
        assert abs(D_r1) == pytest.approx(abs(D_r0) / math.sqrt(2), rel=1e-5)
        assert w.D_r0(D_r1, D_r2) == pytest.approx(abs(D_r0), abs=1e-6)
        assert w.D_t0(D_t1, D_t2) == pytest.approx(abs(D_t0), abs=1e-6)


# Table 3 (5.00 prism-dioptre prism) as printed: beta -> (eps_t/eps_0 measured, eps_r/eps_t).
PAPER_TABLE3 = {beta: (row[1], row[3]) for beta, row in paper_values.TABLE3.items()}


@pytest.fixture(scope="module")
def bench():
    """Table 3's arrangement: collimators every 5 deg through the 5.00 prism-dioptre prism, base toward III."""
    scene = checks.load_scene(SCENES / "bench.toml")
    assert scene.prism.base_azimuth_deg == 225.0 and scene.prism.power_prism_dioptres == 5.0
    out = mt.table3_deviations(scene)
    assert sorted(out) == sorted(PAPER_TABLE3)
    return out


def test_eq8_eps_r_over_eps_t_is_sec_beta_for_the_5_dioptre_prism(bench):
    """Sec. 4.1: 'the maximum departure from equality does not exceed +-0.2 % for a 5.00 diopter prism'.

    The trace: +0.195 % at 45 deg (eps_r as the mean of the two sides; each side alone departs by up to 1.8 %).
    """
    departures = {}
    for beta, (eps_r, eps_t) in bench.items():
        departures[beta] = eps_r / eps_t * math.cos(math.radians(beta)) - 1.0
        assert abs(departures[beta]) <= paper_values.EQ8_MAX_DEPARTURE
    assert departures[45] == pytest.approx(0.00195, abs=0.00005)


def test_table3_eps_t_over_eps0_trace_vs_measured(bench):
    """The paper's measured eps_t/eps_0 against the trace: within 0.0035 (found 0.0031 at 45 deg, 0.0018 at 5)."""
    eps_0 = bench[0][1]
    worst = 0.0
    for beta, (paper_t, _) in PAPER_TABLE3.items():
        worst = max(worst, abs(bench[beta][1] / eps_0 - paper_t))
    assert worst <= 0.0035
    assert bench[45][1] / eps_0 == pytest.approx(1.2310, abs=1e-4)


def test_eq7_vs_trace_for_the_5_dioptre_prism(bench):
    """Eq. (7) is first order in alpha: for the 5.69 deg prism eps_r/eps_0 departs from it by 0.15 % at 45 deg."""
    eps_0 = bench[0][0]
    for beta, (eps_r, _) in bench.items():
        assert eps_r / eps_0 == pytest.approx(w.eps_ratio(N, math.radians(beta)), rel=0.002)
