"""``prismlab score``: any pipeline's detections against the exact truth of every item of a sweep.

Each exposure's detections are matched one-to-one to its targets' centroid truth (``truth.csv``),
nearest pairs first, within half the smallest spacing of the true images.  Per item and per value of
every varied key: completeness (matched / targets), false detections (unmatched), RMS and worst error,
bias (mean dx, dy).  Pixels: OpenCV.  Writes ``score.md``, ``score.json``, ``score.png`` into the sweep folder
(``scorecard``); the detections: ``detections``.
"""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..outputs import commit
from ..outputs.atomic import write_bytes
from ..render_folder import EXPOSURES
from ..scene import reader
from ..scene.errors import InputError
from ..scene.frames import PIXEL_CONVENTION
from ..analysis.truth import TRUTH_COLUMNS
from .items import TEXT_COLUMNS, TRUTH_CSV, read_truth_table, truth_rows
from .detections import (analyzer_detections, detections_bounds, opencv_detections, read_detections,
                         read_detections_within)
from .scorecard import _json, score_markdown, score_png
from .sweep_folder import ITEMS_DIR, complete_items, sweep_entries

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

@dataclass
class ScoreResult:
    data: dict[str, Any]
    lines: list[str]


def _truth_points(item_dir: Path) -> dict[str, np.ndarray]:
    _, _, numbers = read_truth_table(item_dir / TRUTH_CSV)
    columns = [c for c in TRUTH_COLUMNS if c not in TEXT_COLUMNS]
    return {e: numbers[:, [columns.index(f"x_centroid_{e}"), columns.index(f"y_centroid_{e}")]] for e in EXPOSURES}


# The first reading of a detections file, before any item's own file is opened, is bounded by the fewest rows
# the sweep's truth tables can hold as their sizes count them (ASCII lines of at most TRUTH_TABLE.max_line_chars
# characters and a newline): never above the exact bound of a sweep whose items are complete, so it refuses what
# the exact reading would; a file beyond it, or any refusal of the reader (they name the exact bound: ``what``
# marks them), is left to the exact reading after the truth tables' lines are counted.
_PENDING = "detections file (its bound pending: 5c1e)"


def _complete_items_and_detections(folder: Path, detections: Path, reads_images: bool
                                   ) -> tuple[dict[str, Any], list[dict[str, Any]], dict[tuple[str, str], np.ndarray]]:
    """``complete_items`` and the detections file read within the bound of its true images (``read_detections``),
    the detections first: within the fewest rows that ``sweep.json``'s items' truth tables can hold by their sizes
    (no item's file opened), a bad row refused at once; a longer file and the reader's refusals (they name the
    exact bound) left to the exact reading, after the complete items' truth tables' lines are counted (none
    parsed).  A file read whole the first time is not read again if the exact bound holds it."""
    _, entries = sweep_entries(folder)
    fewest, line_bytes, base = 0, reader.TRUTH_TABLE.max_line_chars + 1, os.fspath(folder / ITEMS_DIR)
    for entry in entries:
        try:
            size = os.stat(f"{base}/{entry['id']}/{TRUTH_CSV}").st_size  # no Path per item: 10 000 in ~0.05 s
        except OSError:
            continue
        fewest += max(0, -(-size // line_bytes) - 1)  # its lines, less the header
    bounds = dataclasses.replace(detections_bounds(len(EXPOSURES) * fewest), what=_PENDING)
    ids = {entry["id"] for entry in entries}
    try:
        first = read_detections_within(detections, ids, bounds)
    except InputError as exc:
        if _PENDING in str(exc):
            first = None  # refused by the reader within the estimate: the exact reading names the exact bound
        else:
            raise
    record, items = complete_items(folder, reads_images)
    true_images = len(EXPOSURES) * sum(truth_rows(item["dir"] / TRUTH_CSV) for item in items)
    complete = {item["id"] for item in items}
    if first is not None and complete == ids and first[1] <= detections_bounds(true_images).max_lines:
        return record, items, first[0]  # what the exact reading would give
    return record, items, read_detections(detections, complete, true_images)


def score_dir(folder: Path, detections: Path | None = None, baseline: str | None = None,
              images: str = "auto") -> ScoreResult:
    """Score the pipelines on every complete item of a sweep folder; write score.md, score.json, score.png."""
    if images not in ("auto", "exr", "png"):
        raise InputError(f"--images: must be auto, exr or png, got {images!r}")
    if baseline not in (None, "opencv"):
        raise InputError(f"--baseline: must be opencv, got {baseline!r}")
    folder = Path(folder)
    reads_images = detections is None or baseline is not None
    if detections is None:
        record, items = complete_items(folder, reads_images)
        given = None
    else:
        record, items, given = _complete_items_and_detections(folder, detections, reads_images)
    keys = list(record["sweep"].get("varied_keys", []))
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
