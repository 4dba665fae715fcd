"""The sweep folder's contract, written by ``sweep`` and read by ``score`` (and by anyone scoring a pipeline):
``sweep.json`` (format ``prismlab-sweep/1``: the sweep and its items' ids and digests), ``manifest.csv``,
``items/<id>/`` each with ``item.json`` (``prismlab-sweep-item/1``), ``scene.toml``, the render folder's
files and ``truth.csv`` (the exact trace's truth; pixel coordinates follow OpenCV); ``.staging`` and
``.lock`` while a sweep runs (docs/sweeps.md)."""
from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from ..analysis.truth import truth_table
from ..scene.errors import InputError
from ..scene.frames import PIXEL_CONVENTION
from ..scene.model import Scene

SWEEP_FORMAT = "prismlab-sweep/1"
ITEM_FORMAT = "prismlab-sweep-item/1"
SWEEP_JSON = "sweep.json"
MANIFEST = "manifest.csv"
ITEMS_DIR = "items"
STAGING_DIR = ".staging"
LOCK_FILE = ".lock"
ITEM_JSON = "item.json"
TRUTH_CSV = "truth.csv"
ITEM_SCENE = "scene.toml"


def truth_csv(scene: Scene) -> str:
    """``truth.csv``: the exact trace's point and centroid truth of every target, both exposures."""
    return f"# {PIXEL_CONVENTION}\n" + truth_table(scene).to_csv()


def read_truth_csv(path: Path) -> list[dict[str, Any]]:
    """Rows of a ``truth.csv``, numbers as floats."""
    lines = [line for line in path.read_text(encoding="utf-8").splitlines() if not line.startswith("#")]
    rows = []
    for row in csv.DictReader(lines):
        rows.append({k: (v if k in ("label", "semidiagonal") else float(v)) for k, v in row.items()})
    return rows


def complete_items(folder: Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """``sweep.json``'s record and its complete items (rendered, digest as recorded), each with its ``dir``."""
    path = folder / SWEEP_JSON
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except OSError:
        raise InputError(f"{path}: missing; not a sweep folder (prismlab sweep --out)") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not valid JSON ({exc})") from None
    items = []
    for entry in record.get("sweep", {}).get("items", []):
        item_dir = folder / ITEMS_DIR / entry["id"]
        try:
            info = json.loads((item_dir / ITEM_JSON).read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            continue  # not rendered (yet)
        if info.get("digest") != entry.get("digest"):
            continue
        items.append({**entry, "dir": item_dir})
    if not items:
        raise InputError(f"{folder}: no complete items to score")
    return record, items
