"""Sweep files without Blender: expansion, seeding, validation of every item, refusals; prismlab score on
detections with a known offset."""
from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from prismlab import cli
from prismlab.optics import trace
from prismlab.studies.sweep import load_sweep
from prismlab.studies.sweep_file import render_seed
from prismlab.studies.items import ITEM_JSON, TRUTH_CSV, read_truth_csv, truth_csv
from prismlab.studies.sweep_folder import ITEMS_DIR, SWEEP_JSON
from prismlab.scene.errors import InputError

from small_scenes import PLATE
from prismlab.scene import reader

SWEEP = """
base = "small.toml"
seed = 5
samples = 8
[grid]
"prism.base_azimuth_deg" = [0, 90, 200]
"sensor.read_noise_e" = [2.0, 8.0]
[random]
count = 2
"camera.tip_deg" = [0.0, 1.0]
[sensor]
psf = "gaussian"
psf_sigma_px = 0.7
"""


def _write(tmp_path: Path, sweep: str = SWEEP) -> Path:
    (tmp_path / "small.toml").write_text('title = "small"\n' + PLATE + "[render]\nsamples = 4\nregions = true\n")
    path = tmp_path / "sweep.toml"
    path.write_text(sweep)
    return path


def test_items_are_the_grid_times_the_draws_seeded(tmp_path):
    sweep = load_sweep(_write(tmp_path))
    assert len(sweep.items) == 3 * 2 * 2
    assert sweep.varied_keys == ("prism.base_azimuth_deg", "sensor.read_noise_e", "camera.tip_deg")
    assert [i.id for i in sweep.items] == [f"{n:04d}" for n in range(12)]
    grid = [(i.varied["prism.base_azimuth_deg"], i.varied["sensor.read_noise_e"]) for i in sweep.items]
    assert grid[::2] == [(a, r) for a in (0, 90, 200) for r in (2.0, 8.0)] and grid[::2] == grid[1::2]
    tips = [i.varied["camera.tip_deg"] for i in sweep.items]
    assert all(0.0 <= t <= 1.0 for t in tips) and len(set(tips)) == len(tips)
    for item in sweep.items:
        assert item.scene["prism"]["base_azimuth_deg"] == item.varied["prism.base_azimuth_deg"]
        assert item.scene["camera"]["tip_deg"] == item.varied["camera.tip_deg"]
        assert item.scene["render"]["samples"] == 8  # the sweep's override
        assert item.sensor["read_noise_e"] == item.varied["sensor.read_noise_e"]
        assert item.sensor["psf_sigma_px"] == 0.7
    assert len({i.scene["render"]["seed"] for i in sweep.items}) == len(sweep.items)
    again = load_sweep(tmp_path / "sweep.toml")
    assert again.digest == sweep.digest and [i.digest for i in again.items] == [i.digest for i in sweep.items]
    (tmp_path / "sweep.toml").write_text(SWEEP.replace("seed = 5", "seed = 6"))
    other = load_sweep(tmp_path / "sweep.toml")
    assert other.digest != sweep.digest and [i.varied for i in other.items] != [i.varied for i in sweep.items]


@pytest.mark.parametrize("change, message", [
    (('"prism.base_azimuth_deg" = [0, 90, 200]', '"prism.base_azimuth_deg" = [0, "x"]'),
     r"item 0004: prism\.base_azimuth_deg: must be a number"),
    (('"prism.base_azimuth_deg" = [0, 90, 200]', '"prism.distance_mm" = [10.0, 900.0]'),
     r"item 0004: prism\.distance_mm: the prism reaches"),
    (('"prism.base_azimuth_deg" = [0, 90, 200]', '"prism.colour" = [1]'), r"item 0000: prism\.colour: unknown key"),
    (('"sensor.read_noise_e" = [2.0, 8.0]', '"sensor.bit_depth" = [12, 20]'), r"item 0002: sensor\.bit_depth"),
    (('"camera.tip_deg" = [0.0, 1.0]', '"camera.tip_deg" = [1.0, 0.0]'), r"random\.camera\.tip_deg: must be \[low, high\]"),
    (("[grid]", "[grid]\n\"lens.x\" = [1]"), r"grid\.lens\.x: a varied key must be"),
    (("seed = 5", "seed = 5\nsamplez = 3"), r"samplez: unknown key"),
    (('base = "small.toml"', 'base = "nosuchpreset"'), r"base: no preset named"),
])
def test_a_bad_sweep_file_is_refused_naming_the_item_and_key(tmp_path, capsys, change, message):
    path = _write(tmp_path, SWEEP.replace(*change))
    with pytest.raises(InputError, match=message):
        load_sweep(path)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("prismlab: error: ")
    assert not out.exists()  # nothing written


@pytest.fixture
def traced(monkeypatch):
    """One entry per exposure whose target images the sweep's checks traced (``trace.image_outlines_px`` calls)."""
    calls = []
    outlines = trace.image_outlines_px
    monkeypatch.setattr(trace, "image_outlines_px", lambda *a, **k: calls.append(1) or outlines(*a, **k))
    return calls


def test_an_item_refused_by_its_parts_is_refused_before_any_item_is_traced(tmp_path, traced):
    """The cheap checks (file, parts) run on every item first: the last of 40 distinct geometries, its prism
    beyond the plate, is refused with no target's image traced; a sweep of good items traces each geometry once."""
    distances = ", ".join(f"{10 + i / 10:.1f}" for i in range(39))
    path = _write(tmp_path, f'base = "small.toml"\n[grid]\n"prism.distance_mm" = [{distances}, 900.0]\n')
    with pytest.raises(InputError, match=r"item 0039: prism\.distance_mm: the prism reaches"):
        load_sweep(path)
    assert traced == []
    path.write_text(f'base = "small.toml"\n[grid]\n"prism.distance_mm" = [10.0, 11.0]\n"sensor.read_noise_e" = [2, 8]\n')
    assert len(load_sweep(path).items) == 4 and len(traced) == 2 * 2  # two geometries, both exposures each


def test_an_item_beyond_a_traced_bound_at_a_key_s_extreme_is_traced_first(tmp_path, traced):
    """The traced checks take the geometries holding a key's least or greatest value first: the last of 30
    items, its camera tipped 40 degrees (its targets outside the frame), is refused after two geometries' traces,
    not thirty; a good sweep still traces every geometry once; the order itself."""
    from prismlab.studies.sweep_file import extremes_first

    tips = ", ".join(f"{i / 100:.2f}" for i in range(29))
    path = _write(tmp_path, f'base = "small.toml"\n[grid]\n"camera.tip_deg" = [{tips}, 40.0]\n')
    with pytest.raises(InputError, match=r"item 0029: camera\.sensor_mm: target .* falls outside the frame"):
        load_sweep(path)
    assert len(traced) <= 2 + 2  # item 0029 first (the frame screen), at most after item 0000 (the least tip)
    traced.clear()
    path.write_text(f'base = "small.toml"\n[grid]\n"camera.tip_deg" = [{tips}]\n')
    assert len(load_sweep(path).items) == 29 and len(traced) == 2 * 29
    order = extremes_first([{"a": 2, "b": "x"}, {"a": 1, "b": "y"}, {"a": 3, "b": "x"}, {"a": 3, "b": "z"}, {"a": 2}])
    assert order == [1, 2, 0, 3, 4]  # a's least (1) and greatest (its first: 2); b is not a number


def _critical_tip(tmp_path: Path, azimuth: float) -> float:
    """The camera tip (deg, to 1e-7) beyond which the small scene tipped toward ``azimuth`` has a target outside
    the frame (``check_scene`` alone, bisected)."""
    from prismlab.optics.checks import check_scene
    from prismlab.scene.errors import SpecError

    _write(tmp_path)
    base = reader.load(tmp_path / "small.toml")
    lo, hi = 0.0, 10.0
    while hi - lo > 1e-7:
        mid = 0.5 * (lo + hi)
        try:
            check_scene(reader.with_changes(base, {"camera.tip_deg": mid, "camera.tip_azimuth_deg": azimuth}))
            lo = mid
        except SpecError:
            hi = mid
    return 0.5 * (lo + hi)


def test_a_bad_item_holding_no_key_s_extreme_is_traced_first(tmp_path, traced):
    """The frame screen (one forward trace of the frame's edge, no Newton solve) orders the traced checks: of a
    grid of tips x 6 azimuths, the one item tipped past the frame toward 180 degrees (no key's extreme picked
    first: its tip's greatest value is held by 5 other items, its azimuth is neither the least nor the greatest)
    is refused after its own trace, not after every geometry before it; the check stays exact: 1e-6 degrees
    inside the bound the sweep is accepted with every geometry traced, 1e-6 beyond it refused naming that item,
    with ``check_scene``'s own message."""
    from prismlab.optics.checks import check_scene
    from prismlab.scene.errors import SpecError

    critical = _critical_tip(tmp_path, 180.0)
    traced.clear()  # the bisection's own traces
    azimuths = ", ".join(str(60 * k) for k in range(6))

    def sweep(tip: float) -> Path:
        return _write(tmp_path, f'base = "small.toml"\n[grid]\n"camera.tip_deg" = [0.5, 1.0, 1.5, {tip!r}, 2.0]\n'
                      f'"camera.tip_azimuth_deg" = [{azimuths}]\n')

    with pytest.raises(InputError) as refused:
        load_sweep(sweep(critical + 1e-6))
    assert "item 0021: camera.sensor_mm: target" in str(refused.value)  # tip index 3, azimuth 180 (index 3)
    assert len(traced) == 2  # that item's geometry only, both exposures
    bad = reader.with_changes(reader.load(tmp_path / "small.toml"),
                              {"camera.tip_deg": critical + 1e-6, "camera.tip_azimuth_deg": 180.0})
    with pytest.raises(SpecError) as alone:
        check_scene(bad)
    assert str(refused.value).split(": camera.sensor_mm: ")[1] == str(alone.value).split(": camera.sensor_mm: ")[1]
    traced.clear()
    assert len(load_sweep(sweep(critical - 1e-6)).items) == 30 and len(traced) == 2 * 30  # every geometry traced


def test_a_varied_render_seed_is_the_items_seed_and_the_others_are_drawn(tmp_path):
    sweep = load_sweep(_write(tmp_path, 'base = "small.toml"\nseed = 5\n[grid]\n"render.seed" = [11, 12]\n'))
    assert [item.scene["render"]["seed"] for item in sweep.items] == [11, 12]
    drawn = load_sweep(_write(tmp_path))
    assert [item.scene["render"]["seed"] for item in drawn.items][:2] == [render_seed(5, 0), render_seed(5, 1)]


def test_preset_base_and_too_many_items(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('base = "fig6"\n[grid]\n"prism.base_azimuth_deg" = [0, 45]\n')
    sweep = load_sweep(path)
    assert len(sweep.items) == 2 and sweep.base_path.name == "fig6.toml"
    path.write_text('base = "fig6"\n[grid]\n"prism.base_azimuth_deg" = [0, 45]\n[random]\ncount = 6000\n'
                    '"camera.tip_deg" = [0, 1]\n')
    with pytest.raises(InputError, match="12000 items; at most 10000"):
        load_sweep(path)


@pytest.fixture(scope="module")
def fake_sweep(tmp_path_factory) -> tuple[Path, object]:
    """A sweep folder with every item's truth.csv and item.json as the runner writes them (no images)."""
    tmp_path = tmp_path_factory.mktemp("fake_sweep")
    sweep = load_sweep(_write(tmp_path))
    out = tmp_path / "out"
    for item in sweep.items:
        folder = out / ITEMS_DIR / item.id
        folder.mkdir(parents=True)
        (folder / TRUTH_CSV).write_text(truth_csv(reader.from_dict(item.scene)))
        (folder / ITEM_JSON).write_text(json.dumps({"digest": item.digest, "varied": item.varied}))
    (out / SWEEP_JSON).write_text(json.dumps({"sweep": sweep.to_dict()}))
    return out, sweep


def _fake_sweep_dir(fake_sweep, tmp_path: Path) -> tuple[Path, object]:
    out, sweep = fake_sweep
    shutil.copytree(out, tmp_path / "out")
    return tmp_path / "out", sweep


def test_truth_csv_is_the_exact_trace(fake_sweep):
    out, sweep = fake_sweep
    item = sweep.items[3]
    rows = read_truth_csv(out / ITEMS_DIR / item.id / TRUTH_CSV)
    truth = trace.truth(reader.from_dict(item.scene))
    assert [r["label"] for r in rows] == [t.target.label for t in truth]
    for r, t in zip(rows, truth):
        assert (r["x_centroid_after"], r["y_centroid_after"]) == t.centroid_after
        assert (r["x_point_before"], r["y_point_before"]) == t.point_before


def test_score_recovers_a_known_offset_exactly(fake_sweep, tmp_path, monkeypatch):
    out, sweep = _fake_sweep_dir(fake_sweep, tmp_path)
    saved = _figures_saved(monkeypatch)
    dx, dy = 0.25, -0.125
    lines = ["item,exposure,x,y"]
    extra = 0
    for n, item in enumerate(sweep.items):
        for r in read_truth_csv(out / ITEMS_DIR / item.id / TRUTH_CSV):
            for e in ("before", "after"):
                if n == 0 and e == "after" and r["label"] == "0":
                    continue  # one target missed
                lines.append(f"{item.id},{e},{r[f'x_centroid_{e}'] + dx!r},{r[f'y_centroid_{e}'] + dy!r}")
        if n == 1:
            lines.append(f"{item.id},before,5.0,5.0")  # one false detection
            extra += 1
    detections = tmp_path / "mine.csv"
    detections.write_text("\n".join(lines) + "\n")
    assert cli.main(["score", str(out), "--detections", str(detections)]) == 0
    data = json.loads((out / "score.json").read_text())
    overall = data["pipelines"]["mine"]["overall"]
    targets = sum(2 * len(read_truth_csv(out / ITEMS_DIR / i.id / TRUTH_CSV)) for i in sweep.items)
    assert overall["targets"] == targets and overall["matched"] == targets - 1
    assert overall["completeness"] == pytest.approx((targets - 1) / targets, abs=1e-15)
    assert overall["false_detections"] == extra
    assert overall["bias_x_px"] == pytest.approx(dx, abs=1e-12) and overall["bias_y_px"] == pytest.approx(dy, abs=1e-12)
    assert overall["rms_px"] == pytest.approx(math.hypot(dx, dy), abs=1e-12)
    assert overall["worst_px"] == pytest.approx(math.hypot(dx, dy), abs=1e-12)
    by_azimuth = data["pipelines"]["mine"]["by_key"]["prism.base_azimuth_deg"]
    assert [row["value"] for row in by_azimuth] == [0, 90, 200]
    assert all(row["bias_x_px"] == pytest.approx(dx, abs=1e-12) for row in by_azimuth)
    assert len(data["pipelines"]["mine"]["by_key"]["camera.tip_deg"]) == len(sweep.items)
    item0 = data["pipelines"]["mine"]["items"][sweep.items[0].id]
    assert item0["matched"] == item0["targets"] - 1
    assert "| mine |" in (out / "score.md").read_text()
    png = (out / "score.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    (fig, written), = saved  # the one figure score drew, as laid out and drawn into score.png
    assert written == png
    _check_score_figure(fig)


def _figures_saved(monkeypatch) -> list:
    """(figure, its PNG bytes) of every figure saved through ``report.plots.png_bytes`` from now on: the figure
    is checked as it was drawn into the file, not drawn a second time."""
    from prismlab.report import plots

    saved, png_bytes = [], plots.png_bytes

    def keep(fig, *args, **kwargs):
        data = png_bytes(fig, *args, **kwargs)
        saved.append((fig, data))
        return data

    monkeypatch.setattr(plots, "png_bytes", keep)
    return saved


def _check_score_figure(fig):
    """score.png's figure, after its draw: titled with the sweep, its one legend outside every panel (so over no
    point), every point inside its panel."""
    assert "detections against the exact truth" in fig._suptitle.get_text()
    (legend,) = fig.legends
    box = legend.get_window_extent()
    assert legend.get_texts() and all(not box.overlaps(ax.get_window_extent()) for ax in fig.axes)
    for ax in fig.axes:  # every point drawn lies inside its panel
        inside = ax.get_window_extent()
        for coll in ax.collections:
            for x, y in ax.transData.transform(coll.get_offsets()):
                assert inside.x0 <= x <= inside.x1 and inside.y0 <= y <= inside.y1


def test_bad_detections_are_refused(fake_sweep, tmp_path, capsys):
    out, sweep = _fake_sweep_dir(fake_sweep, tmp_path)
    bad = tmp_path / "bad.csv"
    for text, message in (("item,x,y\n", "missing column"), ("item,exposure,x,y\n9999,before,1,2\n", "row 2: item '9999'"),
                          (f"item,exposure,x,y\n{sweep.items[0].id},during,1,2\n", "exposure must be"),
                          (f"item,exposure,x,y\n{sweep.items[0].id},before,1,nan\n", "finite")):
        bad.write_text(text)
        assert cli.main(["score", str(out), "--detections", str(bad)]) == 2
        assert message in capsys.readouterr().err
    assert not (out / "score.json").exists()


def test_plain_detections_read_as_the_csv_module_reads_them(tmp_path, monkeypatch):
    """A plain file (its columns checked whole) and the same rows quoted (read by ``csv``, row by row) give the
    same detections, keys and order; across chunks (of 64 KiB here) a bad row is named by its line, the first
    one first."""
    from prismlab.scene import bounded_csv as bounded
    from prismlab.studies.score import read_detections

    monkeypatch.setattr(bounded, "CSV_CHUNK_BYTES", 64 << 10)
    rng = np.random.default_rng(3)
    ids = [f"{k:04d}" for k in range(7)]
    rows = [(f"{' ' * int(rng.integers(0, 2))}{ids[rng.integers(0, 7)]}", ("before", "after ")[rng.integers(0, 2)],
             f"{rng.uniform(-5, 4000):.6f}", f"{rng.uniform(-5, 4000):.9g}") for _ in range(6000)]
    plain, quoted = tmp_path / "plain.csv", tmp_path / "quoted.csv"
    plain.write_text("x,item,y,exposure,note\n" + "".join(f"{x},{i},{y},{e},-\n" for i, e, x, y in rows))
    quoted.write_text('x,item,y,exposure,note\n' + "".join(f'"{x}",{i},{y},{e},"-"\n' for i, e, x, y in rows))
    text = plain.read_text().splitlines(keepends=True)
    x = rows[3999][2]
    text[100], text[4000] = text[100].replace(",-\n", ",é\n"), "0" * (70 - len(x)) + text[4000]
    rows[3999] = (*rows[3999][:2], "0" * (70 - len(x)) + x, rows[3999][3])
    plain.write_text("".join(text))  # a chunk not ASCII and one with a 70-character number: read by their rows
    quoted.write_text('x,item,y,exposure,note\n' + "".join(f'"{x}",{i},{y},{e},"-"\n' for i, e, x, y in rows))
    from prismlab.studies import detections

    checked_whole = []
    whole = detections._plain_detections
    monkeypatch.setattr(detections, "_plain_detections", lambda *args: checked_whole.append(whole(*args)) or checked_whole[-1])
    a = read_detections(plain, set(ids))
    assert [found is None for found in checked_whole].count(True) == 1 and len(checked_whole) >= 3
    b = read_detections(quoted, set(ids))
    assert list(a) == list(b) == sorted(a, key="\t".join) and len(a) == 14
    assert all(np.array_equal(a[k], b[k]) for k in a) and sum(map(len, a.values())) == len(rows)
    first = next(k for k, r in enumerate(rows) if r[0].strip() == ids[2] and r[1] == "before")
    assert a[(ids[2], "before")][0].tolist() == [float(rows[first][2]), float(rows[first][3])]  # file order
    lines = plain.read_text().splitlines(keepends=True)
    for bad, message in (({5001: "1,0001,2,before,-,extra\n"}, None),  # a longer row is a row
                         ({5001: "1,0001,before,-\n", 5900: "1,0001,2,during,-\n"}, "row 5002: expected item"),
                         ({5900: "1,0001,2,during,-\n", 5001: "1,0001,1e999,before,-\n"}, "row 5002: x and y must"),
                         ({3: "1,0001,2,before,-\n", 5001: "1,9999,2,before,-\n"}, "row 5002: item '9999'")):
        plain.write_text("".join(bad.get(k, line) for k, line in enumerate(lines)))
        if message is None:
            assert sum(map(len, read_detections(plain, set(ids)).values())) == len(rows)
        else:
            with pytest.raises(InputError, match=message):
                read_detections(plain, set(ids))


def test_an_output_folder_of_another_sweep_is_refused_without_force(fake_sweep, tmp_path):
    from prismlab.studies.sweep import check_out, done_items

    out, sweep = _fake_sweep_dir(fake_sweep, tmp_path)
    (out / SWEEP_JSON).write_text(json.dumps({"sweep": {**sweep.to_dict(), "digest": sweep.digest}}))
    check_out(out, sweep, force=False)  # the same sweep: resumed
    assert done_items(out, sweep) == {i.id for i in sweep.items}
    other = load_sweep(_write(tmp_path, SWEEP.replace("seed = 5", "seed = 6")))
    with pytest.raises(InputError, match="holds another sweep.*--force"):
        check_out(out, other, force=False)
    check_out(out, other, force=True)
    assert done_items(out, other) == set()  # none of its items is the other sweep's
    stray = tmp_path / "stray"
    stray.mkdir()
    (stray / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="not empty and holds no sweep"):
        check_out(stray, sweep, force=False)


def test_plain_floats_reads_every_cell_as_float_does():
    """``bounded_csv.plain_floats`` (Clinger's fast path for <= 15 digits, ``astype(float)`` for the rest) gives
    ``float``'s value bit for bit, signed zeros, 15 and 16 digits, exponents and junk included, and refuses
    what ``float`` refuses."""
    from prismlab.scene.bounded_csv import plain_floats

    rng = np.random.default_rng(11)
    cells = [f"{v:.{int(rng.integers(0, 13))}f}" for v in rng.uniform(-5000, 5000, 20000)]
    cells += [repr(v) for v in rng.uniform(-1e5, 1e5, 2000)] + [repr(v) for v in 10.0 ** rng.uniform(-30, 30, 2000)]
    cells += ["-0.0", "+0", "-0", "5.", ".5", "-.5", "+.25", "0007.50", "1e5", "1.5", "inf", "-nan", "1_0",
              "123456789012345", "1234567890123456", "0.000000000000001", "0.00000000000001", "9007199254740993",
              "999999999999999.9", "99999999999999.99", "1.", "00000000000000.1", "0.1", "0.3", "2.675", "1e-320"]
    got = plain_floats(np.array([c.encode() for c in cells]))
    want = np.array([float(c) for c in cells])
    assert np.array_equal(got.view(np.int64), want.view(np.int64), equal_nan=False) or (
        np.array_equal(np.isnan(got), np.isnan(want))
        and np.array_equal(got[~np.isnan(got)].view(np.int64), want[~np.isnan(want)].view(np.int64)))
    assert plain_floats(np.array([], "S4")).shape == (0,)
    for bad in ("1.2.3", "-", "+", ".", "1-2", "--1", "1e", "x"):
        with pytest.raises(ValueError):
            plain_floats(np.array([b"1.0", bad.encode()]))


def test_items_differing_only_in_tipping_share_their_parts_check_but_a_board_s_does_not(tmp_path):
    """``check_parts`` runs once per geometry but for the camera's tipping, which no part reads but a board
    (its camera must be untipped): a board sweep's tipped item is still refused by name."""
    path = tmp_path / "board.toml"
    path.write_text('base = "calib_chessboard"\n[grid]\n"camera.tip_deg" = [0.0, 1.0]\n')
    with pytest.raises(InputError, match=r"item 0001: camera\.tip_deg: must be 0 with \[board\]"):
        load_sweep(path)
