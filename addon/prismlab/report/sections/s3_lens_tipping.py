"""§3 of the paper: lens tipping — not re-created until prismlab has a lens element (its pinhole has no axis)."""
from __future__ import annotations

from .. import conclusions
from ..document import Section, not_recreated
from .common import Context


def section(ctx: Context) -> Section:
    return Section(
        "3", "Lens tipping",
        "Washer mounted a lens in the precision lens-testing camera with its axis on the 0° collimator and normal to "
        "the focal plane, made a negative, turned the lens 0.6° counter-clockwise and then 0.6° clockwise about the "
        "vertical axis, made a negative each time and measured focal length and distortion on all three. He found "
        "the expected changes of resolving power and no significant change of distortion: under 1/20 of what "
        "tipping the whole camera by the same angle produces.",
        "",
        (conclusions.LENS_TIPPING + "\n",),
        (not_recreated("§3: a lens tipped 0.6° against the focal plane: asymmetric distortion < 1/20 of a camera "
                       "tip", "3", "“negligible”, < 1/20",
                       "needs a lens element with its own axis (prismlab's camera is a pinhole)", key="sec3"),))
