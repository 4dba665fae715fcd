"""scripts/compare_outputs.py without running prismlab: two output folders compared file by file, timings set
aside, and a deliberate change declared by name (``--expect-change GLOB=REASON``) rather than tolerated."""
from __future__ import annotations

import argparse
import importlib.util
import json

import pytest

from conftest import ROOT

spec = importlib.util.spec_from_file_location("compare_outputs", ROOT / "scripts" / "compare_outputs.py")
compare_outputs = importlib.util.module_from_spec(spec)
spec.loader.exec_module(compare_outputs)


def _sides(tmp_path, files_old: dict, files_new: dict):
    sides = []
    for name, files in (("old", files_old), ("new", files_new)):
        side = compare_outputs.Side(name, tmp_path / f"tree-{name}", tmp_path / f"out-{name}")
        for rel, text in files.items():
            (side.out / rel).parent.mkdir(parents=True, exist_ok=True)
            (side.out / rel).write_text(text)
        sides.append(side)
    return sides


def test_timings_are_set_aside_and_real_differences_found(tmp_path):
    old, new = _sides(tmp_path, {
        "render/fig6/summary.json": json.dumps({"rms_px": 0.0018, "seconds": {"measurement": 1.5}}),
        "report/report.md": "Made:** 2026-12-17 09:00 UTC\n12.0 s wall, 11.0 CPU s (load average 1.2)\nTable 3\n"
                            "| `fig6` | Fig. 6 | 2000 x 2000, 256 | centroid | 3 |\n",
        "logs/truth-fig6-md.stdout": "I-3 1.0\n",
        "logs/old-only.status": "0\n",
    }, {
        "render/fig6/summary.json": json.dumps({"rms_px": 0.0018, "seconds": {"measurement": 9.0}}),
        "report/report.md": "Made:** 2026-12-18 10:00 UTC\n99.0 s wall, 98.0 CPU s (load average 7.5)\nTable 3\n"
                            "| `fig6` | Fig. 6 | 2000 x 2000, 256 | centroid | 4 |\n",
        "logs/truth-fig6-md.stdout": "I-3 1.5\n",
    })
    count, problems = compare_outputs.compare(old, new)
    assert count == 3
    assert problems == [("logs/old-only.status", "only in old"),
                        ("logs/truth-fig6-md.stdout", "line 1: 'I-3 1.0' != 'I-3 1.5'")]


def test_a_declared_change_is_listed_with_its_reason_and_an_unused_declaration_named():
    problems = [("report/report.md", "line 40: ..."), ("report/table3.csv", "line 2: ..."),
                ("render/fig6/summary.json", "JSON differs")]
    declared, unexpected, unused = compare_outputs.sort_out(
        problems, [("report/table3.*", "Table 3's Δ signed"), ("render/*/scene.json", "a new key")])
    assert declared == [("report/table3.csv", "line 2: ...", "Table 3's Δ signed")]
    assert unexpected == [("report/report.md", "line 40: ..."), ("render/fig6/summary.json", "JSON differs")]
    assert unused == ["render/*/scene.json"]
    assert compare_outputs.sort_out(problems, [("*", "everything")])[1] == []


@pytest.mark.parametrize("text", ["report.md", "=why", "report.md=", " = "])
def test_an_expectation_needs_a_glob_and_a_reason(text):
    with pytest.raises(argparse.ArgumentTypeError, match="expected GLOB=REASON"):
        compare_outputs.expectation(text)
    assert compare_outputs.expectation("logs/report-* = the progress lines name the lens") == \
        ("logs/report-*", "the progress lines name the lens")
