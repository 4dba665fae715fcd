"""``prismlab score``'s scorecard: ``score.json``, ``score.md`` and ``score.png`` of a score's data."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

def _json(data: Any) -> str:
    def clean(x: Any) -> Any:
        if isinstance(x, float) and not math.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        return x

    return json.dumps(clean(data), indent=2) + "\n"


def _f(v: Any, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


_COLS = (("completeness", "complete", 3), ("false_detections", "false", 0), ("rms_px", "RMS px", 4),
         ("worst_px", "worst px", 4), ("bias_x_px", "bias x px", 4), ("bias_y_px", "bias y px", 4))


def score_markdown(data: dict[str, Any]) -> str:
    pipelines = list(data["pipelines"])
    out = [f"# Scorecard: {data['sweep_file']}", "",
           f"{data['items_scored']} of {data['items_in_sweep']} items scored; truth: {data['truth']}; "
           f"matching: {data['matching']}. Pixels: {data['pixel_convention']}.", "", "## Overall", "",
           "| pipeline | " + " | ".join(c[1] for c in _COLS) + " |", "|---|" + "---:|" * len(_COLS)]
    for p in pipelines:
        o = data["pipelines"][p]["overall"]
        out.append(f"| {p} | " + " | ".join(_f(o[c], d) for c, _, d in _COLS) + " |")
    for k in data["varied_keys"]:
        out += ["", f"## By {k}", "",
                f"| {k} | " + " | ".join(f"{p} {c[1]}" for p in pipelines for c in _COLS) + " |",
                "|---:|" + "---:|" * (len(_COLS) * len(pipelines))]
        rows = {p: data["pipelines"][p]["by_key"][k] for p in pipelines}
        for n in range(len(rows[pipelines[0]])):
            value = rows[pipelines[0]][n]["value"]
            out.append(f"| {_f(value, 4)} | " + " | ".join(_f(rows[p][n][c], d) for p in pipelines for c, _, d in _COLS) + " |")
    out += ["", "## Items", "",
            "| item | " + " | ".join(data["varied_keys"]) + " | "
            + " | ".join(f"{p} {c[1]}" for p in pipelines for c in _COLS) + " |",
            "|---|" + "---:|" * (len(data["varied_keys"]) + len(_COLS) * len(pipelines))]
    for item_id, first in data["pipelines"][pipelines[0]]["items"].items():
        cells = [_f(first["varied"].get(k), 4) for k in data["varied_keys"]]
        cells += [_f(data["pipelines"][p]["items"][item_id][c], d) for p in pipelines for c, _, d in _COLS]
        out.append(f"| {item_id} | " + " | ".join(cells) + " |")
    errors = [(p, i, s["error"]) for p in pipelines for i, s in data["pipelines"][p]["items"].items() if s["error"]]
    if errors:
        out += ["", "## Failures", ""] + [f"- {p}, item {i}: {e.splitlines()[0]}" for p, i, e in errors]
    return "\n".join(out) + "\n"


_SCORE_RC = {"font.size": 11, "axes.titlesize": 11, "axes.labelsize": 11, "legend.fontsize": 10}


def score_png(data: dict[str, Any]) -> bytes:
    """``score_figure`` as PNG bytes (score.png)."""
    from ..report.plots import png_bytes, pyplot  # matplotlib only when drawing

    with pyplot().rc_context(_SCORE_RC):
        return png_bytes(score_figure(data), dpi=120)


def score_figure(data: dict[str, Any]):
    """RMS and worst error against each varied key, one panel per key, every pipeline; titled, with one
    legend below the panels (never over a point)."""
    from ..report.plots import pyplot  # matplotlib only when drawing

    plt = pyplot()
    keys = data["varied_keys"] or ["item"]
    with plt.rc_context(_SCORE_RC):
        fig, axes = plt.subplots(1, len(keys), figsize=(max(6.4, 5.2 * len(keys)), 4.8), squeeze=False,
                                 layout="constrained")
        for ax, k in zip(axes[0], keys):
            for n, (p, pdata) in enumerate(data["pipelines"].items()):
                colour = f"C{n}"
                items = list(pdata["items"].items())
                if k == "item":
                    xs = list(range(len(items)))
                else:
                    xs = [s["varied"].get(k) for _, s in items]
                numeric = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in xs)
                if not numeric:
                    xs = [str(x) for x in xs]
                ax.scatter(xs, [s["rms_px"] for _, s in items], s=22, color=colour, alpha=0.7,
                           label=f"{p}: RMS of an item")
                ax.scatter(xs, [s["worst_px"] for _, s in items], s=26, color=colour, marker="x", alpha=0.7,
                           label=f"{p}: worst of an item")
                if k != "item" and numeric and len({*xs}) < len(xs):
                    rows = pdata["by_key"][k]
                    ax.plot([r["value"] for r in rows], [r["rms_px"] for r in rows], color=colour,
                            label=f"{p}: RMS per value")
            ax.set_xlabel(k)
            ax.set_ylabel("error against the centroid truth (px)")
            if any(y > 0 for _, pdata in data["pipelines"].items() for s in pdata["items"].values()
                   for y in (s["rms_px"], s["worst_px"]) if math.isfinite(y)):
                ax.set_yscale("log")  # else nothing to draw on a log axis (none matched, or exact): linear
            ax.grid(True, alpha=0.3)
        title = data.get("title") or Path(str(data.get("sweep_file") or data["folder"])).stem
        fig.suptitle(f"{title}: detections against the exact truth ({data['items_scored']} items)")
        handles, labels = axes[0][0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 3), frameon=False)
    return fig
