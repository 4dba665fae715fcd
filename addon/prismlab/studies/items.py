"""A sweep item's folder, ``DIR/items/<id>/``: its files, their record in ``item.json`` and the checks that
find a damaged one (docs/sweeps.md).

``item.json`` (written last, before the folder is renamed into place) records each file's size and SHA-256
(``files``).  On resume an item whose files are missing, of another size or whose ``truth.csv`` or
``scene.json`` differ from the record is rendered again; ``score`` refuses, naming the file, any file it
reads that differs from the record.  ``truth.csv`` is read strictly (the columns, one row per label, every
number finite) through the one bounded reader.
"""
from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.truth import TRUTH_COLUMNS, truth_table
from ..scene import model, reader
from ..scene.errors import InputError
from ..scene.frames import PIXEL_CONVENTION

ITEM_FORMAT = "prismlab-sweep-item/1"
ITEM_JSON = "item.json"
TRUTH_CSV = "truth.csv"
ITEM_SCENE = "scene.toml"
CHECKED_ON_RESUME = (TRUTH_CSV, "scene.json", ITEM_SCENE)
"""Small files whose digest is checked on resume (the images: their size)."""
TEXT_COLUMNS = ("label", "semidiagonal")


def truth_csv(scene: model.Scene) -> str:
    """``truth.csv``: the exact trace's point and centroid truth of every target, both exposures; a plain
    CSV (its header first: pandas and spreadsheets read it as it is), OpenCV px as ``sweep.json`` states."""
    return truth_table(scene).to_csv()


def read_truth_csv(path: Path) -> list[dict[str, Any]]:
    """Rows of a ``truth.csv``, numbers as floats; ``InputError`` naming the file if it is damaged (missing,
    empty, other columns, a cell that is not a finite number, a label twice)."""
    labels, texts, numbers = read_truth_table(path)
    names = [c for c in TRUTH_COLUMNS if c not in TEXT_COLUMNS]
    return [{c: (text[TEXT_COLUMNS.index(c)] if c in TEXT_COLUMNS else float(row[names.index(c)])) for c in TRUTH_COLUMNS}
            for text, row in zip(texts, numbers.tolist())]


def read_truth_table(path: Path) -> tuple[list[str], list[tuple[str, ...]], np.ndarray]:
    """A ``truth.csv`` checked as ``read_truth_csv`` checks it, as columns: the labels, each row's text cells
    (``TEXT_COLUMNS``) and its numbers (N, the other columns in order) as ``float`` reads them."""
    if not os.path.lexists(path):
        raise InputError(f"{path}: missing; the item is damaged (prismlab sweep renders it again)")
    rows = reader.csv_rows(path, reader.TRUTH_TABLE)
    _, header = next(rows, (0, []))
    expected = list(TRUTH_COLUMNS)
    if header != expected:
        raise InputError(f"{path}: not a truth table (expected the columns {','.join(expected[:4])},...); "
                         "the item is damaged")
    lines, cells = [], []
    for number, row in rows:
        lines.append(number)
        cells.append(row)
    if not cells:
        raise InputError(f"{path}: no targets; the item is damaged")
    text_at = [expected.index(c) for c in TEXT_COLUMNS]
    number_at = [k for k, c in enumerate(expected) if c not in TEXT_COLUMNS]
    try:  # every row at once; any row refused, the first bad row found one at a time
        if any(len(row) != len(expected) for row in cells):
            raise ValueError
        numbers = np.array([[row[k] for k in number_at] for row in cells], dtype=float)
        labels = [row[0] for row in cells]
        if not np.isfinite(numbers).all() or len(set(labels)) != len(labels):
            raise ValueError
    except ValueError:
        seen: set[str] = set()
        for number, row in zip(lines, cells):
            _check_truth_row(path, number, row, seen)
        labels = [row[0] for row in cells]
        numbers = np.array([[float(row[k]) for k in number_at] for row in cells], dtype=float).reshape(len(cells), -1)
    return labels, [tuple(row[k] for k in text_at) for row in cells], numbers


def _check_truth_row(path: Path, number: int, cells: list[str], labels: set[str]) -> None:
    """One row of a truth table, as ``read_truth_csv`` refuses it (its first fault), its label added to ``labels``."""
    expected = list(TRUTH_COLUMNS)
    if len(cells) != len(expected):
        raise InputError(f"{path}: line {number}: {len(cells)} cells, expected {len(expected)}; the item is damaged")
    try:
        row = {k: (v if k in TEXT_COLUMNS else float(v)) for k, v in zip(expected, cells)}
    except ValueError:
        raise InputError(f"{path}: line {number}: a cell is not a number; the item is damaged") from None
    if not all(math.isfinite(v) for k, v in row.items() if k not in TEXT_COLUMNS):
        raise InputError(f"{path}: line {number}: a number is not finite; the item is damaged")
    if row["label"] in labels:
        raise InputError(f"{path}: line {number}: target {row['label']} appears twice; the item is damaged")
    labels.add(row["label"])


def truth_rows(path: Path) -> int:
    """The rows of a ``truth.csv`` as its lines count them (not parsed: an upper bound that its strict reading,
    ``read_truth_table``, makes exact)."""
    data = reader.read_bytes(path, reader.TRUTH_TABLE)
    return max(0, data.count(b"\n") + (not data.endswith(b"\n")) - 1)


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def files_record(folder: Path) -> dict[str, dict[str, Any]]:
    """``item.json``'s ``files``: size and SHA-256 of every file of the item folder."""
    return {p.name: {"bytes": p.stat().st_size, "sha256": sha256(p)}
            for p in sorted(Path(folder).iterdir()) if p.is_file() and p.name != ITEM_JSON}


def damaged_file(folder: Path, info: dict[str, Any], names: tuple[str, ...] | None = None,
                 digests: tuple[str, ...] = CHECKED_ON_RESUME) -> Path | None:
    """The first file of ``folder`` that differs from ``item.json``'s record ``info`` (missing, another size,
    or for ``digests`` another SHA-256), or None; ``names``: the files to check (default: every one recorded).
    An item recorded before the files were (no ``files``): only its truth table is checked."""
    record = info.get("files")
    if not isinstance(record, dict):
        try:
            read_truth_csv(Path(folder) / TRUTH_CSV)
        except InputError:
            return Path(folder) / TRUTH_CSV
        return None
    for name in names if names is not None else sorted(record):
        path, want = Path(folder) / name, record.get(name)
        if not isinstance(want, dict):
            continue
        try:
            if not path.is_file() or path.is_symlink() or path.stat().st_size != want.get("bytes"):
                return path
            if name in digests and sha256(path) != want.get("sha256"):
                return path
        except OSError:
            return path
    return None
