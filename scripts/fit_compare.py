"""Both measurement methods on one render folder: errors against centroid truth, Table 4's D_r, D_t.

D_r = (D_r(IV) - D_r(III))/2 and D_t = the mean of D_t on I and II at each beta (as
``report.model_tables``), measured and exact (the trace's centroid truth through the same
definitions), in micrometres.  Usage: python scripts/fit_compare.py DIR
"""
from __future__ import annotations

import sys
import time

import numpy as np

from prismlab.analysis.fit import METHODS
from prismlab.analysis.measure import analyze_folder
from prismlab.analysis.distortion import target_number


def table4(q: dict, targets) -> dict[float, tuple[float, float]]:
    out = {}
    by = {}
    for t in targets:
        if t.label != "0" and t.label in q:
            by.setdefault(t.beta_deg, {})[t.semidiagonal] = q[t.label]
    for beta, s in sorted(by.items()):
        d_r = 0.5 * (s["IV"]["D_r"] - s["III"]["D_r"]) if "IV" in s and "III" in s else float("nan")
        d_t = np.mean([s[k]["D_t"] for k in ("I", "II") if k in s]) if ("I" in s or "II" in s) else float("nan")
        out[beta] = (d_r, d_t)
    return out


def main(argv: list[str]) -> int:
    folder = argv[0]
    rows = {}
    for method in METHODS:
        start = time.process_time()
        a = analyze_folder(folder, method=method)
        cpu = time.process_time() - start
        eb, ea = a.error("before"), a.error("after")
        print(f"{method:8s}: before RMS {eb.rms_px:.5f} worst {eb.worst_px:.5f} | after RMS {ea.rms_px:.5f} "
              f"worst {ea.worst_px:.5f} px | {cpu:.2f} CPU s (analysis incl. detection)")
        rows[method] = (table4(a.measured, a.labels.targets), table4(a.exact, a.labels.targets))
    exact = rows["centroid"][1]
    if all(np.isfinite(v[0]) for v in exact.values()):
        print("\n| beta | D_r exact (um) | centroid - exact | fit - exact | D_t exact (um) | centroid - exact | fit - exact |")
        print("|---:|---:|---:|---:|---:|---:|---:|")
        for beta, (xr, xt) in exact.items():
            c, f = rows["centroid"][0][beta], rows["fit"][0][beta]
            print(f"| {beta:g} | {1e3 * xr:.3f} | {1e3 * (c[0] - xr):+.3f} | {1e3 * (f[0] - xr):+.3f} | "
                  f"{1e3 * xt:.3f} | {1e3 * (c[1] - xt):+.3f} | {1e3 * (f[1] - xt):+.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
