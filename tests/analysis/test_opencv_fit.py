"""``prismlab fit``: OpenCV's distortion models recovered from known coefficients, then fitted to a synthetic fig6."""
from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from conftest import SCENES
from prismlab import cli
from prismlab.analysis import opencv_fit, synthetic
from prismlab.optics import checks, trace
from prismlab.scene.errors import InputError

FX, FY, CX, CY = 1142.0, 1150.0, 999.5, 999.5
KNOWN = {
    "k1": 0.05, "k2": -0.12, "p1": -0.02, "p2": 0.015, "k3": 0.09,
    "s1": -0.004, "s2": 0.006, "s3": 0.003, "s4": -0.005, "tau_x": -0.012, "tau_y": 0.008,
}


def _grid() -> np.ndarray:
    u = np.linspace(-0.7, 0.7, 11)
    xs, ys = np.meshgrid(u, u)
    return np.column_stack([xs.ravel(), ys.ravel()])


@pytest.mark.parametrize("model", list(opencv_fit.MODELS))
def test_fit_recovers_known_coefficients(model):
    free = opencv_fit.MODELS[model]
    dist = np.array([KNOWN[c] if c in free else 0.0 for c in opencv_fit.COEFFICIENTS])
    normalized = _grid()
    shifted = (CX + 37.25, CY - 48.5)  # the prism's constant deviation, absorbed by the free principal point
    obj = np.column_stack([normalized, np.ones(len(normalized))])
    img, _ = cv2.projectPoints(obj, np.zeros(3), np.zeros(3), opencv_fit.camera_matrix(FX, FY, *shifted), dist)
    observed = img.reshape(-1, 2)
    labels = tuple(str(i) for i in range(len(observed)))
    fit = opencv_fit.fit_model(model, normalized, observed, FX, FY, (CX, CY), labels, observed)
    assert fit.rank == len(free) + 2
    assert fit.cx == pytest.approx(shifted[0], abs=1e-6) and fit.cy == pytest.approx(shifted[1], abs=1e-6)
    for c in opencv_fit.COEFFICIENTS:
        assert fit.coefficients[c] == pytest.approx(KNOWN[c] if c in free else 0.0, abs=1e-9), c
    assert fit.measured.rms_px < 1e-6 and fit.truth.worst_px < 1e-6
    if model != "tilted":
        assert fit.iterations <= 2  # linear in its free parameters: one least-squares step, one to confirm


@pytest.fixture(scope="module")
def fig6(tmp_path_factory):
    scene = checks.load_scene(SCENES / "fig6.toml")
    truth = trace.truth(scene)
    folder = tmp_path_factory.mktemp("fig6")
    synthetic.write_render_folder(folder, scene, [t.centroid_before for t in truth],
                                  [t.centroid_after for t in truth], scene_file="scenes/fig6.toml")
    assert cli.main(["fit", str(folder)]) == 0
    return folder, scene, truth


def test_fit_on_the_prism_scene(fig6):
    folder, scene, truth = fig6
    record = json.loads((folder / opencv_fit.FIT_JSON).read_text())
    assert record["format"] == opencv_fit.FIT_FORMAT and "top-left pixel centre" in record["pixel_convention"]
    assert len(record["targets"]) == len(truth)
    assert "| thin_prism |" in (folder / opencv_fit.FIT_MD).read_text()
    fits = {f["model"]: f for f in record["fits"]}
    assert list(fits) == list(opencv_fit.MODELS)
    for f in fits.values():
        # measured from exact-coverage discs at the centroid truth: measured and truth residuals agree
        assert abs(f["residual_measured"]["rms_px"] - f["residual_truth"]["rms_px"]) < 0.01
    radial, prism = fits["radial"]["residual_measured"]["rms_px"], fits["thin_prism"]["residual_measured"]["rms_px"]
    assert radial > 10.0 and prism < 1.5 and prism < radial / 10.0
    assert fits["tilted"]["residual_measured"]["rms_px"] <= prism + 1e-9
    # the principal point moves toward the prism's apex (base toward III: the images move toward I-IV's +x, -y)
    cx0, cy0 = scene.principal_point_px
    assert fits["thin_prism"]["cx"] > cx0 + 30.0 and fits["thin_prism"]["cy"] < cy0 - 30.0
    # the decentering direction (p2, p1) in px points along the principal section toward the apex, IV
    p = fits["thin_prism"]["dist_coeffs"]
    assert p["p2"] > 0.02 and p["p1"] < -0.02 and p["p2"] == pytest.approx(-p["p1"], rel=0.01)

    # the JSON's coefficients, projected again from the truth's before centroids, reproduce its truth residuals
    (fx, _, _), (_, fy, _), _ = scene.camera_matrix
    by_label = {t.target.label: t for t in truth}
    before = np.array([by_label[lab].centroid_before for lab in record["targets"]])
    after = np.array([by_label[lab].centroid_after for lab in record["targets"]])
    normalized = np.column_stack([(before[:, 0] - cx0) / fx, (before[:, 1] - cy0) / fy])
    f = fits["thin_prism"]
    dist = np.array([f["dist_coeffs"][c] for c in record["coefficient_order"]])
    projected = opencv_fit.project(normalized, fx, fy, f["cx"], f["cy"], dist)
    rms = float(np.sqrt(np.mean(np.sum((projected - after) ** 2, axis=1))))
    assert rms == pytest.approx(f["residual_truth"]["rms_px"], abs=0.01)


def test_csv_output_for_one_model(fig6, capsys):
    folder, _, _ = fig6
    capsys.readouterr()
    assert cli.main(["fit", str(folder), "--model", "radial", "--format", "csv"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("model,cx,cy,k1,k2,p1,p2,k3,k4,k5,k6,s1,s2,s3,s4,tau_x,tau_y,rms_px")
    assert len(lines) == 2 and lines[1].startswith("radial,")


def test_too_few_targets_are_refused():
    normalized = _grid()[:5]
    with pytest.raises(InputError, match="5 matched targets are too few for 13 parameters"):
        opencv_fit.fit_model("tilted", normalized, normalized * FX + CX, FX, FY, (CX, CY), tuple("abcde"))


def test_bad_input_exits_2(tmp_path, capsys):
    assert cli.main(["fit", str(tmp_path / "missing")]) == 2
    assert "missing" in capsys.readouterr().err
    assert cli.main(["fit", str(tmp_path), "--model", "fisheye"]) == 2
    err = capsys.readouterr().err
    assert "fisheye" in err and err.count("\n") == 1
    assert not list(tmp_path.iterdir())
