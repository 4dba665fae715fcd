"""The exact trace's truth of every target as a table: ``prismlab truth SCENE`` and a sweep item's ``truth.csv``."""
from __future__ import annotations

from ..scene.frames import PIXEL_CENTRES
from ..optics.trace import truth
from ..scene.model import Scene
from ..outputs.tables import Table

TRUTH_COLUMNS = (
    "label", "semidiagonal", "index", "beta_deg",
    "x_point_before", "y_point_before", "x_point_after", "y_point_after",
    "x_centroid_before", "y_centroid_before", "x_centroid_after", "y_centroid_after",
)


def truth_table(scene: Scene) -> Table:
    """One row per target: point and centroid truth of both exposures (OpenCV pixels)."""
    rows = []
    for t in truth(scene):
        rows.append(
            (t.target.label, t.target.semidiagonal, t.target.index, t.target.beta_deg,
             *t.point_before, *t.point_after, *t.centroid_before, *t.centroid_after)
        )
    digits = {c: 6 for c in TRUTH_COLUMNS[4:]}
    digits["beta_deg"] = 4
    return Table(
        TRUTH_COLUMNS,
        tuple(rows),
        title=f"Exact image positions: {scene.title or scene.source}",
        digits=digits,
        notes=(f"Pixels: OpenCV convention ({PIXEL_CENTRES}).",
               "point = chief ray to the target's centre; centroid = area centroid of the exact image of its outline."),
    )
