"""``prismlab analyze DIR``: measure a render folder and write the paper's Tables 1-2 and Figs. 6-7 from it.

Outputs (in DIR): ``measurements.csv``, ``distortion.csv``, ``table1.md/.csv``,
``table2.md/.csv``, ``summary.json``, ``double_exposure.png``,
``distortion.png``.  Everything is computed before the first file is written,
the outputs are committed together (``prismlab.outputs.commit``), and bad input writes nothing.  Definitions
and sign conventions: ``docs/analysis.md``.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import __version__
from ..outputs import commit
from . import paper_values
from ..analysis import distortion, quality, uncertainty
from ..analysis.fit import DEFAULT_METHOD, METHODS
from ..analysis.measure import Analysis, analyze_folder
from ..outputs.atomic import write_bytes, write_text
from ..scene.frames import PIXEL_CONVENTION
from ..scene.errors import InputError
from ..outputs.tables import Table
from . import figures

SUMMARY_FORMAT = "prismlab-analysis/1"

PAPER_FIGURE = "fig6"


def is_paper_scene(analysis: Analysis) -> bool:
    """True for a render of a scene with ``[paper] figure = "fig6"``, the negative of the paper's Tables 1 and 2."""
    return analysis.scene.paper_figure == PAPER_FIGURE


def _row_order(analysis: Analysis, row: tuple[str, str]):
    """The targets of a row as the paper lists them: first semi-diagonal outward-in, the centre, then outward."""
    targets = analysis.labels.targets
    first = sorted((t for t in targets if t.semidiagonal == row[0]), key=lambda t: -t.beta_deg)
    second = sorted((t for t in targets if t.semidiagonal == row[1]), key=lambda t: t.beta_deg)
    centre = [t for t in targets if t.label == "0"]
    return first + centre + second


# --------------------------------------------------------------------------- CSV files


MEASUREMENT_COLUMNS = (
    "label", "semidiagonal", "index", "beta_deg",
    "x_before", "y_before", "sigma_x_before_px", "sigma_y_before_px", "rho_xy_before",
    "x_after", "y_after", "sigma_x_after_px", "sigma_y_after_px", "rho_xy_after",
    "x_true_before", "y_true_before", "x_true_after", "y_true_after",
    "err_before_px", "err_after_px",
)


def measurements_table(analysis: Analysis) -> Table:
    """One row per target of the layout: measured centroids with their standard uncertainties and
    correlation (from the pixels, ``analysis.uncertainty``), true centroids (OpenCV px) and their distances."""
    rows = []
    for m in analysis.targets:
        t = m.target
        rows.append((
            t.label, t.semidiagonal, t.index, t.beta_deg,
            *(m.before or (None, None)), *(uncertainty.sigma_rho(m.cov_before) if m.before else (None,) * 3),
            *(m.after or (None, None)), *(uncertainty.sigma_rho(m.cov_after) if m.after else (None,) * 3),
            *m.true_before, *m.true_after, m.err_before_px, m.err_after_px,
        ))
    return Table(MEASUREMENT_COLUMNS, tuple(rows))


def distortion_columns() -> tuple[str, ...]:
    cols = ["label", "semidiagonal", "index", "beta_deg", "method"]
    for name in distortion.QUANTITIES:
        cols += [f"{name}_mm", f"{name}_u_mm", f"{name}_washer_mm", f"{name}_exact_mm"]
    return tuple(cols)


def _u(analysis: Analysis, label: str, name: str) -> float | None:
    """The standard uncertainty of a measured quantity (mm), None where it was not measured."""
    return (analysis.measured_u or {}).get(label, {}).get(name)


def distortion_table(analysis: Analysis) -> Table:
    """One row per target: Washer's quantities measured (with their standard uncertainty), by his
    formulas and by the exact trace (mm)."""
    rows = []
    for t in analysis.labels.targets:
        row: list[Any] = [t.label, t.semidiagonal, t.index, t.beta_deg, analysis.method]
        for name in distortion.QUANTITIES:
            for source in (analysis.measured, "u", analysis.washer, analysis.exact):
                if source == "u":
                    row.append(_u(analysis, t.label, name) if t.label in analysis.measured else None)
                    continue
                value = None if source is None or t.label not in source else source[t.label][name]
                row.append(value)
        rows.append(tuple(row))
    return Table(distortion_columns(), tuple(rows))


# --------------------------------------------------------------------------- Tables 1 and 2


def table1(analysis: Analysis) -> Table:
    """Table 1: along III-IV, r_p, D_r (the half-difference, signed by side), r_p - r_m and f tan eps0 (Eq. (6))."""
    pairs = {e.number: e for e in analysis.pairs}
    paper = is_paper_scene(analysis)
    cols = ["target", "beta_deg", "r_p_mm", "r_p_u_mm", "D_r_mm", "D_r_u_mm", "r_p_minus_r_m_mm",
            "r_p_minus_r_m_u_mm", "f_tan_eps0_mm", "f_tan_eps0_u_mm"]
    pairs_u = analysis.pairs_u or {}
    if paper:
        cols += ["beta_paper_deg", "r_p_paper_mm", "D_r_paper_mm", "f_tan_eps0_paper_mm"]
    rows = []
    for t in _row_order(analysis, ("III", "IV")):
        measured = analysis.measured.get(t.label)
        number = distortion.target_number(t)
        e = pairs.get(number) if t.label != "0" else None
        half = e.half_difference_mm.get(("III", "IV")) if e else None
        if t.label == "0":
            d_r = 0.0 if measured else None
        else:
            d_r = None if half is None else (half if t.semidiagonal == "IV" else -half)
        ftan = e.f_tan_eps0_mm if e and t.semidiagonal == "III" else None
        pu = pairs_u.get(number, {}) if t.label != "0" else {}
        d_r_u = (0.0 if measured else None) if t.label == "0" else (None if d_r is None else pu.get("III-IV"))
        ftan_u = None if ftan is None else pu.get("f_tan_eps0")
        row = [t.label, t.beta_deg, measured["r_p"] if measured else None, _u(analysis, t.label, "r_p") if measured else None,
               d_r, d_r_u, measured["D_r"] if measured else None, _u(analysis, t.label, "D_r") if measured else None,
               ftan, ftan_u]
        if paper:
            row += list(paper_values.TABLE1.get(t.label, (None, None, None, None)))
        rows.append(tuple(row))
    digits = {c: 4 if c.endswith("_u_mm") else 2 for c in cols}
    digits.update({"beta_deg": 1, "beta_paper_deg": 1, "r_p_paper_mm": 1, "D_r_paper_mm": 1, "f_tan_eps0_paper_mm": 1})
    d0 = math.hypot(*analysis.central_displacement_mm)
    notes = [
        f"Measured from {analysis.folder.path}. r_p: distance from the deviated central image; "
        f"the deviated central image lies {d0:.2f} mm from the undeviated one.",
        "D_r: the half-difference (D_P1 - D_P2)/2 of the pair at this beta, negative on III, as the paper prints it; "
        "r_p_minus_r_m: each image's own D_r.",
        "f_tan_eps0: Eq. (6) with tan eps0 for eps0 and eps_P/eps0 from Eq. (7), the rows combined by Eq. (15); "
        "listed once per pair, on III.",
        "*_u_mm: standard uncertainty (k = 1) from the pixels, propagated with the central images' correlations "
        "(docs/analysis.md, Uncertainty); U = 2u covers about 95 %.",
        "beta: from the plate's layout, atan(k pitch / u).",
    ]
    return _paper_table(1, "Distances r_p along radii III and IV from the deviated central image", cols, rows, digits,
                        notes, paper)


def table2(analysis: Analysis) -> Table:
    """Table 2: along I-II, the transverse displacement t and D_t = t(beta) - t(0)."""
    paper = is_paper_scene(analysis)
    cols = ["target", "beta_deg", "t_mm", "t_u_mm", "D_t_mm", "D_t_u_mm"]
    if paper:
        cols += ["beta_paper_deg", "t_paper_mm", "D_t_paper_mm"]
    b, a = analysis.before_positions(), analysis.after_positions()
    t0 = distortion.t_zero(analysis.scene, analysis.labels.targets, b, a, ("I", "II"))
    rows = []
    for t in _row_order(analysis, ("I", "II")):
        measured = analysis.measured.get(t.label)
        if t.label == "0":
            row = [t.label, 0.0, t0, (analysis.t_zero_u or {}).get(("I", "II")), 0.0, 0.0]
        else:
            row = [t.label, t.beta_deg, measured["t"] if measured else None, _u(analysis, t.label, "t") if measured else None,
                   measured["D_t"] if measured else None, _u(analysis, t.label, "D_t") if measured else None]
        if paper:
            row += list(paper_values.TABLE2.get(t.label, (None, None, None)))
        rows.append(tuple(row))
    digits = {c: 4 if c.endswith("_u_mm") else 2 for c in cols}
    digits.update({"beta_deg": 1, "beta_paper_deg": 1})
    notes = [
        f"Measured from {analysis.folder.path}. t: displacement of the deviated image from the undeviated one "
        "perpendicular to the row I-II, positive toward IV; D_t = t(beta) - t(0).",
        "*_u_mm: standard uncertainty (k = 1) from the pixels, with the central images' correlations.",
    ]
    return _paper_table(2, "Transverse displacement t along the diameter I-II", cols, rows, digits, notes, paper)


def _paper_table(number: int, title: str, cols: list[str], rows: list[tuple], digits: dict[str, int],
                 notes: list[str], paper: bool) -> Table:
    """Table ``number`` of the paper as measured, its columns from the paper noted when they are shown."""
    if paper:
        notes = [*notes, f"*_paper: Washer (1957), Table {number}."]
    return Table(tuple(cols), tuple(rows), title=f"Table {number}. {title}", digits=digits, notes=tuple(notes))


# --------------------------------------------------------------------------- summary.json


def summary(analysis: Analysis, strict: bool, threshold_px: float, outputs: list[str]) -> dict[str, Any]:
    """The analysis in one JSON object (mm, degrees, OpenCV px)."""
    scene = analysis.scene
    v = scene.image_distance_mm
    labels = analysis.labels
    pairs = analysis.pairs
    ftan = [e.f_tan_eps0_mm for e in pairs if e.f_tan_eps0_mm is not None]
    mean = sum(ftan) / len(ftan) if ftan else None
    d0 = analysis.central_displacement_mm
    sep = math.hypot(*d0)
    apex = analysis.apex_azimuth_deg
    eq15 = distortion.asymmetry_azimuth_deg(pairs)
    err_b, err_a = analysis.error("before"), analysis.error("after")
    worst_rms = max(err_b.rms_px, err_a.rms_px)
    points = {"before": analysis.blobs_before, "after": analysis.blobs_after}
    extra = {
        name: [list(map(float, points[name].positions()[i])) for i in idx]
        for name, idx in (("before", labels.extra_before), ("after", labels.extra_after))
    }
    prism = scene.prism
    return {
        "format": SUMMARY_FORMAT,
        "pixel_convention": PIXEL_CONVENTION,
        "units": "mm on the image plane (+X right, +Y up) unless the key says px or deg",
        "folder": str(analysis.folder.path),
        "scene_file": analysis.folder.scene_file,
        "title": scene.title,
        "prismlab_version": __version__,
        "method": analysis.method,
        "method_detail": analysis.method_record,
        "image_distance_mm": v,
        "targets": {
            "in_layout": len(labels.targets),
            "found_before": len(labels.before),
            "matched_after": len(labels.after),
            "missing_before": list(labels.missing_before),
            "missing_after": list(labels.missing_after),
            "outside_frame": list(scene.camera.outside_frame),  # not photographed: outside the frame
        },
        "extra_blobs_px": extra,
        "blobs_at_frame_edge_px": {name: [list(p) for p in points[name].at_edge] for name in points},
        "backlight": {name: points[name].backlight for name in points},
        "scale_px_per_unit_tan_beta": {"measured": labels.scale_px, "scene": scene.focal_length_px},
        "central_image": {
            "before_px": list(analysis.before_positions()["0"]),
            "after_px": list(analysis.after_positions()["0"]),
            "displacement_mm": [float(d0[0]), float(d0[1])],
            "separation_mm": sep,
            "before_sigma_rho_px": list(uncertainty.sigma_rho(_central(analysis).cov_before)),
            "after_sigma_rho_px": list(uncertainty.sigma_rho(_central(analysis).cov_after)),
            "separation_exact_mm": math.hypot(*analysis.exact_central_displacement_mm),
        },
        "f_tan_eps0_mm": _f_tan_eps0(analysis, mean),
        "principal_section": {
            "apex_azimuth_deg": apex,
            "base_azimuth_deg": (apex + 180.0) % 360.0,
            "azimuth_deg": apex % 180.0,
            "base_azimuth_from_eq15_deg": None if eq15 is None else (eq15 + 180.0) % 360.0,
            "scene_base_azimuth_deg": prism.base_azimuth_deg if prism else None,
            "note": "apex/base azimuths from the central image's displacement (toward the apex), "
                    "counted from +X toward +Y; azimuth_deg is the principal section's line, modulo 180",
        },
        "eps0_deg": {
            "from_eq6": None if mean is None else math.degrees(math.atan(mean / v)),
            "from_central_image": math.degrees(math.atan(sep / v)),
            "scene": math.degrees(prism.axial_deviation_rad) if prism else None,
        },
        "error_vs_centroid_truth_px": {"before": err_b.to_dict(), "after": err_a.to_dict()},
        "strict": {"threshold_rms_px": threshold_px, "checked": strict, "passed": bool(worst_rms <= threshold_px)},
        "seconds": {"measurement": analysis.seconds},
        "outputs": outputs,
    }


def _f_tan_eps0(analysis: Analysis, mean: float | None) -> dict[str, Any]:
    """summary.json's f tan eps0 (Eq. (6)): per pair and their mean, measured and by the exact trace."""
    pairs, prism, v = analysis.pairs, analysis.scene.prism, analysis.scene.image_distance_mm
    exact_ftan = [e.f_tan_eps0_mm for e in analysis.exact_pairs if e.f_tan_eps0_mm is not None]
    return {
        "equation": "Eq. (6) with tan(eps0) for eps0, eps_P/eps0 from Eq. (7), rows combined by Eq. (15)",
        "per_target": {e.number: e.f_tan_eps0_mm for e in pairs if e.f_tan_eps0_mm is not None},
        "mean": mean,
        "u_per_target": {e.number: (analysis.pairs_u or {}).get(e.number, {}).get("f_tan_eps0")
                         for e in pairs if e.f_tan_eps0_mm is not None},
        "mean_u": analysis.f_tan_eps0_mean_u,
        "exact_trace_per_target": {e.number: e.f_tan_eps0_mm for e in analysis.exact_pairs
                                   if e.f_tan_eps0_mm is not None},
        "exact_trace_mean": sum(exact_ftan) / len(exact_ftan) if exact_ftan else None,
        "washer_computed": v * math.tan(prism.axial_deviation_rad) if prism else None,
    }


def _central(analysis: Analysis):
    return next(m for m in analysis.targets if m.target.label == "0")


def _json(data: Any) -> str:
    def clean(x):
        if isinstance(x, float) and not math.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, list):
            return [clean(v) for v in x]
        return x

    return json.dumps(clean(data), indent=2) + "\n"


FIGURE_FILES = ("double_exposure.png", "distortion.png")


@dataclass(frozen=True)
class AnalysisResult:
    """What ``analyze_results`` measured and wrote: the analysis, summary.json's object, the folder, and
    the measurement's warnings (``quality.measurement_warnings``)."""

    analysis: Analysis
    summary: dict[str, Any]
    folder: Path
    warnings: tuple[str, ...]


def analyze_results(path: Path, strict: bool = False, threshold_px: float = 0.02, images: str = "exr",
                    figures_png: bool = True, method: str = DEFAULT_METHOD) -> AnalysisResult:
    """Measure ``path``, write its outputs (committed whole) and return the results as values.

    ``threshold_px``: the RMS limit of the warnings; ``images``: ``exr`` (the renders) or ``png`` (the
    sensor's images); ``figures_png``: also the two PNG figures (without them, old figures are removed:
    they would describe an earlier analysis); ``method``: ``centroid`` or ``fit`` (``analysis.fit``)."""
    if not (math.isfinite(threshold_px) and threshold_px > 0):
        raise InputError(f"--threshold: must be a positive number of pixels, got {threshold_px!r}")
    if method not in METHODS:
        raise InputError(f"--method: must be one of {', '.join(METHODS)}, got {method!r}")
    start = time.perf_counter()
    commit.check_writable(Path(path), "analyze")
    commit.check_names_free(Path(path), commit.ANALYSIS_FILES, "analyze")
    with commit.locked(Path(path)):
        return _analyze_locked(Path(path), strict, threshold_px, start, images, figures_png, method)


def _analyze_locked(path: Path, strict: bool, threshold_px: float, start: float, kind: str,
                    figures_png: bool, method: str) -> AnalysisResult:
    analysis = analyze_folder(Path(path), kind, method=method)
    folder = analysis.folder.path
    t1, t2 = table1(analysis), table2(analysis)
    texts = {
        "measurements.csv": measurements_table(analysis).to_csv(),
        "distortion.csv": distortion_table(analysis).to_csv(),
        "table1.md": t1.to_markdown(),
        "table1.csv": t1.to_csv(),
        "table2.md": t2.to_markdown(),
        "table2.csv": t2.to_csv(),
    }
    figures_start = time.perf_counter()
    images = {}
    if figures_png:
        images = dict(zip(FIGURE_FILES, (figures.double_exposure_png(analysis), figures.distortion_png(analysis))))
    figures_seconds = time.perf_counter() - figures_start
    outputs = sorted([*texts, *images, "summary.json"])
    data = summary(analysis, strict, threshold_px, outputs)
    warnings = tuple(quality.measurement_warnings(analysis, threshold_px))
    data["warnings"] = list(warnings)
    data["seconds"]["figures"] = figures_seconds if figures_png else None
    data["seconds"]["total"] = time.perf_counter() - start
    data["images"] = {"kind": kind, **{e.name: {"file": e.path.name, "background": e.background, "noise": e.noise}
                                         for e in (analysis.folder.before, analysis.folder.after)}}
    stale = () if figures_png else FIGURE_FILES
    with commit.writing(folder, stale, "analyze", lock=False) as stage:  # committed whole
        for name, text in texts.items():
            write_text(stage / name, text)
        for name, png in images.items():
            write_bytes(stage / name, png)
        write_text(stage / "summary.json", _json(data))
    return AnalysisResult(analysis, data, Path(folder), warnings)


def summary_lines(result: AnalysisResult) -> list[str]:
    """``prismlab analyze``'s report of ``result``: what was found, the error against the truth, f tan eps0
    and where every output went (``cli`` prints them)."""
    folder, data, analysis = result.folder, result.summary, result.analysis
    err = data["error_vs_centroid_truth_px"]
    ftan = data["f_tan_eps0_mm"]["mean"]
    lines = [f"analyzed {folder} ({analysis.method}) in {data['seconds']['total']:.1f} s: "
             f"{data['targets']['found_before']}/{data['targets']['in_layout']} targets found, "
             f"{data['targets']['matched_after']} matched"]
    if data["images"]["kind"] == "png":
        lines.append("sensor images: background " + ", ".join(
            f"{e.name} {e.background:.1f} DN (noise {e.noise:.2f} DN)" for e in (analysis.folder.before, analysis.folder.after)))
    lines.append(f"error vs centroid truth: before RMS {err['before']['rms_px']:.4f} px (worst {err['before']['worst_px']:.4f}), "
                 f"after RMS {err['after']['rms_px']:.4f} px (worst {err['after']['worst_px']:.4f})")
    if ftan is not None:
        u = data["f_tan_eps0_mm"].get("mean_u")
        lines.append(f"f tan eps0 (Eq. 6): mean {uncertainty.plus_minus(ftan, u)} mm (± U, k = 2); "
                     f"central images {data['central_image']['separation_mm']:.3f} mm apart")
    lines.append(f"Table 1: {folder / 'table1.md'}")
    lines.append(f"Table 2: {folder / 'table2.md'}")
    if FIGURE_FILES[0] in data["outputs"]:
        lines.append(f"Fig. 6 (double exposure): {folder / 'double_exposure.png'}")
        lines.append(f"Fig. 7 (distortion): {folder / 'distortion.png'}")
    lines.append(f"summary: {folder / 'summary.json'}")
    return lines
