"""The command line's parser: each command's options (``_<name>_options``), the table of commands and their
help, and the argument types (whole numbers bounded as the scene file bounds them)."""
from __future__ import annotations

import argparse
import functools
from typing import Any

from .. import __version__
from ..scene.frames import PIXEL_CENTRES
from ..scene.model import MAX_SAMPLES, MAX_SEED
from ..scene.errors import shorten
from .commands import (PEER_SAMPLES, _cmd_analyze, _cmd_bench, _cmd_calibrate, _cmd_docs, _cmd_fit, _cmd_model,
                       _cmd_render, _cmd_report, _cmd_schema, _cmd_scenes, _cmd_score, _cmd_soak, _cmd_sweep,
                       _cmd_sweeps, _cmd_truth)

SCENE_HELP = "scene file (TOML) or preset name (prismlab scenes lists them)"
RESOLUTION_HELP = "image size in pixels (overrides [camera] resolution_px; the sensor keeps its width)"
MODEL_TABLES = ("table3", "table4", "table6", "table7", "fig1", "fig2", "fig3", "fig4")


def _resolution_option(p: argparse.ArgumentParser, help: str = RESOLUTION_HELP, **default: Any) -> None:
    p.add_argument("--resolution", type=_positive_int, nargs=2, metavar=("W", "H"), help=help, **default)


def _format_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--format", choices=("md", "csv"), default="md", help="output format (default: md)")


def _flag(p: argparse._ActionsContainer, name: str, help: str) -> None:
    """An option without a value, true if given, on a parser or a group of options."""
    p.add_argument(name, action="store_true", help=help)


def _force_option(p: argparse.ArgumentParser) -> None:
    _flag(p, "--force", "write into a non-empty output folder")


def _quiet_option(p: argparse.ArgumentParser) -> None:
    _flag(p, "--quiet", "no progress on stderr (a bar per task on a terminal, else a line per 10 %%)")


def _model_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("table", choices=MODEL_TABLES, help="which table or figure of the paper")
    _format_option(p)


def _truth_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", help=SCENE_HELP)
    _format_option(p)


def _render_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", help=SCENE_HELP)
    p.add_argument("--out", help="output folder (default: renders/<scene file stem>/)")
    _force_option(p)
    p.add_argument("--samples", type=_positive_int, help="samples per pixel (overrides [render] samples)")
    _resolution_option(p)
    p.add_argument("--seed", type=_non_negative_int, help="Cycles seed (overrides [render] seed)")
    mode = p.add_mutually_exclusive_group()
    _flag(mode, "--regions", "render only a window about each target's image (sets [render] regions = true); "
          "the default wherever it is exact, i.e. unless the prism has Fresnel reflections")
    _flag(mode, "--full-frame", "render the whole frame (sets [render] regions = false)")
    _flag(p, "--adaptive-windows", "with region rendering: adaptive sampling inside the windows (pixels whose "
          "samples agree stop after 16; faster, not bit-identical to the full frame; prismlab docs bench)")
    _flag(p, "--verbose", "show Cycles' own log")
    _quiet_option(p)


def _analyze_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", help="render folder with before.exr, after.exr and scene.json")
    _flag(p, "--strict", "exit 2 on any warning (targets missing or unmatched, RMS error above --threshold, "
          "no displacement through a prism)")
    p.add_argument("--threshold", type=float, default=0.02,
                   help="RMS error against the truth above which analyze warns, px (default: 0.02)")
    p.add_argument("--images", choices=("exr", "png"), default="exr",
                   help="measure the EXRs (default) or the sensor's PNGs, estimating their background and noise")
    _flag(p, "--no-figures", "write the tables and summary.json only, not double_exposure.png and distortion.png")
    p.add_argument("--method", choices=("centroid", "fit"), default="centroid",
                   help="centroid: background-subtracted intensity centroid; fit: least-squares fit of an exactly "
                   "pixelised ellipse (prismlab docs analysis) (default: centroid)")


def _sweep_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("sweep", help="sweep file (TOML; prismlab sweeps --copy DIR writes the examples)")
    p.add_argument("--out", required=True, help="output folder: items/<id>/, manifest.csv, sweep.json; "
                   "rerunning renders only what is missing")
    p.add_argument("--workers", type=_positive_int, metavar="N", help="local cluster of N worker processes (default: 1)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="submit to an existing Dask scheduler (tcp://host:8786: "
                   "dask scheduler, or a dask-jobqueue / dask-kubernetes cluster's) whose workers have prismlab "
                   "installed and see --out")
    p.add_argument("--threads", type=_positive_int, metavar="N", help="Cycles threads in each worker (default: "
                   "each machine's cores over the sweep's workers on it); the images do not depend on it")
    _flag(p, "--force", "replace the items of another sweep in --out")
    _flag(p, "--png-analysis", "analyze each item's sensor PNGs too, as its EXRs (the manifest's png_* columns); "
          "by default only the EXRs, the PNGs being measured when asked (prismlab score, analyze --images png)")
    _quiet_option(p)


def _score_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", help="sweep folder (prismlab sweep --out)")
    p.add_argument("--detections", metavar="FILE.csv", help="columns item, exposure, x, y (OpenCV px); "
                   "default: prismlab's own analyzer")
    p.add_argument("--baseline", choices=("opencv",), help="also score OpenCV's blob centroids as a reference")
    p.add_argument("--images", choices=("auto", "exr", "png"), default="auto",
                   help="images the analyzer and the baseline measure (default: png where a sensor was applied)")


def _fit_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", help="render folder with before.exr, after.exr and scene.json; "
                   "opencv_fit.json and opencv_fit.md are written into it")
    p.add_argument("--model", default="all",
                   help="radial, radial_tangential, thin_prism, tilted or all (default: all)")
    _format_option(p)


def _calibrate_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", help="captures folder (prismlab render of a scene with [board]); calibration.json, "
                   "calibration.yml, calibration.md, detections.csv, true_error.png, corners.vnl (mrcal's corners "
                   "cache) and mrcal-calibrate-cameras.sh (the command that fits it) are written into it")
    p.add_argument("--model", default="thin_prism", help="pinhole, radial, radial_tangential, thin_prism, rational, "
                   "tilted or all (default: thin_prism)")
    p.add_argument("--detector", choices=("edges", "opencv", "truth"), default="edges",
                   help="opencv: cv2.findChessboardCornersSB on the pixels; edges: those corners refined by the exact "
                   "area sums along the board's lines; truth: the exact corners (the ideal detector) (default: edges)")
    p.add_argument("--detections", metavar="FILE.csv", help="your own detections instead: columns capture, id, "
                   "x_px, y_px (OpenCV px)")
    _flag(p, "--no-figures", "do not write true_error.png")
    p.add_argument("--import-model", metavar="FILE.cameramodel", help="score a camera model in mrcal's .cameramodel "
                   "format (OpenCV lens models; mrcal need not be installed) against the captures' truth; writes nothing")
    _format_option(p)
    p.add_argument("--table", choices=("models", "coefficients", "distance"),
                   help="print only this table: each model's errors, its coefficients against Washer's, or the true "
                   "error by distance (default: all three; with --format csv, models: one table per CSV)")


def _bench_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", nargs="*", default=["fig6"], help="scene files (TOML) or preset names (default: fig6)")
    p.add_argument("--samples", type=_positive_int, nargs="+", metavar="N",
                   help="sample counts to render (default: 16 32 64 and each scene's own [render] samples; with --peers "
                   f"one, default {PEER_SAMPLES})")
    _resolution_option(p)
    p.add_argument("--repeats", type=_positive_int, default=1, metavar="R",
                   help="renders per scene and sample count, seeds [render] seed + 0 .. R-1; medians reported (default: 1)")
    _flag(p, "--regions", "render every configuration twice, full frame and as a region render, and compare them")
    _flag(p, "--peers", "one scene against the alternatives: prismlab (regions), the 1-sample full frame and "
          "post-warps of the before exposure (linear, Lanczos4, area); 'peers' in bench.json")
    p.add_argument("--out", default="renders/bench", help="output folder for bench.json and bench.md (default: renders/bench/)")
    _force_option(p)
    _quiet_option(p)


def _scenes_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--copy", metavar="DIR", help="write every preset's scene file into DIR, for editing")
    _flag(p, "--force", "with --copy: overwrite files of the same names")


def _soak_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", nargs="?", default="fig6", help=SCENE_HELP + " (default: fig6)")
    p.add_argument("--renders", type=_positive_int, default=30, metavar="N", help="renders (default: 30)")
    p.add_argument("--samples", type=_positive_int, default=1, help="samples per pixel (default: 1)")
    _resolution_option(p, "image size in pixels (default: 200 200)", default=[200, 200])
    p.add_argument("--out", default="renders/soak", help="output folder for soak.json and soak.md (default: renders/soak/)")
    _force_option(p)
    _quiet_option(p)


def _report_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", help="output folder (default: renders/report/)")
    _force_option(p)
    p.add_argument("--samples", type=_positive_int, help="samples per pixel of the photographs (overrides [render] samples)")
    _resolution_option(p, "image size of the photographs in pixels (overrides [camera] resolution_px)")
    _flag(p, "--quick", "small renders everywhere (same code paths, seconds instead of minutes; goals not met)")
    _quiet_option(p)


def _sweeps_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--copy", metavar="DIR", help="write every example sweep file into DIR, for editing")
    _flag(p, "--force", "with --copy: overwrite files of the same names")


def _docs_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("topic", nargs="?", metavar="TOPIC", help="a page's name, e.g. sweeps, scene-format, analysis")


def _schema_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", choices=("scene", "sweep"), help="which file's schema")


COMMANDS = (
    ("model", "Washer's analytic model beside the exact trace: the data of a table or figure",
     _model_options, _cmd_model),
    ("truth", "exact ray-traced image positions of every target of a scene file",
     _truth_options, _cmd_truth),
    ("render", "render the before and after exposures of a scene file with Cycles",
     _render_options, _cmd_render),
    ("analyze", "measure the exposures in a render folder and derive Washer's quantities",
     _analyze_options, _cmd_analyze),
    ("sweep", "render a parameter sweep with the truth of every item, on Dask; the Dask dashboard's address is "
              "printed as it starts (prismlab docs sweeps: the format, watching a sweep, clusters)",
     _sweep_options, _cmd_sweep),
    ("score", "score a pipeline's detections against the truth of every item of a sweep",
     _score_options, _cmd_score),
    ("fit", "fit OpenCV's distortion models to the exposures of a render folder",
     _fit_options, _cmd_fit),
    ("calibrate", "calibrate a camera from a board's captures with OpenCV and score it against the exact truth "
                  "(prismlab docs calibration)",
     _calibrate_options, _cmd_calibrate),
    ("bench", "accuracy per CPU-second: render, measure and time scenes at several sample counts",
     _bench_options, _cmd_bench),
    ("scenes", "list the preset scenes (a preset's name works wherever a scene file does)",
     _scenes_options, _cmd_scenes),
    ("soak", "render one scene N times in one process: resident memory per render, bit-identity",
     _soak_options, _cmd_soak),
    ("report", "regenerate the paper's tables and figures into one report.md with its PNGs",
     _report_options, _cmd_report),
    ("sweeps", "list the example sweep files (prismlab sweep takes them; prismlab docs sweeps)",
     _sweeps_options, _cmd_sweeps),
    ("docs", "print a documentation page shipped with prismlab (without TOPIC: the list)",
     _docs_options, _cmd_docs),
    ("schema", "print the JSON Schema of the scene file or the sweep file, for editors (prismlab docs scene-format)",
     _schema_options, _cmd_schema),
)
"""(name, help, options, run) of every command, in the order ``prismlab --help`` lists them."""


@functools.cache  # built once per process: argparse looks up every message's translation (~8 ms a build)
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="prismlab",
        description="Synthetic photographs of Washer's 1957 prism-effect experiment, and their measurement. "
        f"Pixel coordinates everywhere follow OpenCV: {PIXEL_CENTRES}. The documentation: prismlab docs.",
    )
    parser.add_argument("--version", action="version", version=f"prismlab {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, help, options, run in COMMANDS:
        p = sub.add_parser(name, help=help, description=help[0].upper() + help[1:] + ".")
        options(p)
        p.set_defaults(func=run)
    return parser


def _whole_number(text: str, minimum: int, maximum: int = MAX_SAMPLES) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {shorten(repr(text), 40)}") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {shorten(str(value), 40)}")
    if value > maximum:
        raise argparse.ArgumentTypeError(f"must be <= {maximum}, got {shorten(str(value), 40)}")
    return value


def _positive_int(text: str) -> int:
    return _whole_number(text, 1)


def _non_negative_int(text: str) -> int:
    return _whole_number(text, 0, MAX_SEED)
