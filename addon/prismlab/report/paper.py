"""``prismlab report``: the paper's tables and figures regenerated into one folder, ``report.md`` beside its PNGs.

Parts: the aerial camera photographed (``aerial``: Table 4, Figs. 1-4, camera
tipping, Table 3 and Fig. 8 measured from collimator-bank renders); the model
(Tables 4, 6, 7 from ``model_tables``); the copying-camera photographs
(``scenes/fig6.toml`` and ``scenes/fig9.toml`` into ``DIR/fig6/`` and
``DIR/fig9/``: Tables 1-2, Figs. 6, 7 and 9); and Table 5, the paper's census
of 113 cameras, as printed.  Every render is measured by ``photos.measure``
and its results come back as values.  The output folder is refused when it is
not empty unless ``force``; every file is written atomically, ``report.html``
and then ``report.md`` last.  Pixel coordinates follow OpenCV (``docs/report.md``).
"""
from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from . import paper_values
from ..outputs.commit import check_out_dir
from ..outputs.atomic import write_bytes, write_text
from ..scene.frames import PIXEL_CONVENTION
from ..outputs.tables import Table
from . import aerial, conclusions, photographs
from .analysis_report import AnalysisResult, table1, table2
from .html import markdown_to_html
from .model_tables import SCENES_DIR, model_table
from ..outputs.progress import Callback, silent
from .photos import Shots, photograph

DEFAULT_OUT = Path("renders/report")
PHOTOGRAPHS = ("fig6", "fig9")
QUICK_PHOTOGRAPH = (8, (800, 800))
"""--quick: samples and pixels of the fig6 and fig9 photographs."""

# Table 5 as printed (prismlab.report.paper_values): range of f tan eps_0 (mm) -> cameras of f = 130, 150, 210 mm.
PAPER_TABLE5 = tuple((label, *counts) for label, _, _, *counts in paper_values.TABLE5)


def table5() -> Table:
    """Table 5: the paper's distribution of f tan eps_0 over 113 calibrated cameras (data, not computed)."""
    totals = tuple(sum(row[k] for row in PAPER_TABLE5) for k in (1, 2, 3))
    return Table(
        ("f_tan_eps0_range_mm", "cameras_f130mm", "cameras_f150mm", "cameras_f210mm"),
        PAPER_TABLE5 + (("total", *totals),),
        title="Table 5 (the paper's data): distribution of f tan eps_0 for 113 cameras of three focal lengths",
        notes=("Washer (1957), Table 5, as printed: measured on cameras calibrated at NBS, not reproduced here.",),
    )


def _model_part() -> list[str]:
    lines = ["## The model: Tables 4, 6, 7", "",
             "Washer's equations for the paper's example (f = 150 mm, a 3' prism of index 1.5); the `*_exact*` "
             "columns are the exact vector-Snell trace (chief rays). Figs. 1-4 above draw these curves.", ""]
    for name in ("table4", "table6", "table7"):
        lines += [model_table(name).to_markdown(), ""]
    return lines


def _photograph(out: Path, stem: str, force: bool, samples: int | None,
                resolution: tuple[int, int] | None, shots: Shots | None = None) -> AnalysisResult:
    """Render ``scenes/<stem>.toml`` with region rendering into ``out/<stem>`` and measure it."""
    return photograph(SCENES_DIR / f"{stem}.toml", out / stem, force, samples, resolution, shots=shots)


def _error_line(stem: str, data: dict[str, Any]) -> str:
    t, err = data["targets"], data["error_vs_centroid_truth_px"]
    return (f"| {stem} | {t['in_layout']} | {t['found_before']} | {t['matched_after']} | "
            f"{err['before']['rms_px']:.4f} | {err['before']['worst_px']:.4f} | "
            f"{err['after']['rms_px']:.4f} | {err['after']['worst_px']:.4f} | "
            f"{_mm(data['f_tan_eps0_mm']['mean'])} | {_mm(data['f_tan_eps0_mm']['exact_trace_mean'])} |")


def _mm(value: float | None) -> str:
    """A length in mm to 3 decimals; 'n/a' when the analysis had no pair to measure it from."""
    return "n/a" if value is None else f"{value:.3f}"


COPIES = {"fig7.png": "fig6/distortion.png"}
"""Top-level figure files copied from the photographs' analysis folders."""


def _photographs_part(out: Path, force: bool, samples: int | None, resolution: tuple[int, int] | None,
                      shots: Shots | None = None) -> tuple[list[str], dict[str, AnalysisResult]]:
    results = {stem: _photograph(out, stem, force, samples, resolution, shots) for stem in PHOTOGRAPHS}
    for name, source in COPIES.items():
        write_bytes(out / name, (out / source).read_bytes())
    write_bytes(out / "fig5.png", photographs.fig5_png(results["fig6"]))
    write_bytes(out / "fig6.png", photographs.negative_png(
        results["fig6"], "Fig. 6: both exposures' pixels on one negative (5.00 prism-dioptre prism, base toward III)"))
    write_bytes(out / "fig9.png", photographs.negative_png(
        results["fig9"], "Fig. 9: the same prism, its principal section at 45 deg to both rows"))
    lines = ["## The photographs: Tables 1-2, Figs. 6, 7 and 9", "",
             "Both exposures of `scenes/fig6.toml` and `scenes/fig9.toml` rendered by Cycles with region rendering "
             "(bit-identical to the full frame inside each target's window), then measured from the pixels alone "
             "as `prismlab analyze` does (outputs in `fig6/` and `fig9/`).", "",
             "**Measured against the exact truth** (centroid truth, OpenCV px; f tan eps_0 in mm, Eq. (6))", "",
             "| scene | targets | found before | matched after | RMS before px | worst before px | RMS after px "
             "| worst after px | f tan eps_0 measured | f tan eps_0 exact |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    lines += [_error_line(stem, results[stem].summary) for stem in PHOTOGRAPHS] + [""]
    lines += [table1(results["fig6"].analysis).to_markdown(), "", table2(results["fig6"].analysis).to_markdown(), ""]
    lines += ["![Fig. 5: the target pattern before the prism](fig5.png)", "",
              "*Fig. 5: the plate's holes before the prism: the before exposure's pixels, as a negative.*", "",
              "![Fig. 6: the double exposure, photographed](fig6.png)", "",
              "*Fig. 6: both exposures' pixels on one negative, base toward III; arrows from each undeviated to its "
              "deviated image, the outermost pair of IV enlarged.*", "",
              "![Fig. 6: the measured centroids](fig6/double_exposure.png)", "",
              "*Fig. 6 as measured: the centroids, arrows and the circles through the undeviated images.*", "",
              "![Fig. 7: D_r and D_t measured](fig7.png)", "",
              "*Fig. 7: measured D_r (x) and D_t (o), Washer's curves solid, the exact trace dashed.*", "",
              "![Fig. 9: the double exposure, photographed](fig9.png)", "",
              "*Fig. 9: the same prism with its principal section at 45 deg to both rows, photographed.*", "",
              "![Fig. 9: the measured centroids](fig9/double_exposure.png)", "",
              "*Fig. 9 as measured.*", "",
              conclusions.eqs_14_15(results["fig6"], results["fig9"]).to_markdown(), ""]
    return lines, results


def build_report(out_dir: Path | None = None, force: bool = False, samples: int | None = None,
                 resolution: tuple[int, int] | None = None, quick: bool = False,
                 progress: Callback = silent) -> Path:
    """Write ``report.md``, ``report.html``, the figures and CSVs into ``out_dir`` (default ``renders/report/``);
    returns report.md's path.  ``quick``: small renders everywhere (the same code paths).  ``progress``: a
    ``Step`` of ``report`` per photograph taken, and each render's steps."""
    out = Path(out_dir) if out_dir is not None else DEFAULT_OUT
    check_out_dir(out, force)
    start, cpu = time.perf_counter(), time.process_time()
    if quick:
        samples = samples or QUICK_PHOTOGRAPH[0]
        resolution = resolution or QUICK_PHOTOGRAPH[1]
    shots = Shots(aerial.PHOTOGRAPH_COUNT + len(PHOTOGRAPHS), progress)
    part = aerial.measure_all(aerial.photograph_all(out, force, quick, shots))
    photo_lines, _ = _photographs_part(out, force, samples, resolution, shots)
    for name, text in part.csvs.items():
        write_text(out / name, text)
    for name, png in part.pngs.items():
        write_bytes(out / name, png)
    lines = ["# Washer (1957) regenerated by prismlab", "",
             f"Pixel convention: {PIXEL_CONVENTION}. Distances in mm on the image plane." + (
                 " Quick run (--quick): small renders, the accuracy goals are not expected to be met." if quick else ""),
             ""]
    lines += aerial.markdown(part)
    lines += _model_part()
    lines += photo_lines
    lines += aerial.table3_markdown(part)
    lines += ["## Table 3 by the exact trace beside the paper", "", model_table("table3").to_markdown(), "",
              "## Table 5: the paper's census of cameras", "", table5().to_markdown(), "",
              "## Sec. 4.3: Tables 5-7 turned into the paper's conclusions", "",
              conclusions.tolerance_counts().to_markdown(), "", conclusions.tolerance_separations().to_markdown(), "",
              "## Sec. 3: lens tipping", "", conclusions.LENS_TIPPING, ""]
    load = os.getloadavg()
    lines += [f"Written in {time.perf_counter() - start:.1f} s wall, {time.process_time() - cpu:.1f} CPU s "
              f"(load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f})"
              + (f"; fig6/fig9 at samples {samples}" if samples else "")
              + (f", {resolution[0]} x {resolution[1]} px" if resolution else "") + ".", ""]
    text = "\n".join(lines)
    write_text(out / "report.html", markdown_to_html(text, out, "Washer (1957) regenerated by prismlab"))
    report = out / "report.md"
    write_text(report, text)
    return report
