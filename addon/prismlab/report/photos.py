"""The report's photographs: a scene file rendered with region rendering and measured, the results as values."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..outputs.progress import Callback, Step, silent
from .analysis_report import AnalysisResult, analyze_results


@dataclass
class Shots:
    """The report's photographs counted as they are taken: a ``Step`` of ``report`` after each to
    ``progress``, which also gets each render's own steps."""

    total: int
    progress: Callback = silent
    done: int = 0

    def taken(self, name: str) -> None:
        self.done += 1
        self.progress(Step("report", self.done, self.total, "photographs", name))


def measure(folder: Path, pngs: bool = True, method: str = "centroid") -> AnalysisResult:
    """The one place where ``prismlab report`` measures a render folder (as ``prismlab analyze --method
    METHOD`` does; ``pngs=False``: without its two figures)."""
    return analyze_results(folder, figures_png=pngs, method=method)


def photograph(scene_path: Path, out_dir: Path, force: bool, samples: int | None = None,
               resolution: tuple[int, int] | None = None, pngs: bool = True,
               method: str = "centroid", shots: Shots | None = None) -> AnalysisResult:
    """Render ``scene_path`` with region rendering into ``out_dir`` and measure it there (counted in ``shots``)."""
    from ..blender.render import render_exposures  # bpy only when rendering

    folder = render_exposures(scene_path, out_dir=out_dir, force=force, samples=samples, resolution=resolution,
                              regions=True, progress=shots.progress if shots else silent)
    result = measure(folder, pngs, method)
    if shots:
        shots.taken(Path(out_dir).name)
    return result
