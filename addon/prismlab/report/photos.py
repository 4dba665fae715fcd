"""The report's photographs: a scene file rendered with region rendering and measured, the results as values."""
from __future__ import annotations

from pathlib import Path

from .analysis_report import AnalysisResult, analyze_results


def measure(folder: Path, pngs: bool = True, method: str = "centroid") -> AnalysisResult:
    """The one place where ``prismlab report`` measures a render folder (as ``prismlab analyze --method
    METHOD`` does; ``pngs=False``: without its two figures)."""
    return analyze_results(folder, figures_png=pngs, method=method)


def photograph(scene_path: Path, out_dir: Path, force: bool, samples: int | None = None,
               resolution: tuple[int, int] | None = None, pngs: bool = True,
               method: str = "centroid", before_from: Path | None = None) -> AnalysisResult:
    """Render ``scene_path`` with region rendering into ``out_dir`` and measure it there (``before_from``:
    a render folder whose before exposure is this scene's, taken instead of rendered again)."""
    from ..blender.render import render_exposures  # bpy only when rendering

    folder = render_exposures(scene_path, out_dir=out_dir, force=force, samples=samples, resolution=resolution,
                              regions=True, before_from=before_from)  # no progress called back: the report reports its steps
    return measure(folder, pngs, method)
