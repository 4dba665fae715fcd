"""What every section module shares: the measured run and the aerial tables as one value, rows of a table as
dicts, the --quick mark of the figures."""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

from ...outputs.tables import Table
from ..people import Col
from ..plan import Run

UM = 1000.0
"""µm per mm."""
QUICK_MARK = "QUICK RUN (--quick): small renders, accuracy goals not expected"


@dataclass(frozen=True)
class Context:
    """What the section builders read: the measured photographs (``run``), the aerial half's tables
    (``aerial``: table4, fig12, fig3, compensation, central_images, tipping, table3) and their figures."""

    run: Run
    aerial: Any

    @property
    def quick(self) -> bool:
        return self.run.quick

    @property
    def mark(self) -> str:
        """The note every figure title of a quick run carries ('' otherwise)."""
        return QUICK_MARK if self.run.quick else ""

    def result(self, name: str):
        return self.run.results[name]

    @functools.cached_property
    def footnote1(self) -> tuple[Table, dict]:
        """``lens.footnote1`` of the ``decentered_lens`` photographs, made once for Secs. 1 and 5."""
        from .. import lens

        return lens.footnote1(self.result("decentered_lens"))

    def describe(self, name: str) -> str:
        return self.run.describe(name)


def records(table: Table) -> list[dict[str, Any]]:
    """The rows of ``table`` as dicts by column name."""
    return [dict(zip(table.columns, row)) for row in table.rows]


def by(table: Table, key: str) -> dict[Any, dict[str, Any]]:
    """The rows of ``table`` keyed by one column."""
    return {r[key]: r for r in records(table)}


def columns(spec) -> tuple[tuple[str, ...], list[Col]]:
    """A table's machine columns and its people's columns from (name, heading or None) pairs."""
    return tuple(name for name, _ in spec), [Col(name, head) for name, head in spec]


def worst_of(items: list[tuple[Any, float]]) -> tuple[Any, float]:
    """The (key, value) of the largest |value|."""
    return max(items, key=lambda kv: abs(kv[1]))
