"""§1 of the paper: the introduction — what Washer set out to do, what prismlab re-creates, how it measures."""
from __future__ import annotations

from ..document import Section
from ..people import plain
from .common import Context


def section(ctx: Context) -> Section:
    run = ctx.run
    from ..plan import SHOTS

    rows = [(f"`{s.name}`", s.what, run.settings[s.name].text(run.results[s.name].analysis.scene),
             "fit of the exact pixel coverage" if s.method == "fit" else "centroid",
             f"{run.seconds[s.name]:.0f}") for s in SHOTS if s.name in run.results]
    shots = plain(("photograph", "the paper's items", "pixels, samples", "measured by", "seconds"), rows,
                  title="The photographs of this report",
                  notes=["Each folder holds the two exposures (before.exr, after.exr: linear float OpenEXR, no "
                         "denoiser, box filter, fixed seed), scene.json and the analyzer's outputs; the scene files "
                         "of the tipped curves are in scenes/."])
    return Section(
        "1", "Introduction",
        "Washer calibrated aerial mapping cameras at the National Bureau of Standards. Here he compares the two "
        "causes of radial asymmetric distortion, camera tipping and prism effect (a prism before the lens, or a "
        "decentred lens), asks whether tipping can compensate a prism, and shows that a prism also produces "
        "tangential distortion, smaller than the radial asymmetric distortion it produces.",
        "Every experiment of the paper is photographed anew: Blender's Cycles renders the scene (a pinhole camera, "
        "a backlit plate or a bank of collimators, a refracting glass wedge) and prismlab's analyzer finds every "
        "image in the pixels alone, as a laboratory would on a negative. Beside each measured number stands the "
        "exact truth, the same quantity from an exact vector-Snell trace of the same scene, so *measured − exact* "
        "is the measurement's error and *paper − exact* what the paper's set-up, rounding or slips contribute. "
        "The summary above lists every table, figure and claim; each section below opens with what Washer did and "
        "how it was re-created.",
        (shots,), ())
