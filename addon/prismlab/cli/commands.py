"""The commands: each ``_cmd_<name>(args)`` calls the library, prints its values and returns the exit status."""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from ..outputs.progress import Step
from ..scene.presets import scene_path

# Samples of prismlab's row in ``bench --peers``: fig6 at <= 0.002 px RMS in both exposures (docs/bench.md).
PEER_SAMPLES = 384


def _cmd_model(args: argparse.Namespace) -> int:
    from ..report.model_tables import model_table

    sys.stdout.write(model_table(args.table).format(args.format))
    return 0


def _cmd_truth(args: argparse.Namespace) -> int:
    from .. import api

    sys.stdout.write(api.truth_table(api.load_scene(args.scene)).format(args.format))
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    path = scene_path(args.scene)
    from .. import api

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
    from .. import api
    from ..report.analysis_report import summary_lines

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
    from ..analysis.opencv_fit import fit_dir, fit_table

    sys.stdout.write(fit_table(fit_dir(Path(args.dir), args.model)).format(args.format))
    return 0


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from ..analysis.calibrate import calibrate_dir, calibration_table, coefficient_table, distance_table
    from ..analysis.calibration_run import import_model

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
    from ..studies.bench import run_bench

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
    from ..scene.presets import copy_presets, preset_names, preset_title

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
    from ..scene.reader import load

    return sorted({16, 32, 64, *(load(scene_path(s)).render.samples for s in scenes)})


def _cmd_docs(args: argparse.Namespace) -> int:
    from ..scene.shipped import doc_path, doc_title, doc_topics

    if args.topic:
        sys.stdout.write(doc_path(args.topic).read_text(encoding="utf-8"))
        return 0
    _print_titles(doc_topics(), doc_title)
    return 0


def _cmd_sweeps(args: argparse.Namespace) -> int:
    from ..scene.shipped import copy_sweeps, sweep_names, sweep_title

    return _shipped_files(args, copy_sweeps, sweep_names, sweep_title)


def _cmd_schema(args: argparse.Namespace) -> int:
    from ..studies.schemas import schema_text

    sys.stdout.write(schema_text(args.file))
    return 0


def _cmd_soak(args: argparse.Namespace) -> int:
    from ..studies.soak import run_soak

    sys.stdout.write(run_soak(str(scene_path(args.scene)), args.renders, args.samples,
                              tuple(args.resolution) if args.resolution else None, Path(args.out), args.force,
                              progress=args.progress))
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ..studies.sweep import run_sweep

    run = run_sweep(args.sweep, args.out, workers=args.workers, scheduler=args.scheduler, force=args.force,
                    progress=args.progress, png_analysis=args.png_analysis, threads=args.threads)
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
    from ..studies.score import score_dir

    result = score_dir(Path(args.dir), detections=Path(args.detections) if args.detections else None,
                       baseline=args.baseline, images=args.images)
    for line in result.lines:
        print(line)
    return 0


def _report_step(step: Any) -> Step:
    """A finished step of ``prismlab report`` (``report.plan.Step``) as a step of the task ``report``."""
    return Step("report", step.index, step.total, "steps", step.line(), each=True)


def _cmd_report(args: argparse.Namespace) -> int:
    from ..report.paper import build_report

    print(build_report(
        out_dir=Path(args.out) if args.out else None,
        force=args.force,
        samples=args.samples,
        resolution=tuple(args.resolution) if args.resolution else None,
        quick=args.quick,
        progress=lambda step: args.progress(_report_step(step)),
    ))
    return 0
