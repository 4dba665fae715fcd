"""``prismlab`` command line: a thin front end over the package's layers.

Bad input (scene file, arguments, images) prints one message naming the file
or key and exits with status 2.
"""
from __future__ import annotations

import argparse
import contextlib
import functools
import math
import os
import shutil
import sys
import time
import warnings
from pathlib import Path
from typing import Any

from . import __version__
from .scene.frames import PIXEL_CENTRES
from .scene.presets import scene_path
from .scene.model import MAX_SAMPLES, MAX_SEED
from .scene.errors import InputError, printable, shorten
from .outputs.progress import Step

SCENE_HELP = "scene file (TOML) or preset name (prismlab scenes lists them)"
RESOLUTION_HELP = "image size in pixels (overrides [camera] resolution_px; the sensor keeps its width)"
# Samples of prismlab's row in ``bench --peers``: fig6 at <= 0.002 px RMS in both exposures (docs/bench.md).
PEER_SAMPLES = 384
MODEL_TABLES = ("table3", "table4", "table6", "table7", "fig1", "fig2", "fig3", "fig4")


class _Progress:
    """What the library calls back (``progress.Step``s and lines), shown on stderr: a tqdm bar per task on a
    terminal, elsewhere (a log, CI) a line per 10 % of each task; nothing with ``--quiet``."""

    def __init__(self, quiet: bool = False, stream: Any = None):
        self.stream = stream or sys.stderr
        self.quiet = quiet
        self.live = self.stream.isatty() and self._tqdm() is not None  # tqdm imported only for a terminal
        self.bars: dict[str, Any] = {}
        self.tenths: dict[str, int] = {}
        self.started: dict[str, float] = {}
        self.finished: set[str] = set()  # tasks whose last step was all done: a repeat of it is not shown

    @staticmethod
    def _tqdm() -> Any:
        try:  # not in a Blender binary's own Python (scripts/render.py): lines instead
            from tqdm import tqdm
        except ImportError:
            return None
        return tqdm

    def __call__(self, event: Step | str) -> None:
        if self.quiet:
            return
        if not isinstance(event, Step):
            line = printable(str(event), keep="\t")  # a note may quote a scene file's labels
            if self.bars:
                self._tqdm().write(line, file=self.stream)
            else:
                print(line, file=self.stream, flush=True)
            return
        if event.fraction >= 1.0 and event.task in self.finished:
            return
        self.finished.discard(event.task)
        self.started.setdefault(event.task, time.perf_counter())
        (self._bar if self.live else self._line)(event)
        if event.fraction >= 1.0:
            self.started.pop(event.task, None)
            self.tenths.pop(event.task, None)
            self.finished.add(event.task)

    def _bar(self, step: Step) -> None:
        bar = self.bars.get(step.task)
        if bar is None:
            width = shutil.get_terminal_size((100, 24)).columns  # 0 on a pseudo-terminal of no size
            bar = self.bars[step.task] = self._tqdm()(total=step.total, desc=step.task, unit=step.unit or "it",
                                                      file=self.stream, ncols=width if width >= 40 else 100,
                                                      leave=True)
        bar.total = step.total
        bar.n = int(step.done) if float(step.total).is_integer() else step.done  # whole windows, items
        if step.each:  # each step's own line above the bar
            bar.write(printable(step.note, keep="\t"), file=self.stream)
        else:
            bar.set_postfix_str(step.note, refresh=False)
        bar.refresh()
        if step.fraction >= 1.0:
            bar.close()
            del self.bars[step.task]

    def _line(self, step: Step) -> None:
        if step.each:
            print(printable(step.note, keep="\t"), file=self.stream, flush=True)
            return
        tenth = int(10 * step.fraction + 1e-9)
        if tenth <= self.tenths.get(step.task, 0):
            return
        self.tenths[step.task] = tenth
        seconds = time.perf_counter() - self.started[step.task]
        done = f"{step.done:g}" if float(step.done).is_integer() else str(int(step.done))  # whole windows done
        print(f"{step.task}: {10 * tenth:3d}% ({done}/{step.total:g}{' ' + step.unit if step.unit else ''}, "
              f"{seconds:.1f} s){', ' + step.note if step.note else ''}", file=self.stream, flush=True)

    def close(self) -> None:
        for bar in self.bars.values():
            bar.close()
        self.bars.clear()


def _cmd_model(args: argparse.Namespace) -> int:
    from .report.model_tables import model_table

    sys.stdout.write(model_table(args.table).format(args.format))
    return 0


def _cmd_truth(args: argparse.Namespace) -> int:
    from . import api

    sys.stdout.write(api.truth_table(api.load_scene(args.scene)).format(args.format))
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    path = scene_path(args.scene)
    from . import api

    out = api.render(
        path,
        Path(args.out) if args.out else None,
        force=args.force,
        samples=args.samples,
        resolution=tuple(args.resolution) if args.resolution else None,
        seed=args.seed,
        verbose=args.verbose,
        regions=True if args.regions else False if args.full_frame else None,
        adaptive_windows=args.adaptive_windows,
        progress=args.progress,
    )
    print(out)
    return 0


def _cmd_analyze(args: argparse.Namespace) -> int:
    from . import api
    from .report.analysis_report import summary_lines

    result = api.write_analysis(args.dir, strict=args.strict, threshold_px=args.threshold, images=args.images,
                                figures=not args.no_figures, method=args.method)
    for line in summary_lines(result):
        print(line)
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    if args.strict and result.warnings:
        print(f"prismlab: --strict: {len(result.warnings)} warning{'s' if len(result.warnings) != 1 else ''}",
              file=sys.stderr)
        return 2
    return 0


def _cmd_fit(args: argparse.Namespace) -> int:
    from .analysis.opencv_fit import fit_dir, fit_table

    sys.stdout.write(fit_table(fit_dir(Path(args.dir), args.model)).format(args.format))
    return 0


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from .analysis.calibrate import calibrate_dir, calibration_table, coefficient_table, distance_table
    from .analysis.calibration_run import import_model

    if args.import_model:
        lens, te = import_model(Path(args.dir), Path(args.import_model))
        print(f"{args.import_model}: {lens} against the exact truth at {te.depth_mm:.1f} mm, after a fitted rotation "
              f"of {math.degrees(math.sqrt(sum(float(v) ** 2 for v in te.rvec))):.4f} deg and translation of "
              f"{math.sqrt(sum(float(v) ** 2 for v in te.tvec_mm)):.3f} mm")
        print(f"true error, covered: RMS {te.covered_rms_px:.4f} px, worst {te.covered_worst_px:.4f} px "
              f"({int(te.covered.sum())} grid points)")
        print(f"true error, whole frame: RMS {te.rms_px:.4f} px, worst {te.worst_px:.4f} px")
        for depth, rms, worst in te.by_distance:
            print(f"  at {depth:8.1f} mm: RMS {rms:.4f} px, worst {worst:.4f} px")
        return 0

    run = calibrate_dir(Path(args.dir), args.model, args.detector,
                        Path(args.detections) if args.detections else None, figures=not args.no_figures)
    tables = {"models": calibration_table, "coefficients": coefficient_table, "distance": distance_table}
    if args.format == "csv":  # one table, as pandas.read_csv and spreadsheets read a CSV
        sys.stdout.write(tables[args.table or "models"](run).format("csv"))
        return 0
    for name, table in tables.items():
        if args.table in (None, name):
            sys.stdout.write(table(run).format(args.format))
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .studies.bench import run_bench

    samples = args.samples or ([PEER_SAMPLES] if args.peers else _bench_samples(args.scene))
    sys.stdout.write(run_bench(
        [str(scene_path(s)) for s in args.scene],
        samples=samples,
        resolution=tuple(args.resolution) if args.resolution else None,
        repeats=args.repeats,
        out_dir=Path(args.out),
        force=args.force,
        regions=args.regions,
        peers=args.peers,
        progress=args.progress,
    ))
    return 0


def _cmd_scenes(args: argparse.Namespace) -> int:
    from .scene.presets import copy_presets, preset_names, preset_title

    return _shipped_files(args, copy_presets, preset_names, preset_title)


def _shipped_files(args: argparse.Namespace, copy, names, title) -> int:
    """``scenes`` and ``sweeps``: the shipped files' names and titles, or with --copy the files written into a
    folder (``copy(folder, force=...)`` returns their paths)."""
    if args.copy:
        for path in copy(Path(args.copy), force=args.force):
            print(path)
        return 0
    _print_titles(names(), title)
    return 0


def _print_titles(names: list[str], title) -> None:
    width = max(map(len, names))
    for name in names:
        print(f"{name:<{width}}  {title(name)}")


def _bench_samples(scenes: list[str]) -> list[int]:
    """bench's sample counts by default: 16, 32, 64 and each scene's own ``[render] samples``."""
    from .scene.reader import load

    return sorted({16, 32, 64, *(load(scene_path(s)).render.samples for s in scenes)})


def _cmd_docs(args: argparse.Namespace) -> int:
    from .scene.shipped import doc_path, doc_title, doc_topics

    if args.topic:
        sys.stdout.write(doc_path(args.topic).read_text(encoding="utf-8"))
        return 0
    _print_titles(doc_topics(), doc_title)
    return 0


def _cmd_sweeps(args: argparse.Namespace) -> int:
    from .scene.shipped import copy_sweeps, sweep_names, sweep_title

    return _shipped_files(args, copy_sweeps, sweep_names, sweep_title)


def _cmd_schema(args: argparse.Namespace) -> int:
    from .studies.schemas import schema_text

    sys.stdout.write(schema_text(args.file))
    return 0


def _cmd_soak(args: argparse.Namespace) -> int:
    from .studies.soak import run_soak

    sys.stdout.write(run_soak(str(scene_path(args.scene)), args.renders, args.samples,
                              tuple(args.resolution) if args.resolution else None, Path(args.out), args.force,
                              progress=args.progress))
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .studies.sweep import run_sweep

    run = run_sweep(args.sweep, args.out, workers=args.workers, scheduler=args.scheduler, force=args.force,
                    progress=args.progress, png_analysis=args.png_analysis)
    print(f"{run.out}: {run.total - len(run.failed)}/{run.total} items done "
          f"({run.already_done} already, {len(run.rendered)} rendered in {run.seconds:.1f} s, {run.warned} warn, "
          f"{len(run.failed)} failed); manifest: {run.out / 'manifest.csv'}")
    if run.warned:
        print(f"warning: {run.warned} item{'s' if run.warned != 1 else ''} whose own analysis warned: status warn "
              "in the manifest, its warning column says why", file=sys.stderr)
    for item_id, error in sorted(run.failed.items()):
        print(f"item {item_id} failed: {error.splitlines()[0]}", file=sys.stderr)
    return 1 if run.failed else 0


def _cmd_score(args: argparse.Namespace) -> int:
    from .studies.score import score_dir

    result = score_dir(Path(args.dir), detections=Path(args.detections) if args.detections else None,
                       baseline=args.baseline, images=args.images)
    for line in result.lines:
        print(line)
    return 0


def _report_step(step: Any) -> Step:
    """A finished step of ``prismlab report`` (``report.plan.Step``) as a step of the task ``report``."""
    return Step("report", step.index, step.total, "steps", step.line(), each=True)


def _cmd_report(args: argparse.Namespace) -> int:
    from .report.paper import build_report

    print(build_report(
        out_dir=Path(args.out) if args.out else None,
        force=args.force,
        samples=args.samples,
        resolution=tuple(args.resolution) if args.resolution else None,
        quick=args.quick,
        progress=lambda step: args.progress(_report_step(step)),
    ))
    return 0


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


class _Printable:
    """A text stream whose writes show control characters escaped (``scene.errors.printable``; line breaks
    and tabs kept): a title, a key name or a path a user wrote cannot drive the terminal."""

    def __init__(self, stream: Any):
        self._stream = stream

    def write(self, text: str) -> int:
        return self._stream.write(printable(text, keep="\n\t"))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def main(argv: list[str] | None = None) -> int:
    progress = _Progress()
    with contextlib.redirect_stdout(_Printable(sys.stdout)), contextlib.redirect_stderr(_Printable(sys.stderr)):
        args = build_parser().parse_args(argv)
        # progress is drawn on the real stderr (a tqdm bar redraws with a carriage return); its lines are
        # made printable by _Progress itself
        args.progress = progress
        progress.quiet = getattr(args, "quiet", False)
        with warnings.catch_warnings():
            # A Python warning is a message to prismlab's developers (the tests show them), never to its user:
            # bad values are refused with an InputError instead, and numpy's overflow chatter is expected.
            warnings.simplefilter("ignore")
            try:
                return args.func(args)
            except InputError as exc:
                progress.close()
                print(f"prismlab: error: {shorten(str(exc), 400)}", file=sys.stderr)
                return 2
            except BrokenPipeError:  # `prismlab docs | head`: the reader left; no traceback, as cat does
                _stdout_gone()
                return 1
            finally:
                progress.close()


def _stdout_gone() -> None:
    """Point stdout at /dev/null so that Python's flush at exit does not raise again (Python's docs, signal)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, sys.__stdout__.fileno())
    except (OSError, ValueError):
        pass
    finally:
        os.close(devnull)
