"""The sweep folder's contract, written by ``sweep`` and read by ``score`` (and by anyone scoring a pipeline):
``sweep.json`` (format ``prismlab-sweep/1``: the sweep and its items' ids and digests), ``manifest.csv``,
``items/<id>/`` (each an item's folder: ``items``), ``.staging`` and ``.lock`` while a sweep runs
(docs/sweeps.md)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from ..scene import reader
from ..scene.errors import InputError
from .items import ITEM_JSON, TRUTH_CSV, damaged_file

SWEEP_FORMAT = "prismlab-sweep/1"
SWEEP_JSON = "sweep.json"
MANIFEST = "manifest.csv"
ITEMS_DIR = "items"
STAGING_DIR = ".staging"
LOCK_FILE = ".lock"  # the lock of sweeps before the writer's lock beside the folder (outputs.commit.locked)


def sweep_entries(folder: Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """``sweep.json`` and its list of items (each with its id), no item's own files opened."""
    path = folder / SWEEP_JSON
    if not path.is_file():
        raise InputError(f"{path}: missing; not a sweep folder (prismlab sweep --out)")
    record = reader.load_json(path, reader.SWEEP_RECORD)
    sweep = record.get("sweep") if isinstance(record, dict) else None
    entries = sweep.get("items") if isinstance(sweep, dict) else None
    if not isinstance(entries, list) or not all(isinstance(e, dict) and isinstance(e.get("id"), str)
                                                and e["id"].isdigit() for e in entries):
        raise InputError(f"{path}: not a sweep record (no list of items with their ids)")
    return record, entries


def complete_items(folder: Path, reads_images: bool) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """``sweep.json`` and its complete items; a complete item whose files differ from its ``item.json``'s record
    (the truth table, and the images and scene.json when ``reads_images``) is refused, naming the file."""
    record, entries = sweep_entries(folder)
    items = []
    for entry in entries:
        item_dir = folder / ITEMS_DIR / entry["id"]
        try:
            info = reader.load_json(item_dir / ITEM_JSON, reader.ITEM_RECORD)
        except InputError:
            continue  # not rendered (yet)
        if not isinstance(info, dict) or info.get("digest") != entry.get("digest"):
            continue
        names = None if reads_images else (TRUTH_CSV,)
        bad = damaged_file(item_dir, info, names, digests=tuple(info.get("files", {})) if reads_images else (TRUTH_CSV,))
        if bad is not None:
            raise InputError(f"{bad}: damaged (it differs from {ITEM_JSON}'s record); prismlab sweep on this folder "
                             "renders the item again")
        items.append({**entry, "dir": item_dir})
    if not items:
        raise InputError(f"{folder}: no complete items to score")
    return record, items
