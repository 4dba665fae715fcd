"""``prismlab score``: any pipeline's detections against the exact truth of every item of a sweep.

Each exposure's detections are matched one-to-one to its targets' centroid truth (``truth.csv``),
nearest pairs first, within half the smallest spacing of the true images.  Per item and per value of
every varied key: completeness (matched / targets), false detections (unmatched), RMS and worst error,
bias (mean dx, dy).  Pixels: OpenCV.  Writes ``score.md``, ``score.json``, ``score.png`` into the sweep folder.
"""
from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..outputs import commit
from ..outputs.atomic import write_bytes
from ..render_folder import EXPOSURE_FILES, EXPOSURES
from ..scene import reader
from ..scene.errors import InputError, shorten
from ..scene.frames import PIXEL_CONVENTION
from ..analysis.truth import TRUTH_COLUMNS
from .items import TEXT_COLUMNS, TRUTH_CSV, read_truth_table, truth_rows
from .sweep_folder import complete_items

SCORE_FORMAT = "prismlab-score/1"
MIN_MATCH_RADIUS_PX = 1.0
SCORE_FILES = ("score.json", "score.md", "score.png")


@dataclass
class Stats:
    """Scores of a set of (truth, detection) matches."""

    targets: int = 0
    matched: int = 0
    false: int = 0
    dx: list[float] | None = None
    dy: list[float] | None = None

    def add(self, other: "Stats") -> None:
        self.targets += other.targets
        self.matched += other.matched
        self.false += other.false
        self.dx = (self.dx or []) + (other.dx or [])
        self.dy = (self.dy or []) + (other.dy or [])

    def to_dict(self) -> dict[str, Any]:
        dx, dy = np.array(self.dx or []), np.array(self.dy or [])
        err = np.hypot(dx, dy)
        nan = float("nan")
        return {
            "targets": self.targets,
            "matched": self.matched,
            "completeness": self.matched / self.targets if self.targets else nan,
            "false_detections": self.false,
            "rms_px": float(np.sqrt(np.mean(err**2))) if err.size else nan,
            "worst_px": float(err.max()) if err.size else nan,
            "bias_x_px": float(dx.mean()) if dx.size else nan,
            "bias_y_px": float(dy.mean()) if dy.size else nan,
        }


def match(truth: np.ndarray, found: np.ndarray) -> tuple[list[tuple[int, int]], float]:
    """One-to-one matches (truth index, detection index), nearest first, within the match radius."""
    truth = np.asarray(truth, float).reshape(-1, 2)
    found = np.asarray(found, float).reshape(-1, 2)
    if len(truth) > 1:
        d = np.hypot(*(truth[:, None, :] - truth[None, :, :]).transpose(2, 0, 1))
        d[np.diag_indices(len(truth))] = np.inf
        radius = max(MIN_MATCH_RADIUS_PX, 0.5 * float(d.min()))
    else:
        radius = 10.0 * MIN_MATCH_RADIUS_PX
    if not len(truth) or not len(found):
        return [], radius
    dist = np.hypot(*(truth[:, None, :] - found[None, :, :]).transpose(2, 0, 1))
    pairs = sorted((float(dist[i, j]), i, j) for i, j in zip(*np.nonzero(dist <= radius)))
    used_t, used_f, out = set(), set(), []
    for _, i, j in pairs:
        if i not in used_t and j not in used_f:
            used_t.add(i)
            used_f.add(j)
            out.append((int(i), int(j)))
    return out, radius


def score_exposure(truth: np.ndarray, found: np.ndarray) -> Stats:
    pairs, _ = match(truth, found)
    truth = np.asarray(truth, float).reshape(-1, 2)
    found = np.asarray(found, float).reshape(-1, 2)
    return Stats(len(truth), len(pairs), len(found) - len(pairs),
                 [float(found[j, 0] - truth[i, 0]) for i, j in pairs],
                 [float(found[j, 1] - truth[i, 1]) for i, j in pairs])


# --------------------------------------------------------------------------- detections


# A pipeline reports each true image once and perhaps some false detections: a detections file with more rows
# than this per true image of the sweep (and DETECTIONS_SLACK_ROWS more) is no pipeline's output, and is refused
# by its line count before the numbers of the rows beyond are read.  A bad last row is found after reading what
# the sweep allows (~1 CPU s per million rows): 10 a true image keep that within a second for a sweep of up to
# ~100 000 true images (~1000 items of Fig. 6; was 100: a 32 MiB file against 204 items took 3-3.5 CPU s).
DETECTIONS_PER_IMAGE = 10
DETECTIONS_SLACK_ROWS = 10_000


def detections_bounds(true_images: int | None) -> reader.Bounds:
    """The bounds of a detections file for a sweep of ``true_images`` (both exposures of every item; None: any)."""
    if true_images is None:
        return reader.DETECTIONS
    lines = DETECTIONS_PER_IMAGE * true_images + DETECTIONS_SLACK_ROWS + 1  # and the header
    return dataclasses.replace(reader.DETECTIONS, what=f"detections file for {true_images} true images",
                               max_lines=min(lines, reader.DETECTIONS.max_lines))


def read_detections(path: Path, items: set[str], true_images: int | None = None) -> dict[tuple[str, str], np.ndarray]:
    """A detections file: header ``item, exposure, x, y`` (OpenCV px), one row per detection; read through the
    one bounded reader (``scene.reader.DETECTIONS``; at most ``DETECTIONS_PER_IMAGE`` rows per true image and
    ``DETECTIONS_SLACK_ROWS`` more) a chunk of rows at a time, each column checked whole."""
    header: list[str] | None = None
    parts: dict[tuple[str, str], list[np.ndarray]] = {}
    for chunk in reader.csv_chunks(path, detections_bounds(true_images)):
        skip = 0
        if header is None:
            first = chunk.first_row()
            if first is None:
                continue
            header, skip = [h.strip() for h in first[1]], 1
            col = _columns_of(path, header)
        for key, xy in _detection_rows(path, chunk, skip, col, items).items():
            parts.setdefault(key, []).append(xy)
    if header is None:
        _columns_of(path, [])
    return {k: np.concatenate(v) for k, v in parts.items()}


def _columns_of(path: Path, header: list[str]) -> list[int]:
    """Where the header has ``item``, ``exposure``, ``x``, ``y``."""
    need = ("item", "exposure", "x", "y")
    missing = [c for c in need if c not in header]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}; expected a header item,exposure,x,y")
    return [header.index(c) for c in need]


def _detection_rows(path: Path, chunk: reader.CsvChunk, skip: int, col: list[int],
                    items: set[str]) -> dict[tuple[str, str], np.ndarray]:
    """One chunk's detections (its rows after the first ``skip``) by (item, exposure): a plain chunk's columns
    checked whole (``_plain_detections``); any other chunk, or one with a bad row, row by row, the first bad
    row refused naming its line."""
    cells = chunk.cells(skip)
    if cells is not None and cells.fields > max(col):
        found = _plain_detections(cells, col, items)
        if found is not None:
            return found
    numbers, rows = chunk.numbers[skip:], chunk.rows[skip:]

    def refuse(k: int, what: str) -> InputError:
        return InputError(f"{path}: row {numbers[k]}: {what}")

    width = max(col) + 1
    short = next((k for k, row in enumerate(rows) if len(row) < width), None)
    if short is not None:
        raise refuse(short, "expected item, exposure and two numbers x, y")
    item, exposure = ([row[c].strip() for row in rows] for c in col[:2])
    try:
        xy = np.array([(row[col[2]], row[col[3]]) for row in rows], dtype=float).reshape(-1, 2)
    except ValueError:
        k = next(k for k, row in enumerate(rows) if not _numbers(row[col[2]], row[col[3]]))
        raise refuse(k, "expected item, exposure and two numbers x, y") from None
    for values, known, what in ((item, items, "item {} is not an item of the sweep"),
                                (exposure, set(EXPOSURES), "exposure must be before or after, got {}")):
        unknown = set(values) - known
        if unknown:
            k = next(k for k, v in enumerate(values) if v in unknown)
            raise refuse(k, what.format(shorten(repr(values[k]), 40)))
    if not np.all(np.isfinite(xy)):
        raise refuse(int(np.argmin(np.isfinite(xy).all(axis=1))), "x and y must be finite")
    names, which = np.unique(np.array([f"{i}\t{e}" for i, e in zip(item, exposure)]), return_inverse=True)
    order = np.argsort(which, kind="stable")  # each (item, exposure)'s rows together, in file order
    bounds = np.searchsorted(which[order], np.arange(len(names) + 1))
    return {tuple(str(name).split("\t")): xy[order[a:b]] for name, a, b in zip(names, bounds[:-1], bounds[1:])}


def _plain_detections(cells: reader.PlainCells, col: list[int], items: set[str]
                      ) -> dict[tuple[str, str], np.ndarray] | None:
    """The detections of the columns ``col`` (item, exposure, x, y) of a plain chunk's ``cells`` as
    ``_detection_rows`` gives them (keys in the same order, each key's rows in file order), checked whole:
    the numbers read from the text in place (``PlainCells.floats``: as ``float`` reads them), the items and
    exposures as their distinct values; None if a cell is too wide or any row is bad (the rows then name it)."""
    item, exposure = cells.texts(col[0]), cells.texts(col[1])
    if item is None or exposure is None:
        return None
    try:
        x, y = cells.floats(col[2]), cells.floats(col[3])
    except ValueError:
        return None
    if x is None or y is None:
        return None
    xy = np.stack([x, y], axis=1)
    if not np.isfinite(xy).all():
        return None
    codes, names = [], []
    for values, known in ((item, items), (exposure, set(EXPOSURES))):
        raw, inverse = _distinct(values)
        stripped = [name.decode("ascii").strip() for name in raw.tolist()]
        distinct = sorted(set(stripped))
        if not set(distinct) <= known:
            return None
        index = {name: k for k, name in enumerate(distinct)}
        codes.append(np.array([index[name] for name in stripped], np.intp)[inverse.ravel()])
        names.append(distinct)
    which = codes[0] * len(names[1]) + codes[1]
    order = np.argsort(which, kind="stable")  # each (item, exposure)'s rows together, in file order
    present, starts = np.unique(which[order], return_index=True)
    ends = [*starts[1:], len(order)]
    found = {(names[0][w // len(names[1])], names[1][w % len(names[1])]): xy[order[a:b]]
             for w, a, b in zip(present.tolist(), starts.tolist(), ends)}
    return dict(sorted(found.items(), key=lambda kv: f"{kv[0][0]}\t{kv[0][1]}"))


def _distinct(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(values, return_inverse=True)`` of fixed-width bytes up to 8 wide, in no particular order:
    each cell read as one 64-bit integer (sorting integers, not strings)."""
    width = values.dtype.itemsize
    if width > 8:
        return np.unique(values, return_inverse=True)
    words = np.zeros((len(values), 8), np.uint8)
    words[:, :width] = np.frombuffer(values.tobytes(), np.uint8).reshape(len(values), width)
    _, first, inverse = np.unique(words.view(np.uint64).ravel(), return_index=True, return_inverse=True)
    return values[first], inverse


def _numbers(*texts: str) -> bool:
    try:
        [float(t) for t in texts]
    except ValueError:
        return False
    return True


def _images_of(folder: Path, images: str) -> str:
    if images == "auto":
        return "png" if (folder / "before.png").is_file() else "exr"
    return images


def analyzer_detections(folder: Path, images: str) -> tuple[dict[str, np.ndarray], str]:
    """prismlab's analyzer: its labelled targets and any extra blobs of both exposures (or why it failed)."""
    from ..analysis.measure import analyze_folder

    try:
        analysis = analyze_folder(folder, _images_of(folder, images))
    except InputError as exc:
        return {e: np.zeros((0, 2)) for e in EXPOSURES}, str(exc)
    return {"before": analysis.blobs_before.positions(), "after": analysis.blobs_after.positions()}, ""


def opencv_detections(folder: Path, images: str) -> tuple[dict[str, np.ndarray], str]:
    """OpenCV's baseline: the image thresholded half-way to its (median-filtered) peak, and
    ``cv2.connectedComponentsWithStats`` centroids of the components of 2 px or more."""
    import cv2

    from ..analysis.inputs import read_exposure, read_png_exposure

    kind = _images_of(folder, images)
    out = {}
    for exposure, name in EXPOSURE_FILES.items():
        try:
            if kind == "png":
                image = read_png_exposure(folder / f"{exposure}.png", exposure).image
            else:
                image = read_exposure(folder / name, exposure).image
        except InputError as exc:
            return {e: np.zeros((0, 2)) for e in EXPOSURES}, str(exc)
        peak = float(cv2.medianBlur(image.astype(np.float32), 3).max())
        binary = (image > 0.5 * peak).astype(np.uint8)
        count, _, stats, centroids = cv2.connectedComponentsWithStats(binary, connectivity=8)
        keep = [i for i in range(1, count) if stats[i, cv2.CC_STAT_AREA] >= 2]
        out[exposure] = centroids[keep].reshape(-1, 2).astype(float)
    return out, ""


# --------------------------------------------------------------------------- the scorecard


@dataclass
class ScoreResult:
    data: dict[str, Any]
    lines: list[str]


def _truth_points(item_dir: Path) -> dict[str, np.ndarray]:
    _, _, numbers = read_truth_table(item_dir / TRUTH_CSV)
    columns = [c for c in TRUTH_COLUMNS if c not in TEXT_COLUMNS]
    return {e: numbers[:, [columns.index(f"x_centroid_{e}"), columns.index(f"y_centroid_{e}")]] for e in EXPOSURES}


def score_dir(folder: Path, detections: Path | None = None, baseline: str | None = None,
              images: str = "auto") -> ScoreResult:
    """Score the pipelines on every complete item of a sweep folder; write score.md, score.json, score.png."""
    if images not in ("auto", "exr", "png"):
        raise InputError(f"--images: must be auto, exr or png, got {images!r}")
    if baseline not in (None, "opencv"):
        raise InputError(f"--baseline: must be opencv, got {baseline!r}")
    folder = Path(folder)
    record, items = complete_items(folder, reads_images=detections is None or baseline is not None)
    keys = list(record["sweep"].get("varied_keys", []))
    given = None
    if detections is not None:  # bounded by the true images the truth tables' lines count, before any is parsed
        true_images = len(EXPOSURES) * sum(truth_rows(item["dir"] / TRUTH_CSV) for item in items)
        given = read_detections(detections, {item["id"] for item in items}, true_images)
    truths = {item["id"]: _truth_points(item["dir"]) for item in items}
    pipelines = [detections.stem if detections is not None else "prismlab"]
    if baseline:
        pipelines.append("opencv")

    per_item: dict[str, dict[str, Any]] = {p: {} for p in pipelines}
    pooled: dict[str, dict[str, dict[Any, Stats]]] = {p: {k: {} for k in keys} for p in pipelines}
    overall = {p: Stats() for p in pipelines}
    for item in items:
        truth = truths[item["id"]]
        for p in pipelines:
            error = ""
            if given is not None and p == pipelines[0]:
                found = {e: given.get((item["id"], e), np.zeros((0, 2))) for e in EXPOSURES}
            elif p == "opencv":
                found, error = opencv_detections(item["dir"], images)
            else:
                found, error = analyzer_detections(item["dir"], images)
            stats = Stats()
            for e in EXPOSURES:
                stats.add(score_exposure(truth[e], found[e]))
            overall[p].add(stats)
            for k in keys:
                value = item["varied"].get(k)
                pooled[p][k].setdefault(_hashable(value), Stats()).add(stats)
            per_item[p][item["id"]] = {**stats.to_dict(), "varied": item["varied"], "error": error}

    data = {
        "format": SCORE_FORMAT,
        "pixel_convention": PIXEL_CONVENTION,
        "truth": "area centroid of each target's exact image (truth.csv x/y_centroid_<exposure>)",
        "matching": "one-to-one, nearest first, within half the smallest spacing of the true images "
                    f"(at least {MIN_MATCH_RADIUS_PX} px)",
        "folder": str(folder),
        "sweep_file": record["sweep"].get("sweep_file"),
        "title": record["sweep"].get("title", ""),
        "items_scored": len(items),
        "items_in_sweep": len(record["sweep"].get("items", [])),
        "varied_keys": keys,
        "pipelines": {
            p: {
                "overall": overall[p].to_dict(),
                "by_key": {k: [{"value": v, **s.to_dict()} for v, s in sorted(pooled[p][k].items(), key=_order)]
                           for k in keys},
                "items": per_item[p],
            }
            for p in pipelines
        },
    }
    files = {"score.json": _json(data).encode(), "score.md": score_markdown(data).encode(), "score.png": score_png(data)}
    with commit.writing(folder, SCORE_FILES, "score") as stage:  # the three files, one set: old or new
        for name, content in files.items():
            write_bytes(stage / name, content)
    lines = [f"scored {len(items)} item(s) of {folder}"]
    for p in pipelines:
        o = data["pipelines"][p]["overall"]
        lines.append(f"{p}: completeness {o['completeness']:.3f}, {o['false_detections']} false, RMS {o['rms_px']:.4f} px, "
                     f"worst {o['worst_px']:.4f} px, bias ({o['bias_x_px']:+.4f}, {o['bias_y_px']:+.4f}) px")
    lines += [f"scorecard: {folder / 'score.md'}", f"plot: {folder / 'score.png'}"]
    return ScoreResult(data, lines)


def _hashable(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


def _order(kv: tuple[Any, Stats]) -> tuple:
    v = kv[0]
    return (0, v, "") if isinstance(v, (int, float)) and not isinstance(v, bool) else (1, 0, str(v))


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
