"""A small table type written as Markdown or CSV."""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Table:
    """Named columns and rows; ``digits`` maps a column to its printed decimals, ``places`` is every other
    float column's."""

    columns: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]
    title: str = ""
    digits: dict[str, int] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    places: int = 6

    def _cell(self, column: str, value: Any, csv_mode: bool) -> str:
        if value is None or (isinstance(value, float) and value != value):
            return ""
        if isinstance(value, float):
            if csv_mode:
                return repr(float(value))  # np.float64 too: numpy >= 2 would write 'np.float64(...)'
            return f"{value:.{self.digits.get(column, self.places)}f}"
        return str(value)

    def column(self, name: str) -> list[Any]:
        i = self.columns.index(name)
        return [row[i] for row in self.rows]

    def to_csv(self) -> str:
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(self.columns)
        for row in self.rows:
            writer.writerow([self._cell(c, v, True) for c, v in zip(self.columns, row)])
        return buf.getvalue()

    def to_markdown(self) -> str:
        lines = []
        if self.title:
            lines += [f"**{self.title}**", ""]
        lines.append("| " + " | ".join(self.columns) + " |")
        lines.append("|" + "|".join("---:" for _ in self.columns) + "|")
        for row in self.rows:
            lines.append("| " + " | ".join(self._cell(c, v, False) for c, v in zip(self.columns, row)) + " |")
        if self.notes:
            lines.append("")
            lines += [f"- {n}" for n in self.notes]
        return "\n".join(lines) + "\n"

    def format(self, fmt: str) -> str:
        return self.to_csv() if fmt == "csv" else self.to_markdown()
