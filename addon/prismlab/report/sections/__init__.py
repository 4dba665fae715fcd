"""The report's sections in the paper's order: one module per section of the paper, each ``section(ctx)``
returning a ``document.Section`` with its rows of the summary table.  A new section is one entry in ``SECTIONS``."""
from __future__ import annotations

from . import s1_introduction, s2_tipping, s3_lens_tipping, s4_tangential, s5_discussion
from .common import QUICK_MARK, Context

SECTIONS = (
    ("Sec. 1", s1_introduction.section),
    ("Sec. 2", s2_tipping.section),
    ("Sec. 3", s3_lens_tipping.section),
    ("Sec. 4", s4_tangential.section),
    ("Sec. 5", s5_discussion.section),
)
"""(progress name, builder) in the paper's order."""

__all__ = ["SECTIONS", "Context", "QUICK_MARK"]
