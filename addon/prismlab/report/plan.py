"""The report's photographs as a plan: one ``Shot`` per render (scene, pixels, samples, method, what it is for),
run one step at a time with a ``Step`` reported after each (``prismlab report`` prints ``Step.line()``).

A new photograph is one more entry in ``SHOTS``; its section reads it from ``Run.results[name]``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

from ..outputs.atomic import write_text
from ..scene import model, reader
from ..scene.presets import PRESETS_DIR
from .analysis_report import AnalysisResult

Progress = Callable[["Step"], None]


@dataclass(frozen=True)
class Settings:
    """Pixels and samples of one render (the sensor keeps its width); None keeps the scene file's."""

    resolution: tuple[int, int] | None
    samples: int | None

    def text(self, scene: model.Scene) -> str:
        w, h = self.resolution or tuple(scene.camera.resolution_px)
        size = f"{w}²" if w == h else f"{w} × {h}"
        return f"{size} px, {self.samples or scene.render.samples} samples"


@dataclass(frozen=True)
class Shot:
    """One photograph of the report: ``name`` (its folder in DIR and its key in ``Run.results``), ``what``
    (the paper's items it measures, for the progress line), ``scene`` (the scene file, or a function writing it
    into DIR and returning its path), default and ``--quick`` settings, the analyzer's method, and whether
    ``--samples``/``--resolution`` apply to it."""

    name: str
    what: str
    scene: Path | Callable[[Path], Path]
    settings: Settings
    quick: Settings
    method: str = "centroid"
    pngs: bool = False
    overridable: bool = False
    before_from: str | None = None   # a shot rendered earlier whose before exposure is this one's (same settings)

    def scene_path(self, out: Path) -> Path:
        return self.scene if isinstance(self.scene, Path) else self.scene(out)


@dataclass(frozen=True)
class Step:
    """One finished step of the report: its number of ``total``, its name, what it did, its wall seconds."""

    index: int
    total: int
    name: str
    detail: str
    seconds: float

    def line(self) -> str:
        return f"[{self.index}/{self.total}] {self.name}: {self.detail} … {self.seconds:.0f} s"


def _curve_scene(curve: int) -> Callable[[Path], Path]:
    def write(out: Path) -> Path:
        from . import aerial

        path = out / "scenes" / f"curve{curve}.toml"
        write_text(path, reader.dumps_toml(aerial.curve_scene(curve)))
        return path
    return write


def _negative_scene(name: str, kind: str, angle_deg: float) -> Callable[[Path], Path]:
    def write(out: Path) -> Path:
        from . import lens

        path = out / "scenes" / f"{name}.toml"
        write_text(path, reader.dumps_toml(lens.negative_scene(kind, angle_deg)))
        return path
    return write


# The lens element's photographs (footnote 1, Secs. 3 and 5), within about 30 s of the report: the decentred element
# at 2400 px and 64 samples (its equivalent prism, 65 um of image shift, to about 0.1 %); Sec. 3's five negatives at
# 1200 px and 64 samples on one before exposure (the before has no optic and no tip: the same for all five), their
# asymmetric distortions (0.4-1800 um) to about 1 um.
LENS = Settings((2400, 2400), 64)
LENS_QUICK = Settings((1200, 1200), 16)
NEGATIVE = Settings((1200, 1200), 64)
NEGATIVE_QUICK = Settings((800, 800), 16)


def _lens_shots() -> tuple[Shot, ...]:
    from .lens import NEGATIVES

    first = NEGATIVES[0][0]
    return (Shot("decentered_lens", "footnote 1, Sec. 5", PRESETS_DIR / "decentered_lens.toml", LENS, LENS_QUICK,
                 "fit"),
            *(Shot(name, f"Sec. 3: the {kind} turned {angle:+g}°", _negative_scene(name, kind, angle), NEGATIVE,
                   NEGATIVE_QUICK, "fit", before_from=None if name == first else first)
              for name, kind, angle in NEGATIVES))


# Table 4 at the samples where U (k = 2) <= 0.05 um: 0.05 mm pixels (4800 px over 240 mm), 2560 samples (U 0.049-0.051 um
# at 2048, 0.105-0.109 at 512; of it 0.035 um is the renders' floor, fit.RENDER_FLOOR_PX, which samples do not lower;
# docs/report.md).  Curves 2-5 and tipping keep 512 samples (curves' U 0.12 um; what 0.05 um would cost: docs/report.md;
# tipping's f eps_T needs +-0.5 um) on one before exposure (curve 2's: tipping changes the after exposure only), so
# the report stays within 5 minutes.  The bench's ratios need 0.05 %: 0.1 mm pixels and 64 samples give 0.012 %.
# Collimator images are measured by the fit of their exact pixel coverage, which has no centroid bias (docs/analysis.md).
TABLE4 = Settings((4800, 4800), 2560)
AERIAL = Settings((4800, 4800), 512)
AERIAL_QUICK = Settings((1200, 1200), 16)
PHOTOGRAPH_QUICK = Settings((800, 800), 8)
SHOTS: tuple[Shot, ...] = (
    Shot("aerial_150mm", "Table 4, Figs. 1-3", PRESETS_DIR / "aerial_150mm.toml", TABLE4, AERIAL_QUICK, "fit"),
    *(Shot(f"curve{k}", f"Fig. 4 curve {k}", _curve_scene(k), AERIAL, AERIAL_QUICK, "fit",
           before_from=None if k == 2 else "curve2") for k in range(2, 6)),
    Shot("tipping", "Eqs. (1)-(3), Fig. 3", PRESETS_DIR / "tipping.toml", AERIAL, AERIAL_QUICK, "fit",
         before_from="curve2"),
    Shot("bench", "Table 3, Fig. 8", PRESETS_DIR / "bench.toml", Settings((3200, 3200), 64),
         Settings((1600, 1600), 16), "fit"),
    Shot("fig6", "Tables 1-2, Figs. 5-7", PRESETS_DIR / "fig6.toml", Settings(None, None), PHOTOGRAPH_QUICK,
         overridable=True),
    Shot("fig9", "Fig. 9, Eqs. (14)-(15)", PRESETS_DIR / "fig9.toml", Settings(None, None), PHOTOGRAPH_QUICK,
         overridable=True),
    *_lens_shots(),
)


def settings_of(shot: Shot, quick: bool, samples: int | None, resolution: tuple[int, int] | None) -> Settings:
    """The settings a shot is rendered with: default or quick, then --samples/--resolution where they apply."""
    s = shot.quick if quick else shot.settings
    if shot.overridable:
        s = replace(s, samples=samples or s.samples, resolution=resolution or s.resolution)
    return s


@dataclass(frozen=True)
class Run:
    """The photographs of one report, measured, in ``out/<shot name>``.

    By shot name: ``results`` (the analysis), ``settings`` (as rendered), ``seconds`` (render and measure,
    wall); ``quick`` for ``report --quick``."""

    out: Path
    quick: bool
    results: dict[str, AnalysisResult]
    settings: dict[str, Settings]
    seconds: dict[str, float]

    def describe(self, name: str) -> str:
        """'aerial_150mm 4800² px, 512 samples' as rendered."""
        return f"{name} {self.settings[name].text(self.results[name].analysis.scene)}"


def photograph_all(out: Path, force: bool, quick: bool, samples: int | None, resolution: tuple[int, int] | None,
                   progress: Progress, total: int, shots: tuple[Shot, ...] = SHOTS) -> Run:
    """Render and measure every shot into ``out/<name>``, reporting a ``Step`` after each."""
    from .photos import photograph

    results, settings, seconds = {}, {}, {}
    for k, shot in enumerate(shots, start=1):
        start = time.perf_counter()
        s = settings_of(shot, quick, samples, resolution)
        shared = shot.before_from if shot.before_from in results and settings[shot.before_from] == s else None
        results[shot.name] = photograph(shot.scene_path(out), out / shot.name, force, s.samples, s.resolution,
                                        pngs=shot.pngs, method=shot.method,
                                        before_from=None if shared is None else results[shared].folder)
        settings[shot.name] = s
        seconds[shot.name] = time.perf_counter() - start
        scene = results[shot.name].analysis.scene
        progress(Step(k, total, shot.what, f"{shot.name} {s.text(scene)}", seconds[shot.name]))
    return Run(out, quick, results, settings, seconds)
