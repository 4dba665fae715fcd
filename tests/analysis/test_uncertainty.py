"""The uncertainty's propagation against a Monte Carlo: exact-coverage images of a small tipped plate behind
a prism (``synthetic.paint_outlines``) with noise added afresh for every trial, measured by the analyzer's
own steps; the spread of each measured quantity about its Monte Carlo mean against the standard
uncertainty estimated from each trial's pixels (positions, r_p, D_r, t, D_t, half-differences, f tan eps_0).

The trials are tiled side by side into one image per exposure, so one vectorised fit measures them all
(the noise model is then pooled over the trials, as it is over an exposure's images)."""
from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

import small_scenes
from prismlab.scene import reader
from prismlab.analysis import distortion, synthetic, uncertainty
from prismlab.analysis.blobs import find_blobs
from prismlab.analysis.fit import measure_targets
from prismlab.analysis.labels import label_exposures
from prismlab.analysis.measure import TargetMeasurement, propagate
from prismlab.optics import trace
from prismlab.scene.presets import PRESETS_DIR

TRIALS = 16
SEED = 22
SCENE = 'title = "uncertainty"\n' + small_scenes.PLATE
PRESETS_AERIAL = (PRESETS_DIR / "aerial_150mm.toml").read_text()


def _noisy(image, rng, noise):
    if noise == "sampling":        # a renderer's independent samples: Binomial(64, coverage) / 64
        return rng.binomial(64, np.clip(image, 0.0, 1.0)) / 64.0
    return image + 0.01 * rng.standard_normal(image.shape)   # a sensor's noise on every pixel


def _trials(scene, method, noise, trials=TRIALS):
    """Per trial: (positions before, after, covariances before, after, pixelisation errors before, after)
    by label."""
    rng = np.random.default_rng(SEED)
    clean = {e: synthetic.paint_outlines(scene, e) for e in ("before", "after")}
    h, w = clean["before"].shape
    measured = {}
    for e, image in clean.items():
        mosaic = np.concatenate([_noisy(image, rng, noise) for _ in range(trials)], axis=1)
        blobs, _ = measure_targets(mosaic, find_blobs(mosaic, e), method)
        measured[e] = blobs
    reference = {e: find_blobs(image, e) for e, image in clean.items()}
    labels = label_exposures(scene, reference["before"], reference["after"], "before", "after")
    out = []
    for k in range(trials):
        trial = []
        for e, index in (("before", labels.before), ("after", labels.after)):
            ref = reference[e].positions()
            pos, cov, bias = {}, {}, {}
            for b in measured[e].blobs:
                x = b.x - k * w
                if not -0.5 <= x < w - 0.5:
                    continue
                i = int(np.argmin(np.hypot(ref[:, 0] - x, ref[:, 1] - b.y)))
                label = next(lab for lab, j in index.items() if j == i)
                pos[label], cov[label], bias[label] = (x, b.y), b.cov_px, b.bias_px
            trial.append((pos, cov, bias))
        out.append((trial[0][0], trial[1][0], trial[0][1], trial[1][1], trial[0][2], trial[1][2]))
    return labels, out


def _kinds(scene, layout, pb, pa, cb, ca, bb=None, ba=None):
    targets = tuple(TargetMeasurement(t, pb[t.label], pa[t.label], (0.0, 0.0), (0.0, 0.0), cb[t.label], ca[t.label],
                                      (bb or {}).get(t.label), (ba or {}).get(t.label)) for t in layout)
    _, (measured_u, pairs_u, _, _) = propagate(scene, layout, targets)
    measured = distortion.quantities(scene, layout, pb, pa)
    d0 = distortion.central_displacement_mm(scene, pb, pa)
    pairs = distortion.pair_estimates(scene, layout, measured, distortion.azimuth_deg(d0))
    out = {"position": ([], [])}
    for t in layout:
        for xy, cov in ((pb[t.label], cb[t.label]), (pa[t.label], ca[t.label])):
            out["position"][0].extend(xy)
            out["position"][1].extend((math.sqrt(cov[0]), math.sqrt(cov[2])))
    for q in ("r_p", "D_r", "t", "D_t"):
        out[q] = ([measured[lab][q] for lab in sorted(measured) if lab != "0"],
                  [measured_u[lab][q] for lab in sorted(measured) if lab != "0"])
    out["half_difference"] = ([h for e in pairs for _, h in sorted(e.half_difference_mm.items())],
                              [pairs_u[e.number]["-".join(r)] for e in pairs for r, _ in sorted(e.half_difference_mm.items())])
    out["f_tan_eps0"] = ([e.f_tan_eps0_mm for e in pairs], [pairs_u[e.number]["f_tan_eps0"] for e in pairs])
    return out


def _ratio(runs, kind, exact=None):
    """RMS of (value - reference) / u over the trials and the kind's quantities; the reference is the exact
    value (``exact``: the same kinds of the centroid truth) or else the Monte Carlo mean."""
    values = np.array([r[kind][0] for r in runs], float)
    u = np.array([r[kind][1] for r in runs], float)
    if exact is None:
        z = (values - values.mean(axis=0)) / u * math.sqrt(len(runs) / (len(runs) - 1))
    else:
        z = (values - np.array(exact[kind][0], float)) / u
    return float(np.sqrt(np.mean(z * z))), z.size


DERIVED = ("r_p", "D_r", "t", "D_t", "half_difference", "f_tan_eps0")


@pytest.mark.parametrize("method, noise", [("fit", "sampling"), ("centroid", "sampling"), ("fit", "sensor")])
def test_propagated_uncertainty_matches_the_monte_carlo_errors(method, noise):
    """Images with noise: the errors against the exact values (the centroid truth, and the same definitions
    applied to it) in units of the estimated u have an RMS within 10 % of 1, for the positions and for
    the derived quantities (each pooled: 16 trials x 44 coordinates, x 50 derived numbers)."""
    scene = reader.from_dict(tomllib.loads(SCENE), source="test")
    labels, trials = _trials(scene, method, noise)
    layout = tuple(t for t in labels.targets if all(t.label in tr[0] and t.label in tr[1] for tr in trials))
    assert len(layout) >= 10
    runs = [_kinds(scene, layout, *tr) for tr in trials]
    truth = {t.target.label: t for t in trace.truth(scene)}
    unit = {lab: (1.0, 0.0, 1.0) for lab in truth}
    exact = _kinds(scene, layout, {k: t.centroid_before for k, t in truth.items()},
                   {k: t.centroid_after for k, t in truth.items()}, unit, unit)
    ratio, count = _ratio(runs, "position", exact)
    print(method, noise, "position", count, round(ratio, 3))
    assert count >= 700 and 0.9 <= ratio <= 1.1, ratio
    for r in (*runs, exact):
        r["derived"] = tuple(sum((list(r[k][i]) for k in DERIVED), []) for i in (0, 1))
    ratio, count = _ratio(runs, "derived", exact)
    print(method, noise, "derived", count, round(ratio, 3))
    assert count >= 700 and 0.9 <= ratio <= 1.1, ratio


def test_propagation_with_the_central_images_correlations_matches_a_gaussian_monte_carlo():
    """Positions drawn from their covariances (the central images enter every quantity): each kind's
    propagated u within 5 % of the spread over 4000 draws; the half-differences' u taken as if the two
    sides' D_r were independent would be 20 % short."""
    scene = reader.from_dict(tomllib.loads(SCENE), source="test")
    labels, trials = _trials(scene, "fit", "sampling", trials=1)
    pb, pa, cb, ca, _, _ = trials[0]
    layout = tuple(t for t in labels.targets if t.label in pb and t.label in pa)
    names = tuple(t.label for t in layout)
    targets = tuple(TargetMeasurement(t, pb[t.label], pa[t.label], (0.0, 0.0), (0.0, 0.0), cb[t.label], ca[t.label])
                    for t in layout)
    _, (measured_u, pairs_u, _, _) = propagate(scene, layout, targets)
    rng = np.random.default_rng(7)
    draws = 4000

    def draw(positions, covs):
        out = np.empty((draws, len(names), 2))
        for i, lab in enumerate(names):
            c = covs[lab]
            out[:, i] = rng.multivariate_normal(positions[lab], [[c[0], c[1]], [c[1], c[2]]], size=draws)
        return out

    b, a = draw(pb, cb), draw(pa, ca)
    values = distortion.quantities_array(scene, layout, names, b, a)
    spread = values.std(axis=0)
    for q in ("r_p", "D_r", "t", "D_t"):
        j = distortion.QUANTITIES.index(q)
        ratio = [spread[i, j] / measured_u[lab][q] for i, lab in enumerate(names) if lab != "0"]
        assert 0.95 <= float(np.sqrt(np.mean(np.square(ratio)))) <= 1.05, q
    p = scene.camera.pixel_pitch_mm
    i0 = names.index("0")
    central = np.stack([(a[:, i0, 0] - b[:, i0, 0]) * p, (b[:, i0, 1] - a[:, i0, 1]) * p], axis=-1)
    pairs = distortion.pair_arrays(scene, layout, names, values, central)
    j = distortion.QUANTITIES.index("D_r")
    naive = []
    for number, entry in pairs.items():
        for key, h in entry.items():
            assert 0.95 <= h.std() / pairs_u[number][key] <= 1.05, (number, key)
        for row in distortion.ROWS:
            key = "-".join(row)
            if key in entry:
                sides = [f"{s}-{number}" for s in row]
                naive.append(entry[key].std() / (0.5 * math.hypot(*(measured_u[s]["D_r"] for s in sides))))
    assert naive and min(naive) > 1.15


@pytest.mark.parametrize("preset", ["fig6", "fig9", "aerial_150mm"])
def test_the_arrays_give_the_quantities_and_pairs_of_the_dicts(preset):
    """distortion.quantities_array / pair_arrays (the variants' batch) against quantities / pair_estimates."""
    from prismlab.optics import trace
    from prismlab.scene.presets import PRESETS_DIR

    scene = reader.load(PRESETS_DIR / f"{preset}.toml")
    truth = trace.truth(scene)
    pb = {t.target.label: t.centroid_before for t in truth}
    pa = {t.target.label: t.centroid_after for t in truth}
    layout = scene.targets()
    names = tuple(t.label for t in layout)
    values = distortion.quantities_array(scene, layout, names, np.array([[pb[n] for n in names]]),
                                         np.array([[pa[n] for n in names]]))
    expected = distortion.quantities(scene, layout, pb, pa)
    got = distortion.quantities_dicts(names, values)[0]
    assert got.keys() == expected.keys()
    for label, row in expected.items():
        for q, v in row.items():
            assert got[label][q] == pytest.approx(v, abs=1e-12)
    d0 = distortion.central_displacement_mm(scene, pb, pa)
    pairs = distortion.pair_arrays(scene, layout, names, values, d0[None, :])
    estimates = distortion.pair_estimates(scene, layout, expected, distortion.azimuth_deg(d0))
    assert sorted(pairs) == sorted(e.number for e in estimates)
    for e in estimates:
        for row, h in e.half_difference_mm.items():
            assert pairs[e.number]["-".join(row)][0] == pytest.approx(h, abs=1e-12)
        if e.f_tan_eps0_mm is not None:
            assert pairs[e.number]["f_tan_eps0"][0] == pytest.approx(e.f_tan_eps0_mm, abs=1e-10)


def _outline_analysis(scene_text, method="centroid"):
    """An exact-coverage (noise-free) render folder of ``scene_text`` measured: only pixelisation is left."""
    import tempfile
    from pathlib import Path

    from prismlab.analysis.measure import analyze_folder

    scene = reader.from_dict(tomllib.loads(scene_text), source="test")
    with tempfile.TemporaryDirectory() as tmp:
        return analyze_folder(synthetic.write_outline_render_folder(Path(tmp) / "exact", scene), method=method)


def test_the_centroids_pixelisation_error_is_estimated_signed_from_the_pixels():
    """Noise-free exact-coverage images: every centroid's error against the centroid truth is its estimated
    pixelisation error (Blob.bias_px, from the fitted ellipse) to 2 % of the error's RMS; so every derived
    quantity's u equals its |error| within 2 % + 1e-7 mm, the central images' and the sides' errors summed
    signed (u over 1.5 x smaller than the errors counted per image in quadrature)."""
    a = _outline_analysis('title = "pixelisation"\n' + small_scenes.PLATE)
    err, bias = [], []
    for m in a.targets:
        for xy, true, b in ((m.before, m.true_before, m.bias_before), (m.after, m.true_after, m.bias_after)):
            err.append(np.subtract(xy, true))
            bias.append(b)
    err, bias = np.array(err), np.array(bias, float)
    rms = float(np.sqrt(np.mean(err ** 2)))
    assert rms > 1e-3                      # the 8-px holes' pixelisation: the test can see it
    assert float(np.max(np.abs(err - bias))) < 0.02 * rms
    wide = []
    for label, row in a.measured.items():
        if label == "0":
            continue
        for q in ("r_p", "D_r", "t", "D_t"):
            e, u = abs(row[q] - a.exact[label][q]), a.measured_u[label][q]
            assert abs(u - e) <= 0.02 * e + 1e-7, (label, q, e, u)
    exact = {e.number: e for e in a.exact_pairs}
    for e in a.pairs:
        for row, h in e.half_difference_mm.items():
            d, u = abs(h - exact[e.number].half_difference_mm[row]), a.pairs_u[e.number]["-".join(row)]
            assert abs(u - d) <= 0.02 * d + 1e-7, (e.number, row, d, u)
            # the same errors counted per image, independent: sides and both central images in quadrature
            sides = [m for m in a.targets if m.target.label in (f"{s}-{e.number}" for s in row) or m.target.label == "0"]
            wide.append(math.sqrt(sum(b[0] ** 2 + b[1] ** 2 for m in sides for b in (m.bias_before, m.bias_after))) / max(u, 1e-12))
    assert wide and float(np.median(wide)) > 1.5


def test_mirror_images_about_the_frame_centre_have_mirror_pixelisation_errors():
    """The aerial bank without its prism, principal point at the frame centre (a symmetry of the pixel grid):
    the central image has no pixelisation error and IV-beta's is minus III-beta's, so Table 4's
    half-difference sees none of them (the prism left out: the after exposure is the before), where the
    per-image errors reach 0.001 px."""
    from prismlab.analysis import aerial_quantities as aq

    text = (PRESETS_AERIAL.replace("resolution_px = [2400, 2400]", "resolution_px = [1200, 1200]")
            .split("[prism]")[0])
    a = _outline_analysis(text)
    by = {m.target.label: m for m in a.targets}
    assert np.hypot(*by["0"].bias_before) < 1e-9
    sizes, us = [], []
    for beta in (b for b in aq.betas(a) if b > 0):
        iv, iii = by[aq.label("IV", beta)].bias_before, by[aq.label("III", beta)].bias_before
        sizes.append(math.hypot(*iv))
        assert np.allclose(iv, -np.asarray(iii), atol=1e-9 + 1e-6 * math.hypot(*iv)), (beta, iv, iii)
        us.append(a.propagation.u(lambda v: aq.D_r_half(v.measured, beta)))
    assert max(sizes) > 1e-3
    # what is left is the noise model's floor on noise-free pixels: under 1 % of the largest image error
    assert max(us) < 0.01 * max(sizes) * a.scene.camera.pixel_pitch_mm, us


def test_the_models_own_spread_of_the_coverage_share_counts_the_correlations_within_an_analysis():
    """coverage_null: independent z give the binomial spread of the share within 2; z that share their
    central images (correlation 0.7, Table 4's) spread far more at the same count; a known bias fraction f
    gives the share 95.4 % turns into, the same as its closed form."""
    seeds, n = 90, 6
    alone = uncertainty.coverage_null(np.zeros(n), np.eye(n), seeds, draws=3000)
    p = 0.9545
    binomial = math.sqrt(p * (1 - p) / (seeds * n))
    lo, mid, hi = alone["within_2"]
    assert mid == pytest.approx(p, abs=0.004)
    assert (hi - lo) / 2 == pytest.approx(1.645 * binomial, rel=0.15)
    assert alone["rms"][1] == pytest.approx(1.0, abs=0.01)
    r = np.full((n, n), 0.7) + 0.3 * np.eye(n)
    shared = uncertainty.coverage_null(np.zeros(n), r, seeds, draws=3000)
    assert shared["within_2"][2] - shared["within_2"][0] > 1.3 * (hi - lo)
    assert shared["within_2"][0] < 0.935 and shared["within_2"][2] > 0.97
    f = np.full(n, 0.6)
    biased = uncertainty.coverage_null(f, (1 - f[0] ** 2) * np.eye(n), seeds, draws=2000)
    phi = lambda x: 0.5 * (1 + math.erf(x / math.sqrt(2)))  # noqa: E731
    s = math.sqrt(1 - 0.36)
    assert biased["within_2"][1] == pytest.approx(phi((2 - 0.6) / s) - phi((-2 - 0.6) / s), abs=0.004)
    assert biased["rms"][1] == pytest.approx(1.0, abs=0.02)
