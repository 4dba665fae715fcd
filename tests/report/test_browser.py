"""``report.html`` in a real browser: headless Chromium (Debian's ``chromium``) loads the quick report in a
1280 px window and prints it to PDF.  Nothing may be wider than the window or scroll sideways, every image must
decode, and the PDF (read back by poppler's ``pdftotext``) must hold every section of the paper.  Skipped, with
the reason, where chromium or pdftotext is not installed (``.ci/run`` installs both where apt is available)."""
from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from prismlab.report.sections import SECTIONS

pytestmark = pytest.mark.blender

WINDOW = (1280, 900)
CHROMIUM = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None)
PDFTOTEXT = shutil.which("pdftotext")
needs_browser = pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium not installed "
                                   "(apt-get install chromium poppler-utils)")

# Run on load (every image then loaded and decoded, or broken with naturalWidth 0): every element's right edge and
# sideways overflow, every image's decoded size; the verdict is written into the page as JSON for --dump-dom.
PROBE = """<script>
window.addEventListener('load', () => {
  const W = document.documentElement.clientWidth;
  const wide = [];
  for (const el of document.querySelectorAll('body *')) {
    const r = el.getBoundingClientRect();
    const style = getComputedStyle(el);
    const scrolls = style.overflowX !== 'visible' && el.scrollWidth > el.clientWidth + 1;
    if (r.right > W + 0.5 || r.left < -0.5 || scrolls)
      wide.push(`${el.tagName} right=${Math.round(r.right)} ${(el.textContent || el.alt || '').slice(0, 60)}`);
  }
  const images = [...document.images].map(img => [img.alt, img.complete ? img.naturalWidth : 0,
                                                   img.complete ? img.naturalHeight : 0]);
  const out = document.createElement('pre');
  out.id = 'prismlab-probe';
  out.textContent = JSON.stringify({width: W, page: document.documentElement.scrollWidth, wide, images});
  document.body.appendChild(out);
});
</script>"""


def _chromium(*args: str, timeout: float = 180.0) -> subprocess.CompletedProcess:
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                           "--no-first-run", "--disable-dev-shm-usage", *args],
                          capture_output=True, text=True, timeout=timeout, check=False)


def probe(page: Path, tmp: Path) -> dict:
    """Load ``page`` with the probe in a 1280 px window and return the probe's verdict."""
    probed = tmp / "probed.html"
    probed.write_text(page.read_text(encoding="utf-8").replace("</body>", PROBE + "</body>"), encoding="utf-8")
    done = _chromium(f"--window-size={WINDOW[0]},{WINDOW[1]}", "--virtual-time-budget=30000",
                     f"--user-data-dir={tmp / 'profile'}", "--dump-dom", probed.as_uri())
    found = re.search(r'<pre id="prismlab-probe">(.*?)</pre>', done.stdout, re.S)
    assert found, f"no probe result (exit {done.returncode}, {len(done.stdout)} chars): {done.stderr[-2000:]}"
    return json.loads(html.unescape(found.group(1)))


@pytest.fixture(scope="module")
def page(quick_report) -> Path:
    return quick_report.parent / "report.html"


@needs_browser
def test_nothing_wider_than_the_window_and_every_image_decodes(page, tmp_path):
    result = probe(page, tmp_path)
    assert result["width"] <= WINDOW[0] and result["page"] <= result["width"], result["page"]
    assert result["wide"] == [], result["wide"][:10]
    sources = re.findall(r'<img alt="[^"]*" src="data:image/png;base64,', page.read_text(encoding="utf-8"))
    assert len(result["images"]) == len(sources) >= 11
    bad = [alt for alt, w, h in result["images"] if not (w >= 300 and h >= 200)]
    assert bad == [], bad


@needs_browser
@pytest.mark.skipif(PDFTOTEXT is None, reason="pdftotext not installed (apt-get install poppler-utils)")
def test_print_to_pdf_holds_every_section(page, tmp_path):
    pdf = tmp_path / "report.pdf"
    done = _chromium(f"--user-data-dir={tmp_path / 'profile'}", "--no-pdf-header-footer", f"--print-to-pdf={pdf}",
                     page.as_uri())
    assert done.returncode == 0 and pdf.is_file() and pdf.read_bytes()[:5] == b"%PDF-", done.stderr[-2000:]
    text = subprocess.run([PDFTOTEXT, "-layout", str(pdf), "-"], capture_output=True, text=True, check=True).stdout
    flat = re.sub(r"\s+", " ", text)
    headings = re.findall(r"^## (.+)$", (page.parent / "report.md").read_text(encoding="utf-8"), re.M)
    assert len(headings) == len(SECTIONS) + 1  # the summary, then the paper's sections
    for heading in headings:
        assert re.sub(r"\s+", " ", heading) in flat, heading
    assert text.count("\f") >= len(SECTIONS) + 1  # pages: every section starts one
    for item in ("Table 4", "Fig. 9", "Eq. (8) claim", "not re-created"):
        assert item in flat, item
