"""The exact trace's truth of every target as a table: ``prismlab truth SCENE`` and a sweep item's ``truth.csv``;
of a board scene (its target moves), every feature's exact image in every capture."""
from __future__ import annotations

from ..optics.captures import capture_truth, poses
from ..scene.frames import PIXEL_CENTRES, PIXEL_CONVENTION
from ..optics.trace import truth
from ..scene.model import Scene
from ..outputs.tables import Table

TRUTH_COLUMNS = (
    "label", "semidiagonal", "index", "beta_deg",
    "x_point_before", "y_point_before", "x_point_after", "y_point_after",
    "x_centroid_before", "y_centroid_before", "x_centroid_after", "y_centroid_after",
)


def truth_table(scene: Scene) -> Table:
    """One row per target: point and centroid truth of both exposures (OpenCV pixels); a board scene's
    ``captures_truth_table``."""
    if scene.target.MOVES:
        return captures_truth_table(scene)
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


def captures_truth_table(scene: Scene) -> Table:
    """``prismlab truth`` of a board scene: every feature's exact image in every capture, and its forward check."""
    rows = []
    for k, (points, px, miss) in enumerate(capture_truth(scene)):
        for i, (p, q, m) in enumerate(zip(points, px, miss)):
            rows.append((k, i, float(p[0]), float(p[1]), float(q[0]), float(q[1]), float(m)))
    return Table(("capture", "id", "X_mm", "Y_mm", "x_px", "y_px", "forward_check_px"), tuple(rows),
                 title=f"Exact images of the {scene.target.KIND} board's features in {len(poses(scene))} captures",
                 digits={"X_mm": 3, "Y_mm": 3, "x_px": 6, "y_px": 6}, places=3,
                 notes=(f"Pixels: {PIXEL_CONVENTION}.",))
