"""The report's document pieces without rendering: summary rows formatted for people and for machines, headings
in words, tables aligned by content, the HTML's figures, captions, anchors and print CSS, Table 3's signed Delta."""
from __future__ import annotations

import csv
import io
import pytest

from prismlab.outputs.tables import Table
from prismlab.report import document as doc
from prismlab.report import model_tables as mt
from prismlab.report.html import STYLE, markdown_to_html
from prismlab.report.people import Col, heading, plain, view

PNG_1PX = bytes.fromhex("89504e470d0a1a0a0000000d4948445200000001000000010806000000"
                        "1f15c4890000000d4944415478da63f8ffff3f0005fe02fea7d6a4dc0000000049454e44ae426082")


@pytest.mark.parametrize("name, words", [
    ("D_r_measured_mm", "D_r measured (mm)"), ("D_r_error_um", "D_r error (µm)"),
    ("eps_t_over_eps0_measured", "ε_t/ε₀ measured"), ("f_tan_eps0_exact_mm", "f tan ε₀ exact (mm)"),
    ("eps_P_washer_arcmin", "ε_P Washer (′)"), ("beta_deg", "β (°)"), ("Delta_paper", "Δ paper"),
    ("D_T_minus_D_P_measured_mm", "D_T − D_P measured (mm)"), ("worst_ratio_error_percent", "worst ratio error (%)"),
])
def test_headings_in_words(name, words):
    assert heading(name) == words


def test_a_column_scaled_to_micrometres_says_so():
    t = Table(("beta_deg", "D_r_measured_mm", "D_r_error_um"), ((45.0, 0.162549, -0.0754),))
    text = view(t, [Col("beta_deg", digits=1), Col("D_r_measured_mm", digits=3, scale=1000.0), Col("D_r_error_um", digits=3)])
    header, align, row = text.splitlines()[:3]
    assert header == "| β (°) | D_r measured (µm) | D_r error (µm) |"
    assert row == "| 45.0 | 162.549 | −0.075 |"  # errors signed, with a true minus
    assert align == "|---:|---:|---:|"


def test_text_columns_are_left_aligned_and_pipes_never_split_a_cell():
    text = plain(("photograph", "|x| (mm)"), [["`fig6`", "1.5 mm"], ["the |x|", "2"]])
    lines = text.splitlines()
    assert lines[1] == "|:---|---:|" and lines[0] == "| photograph | ∣x∣ (mm) |" and "| the ∣x∣ | 2 |" in text


def test_rows_for_people_and_machines():
    ok = doc.accuracy("Table 4: D_r at 45°", "4.3", 0.16255, 0.16253, 0.3, digits=5, paper=0.162, key="t4")
    assert ok.error == pytest.approx(0.02) and ok.ok is True and ok.goal == "within ±0.3 µm"
    cells = ok.cells()
    assert cells[:6] == ("Table 4: D_r at 45°", "4.3", "0.16200 mm", "0.16255 mm", "0.16253 mm", "+0.020 µm")
    assert cells[7] == "✓"
    bad = doc.accuracy("x", "2", 1.0, 1.001, 0.3)
    assert bad.ok is False and bad.cells()[5] == "−1.000 µm" and bad.cells()[7] == "✗"
    none = doc.not_recreated("§3", "3", "negligible", "needs a lens")
    assert none.ok is None and none.cells()[7] == "–" and none.goal == "not re-created"
    with_u = doc.Row("y", "2", "mm", 1.0, 1.0, 1.0, error=0.05, u=0.02, goal="g", ok=True)
    assert with_u.cells()[5] == "+0.050 ± 0.020 µm"
    claim = doc.claim("Eq. (8)", "4.1", "≤ 0.2 %", 0.199, 0.195, True, "≤ 0.2 %", unit="%", digits=3)
    assert claim.error == pytest.approx(0.004) and claim.cells()[3] == "0.199 %"
    rows = list(csv.DictReader(io.StringIO(doc.summary_csv([ok, bad, none]))))
    assert [r["key"] for r in rows] == ["t4", "", ""] and rows[0]["ok"] == "yes" and rows[2]["ok"] == ""
    assert float(rows[0]["measured"]) == 0.16255 and rows[0]["error_unit"] == "µm"
    md = doc.summary_markdown([ok, bad, none])
    assert md.splitlines()[0].startswith("| Item | § | Paper | Measured | Exact | Error")
    assert len(md.splitlines()) == 5


def test_a_rows_uncertainty_takes_the_rows_own_scale():
    """u is given in the measured value's unit and scaled like the error, for accuracy and claim alike: a claim
    whose error is in its own unit (scale 1) must not come out 1000 x (the old with_u's default scale)."""
    mm = doc.accuracy("D_r", "4", 0.16255, 0.16253, 0.05, digits=5, u=0.00001)
    assert mm.u == pytest.approx(0.02) and mm.cells()[5] == "+0.020 ± 0.020 µm"
    ratio = doc.claim("ratio", "3", "< 1/20", 0.0481, 0.0480, True, "< 0.05", u=0.00005)
    assert ratio.u == pytest.approx(0.0001) and ratio.error == pytest.approx(0.0001)
    assert ratio.cells()[5] == "+0.0001 ± 0.0001"
    percent = doc.claim("ε_P/ε₀", "2.1", "≈ 2", 1.7418, 1.7417, True, "0.05 %", scale=100 / 1.7417, error_unit="%",
                        u=0.0002)
    assert percent.u == pytest.approx(2 * 0.0002 * 100 / 1.7417)
    assert percent.u / percent.error == pytest.approx(2 * 0.0002 / (1.7418 - 1.7417))
    assert doc.claim("no u", "1", "", 1.0, 1.0, True, "").u is None
    assert doc.accuracy("nan u", "1", 1.0, 1.0, 0.3, u=float("nan")).u is None


def test_no_report_row_takes_its_uncertainty_through_a_default_scale():
    """Every report row's U comes from accuracy/claim's u= keyword (the row's own scale): no section imports a
    helper that scales u on its own."""
    import pathlib

    import prismlab.report.sections as sections

    for path in sorted(pathlib.Path(sections.__file__).parent.glob("*.py")):
        assert "with_u" not in path.read_text(encoding="utf-8"), path.name


def test_a_section_opens_with_what_washer_did(tmp_path):
    s = doc.Section("3", "Lens tipping", "He tipped a lens.", "", ("body\n",),
                    (doc.not_recreated("§3", "3", "negligible", "needs a lens"),))
    text = s.markdown()
    assert text.startswith("## 3. Lens tipping\n\n**What Washer did.** He tipped a lens.\n\n**Not re-created.** "
                           "needs a lens\n")


def test_html_figures_captions_anchors_and_print_css(tmp_path):
    (tmp_path / "fig1.png").write_bytes(PNG_1PX)
    md = ("# Title\n\n> **Quick run**: small.\n\n## 2. Compensation\n\n" + doc.figure("fig1.png", "Fig. 1", "Fig. 1: "
          "eps measured.") + "\n" + doc.summary_markdown([doc.accuracy("a", "2", 1.0, 1.0, 0.3)]))
    page = markdown_to_html(md, tmp_path, "t")
    assert '<h2 id="s-2-compensation">' in page and '<p class="quick">' in page
    assert '<figure><img alt="Fig. 1" src="data:image/png;base64,' in page
    assert "<figcaption>Fig. 1: eps measured.</figcaption></figure>" in page
    assert '<table class="summary">' in page and '<td class="c ok">✓</td>' in page
    assert "@media print" in STYLE and "h2{break-before:page}" in STYLE and "break-inside:avoid" in STYLE
    assert "overflow-x:auto" not in STYLE  # tables wrap; nothing scrolls sideways


def test_table3_delta_gets_its_sign_from_the_papers_own_columns():
    assert mt.signed_delta(1.0021, 0.0017, 1.0038) == -0.0017
    assert mt.signed_delta(1.1036, 0.0002, 1.1034) == 0.0002  # sec 25 deg misprinted 1.0134; its Delta used 1.1034
    assert mt.signed_delta(1.0642, 0.0, 1.0642) == 0.0


def test_the_sections_run_in_the_papers_order():
    from prismlab.report.sections import SECTIONS

    assert [name for name, _ in SECTIONS] == ["Sec. 1", "Sec. 2", "Sec. 3", "Sec. 4", "Sec. 5"]
