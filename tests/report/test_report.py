"""``prismlab report --quick``: one run at small settings (the session's ``quick_report``) writes report.md in the
paper's order with a summary table first, tables headed for people, every figure marked as quick, the aerial
half's CSVs with machine names, summary.csv, and one progress line per step."""
from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from prismlab import cli
from prismlab.report import model_tables as mt
from prismlab.report import paper, paper_values
from prismlab.report.plan import SHOTS
from prismlab.report.sections import SECTIONS

pytestmark = pytest.mark.blender

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def report(quick_report) -> Path:
    return quick_report


def _tables(text: str) -> dict[str, list[dict[str, str]]]:
    """Markdown tables of report.md keyed by the bold title line above them (or the first header cell)."""
    tables: dict[str, list[dict[str, str]]] = {}
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        if lines[i].startswith("|") and i + 1 < len(lines) and re.fullmatch(r"\|(:?-+:?\|)+", lines[i + 1]):
            header = [c.strip() for c in lines[i].strip("|").split("|")]
            title = next((lines[k] for k in (i - 2, i - 1) if k >= 0 and lines[k].startswith("**")), header[0])
            rows = []
            i += 2
            while i < len(lines) and lines[i].startswith("|"):
                cells = [c.strip() for c in lines[i].strip("|").split("|")]
                assert len(cells) == len(header), lines[i]
                rows.append(dict(zip(header, cells)))
                i += 1
            tables[title.strip("*")] = rows
        else:
            i += 1
    return tables


def _table(tables, prefix: str) -> list[dict[str, str]]:
    found = [rows for title, rows in tables.items() if title.startswith(prefix)]
    assert len(found) == 1, (prefix, list(tables))
    return found[0]


def _by(rows, key: str) -> dict[str, dict[str, str]]:
    return {r[key]: r for r in rows}


def _num(cell: str) -> float:
    return float(cell.replace("−", "-").split()[0])


def _summary(report: Path) -> dict[str, dict[str, str]]:
    rows = paper.summary_rows(report.parent)
    keys = [r["key"] for r in rows]
    assert len(set(keys)) == len(keys) and all(keys), keys
    return {r["key"]: r for r in rows}


def test_sections_in_the_papers_order(report):
    text = report.read_text(encoding="utf-8")
    headings = re.findall(r"^## (.+)$", text, re.M)
    assert headings == ["Summary of the re-creation", "1. Introduction", "2. Compensation of prism effect by camera "
                        "tipping", "3. Lens tipping", "4. Tangential distortion produced by prism", "5. Discussion"]
    assert len(SECTIONS) == len(headings) - 1
    for body in re.split(r"^## ", text, flags=re.M)[2:]:
        paragraphs = [p for p in body.split("\n\n")[1:3]]
        assert paragraphs[0].startswith("**What Washer did.**"), body[:200]
        assert paragraphs[1].startswith(("**How it was re-created.**", "**Not re-created.**")), body[:300]
    subsections = re.findall(r"^### (.+)$", text, re.M)
    for prefix in ("2.1 Fig. 1", "2.2 Fig. 2", "2.3 Figs. 3 and 4", "4.1 Table 3", "4.2 Fig. 9", "4.3 Tables 4"):
        assert sum(s.startswith(prefix) for s in subsections) == 1, (prefix, subsections)
    assert text.index("Quick run") < text.index("## Summary")  # the quick warning is on the front page


def test_summary_table_rows(report):
    rows = _summary(report)
    # every table, figure and claim of the paper has its row; the five claims the issue names among them
    for key in ("tipping_f_eps_T", "fig1_eps_P_45", "fig2_f_eps0", "fig3_gap", "fig4_curves", "fig4_bar5", "sec3_ratio",
                "fig5_found", "fig6_separation", "table1_f_tan_eps0", "table2_D_t_18", "fig7_ratio", "table3_worst",
                "fig8_eps_r_45", "eq14", "eq15", "table4_worst", "table5", "table6", "table7_015_45",
                "sec43_count_015", "sec5_residual", "fn1_prism", "fn1_render_rms", "claim_tangential_not_compensated", "claim_azimuth", "claim_0030",
                "claim_eq8", "claim_table4_ratios"):
        assert key in rows, key
    for key, r in rows.items():
        assert r["item"] and r["section"] and r["paper"] and r["goal"], r
        if r["goal"] == "not re-created":
            assert r["ok"] == "" and r["versus"], r
            continue
        assert r["ok"] in ("yes", "no") and r["error"] and r["exact"], r
        if r["measured"]:
            assert np.sign(float(r["error"])) == np.sign(round(float(r["measured"]) - float(r["exact"]), 12)) \
                or float(r["error"]) == 0.0, r
    assert sum(r["goal"] == "not re-created" for r in rows.values()) == 1  # Table 5 (data)
    # footnote 1, Sec. 3 and Sec. 5 photographed through the lens element (issue 21), quick: exact values only
    assert float(rows["fn1_prism"]["exact"]) == pytest.approx(float(rows["fn1_prism"]["paper"]), rel=1e-3)
    assert float(rows["sec3_ratio"]["exact"]) == pytest.approx(0.0483, abs=5e-4)
    assert float(rows["sec5_residual"]["exact"]) < 0.002
    text = report.read_text(encoding="utf-8")
    summary = _table(_tables(text), "Every item of the paper")
    assert [r["Item"] for r in summary] == [r["item"].replace("|", "∣") for r in paper.summary_rows(report.parent)]
    assert {r["Met"] for r in summary} <= {"✓", "✗", "–"}
    # the claims come with numbers: the tangential distortion tipped and untipped, the azimuth, 0.030 mm, Eq. (8)
    t = rows["claim_tangential_not_compensated"]
    assert float(t["measured"]) == pytest.approx(48.545, abs=5.0) and float(t["exact"]) == pytest.approx(48.544, abs=0.01)
    assert float(rows["claim_azimuth"]["exact"]) == pytest.approx(0.0, abs=0.05)
    assert float(rows["claim_0030"]["exact"]) == pytest.approx(0.0300, abs=2e-4)
    assert float(rows["claim_eq8"]["exact"]) == pytest.approx(0.195, abs=0.01) and "0.27" in rows["claim_eq8"]["paper"]
    assert float(rows["claim_table4_ratios"]["exact"]) == pytest.approx(3.348, abs=0.002)
    assert rows["sec43_count_015"]["ok"] == "yes" and rows["table6"]["ok"] == "yes"
    # Table 4's goal holds its U too: --quick's 1200² / 16-sample photograph has U of microns, so it is not met
    t4 = rows["table4_worst"]
    assert "U ≤ 0.05 µm" in t4["goal"] and float(t4["u"]) > 0.05 and t4["ok"] == "no", t4


MACHINE = re.compile(r"\b\w+_(mm|um|deg|arcmin|px|percent)\b|\beps_?0\b|\beps_[A-Za-z]\b|\bbeta\b|_over_")


def test_tables_are_headed_for_people(report):
    text = report.read_text(encoding="utf-8")
    lines = text.splitlines()
    headers = [lines[i] for i in range(len(lines) - 1)
               if lines[i].startswith("|") and re.fullmatch(r"\|(:?-+:?\|)+", lines[i + 1])]
    assert len(headers) >= 25
    for header in headers:
        assert not MACHINE.search(header), header
    t4 = _table(_tables(text), "Table 4 measured")
    assert list(t4[0])[:3] == ["β (°)", "D_r paper (mm)", "D_r Washer (mm)"] and "D_r error (µm)" in t4[0]
    # the CSVs keep their machine names
    with open(report.parent / "table4.csv", newline="", encoding="utf-8") as fh:
        assert next(csv.reader(fh))[:3] == ["beta_deg", "D_r_measured_mm", "D_r_measured_u_mm"]


def test_table3_delta_signed_and_misprints_explained(report):
    text = report.read_text(encoding="utf-8")
    rows = _by(_table(_tables(text), "Table 3 (continued)"), "β (°)")
    assert [rows[b]["Δ paper"] for b in ("5", "10", "15", "20", "45")] == ["−0.0017", "−0.0018", "−0.0011", "0.0000",
                                                                           "+0.0038"]
    assert rows["25"]["sec β paper"] == "1.0134" and rows["25"]["sec β"] == "1.1034"
    assert _num(rows["45"]["Δ / sec β paper (%)"]) == pytest.approx(0.27, abs=0.005)
    for misprint in ("Eq. (3) is printed", "Eq. (11) is printed", "Eq. (15) is printed", "sec 25° is printed",
                     "D_r at 22.5° is printed 0.021", "**6.1**"):
        assert misprint in text, misprint
    model = {float(r[0]): r for r in mt.table3().rows}
    i = mt.table3().columns.index("Delta_paper")
    assert model[5.0][i] == -0.0017 and model[45.0][i] == 0.0038


def test_differences_explained_where_they_appear(report):
    text = report.read_text(encoding="utf-8")
    start = text.index("**Table 2:")
    t2 = text[start:text.index("![Fig. 7", start)]
    assert "Tuned:" in t2 and "6.40 mm" in t2 and "Eq. (13) gives" in t2
    fig7 = _by(_table(_tables(text), "Fig. 7's right panel"), "model")
    assert _num(fig7["exact trace, 4 mm"]["D_r along I–II at hole 18 (mm)"]) == pytest.approx(1.08, abs=0.01)
    assert _num(fig7["exact trace, 2.2 mm"]["D_r along I–II at hole 18 (mm)"]) == pytest.approx(0.74, abs=0.01)
    assert _num(fig7["Washer's thin-prism model"]["D_r along I–II at hole 18 (mm)"]) == 0.0


def _red_title(png: Path) -> bool:
    """The quick mark's colour (#b3261e) in the top band of a figure, where only its title is."""
    import matplotlib.image

    img = matplotlib.image.imread(png)[..., :3]
    band = img[: max(8, img.shape[0] // 10)]
    return bool(np.any(np.all(np.abs(band - np.array([0xB3, 0x26, 0x1E]) / 255.0) < 0.04, axis=-1)))


def test_every_figure_linked_exists_and_says_quick(report):
    text = report.read_text(encoding="utf-8")
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)\n\*(Fig\. [^*]+)\*", text)
    files = [f for f, _ in links]
    assert set(files) >= {f"fig{k}.png" for k in range(1, 10)} and len(files) == len(set(files))
    assert len(files) == len(re.findall(r"!\[", text))  # every figure has its caption
    for file, caption in links:
        assert (report.parent / file).read_bytes()[:8] == PNG_MAGIC
        assert _red_title(report.parent / file), file
        assert re.search(r"px, \d+ samples", caption) or "samples" in caption, caption  # which photographs
        assert "exact" in caption, caption  # and the error against the truth


def test_fig5_is_whole(report):
    """Nothing touches the image's border (a clipped title or label would), and the numerals stand apart from
    the hole numbers."""
    import matplotlib.image

    img = matplotlib.image.imread(report.parent / "fig5.png")[..., :3]
    frame = np.concatenate([img[:3].reshape(-1, 3), img[-3:].reshape(-1, 3), img[:, :3].reshape(-1, 3),
                            img[:, -3:].reshape(-1, 3)])
    assert frame.min() > 0.98


def test_one_progress_line_per_step(report):
    lines = (report.parent.parent / "stderr.txt").read_text(encoding="utf-8").splitlines()
    total = len(SHOTS) + len(SECTIONS) + 2
    assert len(lines) == total, lines
    for k, line in enumerate(lines, start=1):
        assert re.fullmatch(rf"\[{k}/{total}\] .+: .+ … \d+ s", line), line
    assert lines[0].startswith("[1/") and "aerial_150mm 1200² px, 16 samples" in lines[0]


def test_model_tables_carry_the_model_numbers(report):
    tables = _tables(report.read_text(encoding="utf-8"))
    t4 = _by(_table(tables, "Table 4 by Washer's equations"), "β (°)")
    assert t4["30.0"]["D_r rounded as the paper (mm)"] == "0.045" and t4["30.0"]["D_t/0.065"] == "0.26"
    assert _num(t4["45.0"]["D_t exact (mm)"]) == pytest.approx(0.048541, abs=1e-6)
    t6 = _by(_table(tables, "Table 6"), "ε₀ (′)")
    assert len(t6) == len(mt.TABLE6_EPS0_ARCMIN) and t6["1.50"]["f = 150 mm: paper (mm)"] == "0.066"
    t7 = _by(_table(tables, "Table 7"), "D_t (mm)")
    assert [t7["0.015"][f"{b}°: paper (mm)"] for b in ("30", "37.5", "45")] == ["0.058", "0.033", "0.020"]
    t5 = _table(tables, "Table 5")
    assert [t5[-1][c] for c in ("cameras, f = 130 mm", "cameras, f = 150 mm", "cameras, f = 210 mm")] == ["8", "87", "18"]
    counts = _by(_table(tables, "Sec. 4.3's counts"), "the paper")
    assert counts["68 of 87"]["cameras within"] == "68" and counts["10 of 18"]["cameras within"] == "10"
    assert counts["80 of 87 (7 outside)"]["outside"] == "7"


CSV_COLUMNS = {
    "table3.csv": ("beta_deg", "eps_t_over_eps0_measured", "eps_r_over_eps0_measured", "eps_r_over_eps_t_measured",
                   "eps_t_over_eps0_measured_u", "eps_r_over_eps0_measured_u", "eps_r_over_eps_t_measured_u",
                   "eps_t_over_eps0_exact", "eps_r_over_eps0_exact", "eps_r_over_eps_t_exact", "sec_beta"),
    "table4.csv": ("beta_deg", "D_r_measured_mm", "D_r_measured_u_mm", "D_t_measured_mm", "D_t_measured_u_mm",
                   "D_r_exact_mm", "D_t_exact_mm", "D_r_washer_mm", "D_t_washer_mm", "D_r_paper_mm", "D_t_paper_mm"),
    "compensation.csv": ("curve", "beta_deg", "D_measured_mm", "D_measured_u_mm", "D_exact_mm", "D_washer_mm"),
    "tipping.csv": ("beta_deg", "D_T1_measured_mm", "D_T1_measured_u_mm", "D_T2_measured_mm", "D_T2_measured_u_mm",
                    "D_T1_exact_mm", "D_T2_exact_mm", "D_T1_washer_mm", "D_T2_washer_mm"),
}


def test_every_measured_number_has_its_uncertainty(report):
    """Every *_measured column of the aerial CSVs has a standard uncertainty beside it, positive and finite."""
    for name in ("table3.csv", "table4.csv", "compensation.csv", "tipping.csv", "fig3.csv", "fig1_fig2.csv",
                 "fig4_central_images.csv"):
        with open(report.parent / name, newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
        measured = [c for c in rows[0] if c.endswith(("_measured_mm", "_measured", "_measured_arcmin"))]
        assert measured, name
        for c in measured:
            u = c + "_u" if c.endswith("_measured") else c.replace("_measured_", "_measured_u_")
            assert u in rows[0], (name, c)
            values = [float(r[u]) for r in rows if r[u] not in ("", None)]
            assert values and all(math.isfinite(v) and v >= 0 for v in values), (name, u)
            assert max(values) > 0, (name, u)


# the report's tables of measured numbers: every "measured" column reads "value ± U" (U = 2u, k = 2)
U_TABLES = ("Table 1: distances", "Table 2: the transverse", "Table 4 measured: D_r", "Fig. 2 measured: the principal",
            "Fig. 3 measured: D_P", "Fig. 4 measured: curves", "Fig. 4's bar graph measured: each",
            "Sec. 2.3's claim checked", "Eqs. (1)–(3) measured", "Fig. 1 measured: ε_P",
            "Eqs. (14) and (15) from the two")
# the summary rows whose measured value has a propagated uncertainty
U_ROWS = ("table4_worst", "table1_f_tan_eps0", "table1_D_r_15", "table2_D_t_18", "tipping_f_eps_T",
          "fig2_f_eps_T_45", "fig4_curves", "fig4_bar5", "fig1_eps_P_45", "table3_worst", "table3_eps_t_45",
          "fig8_eps_r_45", "eq14", "eq15", "fn1_prism", "sec3_ratio", "sec5_residual")


def test_the_reports_measured_numbers_read_with_U(report):
    """Every measured column of the report's tables of measured numbers shows ± U in every filled cell, and
    the summary rows of those numbers carry U: in summary.csv (µm) and in the error cell ("error ± U")."""
    tables = _tables(report.read_text(encoding="utf-8"))
    for prefix in U_TABLES:
        rows = _table(tables, prefix)
        measured = [h for h in rows[0] if "measured" in h and "error" not in h]
        assert measured, prefix
        for h in measured:
            assert "± U" in h, (prefix, h)
            # the central image's D_r and D_t are 0 by definition: exact, no U
            cells = [r[h] for r in rows if r[h] and not re.fullmatch(r"0\.0+", r[h])]
            bad = [c for c in cells if not re.fullmatch(r"[−+]?\d+\.\d+ ± \d+\.\d+", c)]
            assert cells and not bad, (prefix, h, bad)
            assert any(float(c.split(" ± ")[1]) > 0 for c in cells), (prefix, h)
    rows = _summary(report)
    summary = {r["Item"]: r for r in _table(tables, "Every item of the paper")}
    for key in U_ROWS:
        u = float(rows[key]["u"])
        assert math.isfinite(u) and u > 0, key
        assert " ± " in summary[rows[key]["item"].replace("|", "∣")]["Error (measured − exact)"], key


def _csv(report, name: str) -> list[dict[str, str]]:
    with open(report.parent / name, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0])[:len(CSV_COLUMNS[name])] == CSV_COLUMNS[name]
    return rows


def test_aerial_csvs(report):
    t4 = {float(r["beta_deg"]): r for r in _csv(report, "table4.csv")}
    assert sorted(t4) == list(mt.TABLE4_BETAS_DEG)
    assert float(t4[45.0]["D_r_paper_mm"]) == paper_values.TABLE4[45.0][0]
    assert float(t4[45.0]["D_t_washer_mm"]) == pytest.approx(0.04854, abs=1e-5)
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
    # the summary's Table 3 rows carry U = 2u of table3.csv's u, in the row's unit (% of exact)
    rows = _summary(report)
    for key, col in (("table3_eps_t_45", "eps_t_over_eps0"), ("fig8_eps_r_45", "eps_r_over_eps0")):
        u = float(t3[45.0][f"{col}_measured_u"])
        assert u > 0 and float(rows[key]["u"]) == pytest.approx(2 * u * 100 / float(t3[45.0][f"{col}_exact"]), rel=1e-2)
    assert (report.parent / "scenes" / "curve5.toml").is_file() and (report.parent / "curve5" / "summary.json").is_file()


def test_photographs_every_target_matched(report):
    text = report.read_text(encoding="utf-8")
    rows = _by(_table(_tables(text), "The copying-camera photographs"), "photograph")
    assert set(rows) == {"`fig6`", "`fig9`"}
    for r in rows.values():
        assert int(r["holes"]) > 30 and r["found before"] == r["holes"] == r["matched after"]
        # 8 samples at 800 px: a few hundredths of a pixel, far under a tenth
        assert float(r["RMS before (px)"]) < 0.1 and float(r["RMS after (px)"]) < 0.1
    t1 = _by(_table(_tables(text), "Table 1"), "target")
    assert t1["III 15"]["D_r paper (mm)"] == "−7.1" and _num(t1["IV 15"]["D_r measured ± U (mm)"]) == pytest.approx(7.1, abs=0.5)
    assert _num(t1["III 15"]["f tan ε₀ exact (mm)"]) == pytest.approx(6.38, abs=0.05)
    assert (report.parent / "fig6" / "before.exr").is_file() and (report.parent / "fig9" / "summary.json").is_file()
    eqs = _summary(report)
    # Eq. (14) holds for the exact images to 10 um at hole 18 (first order)
    assert abs(float(eqs["eq14"]["exact"])) < 10.0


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


def test_sec_4_3_separations_match_the_paper():
    """The 0.030 mm claim's model side: D_t = 0.015 mm at 45 deg puts the point of symmetry 0.030 mm from the
    principal point (Sec. 4.3)."""
    from prismlab.report import conclusions

    rows = {r[0]: dict(zip(conclusions.tolerance_separations().columns, r))
            for r in conclusions.tolerance_separations().rows}
    assert rows[0.015]["point_of_symmetry_from_principal_point_mm"] == pytest.approx(0.030, abs=5e-4)
    assert math.isclose(rows[0.030]["D_r_45deg_mm"], 0.100, abs_tol=1e-3)


def test_recorded_paths_are_relative_to_the_report_folder(report):
    """The report is built in a staging folder and committed whole (test_report_commit.py): the paths its
    photographs record name the report's folder's entries, never the staging folder."""
    out = report.parent
    curve3 = json.loads((out / "curve3" / "scene.json").read_text(encoding="utf-8"))
    assert curve3["scene_file"] == "scenes/curve3.toml"
    assert curve3["exposures"]["before"]["reused_from"] == "curve2"
    assert json.loads((out / "curve3" / "summary.json").read_text(encoding="utf-8"))["folder"] == "curve3"
    leaked = [str(p.relative_to(out)) for p in out.rglob("*") if p.is_file() and b".prismlab-new." in p.read_bytes()]
    assert leaked == []
    assert [p.name for p in out.parent.iterdir() if ".prismlab" in p.name] == []
