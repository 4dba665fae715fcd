"""The report as a document: sections in the paper's order, each with the rows it adds to the summary table.

A ``Section`` is one section of the paper (§1 ... §5): what Washer did, how
prismlab re-created it, its Markdown blocks (subsections, tables, figures with
captions) and its ``Row``s.  The summary table on the front page is every
section's rows in order, so a new row is added where its section is built and
a new section is one entry in ``report.sections.SECTIONS``.  A row holds
numbers (for ``summary.csv`` and the tests) and formats them for people.
"""
from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field, replace
from typing import Sequence

CHECK, CROSS, NOT_DONE = "✓", "✗", "–"


def number(value: float | None, digits: int, signed: bool = False) -> str:
    """A number for people: fixed decimals, a true minus sign, '' for none."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    text = f"{value:+.{digits}f}" if signed else f"{value:.{digits}f}"
    if float(text) == 0.0:
        text = f"{0.0:.{digits}f}"
    return text.replace("-", "−")


@dataclass(frozen=True)
class Row:
    """One line of the summary table: an item of the paper, the paper's value, prismlab's measured value,
    the exact trace, measured − exact (``error``, in ``error_unit``), the goal it is held to and ✓ / ✗.

    ``paper`` is a number in ``unit`` or the paper's words; ``ok`` None: not re-created or not judged;
    ``u``: the expanded uncertainty (k = 2) of the measured value in ``error_unit``, where known;
    ``versus``: the paper against the exact value, in words (how well the paper agrees and why not)."""

    item: str
    section: str
    unit: str = ""
    paper: float | str | None = None
    measured: float | None = None
    exact: float | None = None
    digits: int = 4
    error: float | None = None
    error_unit: str = "µm"
    error_digits: int = 3
    goal: str = ""
    ok: bool | None = None
    versus: str = ""
    u: float | None = None
    key: str = ""

    def cells(self) -> tuple[str, ...]:
        """The row as people read it: item, §, paper, measured, exact, error, goal, mark, paper vs exact."""
        def with_unit(text: str, unit: str) -> str:
            return f"{text} {unit}".strip() if text else ""

        paper = self.paper if isinstance(self.paper, str) else number(self.paper, self.digits)
        error = number(self.error, self.error_digits, signed=True)
        if error and self.u is not None:
            error = f"{error} ± {number(self.u, self.error_digits)}"
        mark = NOT_DONE if self.ok is None else CHECK if self.ok else CROSS
        return (self.item, self.section, with_unit(paper, "" if isinstance(self.paper, str) else self.unit),
                with_unit(number(self.measured, self.digits), self.unit),
                with_unit(number(self.exact, self.digits), self.unit),
                with_unit(error, self.error_unit), self.goal, mark, self.versus)

    def record(self) -> dict[str, object]:
        """The row for machines (summary.csv): numbers unformatted, names as in the code."""
        return {"key": self.key, "item": self.item, "section": self.section, "unit": self.unit,
                "paper": self.paper, "measured": self.measured, "exact": self.exact,
                "error": self.error, "error_unit": self.error_unit, "u": self.u, "goal": self.goal,
                "ok": "" if self.ok is None else ("yes" if self.ok else "no"), "versus": self.versus}


def expanded_u(u: float | None, scale: float) -> float | None:
    """A row's U (k = 2) in its error unit from ``u``, the measured value's standard uncertainty in the
    measured value's own unit: times the same ``scale`` as the row's error (None without a finite u)."""
    return None if u is None or not math.isfinite(u) else 2.0 * u * scale


def accuracy(item: str, section: str, measured: float | None, exact: float | None, limit: float, *,
             unit: str = "mm", digits: int = 4, scale: float = 1000.0, error_unit: str = "µm",
             error_digits: int = 3, paper: float | str | None = None, versus: str = "", key: str = "",
             u: float | None = None) -> Row:
    """A row held to |measured − exact| ≤ limit (``error_unit``); error = (measured − exact) × scale and
    ``u``, the measured value's standard uncertainty in ``unit``, shown as ± 2 u × scale beside it."""
    error = None if measured is None or exact is None else (measured - exact) * scale
    ok = None if error is None else abs(error) <= limit
    return Row(item, section, unit, paper, measured, exact, digits, error, error_unit, error_digits,
               f"within ±{limit:.3g} {error_unit}", ok, versus, expanded_u(u, scale), key=key)


def claim(item: str, section: str, paper: str, measured: float | None, exact: float | None, holds: bool | None,
          goal: str, *, unit: str = "", digits: int = 4, scale: float = 1.0, error_unit: str = "",
          error_digits: int = 4, versus: str = "", key: str = "", u: float | None = None) -> Row:
    """A claim of the paper checked: ``holds`` says whether the measured value bears it out (``goal`` in words);
    ``u`` as for ``accuracy``: in the measured value's unit, scaled like the error."""
    error = None if measured is None or exact is None else (measured - exact) * scale
    return Row(item, section, unit, paper, measured, exact, digits, error, error_unit or unit, error_digits,
               goal, holds, versus, expanded_u(u, scale), key=key)


def not_recreated(item: str, section: str, paper: str, why: str, key: str = "") -> Row:
    """A row for what prismlab does not re-create (yet): the paper's words and why not."""
    return Row(item, section, "", paper, None, None, goal="not re-created", ok=None, versus=why, key=key)


SUMMARY_HEADINGS = ("Item", "§", "Paper", "Measured", "Exact", "Error (measured − exact)", "Goal", "Met",
                    "Paper against exact")


def summary_markdown(rows: Sequence[Row]) -> str:
    """The front page's summary table."""
    lines = ["| " + " | ".join(SUMMARY_HEADINGS) + " |", "|" + "|".join(
        ":---" if k in (0, 6, 8) else ":---:" if k in (1, 7) else "---:" for k in range(len(SUMMARY_HEADINGS))) + "|"]
    lines += ["| " + " | ".join(c.replace("|", "∣") for c in row.cells()) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def summary_csv(rows: Sequence[Row]) -> str:
    """summary.csv: one line per row, machine names."""
    buf = io.StringIO()
    records = [r.record() for r in rows]
    writer = csv.DictWriter(buf, fieldnames=list(Row("", "").record()), lineterminator="\n")
    writer.writeheader()
    for rec in records:
        writer.writerow({k: ("" if v is None else repr(float(v)) if isinstance(v, float) else v) for k, v in rec.items()})
    return buf.getvalue()


@dataclass(frozen=True)
class Section:
    """One section of the paper re-created: ``number`` ("4"), ``title`` (the paper's), ``washer`` (what he did,
    two or three sentences), ``recreated`` (how prismlab re-created it: scene, pixels, samples, method; '' when
    it is not), ``blocks`` (Markdown: subsections ``### ...``, tables, figures and their captions), ``rows``
    (its lines of the summary table)."""

    number: str
    title: str
    washer: str
    recreated: str
    blocks: tuple[str, ...] = ()
    rows: tuple[Row, ...] = ()
    figures: dict[str, bytes] = field(default_factory=dict)

    @property
    def heading(self) -> str:
        return f"{self.number}. {self.title}"

    def markdown(self) -> str:
        intro = [f"**What Washer did.** {self.washer}", "",
                 f"**How it was re-created.** {self.recreated}" if self.recreated
                 else "**Not re-created.** " + "; ".join(r.versus for r in self.rows if r.ok is None), ""]
        return "\n".join([f"## {self.heading}", "", *intro, *(b.rstrip("\n") + "\n" for b in self.blocks)])

    def with_rows(self, *rows: Row) -> "Section":
        return replace(self, rows=self.rows + rows)


def figure(file: str, alt: str, caption: str) -> str:
    """A figure block: the image on its own line, its caption (italic) on the next."""
    return f"![{alt}]({file})\n*{caption}*\n"
