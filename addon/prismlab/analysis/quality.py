"""When a measurement is poor: the warnings of ``prismlab analyze``, as values (``cli`` prints them).

* targets of the layout not found (before) or not matched (after), and blobs matching no target;
* the RMS error against the exact centroid truth above ``rms_limit_px`` in an exposure;
* a scene with a prism whose after exposure shows no displacement: the median measured
  before-to-after displacement is below a tenth of the exact one (the prism is missing from
  the image, or both files hold the same exposure).
"""
from __future__ import annotations

import math

from ..render_folder import EXPOSURES
from .measure import Analysis

RMS_LIMIT_PX = 0.02
"""Default limit on the RMS error against the centroid truth, px."""
NO_DISPLACEMENT_FRACTION = 0.1
"""'No displacement': the median measured displacement below this fraction of the exact one."""


def _names(labels: tuple[str, ...], most: int = 8) -> str:
    shown = ", ".join(labels[:most])
    return shown + (f", ... ({len(labels) - most} more)" if len(labels) > most else "")


def measurement_warnings(analysis: Analysis, rms_limit_px: float = RMS_LIMIT_PX) -> list[str]:
    """One line per problem of the measurement (empty when it is sound); no ``warning:`` prefix."""
    out: list[str] = []
    labels = analysis.labels
    total = len(labels.targets)
    for exposure, missing, verb in (("before", labels.missing_before, "found"),
                                    ("after", labels.missing_after, "matched")):
        if missing:
            out.append(f"{exposure}: {len(missing)} of {total} targets not {verb}: {_names(missing)}")
    for exposure, extra in (("before", labels.extra_before), ("after", labels.extra_after)):
        if extra:
            out.append(f"{exposure}: {len(extra)} blob{'s' if len(extra) != 1 else ''} matched no target")
    for exposure in EXPOSURES:
        err = analysis.error(exposure)
        if err.count and err.rms_px > rms_limit_px:
            out.append(f"{exposure}: RMS error against the centroid truth {err.rms_px:.4f} px exceeds "
                       f"{rms_limit_px:g} px (worst {err.worst_px:.4f} px at {err.worst_label})")
    if analysis.scene.prism is not None:
        measured, exact = [], []
        for m in analysis.targets:
            if m.before is not None and m.after is not None:
                measured.append(math.dist(m.before, m.after))
                exact.append(math.dist(m.true_before, m.true_after))
        if exact and _median(measured) < NO_DISPLACEMENT_FRACTION * _median(exact):
            out.append(f"after: no displacement although the scene has a prism: the images moved "
                       f"{_median(measured):.3f} px (median), the exact trace moves them {_median(exact):.3f} px")
    return out


def _median(values: list[float]) -> float:
    s = sorted(values)
    n = len(s)
    return s[n // 2] if n % 2 else 0.5 * (s[n // 2 - 1] + s[n // 2])
