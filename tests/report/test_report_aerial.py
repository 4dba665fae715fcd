"""The aerial half of ``prismlab report`` on synthetic photographs (discs painted at the exact trace's image
centroids, no Blender): the measured columns then equal the exact ones, so every definition (D_r, D_t, the
curves, D_T1/D_T2, eps_r/eps_t) is the same on both sides, and the goals' numbers come out right."""
from __future__ import annotations

import math

import pytest

from prismlab.report import paper_values
from prismlab.analysis import synthetic
from prismlab.optics import trace
from prismlab.optics import washer as w
from prismlab.analysis import aerial_quantities
from prismlab.report import aerial
from prismlab.report import model_tables as mt
from prismlab.report.photos import measure
from prismlab.scene import model, reader


def _synthetic(tmp_path, scene: model.Scene, name: str):
    truth = trace.truth(scene)
    folder = synthetic.write_render_folder(tmp_path / name, scene, [t.centroid_before for t in truth],
                                           [t.centroid_after for t in truth], scene_file=f"{name}.toml")
    return measure(folder, pngs=False)


def _at(path, px: int) -> model.Scene:
    data = reader.load(path).to_dict()
    data["camera"]["resolution_px"] = [px, px]
    return reader.from_dict(data, str(path))


@pytest.fixture(scope="module")
def aerial_result(tmp_path_factory):
    return _synthetic(tmp_path_factory.mktemp("aerial"), _at(aerial.AERIAL_SCENE, 2400), "aerial_150mm")


def test_table4_measured_equals_exact_and_washer(aerial_result):
    t = aerial.table4(aerial_result)
    assert t.columns[:11] == ("beta_deg", "D_r_measured_mm", "D_r_measured_u_mm", "D_t_measured_mm",
                              "D_t_measured_u_mm", "D_r_exact_mm", "D_t_exact_mm", "D_r_washer_mm", "D_t_washer_mm",
                              "D_r_paper_mm", "D_t_paper_mm")
    rows = {r[0]: dict(zip(t.columns, r)) for r in t.rows}
    for r in rows.values():
        for q in ("D_r", "D_t"):
            assert math.isfinite(r[f"{q}_measured_u_mm"]) and r[f"{q}_measured_u_mm"] >= 0
            assert r[f"{q}_U_um"] == pytest.approx(2 * 1000 * r[f"{q}_measured_u_mm"])
            assert r[f"{q}_differs_from_paper"] is (abs(r[f"{q}_measured_mm"] - r[f"{q}_paper_mm"])
                                                    > 0.0005 + 2 * r[f"{q}_measured_u_mm"])
    assert sorted(rows) == list(mt.TABLE4_BETAS_DEG)
    for beta, r in rows.items():
        # the painted discs sit on the true centroids: measured = exact to the centroider's error on 4-px discs
        # (< 0.01 px = 1 um at 0.1 mm pixels); a wrong side or sign would be tens of um
        assert abs(r["D_r_error_um"]) < 1.0 and abs(r["D_t_error_um"]) < 1.0
        assert r["D_r_exact_mm"] == pytest.approx(r["D_r_washer_mm"], abs=3e-5)
        assert r["D_t_exact_mm"] == pytest.approx(r["D_t_washer_mm"], abs=1e-5)
    assert rows[45.0]["D_r_paper_mm"] == paper_values.TABLE4[45.0][0] and rows[45.0]["D_r_exact_mm"] == pytest.approx(0.16255, abs=2e-5)
    assert rows[45.0]["D_t_exact_mm"] == pytest.approx(0.048545, abs=2e-6)


def test_figs_1_2_recover_eps_0_and_the_neutralizing_tip(aerial_result):
    rows = {r[0]: dict(zip(aerial.FIG12_COLUMNS, r)) for r in aerial.fig12(aerial_result).rows}
    assert 0.0 not in rows
    for beta in (30.0, 37.5, 45.0):
        assert rows[beta]["f_tan_eps0_measured_mm"] == pytest.approx(0.0654, abs=1.5e-3)
        assert rows[beta]["f_tan_eps0_exact_mm"] == pytest.approx(0.0654, abs=1e-4)
        assert rows[beta]["eps_P_measured_arcmin"] == pytest.approx(rows[beta]["eps_P_washer_arcmin"], rel=0.02)
    # Sec. 2.3's f eps_T = 0.135, 0.146, 0.162 mm at 30, 37.5, 45 deg
    for k, beta in paper_values.FIG4_NEUTRALIZED_DEG.items():
        printed = paper_values.FIG4_F_EPS_T_MM[k]
        assert rows[beta]["f_eps_T_exact_mm"] == pytest.approx(printed, abs=6e-4)
        assert rows[beta]["f_eps_T_measured_mm"] == pytest.approx(rows[beta]["f_eps_T_washer_mm"], abs=2e-3)


def test_tipping_recovers_f_eps_T(tmp_path):
    result = _synthetic(tmp_path, _at(aerial.TIPPING_SCENE, 2400), "tipping")
    table, recovered = aerial.tipping(result)
    assert table.columns[:9] == ("beta_deg", "D_T1_measured_mm", "D_T1_measured_u_mm", "D_T2_measured_mm",
                                 "D_T2_measured_u_mm", "D_T1_exact_mm", "D_T2_exact_mm", "D_T1_washer_mm",
                                 "D_T2_washer_mm")
    assert recovered["measured_u_mm"] > 0
    assert recovered["scene_mm"] == pytest.approx(paper_values.FIG3_F_EPS_T_MM, abs=1e-5)
    assert recovered["exact_mm"] == pytest.approx(paper_values.FIG3_F_EPS_T_MM, abs=1e-5)   # Eq. (3) with its 1/2 is exact to eps^3
    assert abs(recovered["error_um"]) < 2.0   # the centroider on 4-px discs; +-0.5 um is met at 4800 px
    r45 = dict(zip(table.columns, table.rows[-1]))
    # Eq. (1): the side toward which the camera tips is compressed, Eq. (2): the other stretched
    assert r45["D_T1_exact_mm"] < 0 < r45["D_T2_exact_mm"]
    assert r45["D_T1_exact_mm"] == pytest.approx(r45["D_T1_washer_mm"], abs=2e-4)


def test_table3_ratios_from_the_bench_images(tmp_path):
    result = _synthetic(tmp_path, _at(aerial.BENCH_SCENE, 1600), "bench")
    t = aerial.table3(result)
    assert t.columns[:11] == ("beta_deg", "eps_t_over_eps0_measured", "eps_r_over_eps0_measured",
                              "eps_r_over_eps_t_measured", "eps_t_over_eps0_measured_u", "eps_r_over_eps0_measured_u",
                              "eps_r_over_eps_t_measured_u", "eps_t_over_eps0_exact", "eps_r_over_eps0_exact",
                              "eps_r_over_eps_t_exact", "sec_beta")
    rows = {r[0]: dict(zip(t.columns, r)) for r in t.rows}
    assert sorted(rows) == [float(b) for b in range(0, 50, 5)]
    assert max(r["worst_ratio_error_percent"] for r in rows.values()) < 0.05
    assert rows[45.0]["eps_t_over_eps0_exact"] == pytest.approx(1.2310, abs=1e-4)
    assert rows[45.0]["eps_r_over_eps0_exact"] / rows[45.0]["eps_t_over_eps0_exact"] == pytest.approx(
        1 / math.cos(math.radians(45)), rel=0.002)


def test_curve_scenes_tip_the_camera_toward_the_apex():
    for k in range(2, 6):
        scene = aerial.curve_scene(k)
        assert scene.camera.tip_azimuth_deg == mt.TOWARD_APEX_AZIMUTH_DEG
        assert mt.F_MM * math.radians(scene.camera.tip_deg) == pytest.approx(mt.F_MM * mt.fig4_eps_T()[k - 1])
        assert reader.from_dict(reader.load(aerial.AERIAL_SCENE).to_dict()).prism == scene.prism
    assert mt.F_MM * mt.fig4_eps_T()[1] == pytest.approx(mt.F_MM * w.eps_0(mt.ALPHA, mt.N))


def test_a_difference_from_the_paper_is_flagged_only_beyond_its_rounding_plus_U():
    assert aerial.differs_from_paper(0.0216, 0.021, u=0.0) is True          # 0.6 um off, nothing to cover it
    assert aerial.differs_from_paper(0.0216, 0.021, u=0.00006) is False     # 0.5 um rounding + 0.12 um U
    assert aerial.differs_from_paper(0.0219, 0.022, u=0.0) is False          # within the rounding
    assert aerial.differs_from_paper(0.0219, None, u=0.0) is None


def test_f_eps_T_fit_is_eq3_halved():
    f, eps_T = 150.0, 0.162 / 150.0
    rows = [(b, w.D_T1(f, eps_T, math.radians(b)), w.D_T2(f, eps_T, math.radians(b))) for b in (15.0, 30.0, 45.0)]
    assert aerial_quantities.f_eps_T_fit(rows) == pytest.approx(0.162, rel=1e-12)
