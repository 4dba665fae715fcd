"""The aerial-camera photographs of ``prismlab report``: the collimator-bank scenes rendered with region
rendering and measured from the pixels alone (``photos.photograph``) — ``aerial_150mm`` (Table 4, Figs. 1-2,
curve 1 of Fig. 4, D_P of Fig. 3), the same camera tipped toward IV by the eps_T of Fig. 4's curves 2-5 (scene
files written into ``DIR/scenes/``), ``tipping`` and ``bench``; ``aerial`` makes their tables."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ..outputs.atomic import write_text
from ..scene import model, reader
from ..scene.presets import PRESETS_DIR
from . import model_tables as mt
from .analysis_report import AnalysisResult
from .photos import photograph

AERIAL_SCENE = PRESETS_DIR / "aerial_150mm.toml"
TIPPING_SCENE = PRESETS_DIR / "tipping.toml"
BENCH_SCENE = PRESETS_DIR / "bench.toml"


@dataclass(frozen=True)
class Settings:
    """Pixels and samples of one render (the sensor keeps its width)."""

    resolution: tuple[int, int]
    samples: int


# Table 4's 1-160 um effects to +-0.3 um: 0.05 mm pixels (4800 px over 240 mm), 512 samples (at 2400 px and 256
# samples the centroider is off by up to 0.01 px, 1 um: tipping.toml gave f eps_T 0.67 um off).  The bench's ratios
# need 0.05 %: 0.1 mm pixels and 64 samples give 0.012 %.
SETTINGS = {"aerial": Settings((4800, 4800), 512), "tipping": Settings((4800, 4800), 512),
            "bench": Settings((3200, 3200), 64)}
QUICK_SETTINGS = {"aerial": Settings((1200, 1200), 16), "tipping": Settings((1200, 1200), 16),
                  "bench": Settings((1600, 1600), 16)}

# The measurement of every collimator image: the least-squares fit of its exact pixel coverage, which has no
# centroid bias (docs/analysis.md: 0.0008 against 0.0012 px RMS on aerial_150mm at 4800 px, 512 samples).
METHOD = "fit"

@dataclass(frozen=True)
class AerialPhotos:
    """The measured renders: curves[0] is aerial_150mm (curve 1, Table 4), curves[1:] the tipped cameras."""

    curves: tuple[AnalysisResult, ...]
    tipping: AnalysisResult
    bench: AnalysisResult
    settings: dict[str, Settings]


def curve_scene(curve: int) -> model.Scene:
    """aerial_150mm with the camera tipped toward IV (the apex side) by the eps_T of Fig. 4's curve 2-5."""
    base = reader.load(AERIAL_SCENE)
    data = base.to_dict()
    eps_T = mt.fig4_eps_T()[curve - 1]
    data["title"] = (f"Washer 1957, Fig. 4 curve {curve}: aerial_150mm with the camera tipped toward IV, "
                     f"f eps_T = {mt.F_MM * eps_T:.4f} mm")
    data["camera"]["tip_deg"] = math.degrees(eps_T)
    data["camera"]["tip_azimuth_deg"] = mt.TOWARD_APEX_AZIMUTH_DEG
    return reader.from_dict(data, f"curve{curve}.toml")


def photograph_all(out: Path, force: bool, quick: bool) -> AerialPhotos:
    """Render and measure every aerial scene into ``out`` (curve scene files into ``out/scenes/``)."""
    settings = QUICK_SETTINGS if quick else SETTINGS

    def shoot(scene_path: Path, name: str, kind: str) -> AnalysisResult:
        s = settings[kind]
        return photograph(scene_path, out / name, force, s.samples, s.resolution, pngs=False, method=METHOD)

    curves = [shoot(AERIAL_SCENE, "aerial_150mm", "aerial")]
    for k in range(2, 6):
        path = out / "scenes" / f"curve{k}.toml"
        write_text(path, reader.dumps_toml(curve_scene(k)))
        curves.append(shoot(path, f"curve{k}", "aerial"))
    return AerialPhotos(tuple(curves), shoot(TIPPING_SCENE, "tipping", "tipping"),
                        shoot(BENCH_SCENE, "bench", "bench"), settings)
