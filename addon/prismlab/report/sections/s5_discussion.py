"""§5 of the paper: the discussion — a decentred element's asymmetric distortion as a thin prism, and the residual."""
from __future__ import annotations

from .. import lens
from ..document import Section, claim, figure
from .common import Context

RESIDUAL_GOAL = 0.01
"""'Negligibly small in comparison to the initial values': the thin prism leaves < 1 % of the asymmetric distortion."""


def section(ctx: Context) -> Section:
    result = ctx.result("decentered_lens")
    _, s = ctx.footnote1
    asym_m, asym_e = s["asymmetric_um"]["measured"], s["asymmetric_um"]["exact"]
    left_m, left_e = s["residual_thin_prism_um"]["measured"], s["residual_thin_prism_um"]["exact"]
    bc_m, bc_e = s["residual_brown_conrady_um"]["measured"], s["residual_brown_conrady_um"]["exact"]
    rows = (claim("§5: residual after the thin-prism fit / the asymmetric distortion (RMS)", "5",
                  "“negligibly small”", left_m / asym_m, left_e / asym_e, left_m / asym_m < RESIDUAL_GOAL,
                  "< 1 %", digits=5, error_digits=5,
                  versus=f"{left_e:.3f} µm of {asym_e:.1f} µm exact; Brown–Conrady's p1, p2 leave "
                         f"{bc_e:.2f} µm", key="sec5_residual", u=s["residual_over_asymmetric_measured_u"]),)
    text = (f"The asymmetric distortion the ideal lens cannot explain (the radial fit's residual): {asym_m:.3f} µm "
            f"RMS measured, {asym_e:.3f} µm exact. Washer's thin prism leaves {left_m:.4f} µm measured, "
            f"{left_e:.4f} µm exact ({100 * left_e / asym_e:.2f} % of it); Brown–Conrady's decentering (p1, p2 with "
            f"the principal point free) leaves {bc_m:.3f} µm measured, {bc_e:.3f} µm exact. The measured residual "
            "of the prism fit is the centroider's error on top of the exact one.\n")
    return Section(
        "5", "Discussion",
        "Washer does not claim that every asymmetric distortion is a thin prism, but reports that in twenty years of "
        "calibrations at NBS the asymmetric part of every camera's distortion could be accounted for in large "
        "measure by a simple thin prism, with small residuals; until a sounder theory comes, he proposes the prism "
        "effect as the basis of the computations of calibration.",
        f"`decentered_lens` ({ctx.describe('decentered_lens')}, the fit method): the real element of footnote 1 "
        "(§1), decentred, its photographs fitted by an ideal lens plus a thin prism; the residual is the measure "
        "of Washer's approximation.",
        (text, figure("sec5.png", "the asymmetric distortion and the thin prism's residual",
                      "Fig. for §5: left, the decentred element's asymmetric distortion (what the radial fit "
                      "leaves); middle and right, what the thin-prism fit leaves, measured "
                      f"({ctx.describe('decentered_lens')}) and exact (each panel to its own scale).")),
        rows, {"sec5.png": lens.residual_png(result, ctx.mark)})
