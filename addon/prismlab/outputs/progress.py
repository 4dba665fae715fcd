"""Progress of a long command, called back and never printed here (only ``cli`` prints).

A long function takes ``progress: Callback`` and calls it with a ``Step`` (how far a task has come:
``render before`` 12/49 windows, ``sweep`` 3/24 items, ``report`` 2/6 parts) or with a ``str`` (a line
for the user: the dashboard's address, a note).  ``cli`` draws a tqdm bar per task on a terminal and
writes a line per 10 % elsewhere (logs, CI); ``--quiet`` drops both.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Union


@dataclass(frozen=True)
class Step:
    """``done`` of ``total`` ``unit`` of ``task``; ``note``: what else to show (failures, a rate).  ``each``:
    every step is worth a line of its own off a terminal (steps of minutes, as the report's), ``note`` that line."""

    task: str
    done: float
    total: float
    unit: str = ""
    note: str = ""
    each: bool = False

    @property
    def fraction(self) -> float:
        return 1.0 if self.total <= 0 else min(1.0, max(0.0, self.done / self.total))

    def __str__(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        return f"{self.task}: {self.done:g}/{self.total:g}{unit}" + (f", {self.note}" if self.note else "")


Callback = Callable[[Union[Step, str]], None]


def silent(_: Step | str) -> None:
    """The callback of a caller that shows nothing."""
