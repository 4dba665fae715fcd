"""§1 of the paper: the introduction — what Washer set out to do, what prismlab re-creates, how it measures."""
from __future__ import annotations

from ..document import Section
from ..people import plain, view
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
        (shots, *_footnote1_blocks(ctx)), _footnote1_rows(ctx))


PRENTICE_GOAL = 0.01
"""Footnote 1: the decentred element's equivalent prism within 1 % of Prentice's P = c F."""
ELEMENT_SHARE_GOAL_PX = 0.001
"""The element's own share of the render's error: the after exposure (through it) within 0.001 px RMS of the
before (no element), the centroider's floor at the report's settings.  Against the exact trace alone it is held
to 0.003 px at 4800² px and 512 samples and on the 49-target plate (docs/model.md, the mesh study)."""


def _footnote1_blocks(ctx: Context) -> tuple[str, ...]:
    table, _ = ctx.footnote1
    return ("### Footnote 1: a decentred lens is a lens plus a prism\n\n"
            "“The fact that a decentered lens can be treated as a combination of a lens plus a prism is discussed in "
            "texts dealing with spectacle lenses” — Prentice's rule, P = c F. `decentered_lens` "
            f"({ctx.describe('decentered_lens')}, the fit method) puts a real equiconvex element (two exact spheres, "
            "traced by vector Snell, rendered as a smooth mesh whose triangulation moves no image by more than "
            "0.0005 px) before the aerial camera, decentred so that c F is Table 4's 3′ prism; its photographs are "
            "fitted by Washer's thin prism and by Brown–Conrady's decentering.\n",
            view(table, table.columns))


def _footnote1_rows(ctx: Context):
    from ..document import claim

    result = ctx.result("decentered_lens")
    _, s = ctx.footnote1
    p, m, e = s["prentice_prism_dioptres"], s["prism_dioptres_measured"], s["prism_dioptres_exact"]
    after, before = result.analysis.error("after").rms_px, result.analysis.error("before").rms_px
    return (claim("Footnote 1: the decentred element's equivalent prism (thin-prism fit) against Prentice's "
                  "P = c F", "1", p, m, e, abs(m / p - 1.0) < PRENTICE_GOAL, "within 1 % of c F", unit="Δ",
                  digits=5, error_digits=5, versus=f"exact {100 * (e / p - 1):+.3f} % from c F: the rule holds",
                  key="fn1_prism", u=s["prism_dioptres_measured_u"]),
            claim("Footnote 1: `decentered_lens` rendered through the element, RMS against the exact trace", "1",
                  "— (a rendering goal)", after, 0.0, after - before <= ELEMENT_SHARE_GOAL_PX,
                  f"≤ the before's RMS + {ELEMENT_SHARE_GOAL_PX:g} px", unit="px", digits=4,
                  versus=f"before (no element) {before:.4f} px: the element adds {after - before:+.4f} px; "
                         "docs/model.md: 0.0008 px at 4800² px", key="fn1_render_rms"))
