"""mrcal's formats without mrcal (corners.vnl, .cameramodel), and mrcal itself where Debian's is installed."""
from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from prismlab import cli
from prismlab.analysis import calibration_run, mrcal_io
from prismlab.optics.chessboard import Chessboard
from prismlab.scene.errors import InputError

MODEL = """# a model as mrcal writes it
{
    'lensmodel':  'LENSMODEL_OPENCV5',

    # intrinsics are fx,fy,cx,cy,distortion0,distortion1,....
    'intrinsics': [ 533.3333333, 533.3333333, 239.5, 179.5, 0, 0, 0, 0, 0,],

    # extrinsics are rt_fromref
    'extrinsics': [ 0, 0, 0, 0, 0, 0,],

    'imagersize': [ 480, 360,],
}
"""


@pytest.fixture(scope="module")
def folder(small_captures):
    return small_captures


def test_corners_vnl_is_mrcals_corners_cache_with_weights():
    text = mrcal_io.corners_vnl([np.array([[1.5, 2.25], [3.0, 4.0]]), None], 2)
    assert text.splitlines() == ["# filename x y weight", "captures/000.exr 1.5 2.25 1.0",
                                 "captures/000.exr 3.0 4.0 1.0", "captures/001.exr - - -"]
    command = mrcal_io.mrcal_command("thin_prism", Chessboard(9, 6, 20.0), (960, 720), 1066.7)
    assert "--lensmodel LENSMODEL_OPENCV12" in command and "--object-spacing 0.02 " in command
    assert "--object-width-n 9 --object-height-n 6" in command and "--imagersize 960 720" in command
    with pytest.raises(InputError, match="mrcal has no such OpenCV lens model"):
        mrcal_io.mrcal_command("tilted", Chessboard(9, 6, 20.0), (960, 720), 1066.7)


def test_a_cameramodel_is_read_without_mrcal(tmp_path):
    path = tmp_path / "camera-0.cameramodel"
    path.write_text(MODEL)
    lens, k, dist, size = mrcal_io.read_cameramodel(path)
    assert lens == "LENSMODEL_OPENCV5" and size == (480, 360) and dist.shape == (14,) and not dist.any()
    assert np.allclose(k, [[533.3333333, 0, 239.5], [0, 533.3333333, 179.5], [0, 0, 1]])
    path.write_text(MODEL.replace("OPENCV5", "SPLINED_STEREOGRAPHIC_order=3_Nx=16_Ny=12_fov_x_deg=100"))
    with pytest.raises(InputError, match="is not one of LENSMODEL_PINHOLE"):
        mrcal_io.read_cameramodel(path)
    path.write_text(MODEL.replace("0, 0, 0, 0, 0,]", "0, 0,]", 1))
    with pytest.raises(InputError, match="LENSMODEL_OPENCV5 needs 9 finite intrinsics, got 6"):
        mrcal_io.read_cameramodel(path)
    path.write_text("__import__('os').system('true')")
    with pytest.raises(InputError, match="not a camera model"):
        mrcal_io.read_cameramodel(path)


def test_an_imported_model_scores_as_the_calibration_it_holds(folder, tmp_path, capsys):
    run = calibration_run.run_calibration(folder, ("radial_tangential",), "truth")
    cal, te = run.calibrations[0], run.true_errors[0]
    k, d = cal.camera_matrix, cal.dist
    path = tmp_path / "cal.cameramodel"
    path.write_text(MODEL.replace("533.3333333, 533.3333333, 239.5, 179.5, 0, 0, 0, 0, 0,",
                                  ", ".join(repr(float(v)) for v in [k[0, 0], k[1, 1], k[0, 2], k[1, 2], *d[:5]])))
    lens, imported = calibration_run.import_model(folder, path)
    assert lens == "LENSMODEL_OPENCV5" and imported.covered_rms_px > 0.01
    assert imported.covered_rms_px == pytest.approx(te.covered_rms_px, rel=0.05)  # the hull: truth vs detections
    assert imported.rms_px == pytest.approx(te.rms_px, rel=1e-6)
    work = tmp_path / "caps"  # the command writes its outputs into the folder: a copy of the shared one
    shutil.copytree(folder, work)
    assert cli.main(["calibrate", str(work), "--import-model", str(path)]) == 0
    assert "true error, covered: RMS" in capsys.readouterr().out


@pytest.mark.skipif(shutil.which("mrcal-calibrate-cameras") is None,
                    reason="mrcal is not installed (Debian: apt-get install mrcal)")
def test_mrcal_calibrates_the_exported_corners_and_is_scored(folder, tmp_path, capsys):
    work = tmp_path / "caps"
    shutil.copytree(folder, work)
    assert cli.main(["calibrate", str(work), "--model", "thin_prism", "--detector", "truth", "--no-figures"]) == 0
    capsys.readouterr()
    done = subprocess.run(["sh", "mrcal-calibrate-cameras.sh"], cwd=work, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    lens, te = calibration_run.import_model(work, work / "camera-0.cameramodel")
    assert lens == "LENSMODEL_OPENCV12"
    opencv = calibration_run.run_calibration(work, ("thin_prism",), "truth").true_errors[0]
    assert te.covered_rms_px < 0.1 and te.covered_rms_px < 3.0 * opencv.covered_rms_px
