"""Two sweep folders of the same sweep file, item by item: the same images and truth (a speed-up changes nothing).

    python scripts/compare_sweeps.py OLD_DIR NEW_DIR

For every item in both: ``truth.csv``, ``scene.toml`` and the sensor PNGs ``cmp``-identical (byte for byte), the
EXRs' pixels bitwise equal and their headers equal but for the timings (``prismlab:seconds``,
``prismlab:cpu_seconds``) and ``prismlab:scene_file`` (the item's staging path, random in every run).  Prints one line per item and a verdict; exit 0 when all are identical, 1 otherwise.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import OpenEXR

BYTES = ("truth.csv", "scene.toml", "before.png", "after.png")
EXRS = ("before.exr", "after.exr")
EXR_TIMING = {"prismlab:seconds", "prismlab:cpu_seconds", "prismlab:scene_file"}  # scene_file: a staging path


def _exr(path: Path) -> tuple[dict, dict]:
    with OpenEXR.File(str(path)) as f:
        header = {k: v for k, v in f.header().items() if k not in EXR_TIMING}
        pixels = {name: np.array(ch.pixels) for name, ch in f.channels().items()}
    return header, pixels


def compare_item(a: Path, b: Path) -> list[str]:
    """What differs between two item folders (empty: nothing)."""
    out = []
    for name in BYTES:
        if (a / name).exists() != (b / name).exists():
            out.append(f"{name}: in one only")
        elif (a / name).exists() and (a / name).read_bytes() != (b / name).read_bytes():
            out.append(f"{name}: bytes differ")
    for name in EXRS:
        (ha, pa), (hb, pb) = _exr(a / name), _exr(b / name)
        if sorted(pa) != sorted(pb) or any(pa[c].tobytes() != pb[c].tobytes() for c in pa):
            out.append(f"{name}: pixels differ")
        if repr(ha) != repr(hb):
            out.append(f"{name}: header differs")
    return out


def main() -> int:
    old, new = (Path(p) / "items" for p in sys.argv[1:3])
    ids = sorted({p.name for p in old.iterdir()} & {p.name for p in new.iterdir()})
    bad = 0
    for item in ids:
        diff = compare_item(old / item, new / item)
        bad += bool(diff)
        print(f"{item}: {'; '.join(diff) if diff else 'identical (' + ', '.join(BYTES + EXRS) + ')'}")
    print(f"{len(ids)} items compared, {bad} differ")
    return 1 if bad or not ids else 0


if __name__ == "__main__":
    sys.exit(main())
