"""``[paper] figure``: the explicit flag that marks a scene as one of the paper's figures (not its file name)."""
from __future__ import annotations

import csv
import io
import shutil

import pytest

from prismlab import cli
from prismlab.report import paper_values
from prismlab.analysis import synthetic
from prismlab.analysis.measure import analyze_folder
from prismlab.optics import checks, trace
from prismlab.scene.presets import PRESETS_DIR
from prismlab.report import analysis_report
from prismlab.studies.sweep import load_sweep
from prismlab.scene import errors, presets, reader

FIG6 = (PRESETS_DIR / "fig6.toml").read_text(encoding="utf-8")
FIG6_SMALL = FIG6.replace("resolution_px = [2000, 2000]", "resolution_px = [800, 800]")  # the flag's test only


def _without_flag(text: str) -> str:
    lines = text.splitlines(keepends=True)
    start = lines.index("[paper]\n")
    return "".join(lines[:start] + lines[start + 2:])


def test_the_presets_declare_their_figure():
    figures = {n: reader.load(PRESETS_DIR / f"{n}.toml").paper_figure for n in presets.preset_names(boards=False)}
    assert figures == {"aerial_150mm": "", "bench": "", "fig6": "fig6", "fig9": "fig9", "tipping": "",
                       "decentered_lens": "", "lens_tipping": ""}
    scene = reader.load(PRESETS_DIR / "fig6.toml")
    assert scene.to_dict()["paper"] == {"figure": "fig6"}
    assert reader.from_dict(scene.to_dict(), "again").paper_figure == "fig6"
    assert '[paper]\nfigure = "fig6"' in reader.dumps_toml(scene)
    assert "paper" not in reader.load(PRESETS_DIR / "aerial_150mm.toml").to_dict()


@pytest.mark.parametrize("table, message", [
    ('[paper]\nfigure = "fig7"\n', "paper.figure: must be one of 'fig6', 'fig9', got 'fig7'"),
    ('[paper]\nfigure = "Fig6"\n', "paper.figure: must be one of 'fig6', 'fig9', got 'Fig6'"),
    ('[paper]\nfigure = 6\n', "paper.figure: must be a string, got 6"),
    ('[paper]\n', "paper.figure: is missing"),
    ('[paper]\nfigure = "fig6"\nfigur = "fig6"\n', "paper.figur: unknown key"),
    ('paper = "fig6"\n', "paper: must be a table"),
])
def test_bad_flags_are_refused_naming_the_key(tmp_path, capsys, table, message):
    path = tmp_path / "mine.toml"
    base = _without_flag(FIG6)
    path.write_text(base + "\n" + table if table.startswith("[") else table + base, encoding="utf-8")
    with pytest.raises(errors.SpecError) as exc:
        reader.load(path)
    assert str(exc.value) == f"{path}: {message}"
    assert cli.main(["truth", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.strip().splitlines() == [f"prismlab: error: {path}: {message}"]


def test_a_collimator_scene_cannot_be_a_photograph_of_the_plate(tmp_path):
    path = tmp_path / "aerial.toml"
    path.write_text((PRESETS_DIR / "aerial_150mm.toml").read_text(encoding="utf-8") + '\n[paper]\nfigure = "fig6"\n',
                    encoding="utf-8")
    with pytest.raises(errors.SpecError, match=r"paper\.figure: the paper's fig6 photographs the plate"):
        reader.load(path)


def _analysis(tmp_path, name: str, text: str):
    scene_path = tmp_path / f"{name}.toml"
    scene_path.write_text(text, encoding="utf-8")
    scene = checks.load_scene(scene_path)
    truth = trace.truth(scene)
    folder = tmp_path / name
    synthetic.write_render_folder(folder, scene, [t.centroid_before for t in truth],
                                  [t.centroid_after for t in truth], scene_file=str(scene_path))
    return analyze_folder(folder)


def test_the_flag_not_the_file_name_brings_the_papers_columns(tmp_path):
    assert FIG6_SMALL != FIG6
    renamed = _analysis(tmp_path, "my_copy", FIG6_SMALL)                  # fig6 under another name: still the paper's
    (tmp_path / "x").mkdir()
    unflagged = _analysis(tmp_path / "x", "fig6", _without_flag(FIG6_SMALL))   # named fig6.toml, but no flag
    assert analysis_report.is_paper_scene(renamed) and not analysis_report.is_paper_scene(unflagged)
    t1 = analysis_report.table1(renamed)
    assert "r_p_paper_mm" in t1.columns and "Washer (1957), Table 1." in " ".join(t1.notes)
    rows = list(csv.DictReader(io.StringIO(t1.to_csv())))
    assert rows[1]["target"] == "III-15" and float(rows[1]["r_p_paper_mm"]) == paper_values.TABLE1["III-15"][1]
    assert "t_paper_mm" in analysis_report.table2(renamed).columns
    assert not any(c.endswith("_paper_mm") for c in analysis_report.table1(unflagged).columns)
    assert not any(c.endswith("_paper_mm") for c in analysis_report.table2(unflagged).columns)


def test_sweep_items_vary_the_scene_and_drop_the_flag(tmp_path):
    shutil.copy(PRESETS_DIR / "fig6.toml", tmp_path / "fig6.toml")
    path = tmp_path / "s.toml"
    path.write_text('base = "fig6.toml"\n[grid]\n"prism.base_azimuth_deg" = [0, 45]\n', encoding="utf-8")
    sweep = load_sweep(path)
    assert len(sweep.items) == 2 and all("paper" not in item.scene for item in sweep.items)


@pytest.mark.blender
def test_the_add_on_keeps_a_loaded_figure_and_drops_it_with_collimators():
    import bpy

    import prismlab
    from prismlab.blender.ui import props as ui_props

    bpy.ops.wm.read_factory_settings(use_empty=True)
    prismlab.register()
    try:
        props = bpy.context.scene.prismlab
        ui_props.set_props(props, reader.load(PRESETS_DIR / "fig6.toml"), str(PRESETS_DIR / "fig6.toml"))
        assert ui_props.scene_from_props(props).paper_figure == "fig6"
        props.targets = "COLLIMATORS"
        assert "paper" not in ui_props.scene_dict(props)
    finally:
        prismlab.unregister()
