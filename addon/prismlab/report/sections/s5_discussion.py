"""§5 of the paper: the discussion — real lenses as an ideal lens plus a thin prism; not re-created until prismlab
has a lens element."""
from __future__ import annotations

from ..document import Section, not_recreated
from .common import Context


def section(ctx: Context) -> Section:
    return Section(
        "5", "Discussion",
        "Washer does not claim that every asymmetric distortion is a thin prism, but reports that in twenty years of "
        "calibrations at NBS the asymmetric part of every camera's distortion could be accounted for in large "
        "measure by a simple thin prism, with small residuals; until a sounder theory comes, he proposes the prism "
        "effect as the basis of the computations of calibration.",
        "",
        ("A thin prism before a pinhole is what every scene of this report photographs, so it cannot test the claim: "
         "that needs a decentred lens whose distortion is traced exactly and then fitted by an ideal lens plus a "
         "thin prism, the residual being the measure of Washer's approximation.\n",),
        (not_recreated("§5: the asymmetric distortion of real lenses accounted for by a thin prism", "5",
                       "“in large measure”, small residuals",
                       "needs a decentred lens element to fit a thin prism to", key="sec5"),))
