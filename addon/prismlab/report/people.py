"""Tables for people: a machine table's columns chosen, headed in words with symbols and units, scaled and
rounded, as Markdown.  The CSVs keep the machine names (``Table.to_csv``); only the report's view changes.

``heading("D_r_error_um")`` is "D_r error (µm)", ``heading("eps_t_over_eps0_measured")`` is "ε_t/ε₀ measured";
a ``Col`` may scale a column (mm -> µm: ``scale=1000``, its unit follows) and sets its decimals.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Sequence

from ..outputs.tables import Table
from .document import number

UNITS = {"mm": "mm", "um": "µm", "deg": "°", "arcmin": "′", "px": "px", "percent": "%"}
SCALED_UNIT = {("mm", 1000.0): "µm", ("mm", 1.0): "mm", ("arcmin", 1.0): "′"}
# Symbols, longest first: machine spelling -> what the paper prints.
SYMBOLS = (
    ("f_tan_eps0", "f tan ε₀"), ("f_eps0", "f ε₀"), ("f_eps_T", "f ε_T"), ("sec_beta", "sec β"),
    ("eps_P", "ε_P"), ("eps_T", "ε_T"), ("eps_t", "ε_t"), ("eps_r", "ε_r"), ("eps0", "ε₀"), ("eps_0", "ε₀"),
    ("beta", "β"), ("Delta", "Δ"), ("_over_", "/"), ("_minus_", " − "), ("hypot_", "√(sum of squares) "),
)
WORDS = {"washer": "Washer", "exact": "exact", "measured": "measured", "paper": "paper", "model": "model",
         "error": "error", "residual": "residual"}
SIGNED = ("error", "Delta", "residual", "minus")


def _split_unit(name: str) -> tuple[str, str]:
    for suffix in sorted(UNITS, key=len, reverse=True):
        if name.endswith("_" + suffix):
            return name[: -len(suffix) - 1], suffix
    return name, ""


def heading(name: str, unit: str | None = None) -> str:
    """A machine column name in words: symbols for eps/beta/Delta, sources as words, the unit in brackets."""
    stem, suffix = _split_unit(name)
    unit = UNITS.get(suffix, "") if unit is None else unit
    text = stem
    for machine, symbol in SYMBOLS:
        text = text.replace(machine, symbol)
    words = [WORDS.get(w, w) for w in re.split(r"_(?=[a-z]{3,})", text)]
    text = " ".join(words).replace("_error", " error")
    return f"{text} ({unit})" if unit else text


@dataclass(frozen=True)
class Col:
    """One column of a people's table: the machine ``name``, its ``heading`` (default: ``heading(name)``),
    ``digits`` (default: the table's), ``scale`` (mm -> µm: 1000) and ``signed`` (default: errors, Δ)."""

    name: str
    heading: str | None = None
    digits: int | None = None
    scale: float = 1.0
    signed: bool | None = None
    u: str | None = None    # the column of its standard uncertainty: the cell reads "value ± U", U = 2u (k = 2)

    def title(self) -> str:
        if self.heading is not None:
            return self.heading
        _, suffix = _split_unit(self.name)
        unit = SCALED_UNIT.get((suffix, self.scale), UNITS.get(suffix, "")) if suffix else ""
        return heading(self.name, unit)

    def text(self, table: Table, value: Any) -> str:
        if value is None or isinstance(value, str):
            return "" if value is None else value
        if isinstance(value, bool) or not isinstance(value, float):
            return str(value)
        digits = self.digits if self.digits is not None else table.digits.get(self.name, table.places)
        signed = self.signed if self.signed is not None else any(s in self.name for s in SIGNED)
        return number(value * self.scale, digits, signed)


NUMERIC = re.compile(r"[−+±-]?\d[\d.,]*( ?[−+±-] ?\d[\d.,]*)?( ?(mm|µm|%|°|′|″|px|×))?")


def _safe(text: str) -> str:
    """A cell's text with no pipe (it would split the Markdown cell): '|x|' reads as 'abs. x'."""
    return text.replace("|", "∣")


def _aligns(rows: Sequence[Sequence[str]], width: int) -> str:
    """The Markdown alignment row: numbers right, any column holding words left."""
    def numeric(k: int) -> bool:
        return all(not r[k] or NUMERIC.fullmatch(r[k].strip("`")) for r in rows)
    return "|" + "|".join("---:" if numeric(k) else ":---" for k in range(width)) + "|"


def view(table: Table, cols: Sequence[Col | str], title: str | None = None,
         notes: Sequence[str] | None = None, rows: Sequence[int] | None = None) -> str:
    """``table`` for people: the ``cols`` chosen, headed in words, its title and notes (or the given ones)."""
    cols = [c if isinstance(c, Col) else Col(c) for c in cols]
    index = [table.columns.index(c.name) for c in cols]
    chosen = table.rows if rows is None else [table.rows[k] for k in rows]
    lines = []
    title = table.title if title is None else title
    if title:
        lines += [f"**{title}**", ""]
    def cell(c: Col, i: int, row) -> str:
        text = c.text(table, row[i])
        if c.u is not None and text and isinstance(row[i], float):
            u = row[table.columns.index(c.u)]
            if isinstance(u, float):
                text += " ± " + number(2.0 * u * c.scale, c.digits if c.digits is not None
                                       else table.digits.get(c.name, table.places))
        return text

    cells = [[_safe(cell(c, i, row)) for c, i in zip(cols, index)] for row in chosen]
    lines.append("| " + " | ".join(_safe(c.title()) for c in cols) + " |")
    lines.append(_aligns(cells, len(cols)))
    lines += ["| " + " | ".join(r) + " |" for r in cells]
    notes = table.notes if notes is None else notes
    if notes:
        lines.append("")
        lines += [f"- {n}" for n in notes]
    return "\n".join(lines) + "\n"


def plain(columns: Sequence[str], rows: Sequence[Sequence[str]], title: str = "",
          notes: Sequence[str] = ()) -> str:
    """A table of ready-made cells (headings already in words)."""
    lines = [f"**{title}**", ""] if title else []
    rows = [[_safe(c) for c in cells] for cells in rows]
    lines.append("| " + " | ".join(_safe(c) for c in columns) + " |")
    lines.append(_aligns(rows, len(columns)))
    lines += ["| " + " | ".join(cells) + " |" for cells in rows]
    if notes:
        lines += [""] + [f"- {n}" for n in notes]
    return "\n".join(lines) + "\n"
