"""``prismlab`` command line: a thin front end over the package's layers.

Bad input (scene file, arguments, images) prints one message naming the file
or key and exits with status 2.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__
from .spec import InputError

MODEL_TABLES = ("table3", "table4", "table6", "table7", "fig1", "fig2", "fig3", "fig4")


def _cmd_model(args: argparse.Namespace) -> int:
    from .report.model_tables import model_table

    sys.stdout.write(model_table(args.table).format(args.format))
    return 0


def _cmd_truth(args: argparse.Namespace) -> int:
    from .optics.trace import load_scene, truth_table

    sys.stdout.write(truth_table(load_scene(args.scene)).format(args.format))
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    from .blender.render import render_exposures

    out = render_exposures(
        Path(args.scene),
        out_dir=Path(args.out) if args.out else None,
        force=args.force,
        samples=args.samples,
        resolution=tuple(args.resolution) if args.resolution else None,
        seed=args.seed,
        verbose=args.verbose,
        regions=args.regions or None,
    )
    print(out)
    return 0


def _cmd_analyze(args: argparse.Namespace) -> int:
    from .report.analysis_report import analyze_dir

    return analyze_dir(Path(args.dir), strict=args.strict, threshold_px=args.threshold)


def _cmd_fit(args: argparse.Namespace) -> int:
    from .analysis.opencv_fit import fit_dir, fit_table

    sys.stdout.write(fit_table(fit_dir(Path(args.dir), args.model)).format(args.format))
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .report.bench import run_bench

    return run_bench(
        args.scene,
        samples=args.samples,
        resolution=tuple(args.resolution) if args.resolution else None,
        repeats=args.repeats,
        out_dir=Path(args.out),
        force=args.force,
        regions=args.regions,
    )


def _cmd_report(args: argparse.Namespace) -> int:
    from .report.paper import build_report

    print(build_report(
        out_dir=Path(args.out) if args.out else None,
        force=args.force,
        samples=args.samples,
        resolution=tuple(args.resolution) if args.resolution else None,
        quick=args.quick,
    ))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="prismlab",
        description="Synthetic photographs of Washer's 1957 prism-effect experiment, and their measurement. "
        "Pixel coordinates everywhere follow OpenCV: pixel centres at integers, origin at the "
        "top-left pixel centre, x right, y down.",
    )
    parser.add_argument("--version", action="version", version=f"prismlab {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("model", help="Washer's analytic model beside the exact trace: the data of a table or figure")
    p.add_argument("table", choices=MODEL_TABLES, help="which table or figure of the paper")
    p.add_argument("--format", choices=("md", "csv"), default="md", help="output format (default: md)")
    p.set_defaults(func=_cmd_model)

    p = sub.add_parser("truth", help="exact ray-traced image positions of every target of a scene file")
    p.add_argument("scene", help="scene file (TOML)")
    p.add_argument("--format", choices=("md", "csv"), default="md", help="output format (default: md)")
    p.set_defaults(func=_cmd_truth)

    p = sub.add_parser("render", help="render the before and after exposures of a scene file with Cycles")
    p.add_argument("scene", help="scene file (TOML)")
    p.add_argument("--out", help="output folder (default: renders/<scene file stem>/)")
    p.add_argument("--force", action="store_true", help="write into a non-empty output folder")
    p.add_argument("--samples", type=_positive_int, help="samples per pixel (overrides [render] samples)")
    p.add_argument("--resolution", type=_positive_int, nargs=2, metavar=("W", "H"),
                   help="image size in pixels (overrides [camera] resolution_px; the sensor keeps its width)")
    p.add_argument("--seed", type=_non_negative_int, help="Cycles seed (overrides [render] seed)")
    p.add_argument("--regions", action="store_true",
                   help="render only a window about each target's image (sets [render] regions = true)")
    p.add_argument("--verbose", action="store_true", help="show Cycles' own log")
    p.set_defaults(func=_cmd_render)

    p = sub.add_parser("analyze", help="measure the exposures in a render folder and derive Washer's quantities")
    p.add_argument("dir", help="render folder with before.exr, after.exr and scene.json")
    p.add_argument("--strict", action="store_true", help="exit 1 when the error against truth exceeds --threshold")
    p.add_argument("--threshold", type=float, default=0.02, help="RMS error threshold for --strict, px (default: 0.02)")
    p.set_defaults(func=_cmd_analyze)

    p = sub.add_parser("fit", help="fit OpenCV's distortion models to the exposures of a render folder")
    p.add_argument("dir", help="render folder with before.exr, after.exr and scene.json; "
                   "opencv_fit.json and opencv_fit.md are written into it")
    p.add_argument("--model", default="all",
                   help="radial, radial_tangential, thin_prism, tilted or all (default: all)")
    p.add_argument("--format", choices=("md", "csv"), default="md", help="output format (default: md)")
    p.set_defaults(func=_cmd_fit)

    p = sub.add_parser("bench", help="accuracy per CPU-second: render, measure and time scenes at several sample counts")
    p.add_argument("scene", nargs="*", default=["scenes/fig6.toml"], help="scene files (TOML; default: scenes/fig6.toml)")
    p.add_argument("--samples", type=_positive_int, nargs="+", default=[16, 32, 64], metavar="N",
                   help="sample counts to render (default: 16 32 64)")
    p.add_argument("--resolution", type=_positive_int, nargs=2, metavar=("W", "H"),
                   help="image size in pixels (overrides [camera] resolution_px; the sensor keeps its width)")
    p.add_argument("--repeats", type=_positive_int, default=1, metavar="R",
                   help="renders per scene and sample count, seeds [render] seed + 0 .. R-1; medians reported (default: 1)")
    p.add_argument("--regions", action="store_true",
                   help="render every configuration twice, full frame and as a region render, and compare them")
    p.add_argument("--out", default="renders/bench", help="output folder for bench.json and bench.md (default: renders/bench/)")
    p.add_argument("--force", action="store_true", help="write into a non-empty output folder")
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("report", help="regenerate the paper's tables and figures into one report.md with its PNGs")
    p.add_argument("--out", help="output folder (default: renders/report/)")
    p.add_argument("--force", action="store_true", help="write into a non-empty output folder")
    p.add_argument("--samples", type=_positive_int, help="samples per pixel of the photographs (overrides [render] samples)")
    p.add_argument("--resolution", type=_positive_int, nargs=2, metavar=("W", "H"),
                   help="image size of the photographs in pixels (overrides [camera] resolution_px)")
    p.add_argument("--quick", action="store_true",
                   help="small renders everywhere (same code paths, seconds instead of minutes; goals not met)")
    p.set_defaults(func=_cmd_report)
    return parser


def _whole_number(text: str, minimum: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
    return value


def _positive_int(text: str) -> int:
    return _whole_number(text, 1)


def _non_negative_int(text: str) -> int:
    return _whole_number(text, 0)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except InputError as exc:
        print(f"prismlab: error: {exc}", file=sys.stderr)
        return 2
