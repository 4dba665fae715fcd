"""``prismlab report``: the paper's tables and figures regenerated into one folder, ``report.md`` beside its PNGs.

Four parts: the model (Tables 4, 6, 7 and Figs. 1-4 from ``model_tables``,
drawn by ``model_figures``); the photographs (``scenes/fig6.toml`` and
``scenes/fig9.toml`` rendered with region rendering into ``DIR/fig6/`` and
``DIR/fig9/``, measured by ``analyze_dir`` exactly as ``prismlab analyze``:
Tables 1-2, Figs. 6, 7 and 9, the error against the exact truth); Table 3 by
the exact trace of ``scenes/bench.toml``; and Table 5, the paper's census of
113 cameras, as printed.  The output folder is refused when it is not empty
unless ``force``; every file is written atomically, ``report.md`` last.
Pixel coordinates follow OpenCV (``docs/report.md``).
"""
from __future__ import annotations

import contextlib
import io
import json
import time
from pathlib import Path
from typing import Any

from ..blender.render import check_out_dir, render_exposures
from ..files import write_bytes, write_text
from ..spec import PIXEL_CONVENTION
from ..tables import Table
from .analysis_report import analyze_dir
from .model_figures import model_figures
from .model_tables import SCENES_DIR, model_table

DEFAULT_OUT = Path("renders/report")
PHOTOGRAPHS = ("fig6", "fig9")

# Table 5 as printed: range of f tan eps_0 (mm) -> cameras of f = 130, 150, 210 mm.
PAPER_TABLE5 = (
    ("0.000-0.010", 0, 35, 0), ("0.011-0.020", 4, 33, 0), ("0.021-0.030", 3, 7, 3), ("0.031-0.040", 1, 5, 4),
    ("0.041-0.050", 0, 4, 2), ("0.051-0.060", 0, 0, 1), ("0.061-0.080", 0, 2, 3), ("0.081-0.100", 0, 1, 2),
    ("0.101-0.120", 0, 0, 1), ("0.121-0.160", 0, 0, 2), ("over 0.161", 0, 0, 0),
)


def table5() -> Table:
    """Table 5: the paper's distribution of f tan eps_0 over 113 calibrated cameras (data, not computed)."""
    totals = tuple(sum(row[k] for row in PAPER_TABLE5) for k in (1, 2, 3))
    return Table(
        ("f_tan_eps0_range_mm", "cameras_f130mm", "cameras_f150mm", "cameras_f210mm"),
        PAPER_TABLE5 + (("total", *totals),),
        title="Table 5 (the paper's data): distribution of f tan eps_0 for 113 cameras of three focal lengths",
        notes=("Washer (1957), Table 5, as printed: measured on cameras calibrated at NBS, not reproduced here.",),
    )


def _model_part(out: Path) -> list[str]:
    lines = ["## The model: Tables 4, 6, 7 and Figs. 1-4", "",
             "Washer's equations for the paper's example (f = 150 mm, a 3' prism of index 1.5); the `*_exact*` "
             "columns and the dashed curves are the exact vector-Snell trace.", ""]
    for name in ("table4", "table6", "table7"):
        lines += [model_table(name).to_markdown(), ""]
    captions = {"fig1.png": "Fig. 1: eps_P and eps_T against beta",
                "fig2.png": "Fig. 2: f eps_0 and f eps_T against beta",
                "fig3.png": "Fig. 3: D_P, D_T and D_T - D_P over the diameter III-IV",
                "fig4.png": "Fig. 4: curves 1-5 and the central images"}
    for name, png in model_figures().items():
        write_bytes(out / name, png)
        lines += [f"![{captions[name]}]({name})", "", f"*{captions[name]}.*", ""]
    return lines


def _photograph(out: Path, stem: str, force: bool, samples: int | None,
                resolution: tuple[int, int] | None) -> dict[str, Any]:
    """Render ``scenes/<stem>.toml`` with region rendering into ``out/<stem>`` and analyze it; its summary."""
    folder = render_exposures(SCENES_DIR / f"{stem}.toml", out_dir=out / stem, force=force, samples=samples,
                              resolution=resolution, regions=True)
    with contextlib.redirect_stdout(io.StringIO()):
        analyze_dir(folder)
    return json.loads((folder / "summary.json").read_text(encoding="utf-8"))


def _error_line(stem: str, data: dict[str, Any]) -> str:
    t, err = data["targets"], data["error_vs_centroid_truth_px"]
    return (f"| {stem} | {t['in_layout']} | {t['found_before']} | {t['matched_after']} | "
            f"{err['before']['rms_px']:.4f} | {err['before']['worst_px']:.4f} | "
            f"{err['after']['rms_px']:.4f} | {err['after']['worst_px']:.4f} | "
            f"{_mm(data['f_tan_eps0_mm']['mean'])} | {_mm(data['f_tan_eps0_mm']['exact_trace_mean'])} |")


def _mm(value: float | None) -> str:
    """A length in mm to 3 decimals; 'n/a' when the analysis had no pair to measure it from."""
    return "n/a" if value is None else f"{value:.3f}"


def _photographs_part(out: Path, force: bool, samples: int | None,
                      resolution: tuple[int, int] | None) -> tuple[list[str], dict[str, Any]]:
    summaries = {stem: _photograph(out, stem, force, samples, resolution) for stem in PHOTOGRAPHS}
    lines = ["## The photographs: Tables 1-2, Figs. 6, 7 and 9", "",
             "Both exposures of `scenes/fig6.toml` and `scenes/fig9.toml` rendered by Cycles with region rendering "
             "(bit-identical to the full frame inside each target's window), then measured from the pixels alone "
             "as `prismlab analyze` does (outputs in `fig6/` and `fig9/`).", "",
             "**Measured against the exact truth** (centroid truth, OpenCV px; f tan eps_0 in mm, Eq. (6))", "",
             "| scene | targets | found before | matched after | RMS before px | worst before px | RMS after px "
             "| worst after px | f tan eps_0 measured | f tan eps_0 exact |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    lines += [_error_line(stem, summaries[stem]) for stem in PHOTOGRAPHS] + [""]
    for name in ("table1.md", "table2.md"):
        lines += [(out / "fig6" / name).read_text(encoding="utf-8"), ""]
    lines += ["![Fig. 6: the double exposure](fig6/double_exposure.png)", "",
              "*Fig. 6: both exposures on one negative, base toward III.*", "",
              "![Fig. 7: D_r and D_t measured](fig6/distortion.png)", "",
              "*Fig. 7: measured D_r (x) and D_t (o), Washer's curves solid, the exact trace dashed.*", "",
              "![Fig. 9: the double exposure](fig9/double_exposure.png)", "",
              "*Fig. 9: the same prism with its principal section at 45 deg to both rows.*", ""]
    return lines, summaries


def build_report(out_dir: Path | None = None, force: bool = False, samples: int | None = None,
                 resolution: tuple[int, int] | None = None) -> Path:
    """Write ``report.md`` and its PNGs into ``out_dir`` (default ``renders/report/``); returns report.md's path."""
    out = Path(out_dir) if out_dir is not None else DEFAULT_OUT
    check_out_dir(out, force)
    start = time.perf_counter()
    photographs, _ = _photographs_part(out, force, samples, resolution)
    lines = ["# Washer (1957) regenerated by prismlab", "",
             f"Pixel convention: {PIXEL_CONVENTION}. Distances in mm on the image plane.", ""]
    lines += _model_part(out)
    lines += photographs
    lines += ["## Table 3: the 5.00 prism-dioptre prism by the exact trace", "", model_table("table3").to_markdown(), "",
              "## Table 5: the paper's census of cameras", "", table5().to_markdown(), ""]
    lines += [f"Written in {time.perf_counter() - start:.1f} s"
              + (f" (samples {samples})" if samples else "")
              + (f" at {resolution[0]} x {resolution[1]} px" if resolution else "") + ".", ""]
    report = out / "report.md"
    write_text(report, "\n".join(lines))
    return report
