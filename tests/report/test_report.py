"""``prismlab report --quick``: one run at small settings writes report.md and a self-contained report.html whose
tables carry the model's and the paper's numbers, fig1-fig9 PNGs, the aerial half's CSVs with the issue's columns,
and photographs with every target matched."""
from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import pytest

from prismlab import cli
from prismlab.report import paper_values
from prismlab.report import model_tables as mt
from prismlab.report import paper

pytestmark = pytest.mark.blender

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("report")
    assert cli.main(["report", "--out", str(out), "--force", "--quick"]) == 0
    return out / "report.md"


def _tables(text: str) -> dict[str, list[dict[str, str]]]:
    """Markdown tables of report.md keyed by the bold title line above them (or the first header cell)."""
    tables: dict[str, list[dict[str, str]]] = {}
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        if lines[i].startswith("|") and i + 1 < len(lines) and re.fullmatch(r"\|(-*:?\|)+", lines[i + 1]):
            header = [c.strip() for c in lines[i].strip("|").split("|")]
            title = next((lines[k] for k in (i - 2, i - 1) if k >= 0 and lines[k].startswith("**")), header[0])
            rows = []
            i += 2
            while i < len(lines) and lines[i].startswith("|"):
                cells = [c.strip() for c in lines[i].strip("|").split("|")]
                assert len(cells) == len(header), lines[i]
                rows.append(dict(zip(header, cells)))
                i += 1
            tables[title] = rows
        else:
            i += 1
    return tables


def _table(tables, prefix: str) -> list[dict[str, str]]:
    found = [rows for title, rows in tables.items() if title.lstrip("*").startswith(prefix)]
    assert len(found) == 1, (prefix, list(tables))
    return found[0]


def _by(rows, key: str) -> dict[str, dict[str, str]]:
    return {r[key]: r for r in rows}


def test_model_tables_carry_the_model_numbers(report):
    tables = _tables(report.read_text(encoding="utf-8"))
    t4 = _by(_table(tables, "Table 4:"), "beta_deg")
    assert t4["30.0"]["D_r_mm"] == "0.045" and t4["30.0"]["D_t_over_f_tan_eps0"] == "0.26"
    assert float(t4["45.0"]["D_t_exact_mm"]) == pytest.approx(0.048541, abs=1e-6)
    expected6 = mt.table6().to_markdown().splitlines()
    assert len(_table(tables, "Table 6")) == len(mt.TABLE6_EPS0_ARCMIN) and expected6[4] in report.read_text()
    t7 = _by(_table(tables, "Table 7"), "D_t_mm")
    assert [t7["0.015"][c] for c in ("f_tan_eps0_30deg_mm", "f_tan_eps0_37_5deg_mm", "f_tan_eps0_45deg_mm")] \
        == ["0.058", "0.033", "0.020"]


def test_table3_by_the_exact_trace_beside_the_paper(report):
    rows = _by(_table(_tables(report.read_text(encoding="utf-8")), "Table 3:"), "beta_deg")
    assert list(rows) == [str(b) for b in range(0, 50, 5)]
    assert float(rows["45"]["eps_t_over_eps0"]) == pytest.approx(1.2310, abs=1e-4)
    for beta, printed in paper_values.TABLE3.items():
        assert tuple(float(rows[str(beta)][c]) for c in ("eps_t_over_eps0_paper", "eps_r_over_eps0_paper",
                                                         "eps_r_over_eps_t_paper", "sec_beta_paper")) == printed[1:5]
    assert rows["25"]["sec_beta_paper"] == "1.0134"  # the misprint the notes name, shown beside sec_beta
    for beta, r in rows.items():
        assert float(r["sec_beta"]) == pytest.approx(1 / math.cos(math.radians(float(beta))), abs=1e-4)
        # Sec. 4.1: eps_r/eps_t departs from sec beta by no more than 0.2 %
        assert abs(float(r["Delta"])) <= paper_values.EQ8_MAX_DEPARTURE * float(r["sec_beta"])
        assert abs(float(r["eps_t_over_eps0"]) - float(r["eps_t_over_eps0_paper"])) <= 0.0035


def test_table5_is_the_papers_census(report):
    rows = _table(_tables(report.read_text(encoding="utf-8")), "Table 5 (the paper's data)")
    total = rows[-1]
    assert total["f_tan_eps0_range_mm"] == "total"
    assert (total["cameras_f130mm"], total["cameras_f150mm"], total["cameras_f210mm"]) == ("8", "87", "18")
    assert sum(int(total[c]) for c in ("cameras_f130mm", "cameras_f150mm", "cameras_f210mm")) == 113


FIGURES = {f"fig{k}.png" for k in range(1, 10)}
LINKS = FIGURES | {"fig6/double_exposure.png", "fig9/double_exposure.png"}


def test_every_linked_png_exists(report):
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report.read_text(encoding="utf-8"))
    assert set(links) == LINKS
    for link in links:
        assert (report.parent / link).read_bytes()[:8] == PNG_MAGIC


def test_sections(report):
    headings = [line for line in report.read_text(encoding="utf-8").splitlines() if line.startswith("## ")]
    for prefix in ("## Sec. 2 photographed", "## The model", "## The photographs", "## Table 3 and Fig. 8 photographed",
                   "## Table 3 by the exact trace", "## Table 5", "## Sec. 4.3", "## Sec. 3"):
        assert sum(h.startswith(prefix) for h in headings) == 1, (prefix, headings)


def test_html_is_self_contained(report):
    page = (report.parent / "report.html").read_text(encoding="utf-8")
    sources = re.findall(r'src="([^"]*)"', page)
    assert len(sources) == len(LINKS) and all(src.startswith("data:image/png;base64,") for src in sources)
    assert "href=" not in page and page.count("<table>") == report.read_text(encoding="utf-8").count("\n|---")
    assert "<h2>Sec. 2 photographed" in page and "Table 4 measured" in page


CSV_COLUMNS = {
    "table3.csv": ("beta_deg", "eps_t_over_eps0_measured", "eps_r_over_eps0_measured", "eps_r_over_eps_t_measured",
                   "eps_t_over_eps0_exact", "eps_r_over_eps0_exact", "eps_r_over_eps_t_exact", "sec_beta"),
    "table4.csv": ("beta_deg", "D_r_measured_mm", "D_t_measured_mm", "D_r_exact_mm", "D_t_exact_mm",
                   "D_r_washer_mm", "D_t_washer_mm", "D_r_paper_mm", "D_t_paper_mm"),
    "compensation.csv": ("curve", "beta_deg", "D_measured_mm", "D_exact_mm", "D_washer_mm"),
    "tipping.csv": ("beta_deg", "D_T1_measured_mm", "D_T2_measured_mm", "D_T1_exact_mm", "D_T2_exact_mm",
                    "D_T1_washer_mm", "D_T2_washer_mm"),
}


def _csv(report, name: str) -> list[dict[str, str]]:
    with open(report.parent / name, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0])[:len(CSV_COLUMNS[name])] == CSV_COLUMNS[name]
    return rows


def test_aerial_csvs(report):
    t4 = {float(r["beta_deg"]): r for r in _csv(report, "table4.csv")}
    assert sorted(t4) == list(mt.TABLE4_BETAS_DEG)
    assert float(t4[45.0]["D_r_paper_mm"]) == paper_values.TABLE4[45.0][0] and float(t4[45.0]["D_t_washer_mm"]) == pytest.approx(0.04854, abs=1e-5)
    for r in t4.values():
        # quick renders (0.2 mm pixels, 16 samples): tens of um at worst, the sign and size right
        assert float(r["D_r_measured_mm"]) == pytest.approx(float(r["D_r_exact_mm"]), abs=0.03)
        assert float(r["D_t_measured_mm"]) == pytest.approx(float(r["D_t_exact_mm"]), abs=0.03)
        assert float(r["D_r_exact_mm"]) == pytest.approx(float(r["D_r_washer_mm"]), abs=5e-5)
    comp = _csv(report, "compensation.csv")
    assert sorted({int(r["curve"]) for r in comp}) == [1, 2, 3, 4, 5] and len(comp) == 5 * 12
    for r in comp:
        # Washer's first-order Eqs. (1)-(5) added together: within 0.9 um of the exact trace on curve 5
        assert float(r["D_exact_mm"]) == pytest.approx(float(r["D_washer_mm"]), abs=1e-3)
        assert float(r["D_measured_mm"]) == pytest.approx(float(r["D_exact_mm"]), abs=0.03)
    tip = _csv(report, "tipping.csv")
    assert len(tip) == 6
    for r in tip:
        assert float(r["D_T1_exact_mm"]) < 0 < float(r["D_T2_exact_mm"])
        assert float(r["D_T1_measured_mm"]) == pytest.approx(float(r["D_T1_exact_mm"]), abs=0.03)
    t3 = {float(r["beta_deg"]): r for r in _csv(report, "table3.csv")}
    assert sorted(t3) == [float(b) for b in range(0, 50, 5)]
    for r in t3.values():
        assert float(r["eps_r_over_eps_t_measured"]) == pytest.approx(float(r["eps_r_over_eps_t_exact"]), rel=0.01)
    assert (report.parent / "scenes" / "curve5.toml").is_file() and (report.parent / "curve5" / "summary.json").is_file()


def test_photographs_every_target_matched(report):
    text = report.read_text(encoding="utf-8")
    rows = _by(_table(_tables(text), "Measured against the exact truth"), "scene")
    assert set(rows) == {"fig6", "fig9"}
    for r in rows.values():
        assert int(r["targets"]) > 30 and r["found before"] == r["targets"] == r["matched after"]
        # 8 samples at 800 px: a few hundredths of a pixel, far under a tenth
        assert float(r["RMS before px"]) < 0.1 and float(r["RMS after px"]) < 0.1
        assert float(r["f tan eps_0 measured"]) == pytest.approx(float(r["f tan eps_0 exact"]), abs=0.3)
    t1 = _by(_table(_tables(text), "Table 1"), "target")
    assert t1["III-15"]["D_r_paper_mm"] == "-7.1" and float(t1["IV-15"]["D_r_mm"]) == pytest.approx(7.1, abs=0.5)
    assert (report.parent / "fig6" / "before.exr").is_file() and (report.parent / "fig9" / "summary.json").is_file()
    assert (report.parent / "fig7.png").read_bytes() == (report.parent / "fig6" / "distortion.png").read_bytes()
    counts = _by(_table(_tables(text), "Sec. 4.3 computed: Table 5's cameras"), "paper")
    assert counts["68 of 87"]["cameras_within"] == "68" and counts["10 of 18"]["cameras_within"] == "10"
    assert counts["80 of 87 (7 outside)"]["cameras_outside"] == "7"
    eqs = _by(_table(_tables(text), "Eqs. (14) and (15)"), "target")
    # Eq. (14) holds for the exact images to 0.01 mm at hole 18 (first order); measured within 0.1 mm at quick settings
    assert abs(float(eqs["18"]["eq14_residual_exact_mm"])) < 0.01
    assert float(eqs["18"]["D_t0_measured_mm"]) == pytest.approx(float(eqs["18"]["D_t0_exact_mm"]), abs=0.1)


@pytest.mark.parametrize("argv", [["--samples", "0"], ["--resolution", "800"], ["--resolution", "0", "800"],
                                  ["--samples", "x"], ["--bogus"]])
def test_bad_arguments_exit_2(argv, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["report", "--out", str(tmp_path / "r"), *argv])
    assert exc.value.code == 2
    assert not (tmp_path / "r").exists()


def test_non_empty_out_refused(tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("x")
    assert cli.main(["report", "--out", str(tmp_path)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]


def test_cli_model_table3(capsys):
    assert cli.main(["model", "table3", "--format", "csv"]) == 0
    header = capsys.readouterr().out.splitlines()[0].split(",")
    assert header[:7] == ["beta_deg", "eps_t_arcmin", "eps_t_over_eps0", "eps_r_over_eps0", "eps_r_over_eps_t",
                          "sec_beta", "Delta"]


def test_fig4_central_images_model_vs_exact():
    """Fig. 4's bars: curve 1 is the reference; f eps_T of curves 2-5 (0.065 ... 0.162 mm), the exact trace
    within 1 um."""
    _, bars = mt.fig4_with_central_images()
    assert [name for name, _, _ in bars] == list(mt.FIG4_CURVES)
    assert bars[0][1] == 0.0 and bars[0][2] == pytest.approx(0.0, abs=1e-12)
    assert bars[1][1] == pytest.approx(0.0654, abs=1e-4) and bars[4][1] == pytest.approx(0.162, abs=1e-3)
    for _, model, exact in bars:
        assert exact == pytest.approx(model, abs=1e-3)


def test_model_figure_pngs_are_drawn(report):
    for name in ("fig1.png", "fig2.png", "fig3.png", "fig4.png", "fig8.png"):
        data = (report.parent / name).read_bytes()
        width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
        assert data[12:16] == b"IHDR" and width >= 900 and height >= 600


def test_error_line_without_f_tan_eps0():
    """summary.json has f tan eps_0 null when no pair of targets gave it: the row says n/a instead of failing."""
    data = {"targets": {"in_layout": 49, "found_before": 49, "matched_after": 49},
            "error_vs_centroid_truth_px": {e: {"rms_px": 0.01, "worst_px": 0.02} for e in ("before", "after")},
            "f_tan_eps0_mm": {"mean": None, "exact_trace_mean": 0.0432}}
    assert paper._error_line("fig6", data).endswith("| 0.0100 | 0.0200 | n/a | 0.043 |")
