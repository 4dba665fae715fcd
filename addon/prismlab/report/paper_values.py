"""Every number Washer (1957) printed that prismlab compares with or computes from, once, with where it is printed.

F. E. Washer, "Prism Effect, Camera Tipping, and Tangential Distortion", Photogrammetric Engineering 23 (1957).
The copy we work from carries no page numbers, so each value names its table, figure caption or section.  Values
are as printed (misprints included; ``MISPRINTS`` names them); mm, degrees, minutes of arc as the paper gives them.
Pure data: imports nothing.
"""
from __future__ import annotations

import math

# --------------------------------------------------------------------------- Sec. 2: the 3-minute prism example

EXAMPLE_FOCAL_MM = 150.0
"""Sec. 2: "a lens having a focal length of 150 mm." (also Figs. 1-4, Table 4)."""
EXAMPLE_ALPHA_ARCMIN = 3.0
"""Sec. 2: "a prism angle, alpha, of 3 minutes"."""
EXAMPLE_N = 1.5
"""Sec. 2: "a refractive index, n, of 1.5"."""
F_EPS0_MM = 0.065
"""f eps_0 = f tan eps_0 of the example: Fig. 3's caption, Sec. 2.3 (curve 2) and Table 4's caption."""
FIG3_F_EPS_T_MM = 0.162
"""Fig. 3's caption: f eps_T of the tipping that neutralizes the prism at beta = 45 deg."""
FIG4_F_EPS_T_MM = {2: 0.065, 3: 0.135, 4: 0.146, 5: 0.162}
"""Sec. 2.3 and Fig. 4: f eps_T of curve 2 (= f eps_0) and of curves 3-5, neutralized at ``FIG4_NEUTRALIZED_DEG``."""
FIG4_NEUTRALIZED_DEG = {3: 30.0, 4: 37.5, 5: 45.0}
"""Fig. 4's caption: the beta at which curves 3, 4 and 5 neutralize the prism."""

# --------------------------------------------------------------------------- Sec. 4: the copying-camera experiment

FIG6_FOCAL_MM = 90.9
"""Sec. 4 (before Table 1): "the focal length of the lens was 90.9 mm"."""
FIG6_REDUCTION = 1.97
"""Sec. 4: "The reduction ratio was actually approximately 1.97 to 1"."""
FIG6_PRISM_DIOPTRES = 5.00
"""Sec. 4 and Figs. 6, 9: "a 5.00 diopter prism"."""
FIG6_KEEP_EVERY_III_IV = 3
"""Sec. 4: "two out of every three holes in the row designated III-IV were blanked out"."""
FIG9_KEEP_EVERY = 2
"""Sec. 4.2: for Fig. 9 "alternate holes in the target plate were covered"."""
CENTRAL_SEPARATION_MM = 6.4
"""Table 1's caption: the deviated central image lies 6.4 mm from the undeviated one (Table 2: t(0) = 6.40)."""
F_TAN_EPS0_OF_PRISM_MM = 6.8
"""After Table 1: "The computed value of f tan eps_0 for the given prism is approximately 6.8 mm"."""

TABLE1 = {
    "III-18": (40.2, 105.7, None, None),
    "III-15": (35.1, 89.7, -7.1, 6.6),
    "III-12": (29.4, 73.0, -4.3, 6.6),
    "III-9": (22.9, 55.7, -2.3, 6.1),
    "III-6": (15.7, 37.6, -1.0, 6.7),
    "III-3": (8.0, 19.1, -0.2, 6.6),
    "0": (0.0, 0.0, 0.0, None),
    "IV-3": (8.0, 19.6, 0.2, None),
    "IV-6": (15.7, 39.6, 1.0, None),
    "IV-9": (22.9, 60.3, 2.3, None),
    "IV-12": (29.4, 81.6, 4.3, None),
    "IV-15": (35.1, 104.0, 7.1, None),
    "IV-18": (40.2, None, None, None),
}
"""Table 1: label -> (beta deg, r_p mm, D_r mm, f tan eps_0 mm); None where the paper prints nothing."""

TABLE2 = {
    "I-18": (40.1, 9.74, 3.34), "I-15": (35.1, 8.77, 2.37), "I-12": (29.3, 7.90, 1.50),
    "I-9": (22.8, 7.22, 0.82), "I-6": (15.6, 6.75, 0.35), "I-3": (7.9, 6.48, 0.08),
    "0": (0.0, 6.40, 0.00),
    "II-3": (7.9, 6.48, 0.08), "II-6": (15.6, 6.75, 0.35), "II-9": (22.8, 7.24, 0.84),
    "II-12": (29.3, 7.95, 1.55), "II-15": (35.1, 8.80, 2.40), "II-18": (40.1, 9.80, 3.40),
}
"""Table 2: label -> (beta deg, t mm, D_t mm)."""

TABLE3 = {
    0: (18.60, 1.0000, 1.0000, 1.0000, 1.0000, 0.0000), 5: (18.68, 1.0043, 1.0064, 1.0021, 1.0038, 0.0017),
    10: (18.82, 1.0118, 1.0256, 1.0136, 1.0154, 0.0018), 15: (19.05, 1.0242, 1.0592, 1.0342, 1.0353, 0.0011),
    20: (19.38, 1.0419, 1.1088, 1.0642, 1.0642, 0.0000), 25: (19.82, 1.0656, 1.1760, 1.1036, 1.0134, 0.0002),
    30: (20.38, 1.0957, 1.2660, 1.1554, 1.1547, 0.0007), 35: (21.05, 1.1317, 1.3836, 1.2226, 1.2208, 0.0018),
    40: (21.90, 1.1774, 1.5384, 1.3066, 1.3054, 0.0012), 45: (22.84, 1.2279, 1.7412, 1.4180, 1.4142, 0.0038),
}
"""Table 3 (the 5.00 prism-dioptre prism): beta deg -> (eps_t min, eps_t/eps_0, eps_r/eps_0, eps_r/eps_t, sec beta,
|Delta|), as printed (Delta without its sign; sec 25 deg misprinted, ``MISPRINTS``)."""
EQ8_MAX_DEPARTURE = 0.002
"""Sec. 4.1: eps_r/eps_t departs from sec beta by no more than +-0.2 % for the 5.00 prism-dioptre prism."""

# --------------------------------------------------------------------------- Sec. 4.3: Tables 4-7

TABLE4 = {
    0.0: (0.000, 0.000, None, 0.00, 0.00),
    7.5: (0.002, 0.001, 2.00, 0.03, 0.02),
    15.0: (0.009, 0.004, 2.25, 0.14, 0.06),
    22.5: (0.021, 0.009, 2.33, 0.32, 0.14),
    30.0: (0.045, 0.017, 2.65, 0.69, 0.26),
    37.5: (0.086, 0.030, 2.87, 1.32, 0.46),
    45.0: (0.162, 0.048, 3.38, 2.49, 0.74),
}
"""Table 4 (the Sec. 2 example): beta deg -> (D_r mm, D_t mm, D_r/D_t, D_r/f tan eps_0, D_t/f tan eps_0);
f tan eps_0 = ``F_EPS0_MM`` (its caption)."""

TABLE5_FOCAL_MM = (130.0, 150.0, 210.0)
TABLE5 = (
    ("0.000-0.010", 0.000, 0.010, 0, 35, 0), ("0.011-0.020", 0.011, 0.020, 4, 33, 0),
    ("0.021-0.030", 0.021, 0.030, 3, 7, 3), ("0.031-0.040", 0.031, 0.040, 1, 5, 4),
    ("0.041-0.050", 0.041, 0.050, 0, 4, 2), ("0.051-0.060", 0.051, 0.060, 0, 0, 1),
    ("0.061-0.080", 0.061, 0.080, 0, 2, 3), ("0.081-0.100", 0.081, 0.100, 0, 1, 2),
    ("0.101-0.120", 0.101, 0.120, 0, 0, 1), ("0.121-0.160", 0.121, 0.160, 0, 0, 2),
    ("over 0.161", 0.161, math.inf, 0, 0, 0),
)
"""Table 5: (range of f tan eps_0 as printed, lower mm, upper mm, cameras of f = 130, 150, 210 mm); totals 8, 87, 18."""

TABLE6_FOCAL_MM = (130.0, 150.0, 210.0)
TABLE6 = {
    0.25: (0.010, 0.011, 0.015), 0.50: (0.019, 0.022, 0.030), 0.75: (0.028, 0.033, 0.045),
    1.00: (0.038, 0.044, 0.061), 1.50: (0.057, 0.066, 0.091), 2.00: (0.075, 0.087, 0.122),
    2.50: (0.094, 0.109, 0.152), 3.00: (0.113, 0.130, 0.183),
}
"""Table 6: eps_0 (minutes) -> f tan eps_0 (mm) for f = ``TABLE6_FOCAL_MM``."""

TABLE7_BETAS_DEG = (30.0, 37.5, 45.0)
TABLE7 = {0.015: (0.058, 0.033, 0.020), 0.030: (0.115, 0.066, 0.040), 0.045: (0.173, 0.099, 0.060)}
"""Table 7: D_t (mm) -> f tan eps_0 (mm) that produces it at beta = ``TABLE7_BETAS_DEG``."""

D_T_TOLERANCES_MM = (0.015, 0.030)
"""Sec. 4.3: "tentative tolerances ... ranging from 0.015 to 0.030 mm"."""
SEC43_COUNTS = {(150.0, 45.0, 0.015): "68 of 87", (210.0, 30.0, 0.015): "10 of 18",
                (150.0, 45.0, 0.030): "80 of 87 (7 outside)", (210.0, 30.0, 0.030): "16 of 18 (2 outside)"}
"""Sec. 4.3: (focal length mm, half-field beta deg, D_t tolerance mm) -> the cameras of Table 5 within, as stated."""
SEC43_SEPARATIONS_MM = {0.015: (0.050, 0.020, 0.030), 0.030: (0.100, 0.040, None)}
"""Sec. 4.3, beta = 45 deg: D_t tolerance -> (D_r = point of symmetry from the centre image, principal point from it,
point of symmetry from the principal point); None where not stated."""

MISPRINTS = {
    "Eq. (3)": "lacks a factor 1/2: (D_T1 - D_T2)/2 = -f eps_T tan^2 beta (Sec. 2.3's f eps_T follow only with it)",
    "Eq. (11)": "has eps_r in place of eps_t (Table 4's D_t follows Eq. (12))",
    "Table 3, sec 25 deg": "printed 1.0134, a misprint of 1.1034",
    "Table 3, Delta": "printed without its sign",
}
"""The paper's misprints that prismlab corrects or notes (docs/model.md)."""
