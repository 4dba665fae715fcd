"""The proof of honesty of prismlab's uncertainties: independent render seeds, z = (measured - exact) / u.

    python scripts/uncertainty_study.py [--seeds 30] [--out renders/uncertainty] [--docs docs]

Renders ``fig6`` at its defaults (2000 px, its samples) and the aerial bank ``aerial_150mm`` at 2400 x 2400
px and 256 samples for every seed (region rendering, in this one process; a folder already rendered is
reused), measures each with both methods (fit, centroid), and pools the normalised errors z of every
measured quantity against the same definition applied to the exact trace's centroid truth, per scene,
method and kind of quantity. Honest: the RMS of z within 0.85-1.2 and 93-97 % of |z| <= 2.
Writes ``OUT/coverage.md``, ``OUT/coverage.json`` and ``OUT/z_histogram.png`` (with ``--docs``, also the
table and the histogram into that folder as ``uncertainty_coverage.md`` and ``uncertainty_z.png``). Each
seed's z are kept in ``OUT/z/seedNNN.json`` (a seed measured already is skipped): ``--no-summary`` measures
a range of seeds only, ``--summary-only`` pools them.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "addon"))

from prismlab.analysis import distortion, uncertainty  # noqa: E402
from prismlab.analysis.measure import analyze_folder  # noqa: E402
from prismlab.analysis import aerial_quantities as aq  # noqa: E402
from prismlab.scene.errors import InputError  # noqa: E402
from prismlab.scene.presets import PRESETS_DIR  # noqa: E402

SCENES = {"fig6": (None, None), "aerial_150mm": (256, (2400, 2400))}
METHODS = ("fit", "centroid")
STD_BOUNDS = (0.85, 1.2)
WITHIN_BOUNDS = (0.93, 0.97)


def _render(stem: str, seed: int, out: Path) -> Path:
    folder = out / stem / f"seed{seed:03d}"
    if (folder / "scene.json").is_file() and (folder / "after.exr").is_file():
        return folder
    from prismlab.blender.render import render_exposures

    samples, resolution = SCENES[stem]
    return render_exposures(PRESETS_DIR / f"{stem}.toml", out_dir=folder, force=True, samples=samples,
                            resolution=resolution, seed=seed, regions=True)


def _z_plate(a) -> dict[str, list[float]]:
    """fig6: every position, r_p, D_r, t, D_t of every image, the half-differences and f tan eps_0."""
    out: dict[str, list[float]] = {k: [] for k in ("position", "r_p", "D_r", "t", "D_t", "half_difference",
                                                   "f_tan_eps0")}
    for m in a.targets:
        for xy, true, cov in ((m.before, m.true_before, m.cov_before), (m.after, m.true_after, m.cov_after)):
            if xy is not None and cov is not None:
                out["position"] += [(xy[0] - true[0]) / math.sqrt(cov[0]), (xy[1] - true[1]) / math.sqrt(cov[2])]
    for label, row in a.measured.items():
        if label == "0":
            continue
        for q in ("r_p", "D_r", "t", "D_t"):
            out[q].append((row[q] - a.exact[label][q]) / a.measured_u[label][q])
    exact = {e.number: e for e in a.exact_pairs}
    for e in a.pairs:
        for row, h in e.half_difference_mm.items():
            out["half_difference"].append((h - exact[e.number].half_difference_mm[row]) / a.pairs_u[e.number]["-".join(row)])
        if e.f_tan_eps0_mm is not None:
            out["f_tan_eps0"].append((e.f_tan_eps0_mm - exact[e.number].f_tan_eps0_mm) / a.pairs_u[e.number]["f_tan_eps0"])
    return out


def _z_aerial(a) -> dict[str, list[float]]:
    """The aerial bank: every position, Table 4's D_r and D_t, f tan eps_0 and f eps_T (Figs. 1-2) and the
    curve's D = r_p - r_m along III-IV (Fig. 4's curve 1), each against its exact counterpart."""
    out: dict[str, list[float]] = {k: [] for k in ("position", "table4_D_r", "table4_D_t", "f_tan_eps0", "f_eps_T",
                                                   "curve_D")}
    for m in a.targets:
        for xy, true, cov in ((m.before, m.true_before, m.cov_before), (m.after, m.true_after, m.cov_after)):
            if xy is not None and cov is not None:
                out["position"] += [(xy[0] - true[0]) / math.sqrt(cov[0]), (xy[1] - true[1]) / math.sqrt(cov[2])]
    prop = a.propagation
    betas = sorted({t.beta_deg for t in a.scene.targets() if t.beta_deg > 0})
    n = a.scene.prism.refractive_index
    for beta in betas:
        b = math.radians(beta)
        u_r = prop.u(lambda v: aq.D_r_half(v.measured, beta))
        u_t = prop.u(lambda v: aq.D_t_across(v.measured, beta))
        z_r = (aq.D_r_half(a.measured, beta) - aq.D_r_half(a.exact, beta)) / u_r
        out["table4_D_r"].append(z_r)
        out["table4_D_t"].append((aq.D_t_across(a.measured, beta) - aq.D_t_across(a.exact, beta)) / u_t)
        fm = distortion.washer.f_tan_eps0_from_D_r(aq.D_r_half(a.measured, beta), n, b)
        fe = distortion.washer.f_tan_eps0_from_D_r(aq.D_r_half(a.exact, beta), n, b)
        out["f_tan_eps0"].append((fm - fe) / distortion.washer.f_tan_eps0_from_D_r(u_r, n, b))
        out["f_eps_T"].append((aq.D_r_half(a.measured, beta) - aq.D_r_half(a.exact, beta))
                              / math.tan(b) ** 2 / (u_r / math.tan(b) ** 2))
        for signed in (beta, -beta):
            u = prop.u(lambda v: aq.diameter_D(v.measured, signed))
            out["curve_D"].append((aq.diameter_D(a.measured, signed) - aq.diameter_D(a.exact, signed)) / u)
    return out


def _stats_row(z: list[float]) -> dict:
    s = uncertainty.coverage_stats(z)
    s["honest"] = bool(STD_BOUNDS[0] <= s["std"] <= STD_BOUNDS[1] and WITHIN_BOUNDS[0] <= s["within_2"] <= WITHIN_BOUNDS[1])
    return s


def _histogram(pooled: dict[tuple[str, str], list[float]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(pooled), figsize=(3.2 * len(pooled), 3.0), sharey=True)
    edges = np.linspace(-5, 5, 41)
    grid = np.linspace(-5, 5, 400)
    for ax, ((scene, method), z) in zip(np.atleast_1d(axes), pooled.items()):
        z = np.asarray(z)
        ax.hist(np.clip(z, -5, 5), bins=edges, density=True, color="#7aa6d6", edgecolor="white")
        ax.plot(grid, np.exp(-grid ** 2 / 2) / math.sqrt(2 * math.pi), "k-", lw=1, label="N(0, 1)")
        ax.set_title(f"{scene}, {method}: {z.size} z\nRMS {np.sqrt(np.mean(z * z)):.2f}, "
                     f"{100 * np.mean(np.abs(z) <= 2):.1f} % within 2", fontsize=8)
        ax.set_xlabel("z = (measured - exact) / u")
    np.atleast_1d(axes)[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("renders/uncertainty"))
    ap.add_argument("--docs", type=Path, default=None)
    ap.add_argument("--no-summary", action="store_true", help="measure the seeds only (one of several processes)")
    ap.add_argument("--summary-only", action="store_true", help="pool the seeds measured already")
    ap.add_argument("--reverse", action="store_true", help="the seeds from the last (a helper process)")
    args = ap.parse_args(argv)
    start, cpu = time.perf_counter(), time.process_time()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    if not args.summary_only:
        for seed in (reversed(seeds) if args.reverse else seeds):
            done = args.out / "z" / f"seed{seed:03d}.json"
            if done.is_file():
                continue
            per_seed = {}
            for stem in SCENES:
                try:
                    folder = _render(stem, seed, args.out)
                except InputError as exc:   # another process of the study is rendering it (its folder locked)
                    print(f"seed {seed} skipped: {exc}", flush=True)
                    break
                for method in METHODS:
                    a = analyze_folder(folder, method=method)
                    per_seed[f"{stem}/{method}"] = _z_plate(a) if stem == "fig6" else _z_aerial(a)
            if len(per_seed) < len(SCENES) * len(METHODS):
                continue
            done.parent.mkdir(parents=True, exist_ok=True)
            done.write_text(json.dumps(per_seed) + "\n")
            print(f"seed {seed} done, {time.perf_counter() - start:.0f} s", flush=True)
        if args.no_summary:
            return 0
    z: dict[tuple[str, str, str], list[float]] = {}
    pooled: dict[tuple[str, str], list[float]] = {}
    measured = [seed for seed in seeds if (args.out / "z" / f"seed{seed:03d}.json").is_file()]
    for seed in measured:
        per_seed = json.loads((args.out / "z" / f"seed{seed:03d}.json").read_text())
        for key, kinds in per_seed.items():
            stem, method = key.split("/")
            for kind, values in kinds.items():
                z.setdefault((stem, method, kind), []).extend(values)
                pooled.setdefault((stem, method), []).extend(values)
    rows = {f"{s}/{m}/{k}": _stats_row(v) for (s, m, k), v in z.items()}
    load = os.getloadavg()
    record = {"seeds": len(measured), "seed_list": measured, "first_seed": args.first_seed, "scenes": {k: {"samples": v[0], "resolution": v[1]}
                                                                          for k, v in SCENES.items()},
              "bounds": {"std": STD_BOUNDS, "within_2": WITHIN_BOUNDS}, "rows": rows,
              "wall_s": time.perf_counter() - start, "cpu_s": time.process_time() - cpu, "load_average": load}
    lines = [f"| scene | method | quantity | z | RMS of z | mean z | within \\|z\\| <= 2 | honest |",
             "|---|---|---|---:|---:|---:|---:|---|"]
    for key, r in rows.items():
        s, m, k = key.split("/")
        lines.append(f"| {s} | {m} | {k} | {r['count']} | {r['std']:.3f} | {r['mean']:+.3f} | "
                     f"{100 * r['within_2']:.1f} % | {'yes' if r['honest'] else 'NO'} |")
    lines.append("")
    lines.append(f"{len(measured)} seeds ({', '.join(map(str, measured))}); fig6 at its defaults, "
                 f"aerial_150mm at 2400 x 2400 px, 256 samples; "
                 + ("pooled from the seeds' z files" if args.summary_only else f"{record['wall_s']:.0f} s wall")
                 + f", load average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f} at the end.")
    text = "\n".join(lines) + "\n"
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "coverage.md").write_text(text)
    (args.out / "coverage.json").write_text(json.dumps(record, indent=2) + "\n")
    _histogram(pooled, args.out / "z_histogram.png")
    if args.docs:
        (args.docs / "uncertainty_coverage.md").write_text(text)
        _histogram(pooled, args.docs / "uncertainty_z.png")
    print(text)
    return 0 if all(r["honest"] for r in rows.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
