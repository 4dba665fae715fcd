"""``prismlab analyze`` warns about a poor measurement (``analysis.quality``): missing or unmatched
targets, an RMS error above 0.02 px, no displacement through a prism; exit 0, or 2 with ``--strict``.

Synthetic folders (exact-area discs) of scenes/fig6.toml at 600 x 600 px.
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from prismlab import cli
from prismlab.analysis import synthetic
from prismlab.analysis.measure import analyze_folder
from prismlab.analysis.quality import measurement_warnings
from prismlab.optics import trace
from prismlab.scene.presets import preset_path
from prismlab.scene import reader


@pytest.fixture(scope="module")
def fig6_600():
    data = reader.load(preset_path("fig6")).to_dict()
    data["camera"]["resolution_px"] = [600, 600]
    scene = reader.from_dict(data, source="fig6-600")
    return scene, trace.truth(scene)


def _folder(path: Path, fig6_600, before=None, after=None) -> Path:
    scene, truth = fig6_600
    return synthetic.write_render_folder(
        path, scene, before if before is not None else [t.centroid_before for t in truth],
        after if after is not None else [t.centroid_after for t in truth], scene_file="fig6-600.toml")


def _analyze(folder: Path, capsys, *options: str) -> tuple[int, list[str]]:
    # the figures (seconds each) are drawn from the analysis, after the warnings: not drawn here
    status = cli.main(["analyze", str(folder), "--no-figures", *options])
    err = capsys.readouterr().err
    return status, [line for line in err.splitlines() if line.startswith("warning: ")]


def test_a_sound_measurement_has_no_warnings(tmp_path, fig6_600, capsys):
    folder = _folder(tmp_path, fig6_600)
    assert _analyze(folder, capsys, "--strict") == (0, [])
    assert json.loads((folder / "summary.json").read_text())["warnings"] == []


def test_missing_and_unmatched_targets_are_named(tmp_path, fig6_600, capsys):
    scene, truth = fig6_600
    after = [t.centroid_after for t in truth if t.target.label not in ("I-5", "II-7")] + [(40.0, 560.0)]
    folder = _folder(tmp_path, fig6_600, after=after)
    status, warnings = _analyze(folder, capsys)
    assert status == 0
    assert warnings == ["warning: after: 2 of 49 targets not matched: I-5, II-7",
                        "warning: after: 1 blob matched no target"]
    assert json.loads((folder / "summary.json").read_text())["warnings"] == [w[len("warning: "):] for w in warnings]
    status, strict = _analyze(folder, capsys, "--strict")
    assert status == 2 and strict == warnings


def test_an_error_above_0_02_px_rms_is_named(tmp_path, fig6_600, capsys):
    scene, truth = fig6_600
    after = [(x + 0.03, y - 0.02) for x, y in (t.centroid_after for t in truth)]  # 0.036 px off the truth
    status, warnings = _analyze(_folder(tmp_path, fig6_600, after=after), capsys)
    assert status == 0 and len(warnings) == 1
    assert warnings[0].startswith("warning: after: RMS error against the centroid truth 0.036")
    assert warnings[0].endswith(")") and "exceeds 0.02 px (worst 0.0" in warnings[0]
    assert _analyze(tmp_path, capsys, "--threshold", "0.05") == (0, [])


def test_no_displacement_although_the_scene_has_a_prism(tmp_path, fig6_600, capsys):
    scene, truth = fig6_600
    before = [t.centroid_before for t in truth]
    folder = _folder(tmp_path, fig6_600, after=before)  # the after file holds the before exposure
    analysis = analyze_folder(folder)
    lines = measurement_warnings(analysis)
    assert any(w.startswith("after: no displacement although the scene has a prism: the images moved 0.000 px")
               for w in lines), lines
    status, warnings = _analyze(folder, capsys, "--strict")
    assert status == 2 and "warning: " + next(w for w in lines if "no displacement" in w) in warnings


def test_the_analysis_returns_warnings_and_prints_nothing_itself(tmp_path, fig6_600, capsys):
    from prismlab.report.analysis_report import analyze_results, summary_lines

    scene, truth = fig6_600
    after = [t.centroid_after for t in truth if t.target.label != "IV-3"]
    result = analyze_results(_folder(tmp_path, fig6_600, after=after), strict=True, figures_png=False)
    assert result.warnings == ("after: 1 of 49 targets not matched: IV-3",)
    lines = summary_lines(result)
    assert lines[0].startswith(f"analyzed {result.folder} (centroid) in ") and lines[0].endswith(
        "49/49 targets found, 48 matched")
    assert lines[-1] == f"summary: {result.folder / 'summary.json'}"
    assert capsys.readouterr() == ("", "")
