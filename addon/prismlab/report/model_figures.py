"""Figs. 1-4 of the paper drawn from the model tables (``model_tables.fig1`` .. ``fig4``), as PNG bytes.

Washer's model is drawn solid, the exact trace's columns (``*_exact*``) dashed
in the same colour where the table has them.  Fig. 1: eps_P and eps_T against
beta; Fig. 2: f eps_0 and f eps_T against beta; Fig. 3: D_P, D_T and
D_T - D_P over the principal-section diameter; Fig. 4: curves 1-5 over the
diameter and, beside them, the central image of each curve.
"""
from __future__ import annotations

from typing import Sequence


from ..outputs.tables import Table
from . import model_tables
from .plots import png_bytes, pyplot

COLOURS = ("#c0392b", "#1f5fa8", "#2e8b57", "#8e44ad", "#d68910")

Points = tuple[str, Sequence[float], Sequence[float], str, int]
"""Measured points drawn on a figure: (label, x values, y values, marker, colour index)."""


def _points(ax, points: Sequence[Points]) -> None:
    for label, xs, ys, marker, colour in points:
        ax.plot(list(xs), list(ys), marker, color=COLOURS[colour % len(COLOURS)], ms=6, mfc="none", mew=1.2,
                label=label)


def _curves(ax, table: Table, x: str, series: tuple[tuple[str, str, str | None], ...]) -> None:
    """Plot (model column, label, exact column or None) against ``x``: model solid, exact dashed."""
    xs = table.column(x)
    for colour, (column, label, exact) in zip(COLOURS, series):
        ax.plot(xs, table.column(column), "-", color=colour, lw=1.2, label=label)
        if exact is not None:
            ax.plot(xs, table.column(exact), "--", color=colour, lw=1.0, label=f"{label}: exact trace")
    ax.axhline(0.0, color="0.7", lw=0.5)
    ax.legend(fontsize=7)


SYMBOLS = (("eps_P", "ε_P"), ("eps_T", "ε_T"), ("eps_0", "ε₀"), ("eps_r", "ε_r"), ("eps_t", "ε_t"),
           ("beta", "β"), ("D_T - D_P", "D_T − D_P"))


def title(text: str, mark: str = "") -> str:
    """A figure's title in the paper's symbols, with the --quick mark on a line of its own when there is one."""
    for machine, symbol in SYMBOLS:
        text = text.replace(machine, symbol)
    return f"{text}\n{mark}" if mark else text


def _finish(fig, ax, table: Table, xlabel: str, ylabel: str, mark: str = "") -> bytes:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title(table.title, mark), fontsize=8, color="#b3261e" if mark else "black")
    fig.tight_layout()
    return png_bytes(fig)


def fig1_png(table: Table, points: Sequence[Points] = (), mark: str = "") -> bytes:
    """Fig. 1: eps_P (Eq. 7) and the neutralizing tipping eps_T against beta, minutes of arc."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    _points(ax, points)
    _curves(ax, table, "beta_deg", (("eps_P_arcmin", "ε_P", "eps_P_exact_arcmin"), ("eps_T_arcmin", "ε_T", None)))
    return _finish(fig, ax, table, "β (deg)", "minutes of arc", mark)


def fig2_png(table: Table, points: Sequence[Points] = (), mark: str = "") -> bytes:
    """Fig. 2: the principal point (f eps_0) and the point of symmetry (f eps_T) against beta, mm."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    _points(ax, points)
    _curves(ax, table, "beta_deg", (("f_eps0_mm", "f ε₀ (principal point)", None),
                                    ("f_eps_T_mm", "f ε_T (point of symmetry)", None)))
    ax.set_ylim(0.0, None)
    return _finish(fig, ax, table, "β (deg)", "mm from the principal point of autocollimation", mark)


def fig3_png(table: Table, points: Sequence[Points] = (), mark: str = "") -> bytes:
    """Fig. 3: D_P, D_T and D_T - D_P over the diameter (beta > 0 toward the apex side IV), mm."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    _points(ax, points)
    _curves(ax, table, "beta_deg", (("D_P_mm", "D_P", "D_P_exact_mm"), ("D_T_mm", "D_T", "D_T_exact_mm"),
                                    ("D_T_minus_D_P_mm", "D_T − D_P", "D_T_minus_D_P_exact_mm")))
    return _finish(fig, ax, table, "β (deg): negative toward III (base), positive toward IV (apex)", "distortion (mm)",
                   mark)


def fig4_png(table: Table, central_images: tuple[tuple[str, float, float], ...], points: Sequence[Points] = (),
             measured_bars: Sequence[float] | None = None, mark: str = "") -> bytes:
    """Fig. 4: curves 1-5 over the diameter, and each curve's central image (model and exact) as bars;
    ``points`` and ``measured_bars`` (one per curve) drawn from the photographs."""
    plt = pyplot()
    fig, (ax, bars) = plt.subplots(1, 2, figsize=(10.5, 4.6), gridspec_kw={"width_ratios": (2.2, 1)})
    _points(ax, points)
    series = tuple((f"D_curve{k}_mm", f"{k}: {name}", f"D_curve{k}_exact_mm")
                   for k, (name, _, _) in enumerate(central_images, start=1))
    _curves(ax, table, "beta_deg", series)
    ax.legend(fontsize=6, loc="lower right", ncol=2)
    ax.set_xlabel("β (deg): negative toward III (base), positive toward IV (apex)")
    ax.set_ylabel("distortion from the central image (mm)")
    ax.set_title(title(table.title, mark), fontsize=8, color="#b3261e" if mark else "black")
    ks = range(1, len(central_images) + 1)
    h = 0.4 if measured_bars is None else 0.27
    bars.barh([k - h / 2 - (h / 2 if measured_bars is not None else 0) for k in ks], [m for _, m, _ in central_images],
              height=h, color=COLOURS, label="model")
    bars.barh([k + h / 2 - (h / 2 if measured_bars is not None else 0) for k in ks], [e for _, _, e in central_images],
              height=h, color=COLOURS, alpha=0.45, hatch="//", label="exact trace")
    if measured_bars is not None:
        bars.barh([k + h for k in ks], list(measured_bars), height=h, color="none", edgecolor=COLOURS, lw=1.2,
                  label="measured (photographs)")
    bars.set_yticks(list(ks), [f"curve {k}" for k in ks])
    bars.invert_yaxis()
    bars.set_xlabel("central image from the principal point of\nautocollimation, toward the base (mm)")
    bars.legend(fontsize=7)
    fig.tight_layout()
    return png_bytes(fig)


def fig8_png(betas: Sequence[float], model: dict[str, Sequence[float]], exact: dict[str, Sequence[float]],
             measured: dict[str, Sequence[float]], text: str, mark: str = "") -> bytes:
    """Fig. 8: eps_r/eps_0 (x) and eps_t/eps_0 (o) against beta, Washer solid, exact dashed, measured points."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for colour, (key, label, marker) in zip(COLOURS, (("eps_r", "ε_r/ε₀", "x"), ("eps_t", "ε_t/ε₀", "o"))):
        ax.plot(list(betas), list(model[key]), "-", color=colour, lw=1.2, label=f"{label}: Washer (Eqs. 7, 8)")
        ax.plot(list(betas), list(exact[key]), "--", color=colour, lw=1.0, label=f"{label}: exact trace")
        ax.plot(list(betas), list(measured[key]), marker, color=colour, ms=7, mfc="none", mew=1.2,
                label=f"{label}: measured")
    ax.set_xlabel("β (deg)")
    ax.set_ylabel("deviation / ε₀")
    ax.set_title(title(text, mark), fontsize=8, color="#b3261e" if mark else "black")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return png_bytes(fig)


def model_figures() -> dict[str, bytes]:
    """file name -> PNG of Figs. 1-4."""
    fig4, central = model_tables.fig4_with_central_images()
    return {
        "fig1.png": fig1_png(model_tables.fig1()),
        "fig2.png": fig2_png(model_tables.fig2()),
        "fig3.png": fig3_png(model_tables.fig3()),
        "fig4.png": fig4_png(fig4, central),
    }
