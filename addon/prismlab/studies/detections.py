"""A pipeline's detections for ``prismlab score``: a detections file (header ``item, exposure, x, y``, OpenCV px)
read through the one bounded reader within a bound set by the sweep's true images, or found by prismlab's
analyzer or OpenCV's baseline in an item's images."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..render_folder import EXPOSURE_FILES, EXPOSURES
from ..scene import reader
from ..scene.errors import InputError, shorten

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
    return read_detections_within(path, items, detections_bounds(true_images))[0]


def read_detections_within(path: Path, items: set[str], bounds: reader.Bounds
                           ) -> tuple[dict[tuple[str, str], np.ndarray], int]:
    """``read_detections`` within ``bounds``; and the file's lines as the reader counts them."""
    header: list[str] | None = None
    lines = 0
    parts: dict[tuple[str, str], list[np.ndarray]] = {}
    for chunk in reader.csv_chunks(path, bounds):
        lines = chunk.number + chunk.count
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
    return {k: np.concatenate(v) for k, v in parts.items()}, lines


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
