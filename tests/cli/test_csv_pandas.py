"""Every CSV prismlab writes is read by ``pandas.read_csv`` with its default arguments: the header is the
first line (no comment before it), every row has the header's columns, and a column of numbers comes
back as numbers. The analyzer's, the sweep's (truth.csv, manifest.csv), the model's, the truth's, the
OpenCV fit's, the report's aerial tables and summary, a board scene's captures and the calibration's
detections, written by the code that writes them."""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import pytest

from board_scenes import board_scene, small
from conftest import SCENES
from prismlab import cli
from prismlab.analysis import calibrate
from prismlab.analysis.synthetic_captures import write_captures_folder
from prismlab.report import document
from prismlab.scene import reader
from prismlab.analysis import synthetic
from prismlab.optics import trace
from prismlab.report import aerial
from prismlab.report.analysis_report import analyze_results
from prismlab.report.photos import measure
from prismlab.studies.sweep import load_sweep, manifest_csv, truth_csv


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _check(text: str, name: str) -> pd.DataFrame:
    """``text`` as pandas reads it by default, checked against the csv module's reading of it."""
    import pandas as pd  # here, not at the top: only the worker running this module pays for it

    rows = list(csv.reader(io.StringIO(text)))
    header, body = rows[0], rows[1:]
    assert not header[0].startswith("#"), f"{name}: a comment line before the header"
    frame = pd.read_csv(io.StringIO(text))
    assert list(frame.columns) == header, name
    assert len(frame) == len(body) > 0, name
    for k, column in enumerate(header):
        cells = [row[k] for row in body]
        if all(_is_number(c) for c in cells if c) and any(cells):
            assert pd.api.types.is_numeric_dtype(frame[column]), f"{name}: {column} read as {frame[column].dtype}"
            for cell, value in zip(cells, frame[column]):
                if cell:
                    # pandas' default parser is within 1e-12 (float_precision="round_trip" reads them exactly)
                    assert value == pytest.approx(float(cell), rel=1e-12, abs=0), (name, column)
                else:
                    assert math.isnan(value)
    return frame


@pytest.fixture(scope="module")
def fig6_folder(tmp_path_factory):
    data = reader.load(SCENES / "fig6.toml").to_dict()
    data["camera"]["resolution_px"] = [1000, 1000]
    scene = reader.from_dict(data, "fig6.toml")
    truth = trace.truth(scene)
    folder = synthetic.write_render_folder(tmp_path_factory.mktemp("csv") / "fig6", scene,
                                           [t.centroid_before for t in truth], [t.centroid_after for t in truth],
                                           scene_file="fig6.toml")
    analyze_results(folder, figures_png=False)
    return folder


def test_the_analyzers_csvs(fig6_folder):
    written = sorted(p.name for p in fig6_folder.glob("*.csv"))
    assert written == ["distortion.csv", "measurements.csv", "table1.csv", "table2.csv"]
    for name in written:
        frame = _check((fig6_folder / name).read_text(encoding="utf-8"), name)
        if name == "measurements.csv":
            assert len(frame) == len(reader.load(SCENES / "fig6.toml").targets()) == 49


def test_the_opencv_fit_csv(fig6_folder, capsys):
    assert cli.main(["fit", str(fig6_folder), "--model", "radial", "--format", "csv"]) == 0
    _check(capsys.readouterr().out, "prismlab fit --format csv")


@pytest.mark.parametrize("name", ["table4", "table6", "table7", "fig1", "fig2"])  # fig3, fig4, table3: the same Table
def test_the_model_csvs(name, capsys):
    assert cli.main(["model", name, "--format", "csv"]) == 0
    _check(capsys.readouterr().out, f"prismlab model {name}")


@pytest.mark.parametrize("stem", ["fig6", "tipping"])  # a plate, collimators
def test_the_truth_csvs(stem, capsys):
    scene = reader.load(SCENES / f"{stem}.toml")
    assert cli.main(["truth", stem, "--format", "csv"]) == 0
    frame = _check(capsys.readouterr().out, f"prismlab truth {stem} --format csv")
    assert list(frame["label"]) == [t.label for t in scene.targets()]


def test_a_sweep_items_truth_csv_and_the_manifest(tmp_path):
    sweep_file = tmp_path / "s.toml"
    sweep_file.write_text('base = "fig6"\nseed = 4\nsamples = 8\nresolution_px = [800, 800]\n'
                          '[grid]\n"prism.base_azimuth_deg" = [0, 90]\n')
    sweep = load_sweep(sweep_file)
    scene = reader.from_dict(sweep.items[0].scene, "item")
    frame = _check(truth_csv(scene), "truth.csv")
    assert len(frame) == len(scene.targets())
    assert frame["x_centroid_after"].dtype.kind == "f"
    manifest = _check(manifest_csv(tmp_path, sweep, {"0001": "RuntimeError: planted"}), "manifest.csv")
    assert list(manifest["status"]) == ["pending", "failed"]
    assert list(manifest["prism.base_azimuth_deg"]) == [0, 90]


def test_the_reports_aerial_csvs(tmp_path):
    data = reader.load(aerial.AERIAL_SCENE).to_dict()
    data["camera"]["resolution_px"] = [800, 800]
    scene = reader.from_dict(data, "aerial_150mm.toml")
    truth = trace.truth(scene)
    folder = synthetic.write_render_folder(tmp_path / "aerial", scene, [t.centroid_before for t in truth],
                                           [t.centroid_after for t in truth], scene_file="aerial_150mm.toml")
    result = measure(folder, pngs=False)
    for name, table in {"table4.csv": aerial.table4(result), "fig1_fig2.csv": aerial.fig12(result)}.items():
        _check(table.to_csv(), name)  # as the report writes them (Table.to_csv)


def test_a_board_scenes_captures_csvs_and_the_calibrations_detections(tmp_path, capsys):
    folder = write_captures_folder(tmp_path / "caps", board_scene(small(count=3)))
    captures = sorted((folder / "captures").glob("*.csv"))
    assert captures
    for path in captures:  # each capture's exact features, as prismlab render writes them
        frame = _check(path.read_text(encoding="utf-8"), path.name)
        assert frame.select_dtypes("number").shape[1] >= 2
    run = calibrate.calibrate_dir(folder, "thin_prism", "truth", None, figures=False)  # as prismlab calibrate
    frame = _check((folder / "detections.csv").read_text(encoding="utf-8"), "detections.csv")
    assert list(frame.columns) == ["capture", "id", "x_px", "y_px"] and frame["x_px"].dtype.kind == "f"
    for table in (calibrate.calibration_table, calibrate.coefficient_table, calibrate.distance_table):
        _check(table(run).format("csv"), table.__name__)
    # the command prints one table per CSV (all three one after another as Markdown)
    assert cli.main(["calibrate", str(folder), "--model", "radial", "--detector", "truth", "--no-figures",
                     "--format", "csv"]) == 0
    assert list(_check(capsys.readouterr().out, "prismlab calibrate --format csv").columns)[0] == "model"


def test_the_reports_summary_csv():
    rows = [document.accuracy("Table 4: D_r at 45°", "4.3", 0.16255, 0.16253, 0.3, digits=5, paper=0.162, key="t4"),
            document.claim("Eq. (8)", "4.1", "≤ 0.2 %", 0.199, 0.195, True, "≤ 0.2 %", unit="%", digits=3),
            document.not_recreated("§3", "3", "negligible", "needs a lens")]
    frame = _check(document.summary_csv(rows), "summary.csv")
    assert list(frame["key"].fillna("")) == ["t4", "", ""] and frame["measured"].dtype.kind == "f"


class _Float64Like(float):
    """A float subclass whose repr names its type, as numpy >= 2's np.float64 does ('np.float64(0.1)')."""

    def __repr__(self) -> str:
        return f"np.float64({float(self)!r})"


def test_numpy_2_floats_are_written_as_numbers():
    from prismlab.outputs.tables import Table
    from prismlab.report.model_tables import round_half_up
    from prismlab.scene.reader import _toml_value

    x = _Float64Like(0.1)
    assert Table(("a",), ((x,),)).to_csv() == "a\n0.1\n"
    assert _toml_value(x) == "0.1"
    assert round_half_up(_Float64Like(0.125), 2) == 0.13
