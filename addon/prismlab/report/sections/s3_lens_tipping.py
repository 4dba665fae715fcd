"""§3 of the paper: lens tipping — a real element turned ±0.6° against the camera turned ±0.6°, photographed."""
from __future__ import annotations

from .. import lens
from ..document import Section, claim
from ..people import plain, view
from .common import Context

def section(ctx: Context) -> Section:
    negatives = {name: ctx.result(name) for name, _, _ in lens.NEGATIVES}
    per_negative, ratio, summary = lens.sec3(negatives)
    worst_m, worst_e = summary["worst_ratio_measured"], summary["worst_ratio_exact"]
    rows = [claim("§3: asymmetric distortion of a 0.6° lens turn / a 0.6° camera turn (largest over β)", "3",
                  "< 1/20", worst_m, worst_e, worst_m < lens.PAPER_RATIO, "< 0.05", digits=4, error_digits=4,
                  versus=f"exact {worst_e:.4f} = 1/{1 / worst_e:.1f}: the claim holds, narrowly at β = 45°, "
                         "for this single element (its own distortion turns with it)", key="sec3_ratio",
                  u=summary["worst_ratio_measured_u"])]
    errors = plain(("negative", "RMS px", "worst px"),
                   [(f"`{name}`", f"{negatives[name].analysis.error('after').rms_px:.4f}",
                     f"{negatives[name].analysis.error('after').worst_px:.4f}") for name, _, _ in lens.NEGATIVES],
                   title="The negatives through the element against the exact trace (after exposure, OpenCV px)",
                   notes=["At 1200 px and 64 samples the centroider's error is about 0.007 px (1.5 µm), small "
                          "beside the asymmetric distortions measured here (0.4–1800 µm)."])
    recreated = (f"`lens_tipping`: the aerial camera behind a real equiconvex element (F = 1 D, 5 mm before the lens "
                 "centre) centred and turned −0.6°, 0°, +0.6° about its centre, and the camera turned −0.6° and "
                 "+0.6° with the element; the bank's diameter III–IV is the lens-testing camera's row, so 'the "
                 f"vertical axis' is the axis normal to it ({ctx.describe('lens_plus')}, the fit method). Each "
                 "negative is measured as the paper did: the equivalent focal length, the distortion, the "
                 "asymmetric distortion over III–IV.")
    return Section(
        "3", "Lens tipping",
        "Washer mounted a lens in the precision lens-testing camera with its axis on the 0° collimator and normal to "
        "the focal plane, made a negative, turned the lens 0.6° counter-clockwise and then 0.6° clockwise about the "
        "vertical axis, made a negative each time and measured focal length and distortion on all three. He found "
        "the expected changes of resolving power and no significant change of distortion: under 1/20 of what "
        "tipping the whole camera by the same angle produces.",
        recreated,
        (view(ratio, ratio.columns), view(per_negative, per_negative.columns), errors),
        tuple(rows))
