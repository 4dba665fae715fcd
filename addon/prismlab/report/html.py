"""report.md turned into one self-contained report.html: every linked PNG embedded as a data URI.

Only the Markdown that ``prismlab report`` writes is understood: headings,
paragraphs, bold title lines, italic captions, bullet lists, pipe tables,
images on a line of their own, inline code and bold.
"""
from __future__ import annotations

import base64
import html
import re
from pathlib import Path

IMAGE = re.compile(r"!\[([^\]]*)\]\(([^)]+)\)")
STYLE = """body{font-family:Georgia,serif;max-width:72rem;margin:2rem auto;padding:0 1rem;color:#222;line-height:1.45}
table{border-collapse:collapse;font:0.78rem/1.3 monospace;margin:0.6rem 0;display:block;overflow-x:auto}
th,td{border:1px solid #bbb;padding:2px 6px;text-align:right;white-space:nowrap}th{background:#eee}
img{max-width:100%;border:1px solid #ddd}figure{margin:1rem 0}figcaption,em{color:#444}
h1,h2{font-family:Helvetica,Arial,sans-serif}li{font-size:0.9rem}code{background:#f4f4f4}"""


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
            body.append(f"<h{level}>{_inline(line[level:].strip())}</h{level}>")
            i += 1
        elif IMAGE.fullmatch(line.strip()):
            alt, src = IMAGE.fullmatch(line.strip()).groups()
            body.append(f'<figure><img alt="{html.escape(alt)}" src="{_data_uri(base, src)}"></figure>')
            i += 1
        elif line.startswith("|"):
            header = _cells(line)
            rows = []
            i += 2
            while i < len(lines) and lines[i].startswith("|"):
                rows.append(_cells(lines[i]))
                i += 1
            body.append("<table><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in header) + "</tr>"
                        + "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in rows)
                        + "</table>")
        elif line.startswith("- "):
            items = []
            while i < len(lines) and lines[i].startswith("- "):
                items.append(f"<li>{_inline(lines[i][2:])}</li>")
                i += 1
            body.append("<ul>" + "".join(items) + "</ul>")
        else:
            para = []
            while i < len(lines) and lines[i].strip() and not lines[i].startswith(("#", "|", "- ")) \
                    and not IMAGE.fullmatch(lines[i].strip()):
                para.append(lines[i])
                i += 1
            body.append(f"<p>{_inline(' '.join(para))}</p>")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")
