"""The whole measurement of a render folder, with the exact trace's truth beside it.

Positions come from the pixels alone (``blobs``, ``labels``); the truth
(``prismlab.optics.trace``: centroid truth of every target in both exposures)
is computed afterwards, only to compare.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..optics import checks, trace
from ..scene.errors import InputError
from ..scene.model import Scene, Target
from . import distortion, uncertainty
from .blobs import BlobSet, find_blobs
from .fit import DEFAULT_METHOD, RENDER_FLOOR_PX, first_sample_weight, measure_targets
from .inputs import RenderFolder, load_render_folder
from .labels import Labels, label_exposures


@dataclass(frozen=True)
class TargetMeasurement:
    """One target: measured and true centroids (OpenCV px); a measured position is None if not found."""

    target: Target
    before: tuple[float, float] | None
    after: tuple[float, float] | None
    true_before: tuple[float, float]
    true_after: tuple[float, float]
    cov_before: tuple[float, float, float] | None = None   # var x, cov xy, var y (px^2), from the pixels
    cov_after: tuple[float, float, float] | None = None
    bias_before: tuple[float, float] | None = None        # a centroid's known pixelisation error (px), in cov too
    bias_after: tuple[float, float] | None = None

    @property
    def err_before_px(self) -> float | None:
        return None if self.before is None else math.dist(self.before, self.true_before)

    @property
    def err_after_px(self) -> float | None:
        return None if self.after is None else math.dist(self.after, self.true_after)


@dataclass(frozen=True)
class ErrorStats:
    count: int
    rms_px: float
    worst_px: float
    worst_label: str

    def to_dict(self) -> dict:
        return {"count": self.count, "rms_px": self.rms_px, "worst_px": self.worst_px, "worst_label": self.worst_label}


def _stats(pairs: list[tuple[str, float]]) -> ErrorStats:
    if not pairs:
        return ErrorStats(0, math.nan, math.nan, "")
    errs = np.array([e for _, e in pairs])
    worst = int(np.argmax(errs))
    return ErrorStats(len(pairs), float(np.sqrt(np.mean(errs**2))), float(errs[worst]), pairs[worst][0])


@dataclass(frozen=True)
class Analysis:
    """Everything ``prismlab analyze`` reports."""

    folder: RenderFolder
    blobs_before: BlobSet
    blobs_after: BlobSet
    labels: Labels
    targets: tuple[TargetMeasurement, ...]
    measured: dict[str, dict[str, float]]
    exact: dict[str, dict[str, float]]
    washer: dict[str, dict[str, float]] | None
    pairs: list[distortion.PairEstimate]
    exact_pairs: list[distortion.PairEstimate]
    central_displacement_mm: np.ndarray
    exact_central_displacement_mm: np.ndarray
    seconds: float
    method: str = DEFAULT_METHOD
    method_record: dict | None = None
    propagation: uncertainty.Propagation | None = None
    measured_u: dict[str, dict[str, float]] | None = None
    pairs_u: dict[str, dict[str, float]] | None = None
    f_tan_eps0_mean_u: float | None = None
    t_zero_u: dict[tuple[str, str], float] | None = None

    @property
    def scene(self) -> Scene:
        return self.folder.scene

    @property
    def apex_azimuth_deg(self) -> float:
        """Direction in which the central image moved (toward the prism's apex), +X = 0, +Y = 90 deg."""
        return distortion.azimuth_deg(self.central_displacement_mm)

    def error(self, exposure: str) -> ErrorStats:
        attr = f"err_{exposure}_px"
        return _stats([(m.target.label, getattr(m, attr)) for m in self.targets if getattr(m, attr) is not None])

    def before_positions(self) -> dict[str, tuple[float, float]]:
        return {m.target.label: m.before for m in self.targets if m.before is not None}

    def after_positions(self) -> dict[str, tuple[float, float]]:
        return {m.target.label: m.after for m in self.targets if m.after is not None}


def analyze(folder: RenderFolder, method: str = DEFAULT_METHOD, *, uncertainty: bool = True,
            scene_checked: bool = False) -> Analysis:
    """Measure a checked render folder; ``method`` is "centroid" or "fit" (``fit.measure_targets``).

    ``uncertainty=False``: the positions and their errors only (what a sweep item records): with the
    centroid method the blobs as found, without the pixel-noise model, covariances and propagation (the
    same positions: the centroid method's are the blobs as found); ``method_record``, ``propagation`` and
    the ``*_u`` fields are None.  ``scene_checked``: the scene was checked (``checks.check_scene``) before."""
    start = time.perf_counter()
    scene = folder.scene
    (blobs_before, record_before), (blobs_after, record_after) = _measured(folder, method, uncertainty)
    labels = label_exposures(scene, blobs_before, blobs_after, str(folder.before.path), str(folder.after.path))
    try:
        if not scene_checked:
            checks.check_scene(scene)
        truth = {t.target.label: t for t in trace.truth(scene)}
    except trace.TraceError as exc:
        raise InputError(f"{scene.source}: the scene cannot be traced: {exc}") from None

    def position(blobs: BlobSet, index: int | None) -> tuple[float, float] | None:
        if index is None:
            return None
        b = blobs.blobs[index]
        return (b.x, b.y)

    def covariance(blobs: BlobSet, index: int | None):
        return None if index is None else blobs.blobs[index].cov_px

    def bias(blobs: BlobSet, index: int | None):
        return None if index is None else blobs.blobs[index].bias_px

    targets = tuple(
        TargetMeasurement(
            t,
            position(blobs_before, labels.before.get(t.label)),
            position(blobs_after, labels.after.get(t.label)),
            truth[t.label].centroid_before,
            truth[t.label].centroid_after,
            covariance(blobs_before, labels.before.get(t.label)),
            covariance(blobs_after, labels.after.get(t.label)),
            bias(blobs_before, labels.before.get(t.label)),
            bias(blobs_after, labels.after.get(t.label)),
        )
        for t in labels.targets
    )
    before = {m.target.label: m.before for m in targets if m.before is not None}
    after = {m.target.label: m.after for m in targets if m.after is not None}
    true_before = {m.target.label: m.true_before for m in targets}
    true_after = {m.target.label: m.true_after for m in targets}
    measured = distortion.quantities(scene, labels.targets, before, after)
    exact = distortion.quantities(scene, labels.targets, true_before, true_after)
    d0 = distortion.central_displacement_mm(scene, before, after)
    d0_exact = distortion.central_displacement_mm(scene, true_before, true_after)
    prop, u = propagate(scene, labels.targets, targets) if uncertainty else (None, (None, None, None, None))
    return Analysis(
        folder,
        blobs_before,
        blobs_after,
        labels,
        targets,
        measured,
        exact,
        distortion.washer_quantities(scene, labels.targets),
        distortion.pair_estimates(scene, labels.targets, measured, distortion.azimuth_deg(d0)),
        distortion.pair_estimates(scene, labels.targets, exact, distortion.azimuth_deg(d0_exact)),
        d0,
        d0_exact,
        time.perf_counter() - start,
        method,
        {"before": record_before, "after": record_after} if record_before is not None else None,
        prop,
        *u,
    )


def _measured(folder: RenderFolder, method: str, uncertainty: bool) -> list[tuple[BlobSet, dict | None]]:
    """Each exposure's blobs measured by ``method`` with the method's record (``fit.measure_targets``); without
    ``uncertainty`` the centroid method's are the blobs as found, with no record."""
    # Cycles' pixel-centre first sample, in the fit's model of an EXR pixel (fit.first_sample_weight).
    first = first_sample_weight(folder.record.get("render")) if folder.before.path.suffix == ".exr" else 0.0
    # a Cycles render's fixed position error, a Type B component of every position (fit.RENDER_FLOOR_PX)
    floor = RENDER_FLOOR_PX if (folder.record.get("render") or {}).get("engine") == "CYCLES" else 0.0
    found = [(e, find_blobs(e.image, str(e.path))) for e in (folder.before, folder.after)]
    if not uncertainty and method == "centroid":
        return [(blobs, None) for _, blobs in found]
    return [measure_targets(e.image, blobs, method, first, floor) for e, blobs in found]


def propagate(scene: Scene, layout: tuple[Target, ...], targets: tuple[TargetMeasurement, ...]):
    """The measured positions' noise sources (``uncertainty.propagation``) and the standard uncertainty of
    every measured quantity: {label: {quantity: u mm}}, {number: {row / "asymmetry" / "f_tan_eps0": u mm}},
    u of the mean f tan eps_0, and u of each row's t(0)."""
    labels = tuple(m.target.label for m in targets)

    def derive(b, a):
        return distortion.quantities_dicts(labels, distortion.quantities_array(scene, layout, labels, b, a))

    prop = uncertainty.propagation(
        labels, {m.target.label: m.before for m in targets if m.before is not None},
        {m.target.label: m.after for m in targets if m.after is not None},
        {m.target.label: m.cov_before for m in targets}, {m.target.label: m.cov_after for m in targets}, derive,
        {m.target.label: m.bias_before for m in targets}, {m.target.label: m.bias_after for m in targets})
    b, a = prop.stacked()
    values = distortion.quantities_array(scene, layout, labels, b, a)
    u_q = prop.u_of(values)
    measured_u = {lab: dict(zip(distortion.QUANTITIES, map(float, u_q[i])))
                  for i, lab in enumerate(labels) if np.all(np.isfinite(values[0, i]))}
    p = scene.camera.pixel_pitch_mm
    i0 = labels.index("0")
    central = np.stack([(a[:, i0, 0] - b[:, i0, 0]) * p, (b[:, i0, 1] - a[:, i0, 1]) * p], axis=-1)
    pairs = distortion.pair_arrays(scene, layout, labels, values, central)
    pairs_u = {number: {k: float(prop.u_of(v)) for k, v in entry.items()} for number, entry in pairs.items()}
    ftan = [entry["f_tan_eps0"] for entry in pairs.values() if "f_tan_eps0" in entry]
    mean_u = float(prop.u_of(np.mean(ftan, axis=0))) if ftan else None
    t_zero_u = {}
    for row in distortion.ROWS:
        on_row = [i for i, lab in enumerate(labels) if lab != "0" and lab in measured_u
                  and distortion.row_of(targets[i].target.semidiagonal) == row]
        if on_row:
            i = on_row[0]
            t0 = values[:, i, distortion.QUANTITIES.index("t")] - values[:, i, distortion.QUANTITIES.index("D_t")]
            t_zero_u[row] = float(prop.u_of(t0))
    return prop, (measured_u, pairs_u, mean_u, t_zero_u)


def analyze_folder(path: Path, images: str = "exr", *, method: str = DEFAULT_METHOD) -> Analysis:
    """Read, check and measure a render folder (``images``: exr, or png for the sensor images;
    ``method``: centroid or fit, ``prismlab.analysis.fit``)."""
    return analyze(load_render_folder(Path(path), images), method)
