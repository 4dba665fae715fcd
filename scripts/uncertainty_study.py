"""The proof of honesty of prismlab's uncertainties: independent render seeds, z = (measured - exact) / u.

    python scripts/uncertainty_study.py [--seeds 30] [--out renders/uncertainty] [--docs docs]

Renders ``fig6`` at its defaults (2000 px, its samples) and the aerial bank ``aerial_150mm`` at 2400 x 2400
px and 256 samples for every seed (region rendering, in this one process; a folder already rendered is
reused), measures each with both methods (fit, centroid), and pools the normalised errors z of every
measured quantity against the same definition applied to the exact trace's centroid truth, per scene,
method and kind of quantity. Honest: the RMS of z within 0.85-1.2 and 93-97 % of |z| <= 2.
Beside each kind: the share within 2 the model itself predicts (95.4 % without a known bias; more where a
centroid's uncorrected pixelisation error is counted in u), the 5-95 % range of the RMS and of the share
over resamplings of the seeds (a seed's z share its central images, so they are fewer independent draws than
z), and the same z decorrelated by the model's own correlation matrix within a seed (from the first seed's
propagation): independent N(0, 1) if the model, correlations included, is right.
Writes ``OUT/coverage.md``, ``OUT/coverage.json`` and ``OUT/z_histogram.png`` (with ``--docs``, also the
table and the histogram into that folder as ``uncertainty_coverage.md`` and ``uncertainty_z.png``). Each
seed's z are kept in ``OUT/z/seedNNN.json`` and every image's error, u and pixelisation error (px) in
``OUT/images/seedNNN.json`` (a seed measured already is skipped): ``--no-summary`` measures a range of seeds
only, ``--summary-only`` pools them; ``--diagnose`` splits the positions' errors into their spread over the
seeds (against the model's noise u) and their fixed part (against the render floor), ``OUT/diagnose.md``.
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
CROSS = "aerial_150mm (before k, after k+1)"
"""The aerial bank's rows with each seed's before exposure against the next seed's after (``cross_seed``)."""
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


def _moved(a, sign: float):
    """The analysis' quantities (and fig6's pairs) with every image moved by ``sign`` times its known
    pixelisation error (a centroid's; none for the fit): the shared source of ``uncertainty.propagation``."""
    def moved(xy, b):
        return xy if b is None else (xy[0] + sign * b[0], xy[1] + sign * b[1])

    before = {m.target.label: moved(m.before, m.bias_before) for m in a.targets if m.before is not None}
    after = {m.target.label: moved(m.after, m.bias_after) for m in a.targets if m.after is not None}
    q = distortion.quantities(a.scene, a.labels.targets, before, after)
    pairs = distortion.pair_estimates(a.scene, a.labels.targets, q,
                                      distortion.azimuth_deg(distortion.central_displacement_mm(a.scene, before, after)))
    return q, {e.number: e for e in pairs}


def _bias_positions(a) -> list[float]:
    """Each measured coordinate's known-bias fraction b / u, in ``_z_plate``'s order."""
    out = []
    for m in a.targets:
        for xy, cov, b in ((m.before, m.cov_before, m.bias_before), (m.after, m.cov_after, m.bias_after)):
            if xy is not None and cov is not None:
                b = b or (0.0, 0.0)
                out += [b[0] / math.sqrt(cov[0]), b[1] / math.sqrt(cov[2])]
    return out


def _bias_plate(a) -> dict[str, list[float]]:
    """fig6: each z of ``_z_plate``'s known-bias part f = (dq/d shared source) / u, in the same order: the
    model says z = f + sqrt(1 - f^2) n, n standard normal."""
    out: dict[str, list[float]] = {k: [] for k in ("position", "r_p", "D_r", "t", "D_t", "half_difference",
                                                   "f_tan_eps0")}
    (qp, pp), (qm, pm) = _moved(a, 1.0), _moved(a, -1.0)
    out["position"] = _bias_positions(a)
    for label, row in a.measured.items():
        if label == "0":
            continue
        for q in ("r_p", "D_r", "t", "D_t"):
            out[q].append((qp[label][q] - qm[label][q]) / 2.0 / a.measured_u[label][q])
    for e in a.pairs:
        for row in e.half_difference_mm:
            g = (pp[e.number].half_difference_mm[row] - pm[e.number].half_difference_mm[row]) / 2.0
            out["half_difference"].append(g / a.pairs_u[e.number]["-".join(row)])
        if e.f_tan_eps0_mm is not None:
            g = (pp[e.number].f_tan_eps0_mm - pm[e.number].f_tan_eps0_mm) / 2.0
            out["f_tan_eps0"].append(g / a.pairs_u[e.number]["f_tan_eps0"])
    return out


def _bias_aerial(a) -> dict[str, list[float]]:
    """The aerial bank: each z of ``_z_aerial``'s known-bias part, in the same order (``_bias_plate``)."""
    out: dict[str, list[float]] = {k: [] for k in ("position", "table4_D_r", "table4_D_t", "f_tan_eps0", "f_eps_T",
                                                   "curve_D")}
    (qp, _), (qm, _) = _moved(a, 1.0), _moved(a, -1.0)
    out["position"] = _bias_positions(a)
    prop = a.propagation
    for beta in sorted({t.beta_deg for t in a.scene.targets() if t.beta_deg > 0}):
        f_r = (aq.D_r_half(qp, beta) - aq.D_r_half(qm, beta)) / 2.0 / prop.u(lambda v: aq.D_r_half(v.measured, beta))
        f_t = (aq.D_t_across(qp, beta) - aq.D_t_across(qm, beta)) / 2.0 / prop.u(lambda v: aq.D_t_across(v.measured, beta))
        out["table4_D_r"].append(f_r)
        out["table4_D_t"].append(f_t)
        out["f_tan_eps0"].append(f_r)   # linear in D_r (to first order): the same fraction
        out["f_eps_T"].append(f_r)
        for signed in (beta, -beta):
            g = (aq.diameter_D(qp, signed) - aq.diameter_D(qm, signed)) / 2.0
            out["curve_D"].append(g / prop.u(lambda v: aq.diameter_D(v.measured, signed)))
    return out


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


def _images(a) -> dict[str, list]:
    """Every image's error against the truth, its standard uncertainties and a centroid's known pixelisation
    error (px; before x, y, after x, y each): what a kind's z outside the bounds is traced back to."""
    out = {}
    for m in a.targets:
        row = []
        for xy, true, cov, bias in ((m.before, m.true_before, m.cov_before, m.bias_before),
                                    (m.after, m.true_after, m.cov_after, m.bias_after)):
            if xy is None or cov is None:
                row += [None] * 6
                continue
            b = bias if bias is not None else (0.0, 0.0)
            row += [xy[0] - true[0], xy[1] - true[1], math.sqrt(cov[0]), math.sqrt(cov[2]), b[0], b[1]]
        out[m.target.label] = row
    return out


def _position_values(a) -> list[np.ndarray]:
    """Every measured coordinate of ``_z_plate``'s "position" list, on each of the propagation's stacked variants."""
    prop = a.propagation
    b, af = prop.stacked()
    index = {lab: i for i, lab in enumerate(prop.labels)}
    out = []
    for m in a.targets:
        for e, (xy, cov) in enumerate(((m.before, m.cov_before), (m.after, m.cov_after))):
            if xy is not None and cov is not None:
                arr = (b, af)[e][:, index[m.target.label]]
                out += [arr[:, 0], arr[:, 1]]
    return out


def _variants_plate(a) -> dict[str, np.ndarray]:
    """fig6: each z of ``_z_plate`` as its quantity on every stacked variant (n_z, 1 + 2K), in the same order."""
    prop = a.propagation
    b, af = prop.stacked()
    labels = prop.labels
    values = distortion.quantities_array(a.scene, a.labels.targets, labels, b, af)
    p = a.scene.camera.pixel_pitch_mm
    i0 = labels.index("0")
    central = np.stack([(af[:, i0, 0] - b[:, i0, 0]) * p, (b[:, i0, 1] - af[:, i0, 1]) * p], axis=-1)
    pairs = distortion.pair_arrays(a.scene, a.labels.targets, labels, values, central)
    out = {"position": _position_values(a)}
    for q in ("r_p", "D_r", "t", "D_t"):
        j = distortion.QUANTITIES.index(q)
        out[q] = [values[:, labels.index(lab), j] for lab in a.measured if lab != "0"]
    out["half_difference"] = [pairs[e.number]["-".join(row)] for e in a.pairs for row in e.half_difference_mm]
    out["f_tan_eps0"] = [pairs[e.number]["f_tan_eps0"] for e in a.pairs if e.f_tan_eps0_mm is not None]
    return {k: np.array(v) for k, v in out.items()}


def _variants_aerial(a) -> dict[str, np.ndarray]:
    """The aerial bank: each z of ``_z_aerial`` on every stacked variant, in the same order (f tan eps_0 and
    f eps_T are linear in Table 4's D_r: its variants)."""
    variants = a.propagation.variants
    betas = sorted({t.beta_deg for t in a.scene.targets() if t.beta_deg > 0})
    d_r = [np.array([aq.D_r_half(v.measured, beta) for v in variants]) for beta in betas]
    return {k: np.array(v) for k, v in {
        "position": _position_values(a), "table4_D_r": d_r,
        "table4_D_t": [np.array([aq.D_t_across(v.measured, beta) for v in variants]) for beta in betas],
        "f_tan_eps0": d_r, "f_eps_T": d_r,
        "curve_D": [np.array([aq.diameter_D(v.measured, signed) for v in variants])
                    for beta in betas for signed in (beta, -beta)]}.items()}


def _correlations(a, stem: str) -> dict[str, dict[str, np.ndarray]]:
    """The model of each kind's z within one analysis, from the propagation's gradients G over every source:
    ``R`` its correlation matrix (the shared known bias included, as in u), R = D^-1 G G^T D^-1; ``f`` each z's
    known-bias fraction and ``noise`` the correlation of its noise part (the shared source left out), so that
    z = f + e, e ~ N(0, noise), in every analysis."""
    out = {}
    prop = a.propagation
    k = prop.sources - prop.shared
    for kind, values in (_variants_plate(a) if stem == "fig6" else _variants_aerial(a)).items():
        g = np.array([prop.gradients_of(v) for v in values])
        cov = g @ g.T
        d = np.sqrt(np.diag(cov))
        noise = g[:, :k] / d[:, None]
        out[kind] = {"R": cov / np.outer(d, d), "f": g[:, k:].sum(axis=1) / d, "noise": noise @ noise.T}
    return out


def _whitened(per_seed: list[list[float]], r: np.ndarray | None) -> np.ndarray | None:
    """Each seed's z vector decorrelated by the model's own correlation matrix R (w = L^-1 z, L L^T = R, over
    R's non-negligible eigenvalues): independent N(0, 1) draws if the model, correlations included, is right."""
    if r is None:
        return None
    vals, vecs = np.linalg.eigh(r)
    keep = vals > 1e-9 * vals.max()
    out = [(vecs[:, keep].T @ np.asarray(z, float)) / np.sqrt(vals[keep]) for z in per_seed if len(z) == len(r)]
    return np.concatenate(out) if out else None


def _model_within_2(f: np.ndarray) -> float:
    """The share of |z| <= 2 the uncertainty model itself predicts, z = f + sqrt(1 - f^2) n for each z's
    known-bias fraction f (``_bias_plate``): 95.4 % for f = 0, more for an uncorrected known bias counted
    in quadrature (RSSu), whose z is then not N(0, 1) though its RMS is 1."""
    f = np.clip(np.asarray(f, float), -0.999999, 0.999999)
    s = np.sqrt(1.0 - f * f)
    phi = np.vectorize(lambda x: 0.5 * (1.0 + math.erf(x / math.sqrt(2.0))))
    return float(np.mean(phi((2.0 - f) / s) - phi((-2.0 - f) / s)))


def _bootstrap(per_seed: list[np.ndarray], draws: int = 2000) -> dict[str, list[float]]:
    """The 5-95 % range of the RMS of z and of the share within 2 over resamplings of the seeds (a seed's z
    kept together: the images of one render share their central images and pixels' phases)."""
    rng = np.random.default_rng(0)
    rms, within = [], []
    for _ in range(draws):
        z = np.concatenate([per_seed[i] for i in rng.integers(0, len(per_seed), len(per_seed))])
        rms.append(np.sqrt(np.mean(z * z)))
        within.append(np.mean(np.abs(z) <= 2.0))
    return {"rms": [float(np.percentile(rms, 5)), float(np.percentile(rms, 95))],
            "within_2": [float(np.percentile(within, 5)), float(np.percentile(within, 95))]}


def _measured_correlation(per_seed: list[list[float]], n: int) -> float | None:
    """The mean correlation between two z of one analysis, measured over the seeds (the off-diagonal mean of
    the seeds' correlation matrix, each z's mean over the seeds taken out)."""
    z = np.array([v for v in per_seed if len(v) == n], float)
    if n < 2 or len(z) < 3:
        return None
    c = np.corrcoef(z.T)
    return float(c[np.triu_indices(n, 1)].mean())


def _stats_row(per_seed: list[list[float]], f: list[float] | None, model: dict | None = None) -> dict:
    z = [v for values in per_seed for v in values]
    s = uncertainty.coverage_stats(z)
    s["honest"] = bool(STD_BOUNDS[0] <= s["std"] <= STD_BOUNDS[1] and WITHIN_BOUNDS[0] <= s["within_2"] <= WITHIN_BOUNDS[1])
    s["model_within_2"] = _model_within_2(f) if f is not None and len(f) == len(z) else None
    s["seeds_5_95"] = _bootstrap([np.asarray(v, float) for v in per_seed if len(v)])
    r = None if model is None else model["R"]
    s["model_at_seeds"] = None
    s["correlation"] = None
    if model is not None:
        n = len(model["f"])
        count = sum(1 for v in per_seed if len(v) == n)
        null = uncertainty.coverage_null(model["f"], model["noise"], count)
        s["model_at_seeds"] = {"seeds": count, "rms_5_50_95": null["rms"], "within_2_5_50_95": null["within_2"],
                               "p_within_2_at_least": float(np.mean(null["within_2_draws"] >= s["within_2"] - 1e-12))}
        if n > 1:
            d = np.sqrt(np.diag(model["noise"]))
            c = model["noise"] / np.outer(d, d)
            s["correlation"] = {"model": float(c[np.triu_indices(n, 1)].mean()),
                                "measured": _measured_correlation(per_seed, n)}
    w = _whitened(per_seed, r)
    s["whitened"] = None if w is None else {"count": int(w.size), "rms": float(np.sqrt(np.mean(w * w))),
                                            "within_2": float(np.mean(np.abs(w) <= 2.0))}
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


def diagnose(out: Path, seeds: list[int], floor_px: float) -> str:
    """Where the positions' z stand, from every seed's per-image errors (``OUT/images``): per scene, method and
    exposure, the spread of each coordinate's error over the seeds against the model's noise u (u without the
    render floor), and the fixed part of the error (the same in every seed: the per-coordinate mean over seeds
    beyond its own standard error, its variance mean(m^2) - mean(s^2)/N), beside the floor."""
    per: dict[tuple[str, str, str], list[list[tuple[float, float]]]] = {}
    for seed in seeds:
        path = out / "images" / f"seed{seed:03d}.json"
        if not path.is_file():
            continue
        for key, images in json.loads(path.read_text()).items():
            for label, row in images.items():
                for start, exposure in ((0, "before"), (6, "after")):
                    if row[start] is None:
                        continue
                    ex, ey, sx, sy, bx, by = row[start:start + 6]
                    for c, (e, s_, b) in enumerate(((ex, sx, bx), (ey, sy, by))):
                        per.setdefault((key, exposure, f"{label}/{c}"), []).append((e - b, s_ * s_ - b * b))
    lines = ["| scene / method | exposure | coordinates | seeds | error spread / model noise u | t RMS of the "
             "per-coordinate means | fixed part (px) | floor (px) |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    groups: dict[tuple[str, str], list] = {}
    for (key, exposure, _), values in per.items():
        groups.setdefault((key, exposure), []).append(np.array(values))
    for (key, exposure), arrays in groups.items():
        n = min(len(a) for a in arrays)
        e = np.array([a[:n, 0] for a in arrays])
        u2 = np.array([a[:n, 1] for a in arrays]) - floor_px ** 2
        var = e.var(axis=1, ddof=1)
        mean = e.mean(axis=1)
        ratio = math.sqrt(var.mean() / u2.mean())
        t = mean / np.sqrt(var / n)
        fixed = float(np.mean(mean ** 2) - np.mean(var) / n)
        lines.append(f"| {key} | {exposure} | {len(e)} | {n} | {ratio:.3f} | {np.sqrt(np.mean(t * t)):.3f} | "
                     f"{math.copysign(math.sqrt(abs(fixed)), fixed):+.5f} | {floor_px:.4f} |")
    return "\n".join(lines) + "\n"


def _errors(out: Path, seeds: list[int]) -> dict[str, list[dict[str, list]]]:
    """Every seed's per-image rows (``_images``) by scene/method, in seed order."""
    per: dict[str, list[dict[str, list]]] = {}
    for seed in seeds:
        path = out / "images" / f"seed{seed:03d}.json"
        if path.is_file():
            for key, images in json.loads(path.read_text()).items():
                per.setdefault(key, []).append(images)
        cross = out / "cross" / f"pair{seed:03d}.json"
        if cross.is_file():
            for method, entry in json.loads(cross.read_text()).items():
                per.setdefault(f"{CROSS}/{method}", []).append(entry["images"])
    return per


def diagnose_exposures(out: Path, seeds: list[int], floor_px: float) -> str:
    """Why a kind's z land where they do, from the images' errors alone (``OUT/images``), per scene and method:
    (1) the correlation over the seeds between each target's before and after errors (the two exposures
    are rendered with the same seed, so where an after image falls on its before image's pixels — the aerial
    bank's images move by about a pixel — they share their pixels' sampling patterns; the model takes the
    exposures as independent), from the spread of after - before against after + before, each image's noise
    (error - b) over its noise u; (2) the central images' draw along the principal section,
    e.(C_a - C_b) over its noise u, e = (1, -1)/sqrt(2) in pixels (IV, toward the apex): about 70 % of the
    variance of every Table 4 D_r and D_t of a seed (both are along e), one draw per seed; (3) the render
    floor's share of Table 4's u^2 (it adds floor^2 per coordinate, 3 floor^2 to a D_r or D_t)."""
    e = np.array([1.0, -1.0]) / math.sqrt(2.0)
    n = np.array([1.0, 1.0]) / math.sqrt(2.0)
    lines = ["| scene / method | seeds | before-after correlation along e | along n | central draw e.(C_a - C_b): "
             "RMS | kurtosis | beyond 2 (expected) | floor's share of Table 4's u^2 |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for key, rows in _errors(out, seeds).items():
        diffs = {"e": [], "n": []}
        sums = {"e": [], "n": []}
        central, share = [], []
        for images in rows:
            for label, r in images.items():
                if r[0] is None or r[6] is None:
                    continue
                r = np.array(r, float)
                eb, ea = r[0:2] - r[4:6], r[6:8] - r[10:12]
                vb, va = r[2:4] ** 2 - r[4:6] ** 2, r[8:10] ** 2 - r[10:12] ** 2
                for name, d in (("e", e), ("n", n)):
                    s_ = math.sqrt((d * d) @ (va + vb))
                    diffs[name].append(d @ (ea - eb) / s_)
                    sums[name].append(d @ (ea + eb) / s_)
                if label == "0":
                    central.append(e @ (ea - eb) / math.sqrt((e * e) @ (va + vb)))
            if key.startswith("aerial") and "IV-45" in images and images["IV-45"][2] is not None:
                u2 = sum((e * e) @ np.array(images["0"][s:s + 2]) ** 2 for s in (2, 8))
                u2 += sum(0.25 * (e * e) @ np.array(images[f"{side}-45"][s:s + 2]) ** 2
                          for side in ("IV", "III") for s in (2, 8))
                share.append(3 * floor_px ** 2 / u2)

        def rho(name: str) -> float:
            q = np.mean(np.square(diffs[name])) / np.mean(np.square(sums[name]))
            return (1 - q) / (1 + q)

        c = np.array(central)
        kurt = float(np.mean(c ** 4) / np.mean(c ** 2) ** 2) if c.size else math.nan
        lines.append(f"| {key} | {len(rows)} | {rho('e'):+.3f} | {rho('n'):+.3f} | {math.sqrt(np.mean(c * c)):.3f} | "
                     f"{kurt:.2f} | {int(np.sum(np.abs(c) > 2))} ({0.0455 * c.size:.1f}) | "
                     + (f"{100 * np.mean(share):.1f} % |" if share else "|"))
    return "\n".join(lines) + "\n"


def cross_seed(out: Path, seeds: list[int]) -> dict[str, dict]:
    """The aerial bank re-analysed with each seed's before exposure against the next seed's after exposure
    (no new renders): the two exposures then sample their pixels independently, as the model takes them,
    where the study's own pairs share one seed (and, the images moving by about a pixel, their pixels'
    sampling patterns). Per method, each pair's z (``_z_aerial``) and images (``_images``), kept in
    ``OUT/cross/pairNNN.json`` (a pair done is skipped); returns them by pair."""
    from dataclasses import replace

    from prismlab.analysis.inputs import load_render_folder
    from prismlab.analysis.measure import analyze

    done = {}
    for first, second in zip(seeds, seeds[1:]):
        path = out / "cross" / f"pair{first:03d}.json"
        if not path.is_file():
            folders = [load_render_folder(out / "aerial_150mm" / f"seed{seed:03d}") for seed in (first, second)]
            folder = replace(folders[0], after=folders[1].after)
            record = {}
            for method in METHODS:
                a = analyze(folder, method)
                record[method] = {"z": _z_aerial(a), "images": _images(a)}
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(record) + "\n")
            print(f"pair {first}/{second} done", flush=True)
        done[first] = json.loads(path.read_text())
    return done


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("renders/uncertainty"))
    ap.add_argument("--docs", type=Path, default=None)
    ap.add_argument("--no-summary", action="store_true", help="measure the seeds only (one of several processes)")
    ap.add_argument("--summary-only", action="store_true", help="pool the seeds measured already")
    ap.add_argument("--reverse", action="store_true", help="the seeds from the last (a helper process)")
    ap.add_argument("--no-whiten", action="store_true", help="skip the decorrelated z (no analysis in the summary)")
    ap.add_argument("--diagnose", action="store_true",
                    help="the positions' error spread against the model's noise u and their fixed part (OUT/images)")
    ap.add_argument("--cross-seed", action="store_true",
                    help="the aerial bank with each seed's before exposure against the next seed's after (OUT/cross)")
    args = ap.parse_args(argv)
    if args.cross_seed:
        cross_seed(args.out, list(range(args.first_seed, args.first_seed + args.seeds)))
        return 0
    if args.diagnose:
        from prismlab.analysis.fit import RENDER_FLOOR_PX

        seed_list = list(range(args.first_seed, args.first_seed + args.seeds))
        text = (diagnose(args.out, seed_list, RENDER_FLOOR_PX) + "\n"
                + diagnose_exposures(args.out, seed_list, RENDER_FLOOR_PX))
        (args.out / "diagnose.md").write_text(text)
        print(text)
        return 0
    start, cpu = time.perf_counter(), time.process_time()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    if not args.summary_only:
        for seed in (reversed(seeds) if args.reverse else seeds):
            done = args.out / "z" / f"seed{seed:03d}.json"
            images = args.out / "images" / f"seed{seed:03d}.json"
            known = args.out / "bias" / f"seed{seed:03d}.json"
            if done.is_file() and images.is_file() and known.is_file():
                continue
            per_seed, per_image, per_bias = {}, {}, {}
            for stem in SCENES:
                try:
                    folder = _render(stem, seed, args.out)
                except InputError as exc:   # another process of the study is rendering it (its folder locked)
                    print(f"seed {seed} skipped: {exc}", flush=True)
                    break
                for method in METHODS:
                    a = analyze_folder(folder, method=method)
                    per_seed[f"{stem}/{method}"] = _z_plate(a) if stem == "fig6" else _z_aerial(a)
                    per_image[f"{stem}/{method}"] = _images(a)
                    per_bias[f"{stem}/{method}"] = _bias_plate(a) if stem == "fig6" else _bias_aerial(a)
            if len(per_seed) < len(SCENES) * len(METHODS):
                continue
            done.parent.mkdir(parents=True, exist_ok=True)
            done.write_text(json.dumps(per_seed) + "\n")
            images.parent.mkdir(parents=True, exist_ok=True)
            images.write_text(json.dumps(per_image) + "\n")
            known.parent.mkdir(parents=True, exist_ok=True)
            known.write_text(json.dumps(per_bias) + "\n")
            print(f"seed {seed} done, {time.perf_counter() - start:.0f} s", flush=True)
        if args.no_summary:
            return 0
    z: dict[tuple[str, str, str], list[list[float]]] = {}
    f: dict[tuple[str, str, str], list[float]] = {}
    pooled: dict[tuple[str, str], list[float]] = {}
    measured = [seed for seed in seeds if (args.out / "z" / f"seed{seed:03d}.json").is_file()]
    with_bias = all((args.out / "bias" / f"seed{seed:03d}.json").is_file() for seed in measured)
    for seed in measured:
        per_seed = json.loads((args.out / "z" / f"seed{seed:03d}.json").read_text())
        known = json.loads((args.out / "bias" / f"seed{seed:03d}.json").read_text()) if with_bias else {}
        for key, kinds in per_seed.items():
            stem, method = key.split("/")
            for kind, values in kinds.items():
                z.setdefault((stem, method, kind), []).append(values)
                pooled.setdefault((stem, method), []).extend(values)
                if with_bias:
                    f.setdefault((stem, method, kind), []).extend(known[key][kind])
    # the model's correlations within a seed, from the first seed's analyses (they vary little with the seed)
    corr = {}
    if measured and not args.no_whiten:
        for stem in SCENES:
            for method in METHODS:
                a = analyze_folder(args.out / stem / f"seed{measured[0]:03d}", method=method)
                corr.update({(stem, method, k): r for k, r in _correlations(a, stem).items()})
    # the aerial bank with each seed's before exposure against the next seed's after (--cross-seed), if measured
    pairs = [seed for seed in measured if (args.out / "cross" / f"pair{seed:03d}.json").is_file()]
    for seed in pairs:
        record = json.loads((args.out / "cross" / f"pair{seed:03d}.json").read_text())
        for method, entry in record.items():
            for kind, values in entry["z"].items():
                z.setdefault((CROSS, method, kind), []).append(values)
                pooled.setdefault((CROSS, method), []).extend(values)
    for (stem, method, kind), model in list(corr.items()):
        if stem == "aerial_150mm" and (CROSS, method, kind) in z:
            corr[(CROSS, method, kind)] = model
            f[(CROSS, method, kind)] = list(model["f"]) * len(z[(CROSS, method, kind)])
    rows = {f"{s}/{m}/{k}": _stats_row(v, f.get((s, m, k)), corr.get((s, m, k))) for (s, m, k), v in z.items()}
    load = os.getloadavg()
    record = {"seeds": len(measured), "seed_list": measured, "first_seed": args.first_seed, "scenes": {k: {"samples": v[0], "resolution": v[1]}
                                                                          for k, v in SCENES.items()},
              "bounds": {"std": STD_BOUNDS, "within_2": WITHIN_BOUNDS}, "rows": rows,
              "wall_s": time.perf_counter() - start, "cpu_s": time.process_time() - cpu, "load_average": load}
    lines = [f"| scene | method | quantity | z | RMS of z | mean z | within \\|z\\| <= 2 | outside: count (model) | honest "
             "| model's within 2 | model at these seeds: within 2, 5-50-95 % | model: P(share >= measured) "
             "| correlation within a seed: model / measured | decorrelated: RMS | decorrelated: within 2 |",
             "|---|---|---|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|"]
    for key, r in rows.items():
        s, m, k = key.split("/")
        model = "" if r["model_within_2"] is None else f"{100 * r['model_within_2']:.1f} %"
        outside = round(r["count"] * (1 - r["within_2"]))
        expected = "" if r["model_within_2"] is None else f" ({r['count'] * (1 - r['model_within_2']):.1f})"
        null = r["model_at_seeds"]
        null_cells = ("| |" if null is None else
                      "{:.1f}-{:.1f}-{:.1f} % | {:.2f} |".format(*(100 * v for v in null["within_2_5_50_95"]),
                                                              null["p_within_2_at_least"]))
        c = r["correlation"]
        corr_cell = "" if c is None or c["measured"] is None else f"{c['model']:.2f} / {c['measured']:.2f}"
        lines.append(f"| {s} | {m} | {k} | {r['count']} | {r['std']:.3f} | {r['mean']:+.3f} | "
                     f"{100 * r['within_2']:.1f} % | {outside}{expected} | {'yes' if r['honest'] else 'NO'} | {model} | "
                     f"{null_cells} {corr_cell} | "
                     + ("| |" if r["whitened"] is None else
                        f"{r['whitened']['rms']:.3f} | {100 * r['whitened']['within_2']:.1f} % |"))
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
