"""matplotlib, set up once for every figure prismlab draws (the Agg backend: no display), and the one PNG
saver."""
from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

DPI = 150
"""The report's figures' resolution (dots per inch)."""


def png_bytes(fig, dpi: int = DPI) -> bytes:
    """``fig`` as PNG bytes; the figure is closed."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return buf.getvalue()
