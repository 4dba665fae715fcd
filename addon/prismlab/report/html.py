"""report.md turned into one self-contained report.html: every linked PNG embedded as a data URI.

Only the Markdown that ``prismlab report`` writes is understood: headings,
paragraphs, bold title lines, italic captions, bullet lists, pipe tables
(``:---`` left-aligned, ``:---:`` centred, ``---:`` right), images on a line of
their own (with the italic line after them as the figure's caption), inline
code and bold.  The page fits a 1280 px window (tables wrap their headings and
cells, never scroll sideways) and prints as a handout: every ``##`` section
starts a page (the summary stays on the front page), no figure or table row is split across pages.
"""
from __future__ import annotations

import base64
import html
import re
from pathlib import Path

IMAGE = re.compile(r"!\[([^\]]*)\]\(([^)]+)\)")
CAPTION = re.compile(r"\*(?!\*)(.+)\*")
STYLE = """
body{font-family:Georgia,serif;max-width:74rem;margin:1.5rem auto;padding:0 1.2rem;color:#222;line-height:1.45}
h1,h2,h3{font-family:Helvetica,Arial,sans-serif;line-height:1.2}h2{border-bottom:2px solid #bbb;padding-bottom:.2rem;
margin-top:2.4rem}h3{margin-top:1.6rem}
table{border-collapse:collapse;font:0.8rem/1.3 Helvetica,Arial,sans-serif;margin:0.6rem 0;max-width:100%}
th,td{border:1px solid #bbb;padding:2px 5px;text-align:right;vertical-align:top;overflow-wrap:anywhere}
th{background:#eee;font-weight:600;overflow-wrap:normal}td{font-variant-numeric:tabular-nums;white-space:nowrap}
td.l,th.l{text-align:left;white-space:normal}td.c,th.c{text-align:center}
table.summary td{white-space:nowrap}table.summary td.l{white-space:normal;min-width:9rem}table.summary td.ok{color:#1d7a35;font-weight:bold}
table.summary td.no{color:#b3261e;font-weight:bold}
figure{margin:1rem 0;max-width:100%}img{max-width:100%;max-height:85vh;width:auto;height:auto;border:1px solid #ddd}
figcaption{color:#444;font-style:italic;font-size:.92rem;max-width:62rem}
li{font-size:.9rem}code{background:#f4f4f4;overflow-wrap:anywhere}p{max-width:66rem}
.quick{background:#fff3cd;border:1px solid #e0b252;padding:.4rem .8rem}
@media print{
 @page{size:A4;margin:14mm 12mm}
 body{max-width:none;margin:0;padding:0;font-size:10pt}
 h2{break-before:page}h2[id^="s-summary"]{break-before:auto}h2,h3,p:has(+table){break-after:avoid}
 figure,tr,.keep{break-inside:avoid}thead{display:table-header-group}
 table{font-size:7pt}th,td{padding:1px 3px}
 img{max-height:11.5cm;border:none}
}
"""


def _inline(text: str) -> str:
    out = html.escape(text, quote=False)
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    out = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", out)
    return re.sub(r"(?<![\w*])\*([^*]+)\*(?![\w*])", r"<em>\1</em>", out)


def _data_uri(base: Path, src: str) -> str:
    data = (base / src).read_bytes()
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def _align(spec: str) -> str:
    spec = spec.strip()
    if spec.startswith(":") and spec.endswith(":"):
        return "c"
    return "l" if spec.startswith(":") else ""


def _cell(tag: str, text: str, align: str) -> str:
    cls = align
    if tag == "td" and text in ("✓", "✗"):
        cls = (cls + " " + ("ok" if text == "✓" else "no")).strip()
    attr = f' class="{cls}"' if cls else ""
    return f"<{tag}{attr}>{_inline(text)}</{tag}>"


def _slug(text: str) -> str:
    return "s-" + re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")[:48]


def markdown_to_html(text: str, base: Path, title: str) -> str:
    """The HTML page of ``text`` (report.md), images read from ``base`` and embedded."""
    body: list[str] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if not line.strip():
            i += 1
        elif line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            words = line[level:].strip()
            body.append(f'<h{level} id="{_slug(words)}">{_inline(words)}</h{level}>')
            i += 1
        elif IMAGE.fullmatch(line.strip()):
            alt, src = IMAGE.fullmatch(line.strip()).groups()
            i += 1
            caption = ""
            if i < len(lines) and CAPTION.fullmatch(lines[i].strip()):
                caption = f"<figcaption>{_inline(CAPTION.fullmatch(lines[i].strip()).group(1))}</figcaption>"
                i += 1
            body.append(f'<figure><img alt="{html.escape(alt)}" src="{_data_uri(base, src)}">{caption}</figure>')
        elif line.startswith("|"):
            header = _cells(line)
            aligns = [_align(s) for s in _cells(lines[i + 1])] if i + 1 < len(lines) else [""] * len(header)
            rows = []
            i += 2
            while i < len(lines) and lines[i].startswith("|"):
                rows.append(_cells(lines[i]))
                i += 1
            cls = ' class="summary"' if header and header[0] == "Item" else ""
            body.append(f"<table{cls}><thead><tr>" + "".join(_cell("th", c, a) for c, a in zip(header, aligns))
                        + "</tr></thead><tbody>"
                        + "".join("<tr>" + "".join(_cell("td", c, a) for c, a in zip(r, aligns)) + "</tr>"
                                  for r in rows)
                        + "</tbody></table>")
        elif line.startswith("- "):
            items = []
            while i < len(lines) and lines[i].startswith("- "):
                items.append(f"<li>{_inline(lines[i][2:])}</li>")
                i += 1
            body.append("<ul>" + "".join(items) + "</ul>")
        elif line.startswith("> "):
            para = []
            while i < len(lines) and lines[i].startswith("> "):
                para.append(lines[i][2:])
                i += 1
            body.append(f'<p class="quick">{_inline(" ".join(para))}</p>')
        else:
            para = []
            while i < len(lines) and lines[i].strip() and not lines[i].startswith(("#", "|", "- ", "> ")) \
                    and not IMAGE.fullmatch(lines[i].strip()):
                para.append(lines[i])
                i += 1
            body.append(f"<p>{_inline(' '.join(para))}</p>")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")
