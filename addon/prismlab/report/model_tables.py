"""Washer's analytic model beside the exact trace: the data of Tables 4, 6, 7 and Figs. 1-4.

The paper's example (Sec. 2): a thin prism of angle alpha = 3 minutes and index
n = 1.5 before a lens of f = 150 mm.  Where the paper printed numbers computed
from its own rounded values, the primary columns are computed the same way and
the unrounded model follows in ``*_model`` columns; ``*_exact_mm`` columns come
from the exact vector-Snell trace (``prismlab.optics.trace``) of a collimator
scene built here.  ``docs/model.md`` lists every place where the paper's own
rounding differs.

Sign conventions: the prism's base points toward semi-diagonal III, so its
principal section is the diameter III-IV and the images move toward IV (the
apex side).  On a diameter, beta > 0 lies on the apex side IV and beta < 0 on
the base side III; a distortion is positive when the image lies farther from
the central image than f tan|beta|.
"""
from __future__ import annotations

import math
from decimal import ROUND_HALF_UP, Decimal
from typing import Callable, Iterable

import numpy as np

from . import paper_values
from ..optics import checks, trace
from ..optics import washer as w
from ..scene.presets import PRESETS_DIR
from ..scene.errors import InputError
from ..outputs.tables import Table
from ..scene import model, reader
from ..analysis import aerial_quantities as aq
from ..render_folder import EXPOSURES

F_MM = paper_values.EXAMPLE_FOCAL_MM
ALPHA = paper_values.EXAMPLE_ALPHA_ARCMIN * w.ARCMIN
N = paper_values.EXAMPLE_N
PRINTED_F_TAN_EPS0 = Decimal(str(paper_values.F_EPS0_MM))
"""f tan eps_0 as the paper printed it (Table 4's caption) and divided by."""

BASE_AZIMUTH_DEG = 225.0
"""Base toward III: principal section III-IV, images moving toward IV."""
TOWARD_APEX_AZIMUTH_DEG = 45.0
"""Tipping the camera toward IV (the apex side) compensates the prism; toward III imitates it."""

TABLE4_BETAS_DEG = tuple(paper_values.TABLE4)
TABLE6_EPS0_ARCMIN = tuple(paper_values.TABLE6)
TABLE6_FOCAL_MM = paper_values.TABLE6_FOCAL_MM
TABLE7_D_T_MM = tuple(paper_values.TABLE7)
TABLE7_BETAS_DEG = paper_values.TABLE7_BETAS_DEG
FIG4_CURVES = ("no tipping", "f eps_T = f eps_0", "neutralized at 30 deg", "neutralized at 37.5 deg",
               "neutralized at 45 deg")

_U_APEX = np.array(model.SEMIDIAGONAL_UNIT["IV"])


def model_table(name: str) -> Table:
    """The data of one of the paper's tables or figures: table3, table4, table6, table7, fig1, fig2, fig3, fig4."""
    builders: dict[str, Callable[[], Table]] = {
        "table3": table3, "table4": table4, "table6": table6, "table7": table7,
        "fig1": fig1, "fig2": fig2, "fig3": fig3, "fig4": fig4,
    }
    if name not in builders:
        raise InputError(f"unknown model table {name!r}; choose one of {', '.join(builders)}")
    return builders[name]()


# --------------------------------------------------------------------------- rounding the paper's way


def round_half_up(x: float, digits: int) -> float:
    """Round as printed tables do (halves away from zero), on the decimal value of ``x``."""
    return float(Decimal(repr(float(x))).quantize(Decimal(1).scaleb(-digits), rounding=ROUND_HALF_UP))


def paper_ratio(numerator_mm: float, denominator_mm: float | Decimal) -> float:
    """A ratio column of Table 4: the quotient of two values as printed (to 0.001 mm), to 0.01."""
    q = Decimal(str(numerator_mm)) / Decimal(str(denominator_mm))
    return float(q.quantize(Decimal("0.01"), rounding=ROUND_HALF_UP))


def paper_ratios(D_r_mm: float, D_t_mm: float) -> tuple[float | None, float, float]:
    """Table 4's three ratio columns from D_r and D_t as printed: D_r/D_t, D_r/0.065, D_t/0.065."""
    return (
        paper_ratio(D_r_mm, D_t_mm) if D_t_mm else None,
        paper_ratio(D_r_mm, PRINTED_F_TAN_EPS0),
        paper_ratio(D_t_mm, PRINTED_F_TAN_EPS0),
    )


# --------------------------------------------------------------------------- the exact trace


def _scene(angles_deg: Iterable[float], semidiagonals: tuple[str, ...], prism: bool,
           eps_T: float = 0.0, tip_azimuth_deg: float = 0.0) -> model.Scene:
    """The paper's collimator camera (f = 150 mm) with or without the 3' prism, tipped by eps_T (rad)."""
    data = {
        "title": "Washer 1957 Sec. 2 example: f = 150 mm, 3-minute prism of index 1.5",
        "camera": {"focal_length_mm": F_MM, "sensor_mm": 240.0, "resolution_px": [2400, 2400],
                   "tip_deg": math.degrees(eps_T), "tip_azimuth_deg": tip_azimuth_deg},
        "collimators": {"angles_deg": sorted(set(angles_deg)), "diameter_arcmin": 20.0,
                        "semidiagonals": list(semidiagonals)},
    }
    if prism:
        data["prism"] = {"apex_deg": math.degrees(ALPHA), "refractive_index": N,
                         "base_azimuth_deg": BASE_AZIMUTH_DEG, "distance_mm": 20.0, "axial_thickness_mm": 4.0}
    scene = reader.from_dict(data, source="prismlab.report.model_tables")
    checks.check_scene(scene)
    return scene


class _Images:
    """Exact image points (sensor mm) of every target of a scene in both exposures."""

    def __init__(self, scene: model.Scene):
        self.points = {
            (t.label, e): np.array(trace.image_point_mm(scene, t, e))
            for t in scene.targets() for e in EXPOSURES
        }

    def point(self, semidiagonal: str, beta_deg: float, exposure: str) -> np.ndarray:
        label = "0" if beta_deg == 0 else f"{semidiagonal}-{beta_deg:g}"
        return self.points[(label, exposure)]

    def radial_D(self, semidiagonal: str, beta_deg: float) -> float:
        """r_p - r_m: r_p from the deviated central image ('after'), r_m from the undeviated ('before')."""
        r_p = np.linalg.norm(self.point(semidiagonal, beta_deg, "after") - self.point("", 0.0, "after"))
        r_m = np.linalg.norm(self.point(semidiagonal, beta_deg, "before") - self.point("", 0.0, "before"))
        return float(r_p - r_m)

    def diameter_D(self, beta_deg: float) -> float:
        """Distortion along the principal-section diameter: beta > 0 on IV (apex side), < 0 on III."""
        if beta_deg == 0:
            return 0.0
        return self.radial_D("IV" if beta_deg > 0 else "III", abs(beta_deg))

    def t(self, semidiagonal: str, beta_deg: float) -> float:
        """Displacement of an image perpendicular to the diameter I-II (toward the apex side IV)."""
        return float((self.point(semidiagonal, beta_deg, "after") - self.point(semidiagonal, beta_deg, "before"))
                     @ _U_APEX)

    def D_r(self, beta_deg: float) -> float:
        """Half-difference of r_p - r_m on the two sides of the principal-section diameter (as Table 1)."""
        return 0.5 * (self.radial_D("IV", beta_deg) - self.radial_D("III", beta_deg))

    def D_t(self, beta_deg: float) -> float:
        """t(beta) - t(0) on the diameter I-II, averaged over its two sides (as Table 2)."""
        return float(np.mean([self.t(s, beta_deg) - self.t(s, 0.0) for s in ("I", "II")]))

    def eps_P(self, beta_deg: float) -> float:
        """Deviation in the principal section, the mean of the images at +beta (IV) and -beta (III), rad."""
        def angle(semidiagonal: str) -> float:
            return math.atan2(float(self.point(semidiagonal, beta_deg, "after") @ _U_APEX), F_MM)
        return 0.5 * (angle("IV") + angle("III"))

    def central_image(self) -> float:
        """Where the central image lies along the principal-section diameter, mm toward IV."""
        return float(self.point("", 0.0, "after") @ _U_APEX)


# --------------------------------------------------------------------------- the model


def _eps(beta_deg: float) -> tuple[float, float, float]:
    """(beta rad, eps_P by Eq. (7), eps_0) for the paper's 3' prism."""
    beta = math.radians(beta_deg)
    return beta, w.eps_P(ALPHA, N, beta), w.eps_0(ALPHA, N)


def _D_r_model(beta_deg: float) -> float:
    beta, e, e0 = _eps(beta_deg)
    return w.D_r(F_MM, e, e0, beta)


def _D_t_model(beta_deg: float) -> float:
    beta, e, e0 = _eps(beta_deg)
    return w.D_t(F_MM, w.eps_t(e, beta), e0, beta)


def _diameter_D_P(beta_deg: float) -> float:
    """Eqs. (4)/(5) on the principal-section diameter."""
    beta, e, e0 = _eps(abs(beta_deg))
    return w.D_P1(F_MM, e, e0, beta) if beta_deg >= 0 else w.D_P2(F_MM, e, e0, beta)


def _diameter_D_T(eps_T: float, beta_deg: float) -> float:
    """Eqs. (1)/(2) on the principal-section diameter for the camera tipped by eps_T toward IV (the apex side:
    it compensates the prism; eps_T < 0 tips toward III and imitates it); side 1 of the tipping is IV."""
    beta = math.radians(abs(beta_deg))
    return w.D_T1(F_MM, eps_T, beta) if beta_deg >= 0 else w.D_T2(F_MM, eps_T, beta)


def _table4_row(beta_deg: float) -> dict[str, float | None]:
    D_r_model, D_t_model = _D_r_model(beta_deg), _D_t_model(beta_deg)
    D_r_mm, D_t_mm = round_half_up(D_r_model, 3), round_half_up(D_t_model, 3)
    ratios = paper_ratios(D_r_mm, D_t_mm)
    f_tan_eps0 = F_MM * math.tan(w.eps_0(ALPHA, N))
    return {
        "beta_deg": beta_deg, "D_r_mm": D_r_mm, "D_t_mm": D_t_mm,
        "D_r_over_D_t": ratios[0], "D_r_over_f_tan_eps0": ratios[1], "D_t_over_f_tan_eps0": ratios[2],
        "D_r_model_mm": D_r_model, "D_t_model_mm": D_t_model,
        "D_r_over_D_t_model": D_r_model / D_t_model if beta_deg else None,
        "D_r_over_f_tan_eps0_model": D_r_model / f_tan_eps0,
        "D_t_over_f_tan_eps0_model": D_t_model / f_tan_eps0,
    }


# --------------------------------------------------------------------------- tables


TABLE4_COLUMNS = (
    "beta_deg", "D_r_mm", "D_t_mm", "D_r_over_D_t", "D_r_over_f_tan_eps0", "D_t_over_f_tan_eps0",
    "D_r_exact_mm", "D_t_exact_mm",
    "D_r_model_mm", "D_t_model_mm", "D_r_over_D_t_model", "D_r_over_f_tan_eps0_model", "D_t_over_f_tan_eps0_model",
)


def table4() -> Table:
    """Table 4: D_r (Eq. 9), D_t (Eq. 12) and their ratios for f = 150 mm, alpha = 3', n = 1.5."""
    images = _Images(_scene(TABLE4_BETAS_DEG, model.SEMIDIAGONALS, prism=True))
    rows = []
    for beta_deg in TABLE4_BETAS_DEG:
        row = _table4_row(beta_deg)
        row["D_r_exact_mm"] = images.D_r(beta_deg) if beta_deg else 0.0
        row["D_t_exact_mm"] = images.D_t(beta_deg) if beta_deg else 0.0
        rows.append(tuple(row[c] for c in TABLE4_COLUMNS))
    digits = {"beta_deg": 1, "D_r_mm": 3, "D_t_mm": 3, "D_r_over_D_t": 2, "D_r_over_f_tan_eps0": 2,
              "D_t_over_f_tan_eps0": 2, "D_r_exact_mm": 6, "D_t_exact_mm": 6, "D_r_model_mm": 6,
              "D_t_model_mm": 6, "D_r_over_D_t_model": 4, "D_r_over_f_tan_eps0_model": 4,
              "D_t_over_f_tan_eps0_model": 4}
    return Table(
        TABLE4_COLUMNS, tuple(rows),
        title="Table 4: radial asymmetric and tangential distortion of a 3' prism (n = 1.5) before a 150 mm lens",
        digits=digits,
        notes=(
            "D_r by Eq. (9), D_t by Eq. (11) with eps_t of Eq. (8) (= Eq. (12)); eps_r = eps_P by Eq. (7); "
            f"f tan eps_0 = {F_MM * math.tan(w.eps_0(ALPHA, N)):.6f} mm.",
            "As the paper did: D_r, D_t rounded to 0.001 mm and the ratio columns computed from those rounded "
            f"values and from f tan eps_0 = {paper_values.F_EPS0_MM:.3f} mm; the unrounded model is in the *_model columns.",
            "*_exact_mm: exact vector-Snell trace, prism base toward III; D_r = half-difference of r_p - r_m "
            "along IV and III, D_t = t(beta) - t(0) along I and II (their mean).",
        ),
    )


SCENES_DIR = PRESETS_DIR
"""The preset scene files (package data)."""
TABLE3_SCENE = SCENES_DIR / "bench.toml"
def table3_deviations(scene: model.Scene) -> dict[float, tuple[float, float]]:
    """beta deg -> (eps_r, eps_t) rad by the exact trace of a collimator scene with its base toward III.

    eps_t: deviation parallel to the principal section (toward IV) of the rays along I and II, their mean;
    eps_r: deviation in the principal section, mean of the apex (IV) and base (III) sides; at 0 both are eps_0.
    """
    points = {t.label: trace.image_point_mm(scene, t, "after") for t in scene.targets()}
    return aq.deviations_from_images(points, scene.image_distance_mm, scene.targets())


def signed_delta(eps_r_over_eps_t: float, printed_delta: float, sec_beta: float) -> float:
    """Table 3's Delta with its sign: the printed magnitude, signed as the paper's own eps_r/eps_t - sec beta
    (the true sec beta: the printed sec 25 deg is a misprint, its Delta was computed with the right one)."""
    return math.copysign(printed_delta, round(eps_r_over_eps_t - sec_beta, 4)) if printed_delta else 0.0


def table3() -> Table:
    """Table 3: eps_t/eps_0, eps_r/eps_0, eps_r/eps_t, sec beta and Delta of the 5.00 prism-dioptre prism, traced."""
    deviations = table3_deviations(checks.load_scene(TABLE3_SCENE))
    eps_0 = deviations[0.0][1]
    columns = ("beta_deg", "eps_t_arcmin", "eps_t_over_eps0", "eps_r_over_eps0", "eps_r_over_eps_t", "sec_beta",
               "Delta", "eps_t_paper_arcmin", "eps_t_over_eps0_paper", "eps_r_over_eps0_paper",
               "eps_r_over_eps_t_paper", "sec_beta_paper", "Delta_paper")
    rows = []
    for beta, (eps_r, eps_t) in deviations.items():
        sec = 1.0 / math.cos(math.radians(beta))
        paper = paper_values.TABLE3.get(int(beta))
        printed = paper or (None,) * 6
        if paper:  # Delta as printed lost its sign: signed from the paper's own eps_r/eps_t and the true sec beta
            printed = (*paper[:5], signed_delta(paper[3], paper[5], sec))
        rows.append((beta, eps_t / w.ARCMIN, eps_t / eps_0, eps_r / eps_0, eps_r / eps_t, sec,
                     eps_r / eps_t - sec, *printed))
    return Table(
        columns, tuple(rows),
        title="Table 3: deviation of the 5.00 prism-dioptre prism vs incidence beta, exact trace beside the paper",
        places=4, digits={"beta_deg": 0, "eps_t_arcmin": 2, "eps_t_paper_arcmin": 2},
        notes=("Exact vector-Snell trace of scenes/bench.toml (base toward III): eps_t of the rays along I and II "
               "parallel to the principal section, eps_r in the principal section (mean of sides IV and III).",
               "Delta = eps_r/eps_t - sec beta (Eq. (8)); *_paper: Washer (1957), Table 3 as printed (measured "
               "eps_t; its eps_r/eps_0 from Eq. (7)); the paper prints Delta without its sign (Delta_paper here: "
               "signed as its own eps_r/eps_t - sec beta: -0.0017 at 5 deg), and its sec 25 deg = "
               f"{paper_values.TABLE3[25][4]:.4f} is a misprint of {1.0 / math.cos(math.radians(25.0)):.4f}.",
               f"The paper's eps_t column ({paper_values.TABLE3[0][0]:.2f} at 0 deg) cannot be minutes of arc of a "
               "5.00 prism-dioptre "
               "deviation (172'); its ratio columns are the ones to compare."),
    )


def table6() -> Table:
    """Table 6: f tan eps_0 as a function of f and eps_0."""
    columns = ("eps_0_arcmin",) + tuple(f"f_tan_eps0_f{f:g}_mm" for f in TABLE6_FOCAL_MM) \
        + tuple(f"f_tan_eps0_f{f:g}_model_mm" for f in TABLE6_FOCAL_MM)
    rows = []
    for eps0_arcmin in TABLE6_EPS0_ARCMIN:
        model = [f * math.tan(eps0_arcmin * w.ARCMIN) for f in TABLE6_FOCAL_MM]
        rows.append((eps0_arcmin, *(round_half_up(m, 3) for m in model), *model))
    digits = {c: (2 if c == "eps_0_arcmin" else 3 if "model" not in c else 6) for c in columns}
    return Table(columns, tuple(rows), title="Table 6: f tan eps_0 as a function of f and eps_0", digits=digits,
                 notes=("Primary columns rounded to 0.001 mm as printed; *_model unrounded.",))


def table7() -> Table:
    """Table 7: f tan eps_0 that gives tangential distortion D_t at beta, by Eq. (13) inverted."""
    printed_ratio = {b: _table4_row(b)["D_t_over_f_tan_eps0"] for b in TABLE7_BETAS_DEG}

    def name(beta_deg: float) -> str:
        return f"{beta_deg:g}".replace(".", "_") + "deg"

    columns = ("D_t_mm",) + tuple(f"f_tan_eps0_{name(b)}_mm" for b in TABLE7_BETAS_DEG) \
        + tuple(f"f_tan_eps0_{name(b)}_model_mm" for b in TABLE7_BETAS_DEG)
    rows = []
    for D_t_mm in TABLE7_D_T_MM:
        paper_way = [round_half_up(D_t_mm / printed_ratio[b], 3) for b in TABLE7_BETAS_DEG]
        model = [w.f_tan_eps0_from_D_t(D_t_mm, N, math.radians(b)) for b in TABLE7_BETAS_DEG]
        rows.append((D_t_mm, *paper_way, *model))
    digits = {c: (3 if "model" not in c else 6) for c in columns}
    ratios = ", ".join(f"{printed_ratio[b]:.2f} at {b:g} deg" for b in TABLE7_BETAS_DEG)
    return Table(
        columns, tuple(rows), title="Table 7: f tan eps_0 needed for a given tangential distortion D_t",
        digits=digits,
        notes=(f"As the paper did: D_t divided by Table 4's rounded ratio D_t/f tan eps_0 ({ratios}), "
               "rounded to 0.001 mm.",
               "*_model: Eq. (13) inverted with eps_P/eps_0 from Eq. (7), unrounded."),
    )


def _degrees(start: float, stop: float, step: float = 2.5) -> tuple[float, ...]:
    count = int(round((stop - start) / step))
    return tuple(start + i * step for i in range(count + 1))


def fig1() -> Table:
    """Fig. 1: eps_P (Eq. 7) and the camera tipping eps_T that neutralizes it at each beta, in minutes."""
    betas = _degrees(0.0, 45.0)
    images = _Images(_scene(betas, ("III", "IV"), prism=True))
    rows = []
    for beta_deg in betas:
        beta, e, _ = _eps(beta_deg)
        rows.append((beta_deg, e / w.ARCMIN, w.eps_T_neutralizing(ALPHA, N, beta) / w.ARCMIN,
                     images.eps_P(beta_deg) / w.ARCMIN))
    columns = ("beta_deg", "eps_P_arcmin", "eps_T_arcmin", "eps_P_exact_arcmin")
    return Table(
        columns, tuple(rows),
        title="Fig. 1: deviation eps_P of a 3' prism (n = 1.5) and the tipping eps_T that neutralizes it",
        digits={"beta_deg": 1, "eps_P_arcmin": 4, "eps_T_arcmin": 4, "eps_P_exact_arcmin": 4},
        notes=("eps_T: Eq. (3) halved set equal and opposite to Eq. (6); at beta = 0 its limit "
               "alpha (3n/2 - 1/(2n) - 1).",
               "eps_P_exact: exact trace, mean deviation of the images at +beta (IV) and -beta (III)."),
    )


def fig2() -> Table:
    """Fig. 2: the principal point (f eps_0) and the point of symmetry (f eps_T) from the principal point
    of autocollimation."""
    rows = []
    for beta_deg in _degrees(7.5, 45.0):
        beta = math.radians(beta_deg)
        rows.append((beta_deg, F_MM * w.eps_0(ALPHA, N), F_MM * w.eps_T_neutralizing(ALPHA, N, beta)))
    return Table(
        ("beta_deg", "f_eps0_mm", "f_eps_T_mm"), tuple(rows),
        title="Fig. 2: principal point (f eps_0) and point of symmetry (f eps_T) from the centre of autocollimation",
        digits={"beta_deg": 1, "f_eps0_mm": 5, "f_eps_T_mm": 5},
        notes=("f eps_T from Eq. (3) halved equal to Eq. (6) at each beta.",),
    )


def fig3() -> Table:
    """Fig. 3: D_P over a whole diameter, D_T of a tipping with D_T = D_P at 45 deg, and D_T - D_P."""
    betas = _degrees(-45.0, 45.0)
    eps_T = w.eps_T_neutralizing(ALPHA, N, math.radians(45.0))
    prism = _Images(_scene([abs(b) for b in betas], ("III", "IV"), prism=True))
    tipped = _Images(_scene([abs(b) for b in betas], ("III", "IV"), prism=False,
                            eps_T=eps_T, tip_azimuth_deg=BASE_AZIMUTH_DEG))
    rows = []
    for beta_deg in betas:
        D_P = _diameter_D_P(beta_deg)
        D_T = _diameter_D_T(-eps_T, beta_deg)
        D_P_exact, D_T_exact = prism.diameter_D(beta_deg), tipped.diameter_D(beta_deg)
        rows.append((beta_deg, D_P, D_T, D_T - D_P, D_P_exact, D_T_exact, D_T_exact - D_P_exact))
    columns = ("beta_deg", "D_P_mm", "D_T_mm", "D_T_minus_D_P_mm", "D_P_exact_mm", "D_T_exact_mm",
               "D_T_minus_D_P_exact_mm")
    return Table(
        columns, tuple(rows),
        title="Fig. 3: the 3' prism's D_P treated as camera tipping, D_T = D_P at 45 deg",
        digits={c: (1 if c == "beta_deg" else 4) for c in columns},
        notes=("beta > 0 on the apex side (IV), beta < 0 toward the base (III).",
               f"D_P by Eqs. (4)/(5); D_T by Eqs. (1)/(2) for a tipping toward III of f eps_T = "
               f"{F_MM * eps_T:.4f} mm (the paper's {paper_values.FIG3_F_EPS_T_MM:.3f} mm), which imitates the prism.",
               "*_exact: exact trace of the prism alone and of the tipped camera alone."),
    )


def curve_D_model_mm(curve: int, beta_deg: float) -> float:
    """Washer's model of Fig. 4's curve 1-5 at signed beta (> 0 on IV): Eqs. (4)/(5) plus Eqs. (1)/(2)."""
    return _diameter_D_P(beta_deg) + _diameter_D_T(_fig4_eps_T()[curve - 1], beta_deg)


def fig4_eps_T() -> tuple[float, ...]:
    """Camera tipping (rad, toward IV) of Fig. 4's curves 1-5."""
    return _fig4_eps_T()


def _fig4_eps_T() -> tuple[float, ...]:
    """Tipping of curves 1-5: none, eps_0, and the eps_T that neutralize at 30, 37.5 and 45 deg."""
    return (0.0, w.eps_0(ALPHA, N)) + tuple(w.eps_T_neutralizing(ALPHA, N, math.radians(b))
                                            for b in (30.0, 37.5, 45.0))


def fig4() -> Table:
    """Fig. 4: the prism's distortion along its principal section, compensated by tipping the camera."""
    return fig4_with_central_images()[0]


def fig4_with_central_images() -> tuple[Table, tuple[tuple[str, float, float], ...]]:
    """Fig. 4's table and its bar graph: (curve, model mm, exact mm) of each curve's central image from the
    principal point of autocollimation (curve 1's central image) toward the base."""
    betas = _degrees(-45.0, 45.0)
    tips = _fig4_eps_T()
    images = [_Images(_scene([abs(b) for b in betas], ("III", "IV"), prism=True,
                             eps_T=eps_T, tip_azimuth_deg=TOWARD_APEX_AZIMUTH_DEG)) for eps_T in tips]
    rows = []
    for beta_deg in betas:
        model = [_diameter_D_P(beta_deg) + _diameter_D_T(eps_T, beta_deg) for eps_T in tips]
        exact = [im.diameter_D(beta_deg) for im in images]
        rows.append((beta_deg, *model, *exact))
    curves = range(1, len(tips) + 1)
    columns = ("beta_deg",) + tuple(f"D_curve{k}_mm" for k in curves) + tuple(f"D_curve{k}_exact_mm" for k in curves)
    centre = images[0].central_image()
    bars = tuple((FIG4_CURVES[k - 1], F_MM * eps_T, centre - im.central_image())
                 for k, eps_T, im in zip(curves, tips, images))
    bar = "; ".join(f"curve {k} ({name}): model {model:.4f}, exact {exact:.4f}"
                    for k, (name, model, exact) in zip(curves, bars))
    table = Table(
        columns, tuple(rows),
        title="Fig. 4: compensation of the 3' prism's asymmetric distortion by camera tipping (f = 150 mm)",
        digits={c: (1 if c == "beta_deg" else 4) for c in columns},
        notes=("beta > 0 on the apex side (IV), beta < 0 toward the base (III); D from the central image.",
               "Model: Eqs. (4)/(5) plus Eqs. (1)/(2) for the camera tipped toward IV by eps_T, f eps_T = "
               + ", ".join(f"{F_MM * e:.4f}" for e in tips) + " mm for curves 1-5.",
               "*_exact: exact trace of the camera and prism tipped together about the lens centre.",
               "Bar graph, central image from the principal point of autocollimation (curve 1's central image) "
               f"toward the base, mm: {bar}."),
    )
    return table, bars
