"""matplotlib, set up once for every figure prismlab draws (the Agg backend: no display), and the one PNG
saver.  pyplot is imported when a figure is first drawn (seconds on a loaded machine: not paid by a command
that refuses its input first)."""
from __future__ import annotations

import io

DPI = 150
"""The report's figures' resolution (dots per inch)."""


def pyplot():
    """matplotlib's pyplot on the Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def png_bytes(fig, dpi: int = DPI) -> bytes:
    """``fig`` as PNG bytes; the figure is closed."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    pyplot().close(fig)
    return buf.getvalue()
