"""Issue 18's findings, without Blender: each reproducer once took gigabytes, deleted a user's file, printed a
traceback, hung or labelled a dataset wrongly; each is now a one-line refusal (exit 2, nothing written), or
works and says what it did.  Numbered as the issue's findings."""
from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest

import small_scenes
import toml_text
from conftest import SCENES
from prismlab import cli
from prismlab.analysis import synthetic
from prismlab.optics import trace
from prismlab.outputs import commit
from prismlab.scene import reader
from prismlab.scene.errors import InputError
from prismlab.studies.sweep import (ITEM_JSON, ITEMS_DIR, SWEEP_JSON, TRUTH_CSV, done_items, load_sweep,
                                    manifest_csv, read_truth_csv, truth_csv)

FIG6 = (SCENES / "fig6.toml").read_text()
SMALL = 'title = "small"\n' + small_scenes.PLATE + "[render]\nsamples = 4\nregions = true\n"
SWEEP = """
base = "small.toml"
seed = 5
samples = 8
[grid]
"prism.base_azimuth_deg" = [0, 90]
"""


def _run(capfd, argv: list[str]) -> tuple[int, str, str]:
    capfd.readouterr()
    rc = cli.main([str(a) for a in argv])
    out, err = capfd.readouterr()
    return rc, out, err


def _one_line(rc: int, err: str, *fragments: str) -> None:
    assert rc == 2, (rc, err)
    assert err.startswith("prismlab: error: ") and err.count("\n") == 1, err
    for fragment in fragments:
        assert fragment in err, err


def _listing(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else b"<dir>")
            for p in sorted(folder.rglob("*"))}


def _sweep_dir(tmp_path: Path, sweep: str = SWEEP) -> tuple[Path, object]:
    """A sweep folder whose items hold truth.csv and item.json as the runner writes them (no images)."""
    (tmp_path / "small.toml").write_text(SMALL)
    (tmp_path / "sweep.toml").write_text(sweep)
    loaded = load_sweep(tmp_path / "sweep.toml")
    out = tmp_path / "out"
    for item in loaded.items:
        folder = out / ITEMS_DIR / item.id
        folder.mkdir(parents=True)
        (folder / TRUTH_CSV).write_text(truth_csv(reader.from_dict(item.scene)))
        (folder / ITEM_JSON).write_text(json.dumps({"digest": item.digest, "varied": item.varied}))
    (out / SWEEP_JSON).write_text(json.dumps({"sweep": loaded.to_dict()}))
    return out, loaded


def _detections(out: Path, sweep, dx: float = 0.1) -> str:
    lines = ["item,exposure,x,y"]
    for item in sweep.items:
        for r in read_truth_csv(out / ITEMS_DIR / item.id / TRUTH_CSV):
            for e in ("before", "after"):
                lines.append(f"{item.id},{e},{r[f'x_centroid_{e}'] + dx!r},{r[f'y_centroid_{e}']!r}")
    return "\n".join(lines) + "\n"


@pytest.fixture()
def alarm():
    """Fail instead of hanging: SIGALRM after 20 s."""
    def hung(signum, frame):
        raise AssertionError("hung")
    old = signal.signal(signal.SIGALRM, hung)
    signal.alarm(20)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


# --------------------------------------------------------------------------- 1. memory blow-up


def test_1_a_dotted_key_of_thousands_of_parts_is_refused_before_parsing(tmp_path, capfd):
    path = tmp_path / "scene.toml"
    path.write_text(FIG6.replace("[render]\n", "[render]\n" + "a." * 4000 + "b = 1\n"))  # fig6 has [render]
    rc, out, err = _run(capfd, ["truth", path])
    _one_line(rc, err, str(path), "4001 parts")  # the bound, not the parser's "render.a: unknown key"
    assert out == ""


def test_1_a_table_header_of_thousands_of_parts_is_refused(tmp_path, capfd):
    path = tmp_path / "scene.toml"
    path.write_text(FIG6 + "\n[" + ".".join(f'"k{i}"' for i in range(3000)) + "]\n")
    rc, out, err = _run(capfd, ["truth", path])
    _one_line(rc, err, str(path), "3000 parts")


def test_1_a_huge_sweep_file_is_refused_by_its_size(tmp_path, capfd):
    (tmp_path / "small.toml").write_text(SMALL)
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP + "\n" + "# padding " * 300_000 + "\n")
    rc, out, err = _run(capfd, ["sweep", path, "--out", tmp_path / "out"])
    _one_line(rc, err, str(path), "bytes")
    assert not (tmp_path / "out").exists()


def test_1_a_sweep_file_nested_500_deep_and_a_fifo_are_refused(tmp_path, capfd, alarm):
    path = tmp_path / "sweep.toml"
    path.write_text('base = "fig6"\nseed = ' + "[" * 500 + "]" * 500 + "\n")
    rc, out, err = _run(capfd, ["sweep", path, "--out", tmp_path / "out"])
    _one_line(rc, err, str(path), "nested")
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    rc, out, err = _run(capfd, ["sweep", fifo, "--out", tmp_path / "out"])
    _one_line(rc, err, str(fifo), "not a regular file")
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- 2. data loss


def test_2_render_force_keeps_files_a_summary_json_lists(tmp_path):
    folder = tmp_path / "render"
    folder.mkdir()
    for name in (*commit.RENDER_FILES, "table1.md"):
        (folder / name).write_text("old")
    (folder / "NOTES.txt").write_text("my notes")
    (folder / "mydata").mkdir()
    (folder / "mydata" / "x.csv").write_text("1,2\n")
    (folder / "summary.json").write_text(json.dumps({"outputs": ["NOTES.txt", "mydata", "table1.md"]}))
    with commit.writing(folder, commit.render_drop(folder), "render") as stage:
        for name in commit.RENDER_FILES:
            (stage / name).write_text("new")
    assert (folder / "NOTES.txt").read_text() == "my notes"
    assert (folder / "mydata" / "x.csv").read_text() == "1,2\n"
    assert not (folder / "table1.md").exists() and not (folder / "summary.json").exists()
    assert (folder / "scene.json").read_text() == "new"


def test_2_sweep_force_removes_only_item_folders(tmp_path, monkeypatch):
    from prismlab.studies import sweep as sweep_module

    monkeypatch.setattr(sweep_module, "_versions", dict)  # not what is tested: importing Dask costs seconds

    out, sweep = _sweep_dir(tmp_path)
    (out / ITEMS_DIR / "mine").mkdir()
    (out / ITEMS_DIR / "mine" / "data.csv").write_text("1,2\n")
    (out / ITEMS_DIR / "9999").mkdir()  # a stale item of another sweep
    sweep_module._prepare(out, sweep, {sweep.items[0].id})
    assert (out / ITEMS_DIR / "mine" / "data.csv").read_text() == "1,2\n"
    assert sorted(p.name for p in (out / ITEMS_DIR).iterdir()) == [sweep.items[0].id, "mine"]


# --------------------------------------------------------------------------- 3. score


def test_3_detections_with_a_header_and_no_rows_are_scored_as_nothing_found(tmp_path, capfd):
    out, sweep = _sweep_dir(tmp_path)
    good = tmp_path / "mine.csv"
    good.write_text(_detections(out, sweep))
    assert _run(capfd, ["score", out, "--detections", good])[0] == 0
    old = {n: (out / n).read_bytes() for n in ("score.json", "score.md", "score.png")}
    good.write_text("item,exposure,x,y\n")
    rc, _, err = _run(capfd, ["score", out, "--detections", good])
    assert rc == 0, err
    new = {n: (out / n).read_bytes() for n in old}
    assert all(new[n] != old[n] for n in old)  # one new set, not json and md new beside the old png
    overall = json.loads(new["score.json"])["pipelines"]["mine"]["overall"]
    assert overall["completeness"] == 0.0 and overall["matched"] == 0


def test_3_a_failed_score_leaves_the_previous_set(tmp_path, capfd, monkeypatch):
    from prismlab.studies import score

    out, sweep = _sweep_dir(tmp_path)
    good = tmp_path / "mine.csv"
    good.write_text(_detections(out, sweep))
    assert _run(capfd, ["score", out, "--detections", good])[0] == 0
    before = _listing(tmp_path)

    def broken(data):
        raise InputError("the plot failed")
    monkeypatch.setattr(score, "score_png", broken)
    good.write_text(_detections(out, sweep, dx=0.3))
    before = _listing(tmp_path)
    rc, _, err = _run(capfd, ["score", out, "--detections", good])
    assert rc == 2
    assert _listing(tmp_path) == before


def test_3_a_200000_character_field_and_a_fifo_are_refused(tmp_path, capfd, alarm):
    out, sweep = _sweep_dir(tmp_path)
    bad = tmp_path / "bad.csv"
    bad.write_text("item,exposure,x,y\n" + f"{sweep.items[0].id},before,1.0,{'9' * 200_000}\n")
    rc, _, err = _run(capfd, ["score", out, "--detections", bad])
    _one_line(rc, err, str(bad))
    assert len(err) < 500
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    rc, _, err = _run(capfd, ["score", out, "--detections", fifo])
    _one_line(rc, err, str(fifo), "not a regular file")
    assert not (out / "score.json").exists()


def test_3_detections_beyond_their_rows_per_true_image_are_refused_by_their_line_count(tmp_path, capfd, monkeypatch):
    """A detections file of more rows than ``DETECTIONS_PER_IMAGE`` per true image of the sweep and
    ``DETECTIONS_SLACK_ROWS`` more is refused naming the count before its numbers are read (a 31 MiB file
    against a 2-item sweep took 3 CPU s to read to its bad last row); one at the bound is scored."""
    from prismlab.studies import detections

    monkeypatch.setattr(detections, "DETECTIONS_SLACK_ROWS", 50)  # the same rule, a smaller file
    out, sweep = _sweep_dir(tmp_path)
    good = _detections(out, sweep)
    images = good.count("\n") - 1
    limit = detections.DETECTIONS_PER_IMAGE * images + 50
    row = good.splitlines()[1] + "\n"
    path = tmp_path / "many.csv"
    path.write_text(good + row * (limit - images))
    rc, _, err = _run(capfd, ["score", out, "--detections", path])
    assert rc == 0, err
    assert json.loads((out / "score.json").read_text())["pipelines"]["many"]["overall"]["false_detections"] > 0
    before = _listing(out)
    path.write_text(good + row * (limit - images + 1) + "0000,during,1,2\n")
    rc, _, err = _run(capfd, ["score", out, "--detections", path])
    _one_line(rc, err, str(path), f"for {images} true images has more than {limit + 1} lines")
    assert _listing(out) == before


def test_3_a_bad_last_row_is_found_after_at_most_10_rows_per_true_image(tmp_path, capfd, monkeypatch):
    """A detections file with a bad last row is read only as far as 10 rows a true image of the sweep (and the
    slack) allow: a file of more rows is refused by its line count before a number of the rows beyond is read
    (at 100 a true image, a 32 MiB file with a bad last row against 204 items of Fig. 6 took 3-3.5 CPU s)."""
    from prismlab.scene import bounded_csv as bounded
    from prismlab.studies import detections

    monkeypatch.setattr(detections, "DETECTIONS_SLACK_ROWS", 50)
    out, sweep = _sweep_dir(tmp_path)
    good = _detections(out, sweep)
    images = good.count("\n") - 1
    row = good.splitlines()[1] + "\n"
    cells = []
    monkeypatch.setattr(bounded, "_clinger", lambda columns, n, cells_of, real=bounded._clinger:
                        cells.append(n) or real(columns, n, cells_of))
    path = tmp_path / "beyond.csv"
    path.write_text(good + row * (9 * images + 51) + "0000,during,1,2\n")  # 10 a true image + 52 rows
    rc, _, err = _run(capfd, ["score", out, "--detections", path])
    _one_line(rc, err, str(path), f"for {images} true images has more than {10 * images + 50 + 1} lines")
    assert sum(cells) == 0  # refused by the line count of the first chunk, before its numbers
    assert not (out / "score.json").exists()
    (tmp_path / "good.csv").write_text(good)  # the same patch counts the numbers of a file that is scored
    assert _run(capfd, ["score", out, "--detections", tmp_path / "good.csv"])[0] == 0 and sum(cells) > 0


def test_3_detections_read_from_their_bytes_are_floats_bit_for_bit(tmp_path):
    """The plain ASCII chunks are split from their bytes and their numbers read in place; every cell equals
    ``float``'s value bit for bit (Clinger's fast path, 16-17 digits, exponents, signed zeros), in file order."""
    from prismlab.studies.score import read_detections

    rng = np.random.default_rng(7)
    values = [f"{v:.{int(rng.integers(0, 13))}f}" for v in rng.uniform(-5000, 5000, 30000)]
    values += [repr(v) for v in rng.uniform(-1e4, 1e4, 30000)] + [repr(v) for v in 10.0 ** rng.uniform(-30, 30, 3000)]
    values += ["-0.0", "+0", "5.", ".5", "-.5", "0007.50", "1e5", "1234567890123456", "999999999999999.9", "2.675"]
    values = [values[k] for k in rng.permutation(len(values))]
    ids = ["0000", "0001"]
    rows = [f"{ids[k % 2]},{('before', 'after')[k // 2 % 2]},{values[k]},{values[-1 - k]}" for k in range(len(values))]
    path = tmp_path / "d.csv"
    path.write_text("item,exposure,x,y\n" + "\n".join(rows) + "\n")
    assert path.stat().st_size > 2 * (1 << 20)  # several chunks
    got = read_detections(path, set(ids))
    for key, xy in got.items():
        want = np.array([(float(values[k]), float(values[-1 - k])) for k in range(len(values))
                         if (ids[k % 2], ("before", "after")[k // 2 % 2]) == key])
        assert np.array_equal(xy.view(np.int64), want.view(np.int64))
    assert sum(len(v) for v in got.values()) == len(values)


# --------------------------------------------------------------------------- 4. sweep --scheduler


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:{port}", "file:///etc/passwd", "127.0.0.1:{port}",
                                     "tcp://", "tcp://127.0.0.1:99999"])
def test_4_a_scheduler_that_cannot_be_reached_is_refused_before_anything_is_written(tmp_path, capfd, alarm,
                                                                                    address):
    (tmp_path / "small.toml").write_text(SMALL)
    (tmp_path / "sweep.toml").write_text(SWEEP)
    out = tmp_path / "out"
    rc, _, err = _run(capfd, ["sweep", tmp_path / "sweep.toml", "--out", out,
                              "--scheduler", address.format(port=_free_port())])
    _one_line(rc, err, "--scheduler")
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["small.toml", "sweep.toml"]


# --------------------------------------------------------------------------- 5. more tracebacks


@pytest.mark.parametrize("damage", ["delete", "truncate", "empty", "nan", "duplicate", "garbage"])
def test_5_6_a_damaged_truth_csv_is_refused_by_score_and_rendered_again_on_resume(tmp_path, capfd, damage):
    out, sweep = _sweep_dir(tmp_path)
    path = out / ITEMS_DIR / sweep.items[1].id / TRUTH_CSV
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    if damage == "delete":
        path.unlink()
    elif damage == "truncate":
        path.write_text(text[: len(text) // 2 + 3])
    elif damage == "empty":
        path.write_text("")
    elif damage == "nan":
        cells = lines[-1].split(",")
        cells[3] = "nan"
        path.write_text("".join(lines[:-1]) + ",".join(cells))
    elif damage == "duplicate":
        path.write_text(text + lines[-1])
    else:
        path.write_bytes(b"\xff\xfe\x00garbage")
    good = tmp_path / "mine.csv"
    good.write_text("item,exposure,x,y\n")
    rc, _, err = _run(capfd, ["score", out, "--detections", good])
    _one_line(rc, err, f"{ITEMS_DIR}/{sweep.items[1].id}/{TRUTH_CSV}")
    assert not (out / "score.json").exists()
    assert done_items(out, sweep) == {sweep.items[0].id}  # resumed, the damaged item is rendered again


def _deep_header_folder(tmp_path: Path, exposure: str) -> Path:
    data = tomllib.loads(small_scenes.PLATE + "[render]\nsamples = 4\n")
    scene = reader.from_dict(data, source="small")
    truth = trace.truth(scene)
    folder = synthetic.write_render_folder(tmp_path / "render", scene, [t.centroid_before for t in truth],
                                           [t.centroid_after for t in truth], scene_file="small.toml")
    image = synthetic.paint_discs((200, 240), [t.centroid_after for t in truth], 4.0)
    synthetic.write_exr(folder / f"{exposure}.exr", image,
                        {"prismlab:exposure": exposure, "prismlab:scene": "[" * 100_000 + "]" * 100_000})
    return folder


@pytest.mark.parametrize("command", ["analyze", "fit"])
def test_5_an_exr_header_nested_100000_deep_is_refused_naming_the_exr(tmp_path, capfd, command):
    folder = _deep_header_folder(tmp_path, "after")
    before = _listing(tmp_path)
    rc, out, err = _run(capfd, [command, folder])
    _one_line(rc, err, str(folder / "after.exr"), "prismlab:scene")
    assert _listing(tmp_path) == before


# --------------------------------------------------------------------------- 6. silently wrong datasets


def test_6_a_grid_over_apex_and_power_is_refused_naming_both(tmp_path, capfd):
    (tmp_path / "small.toml").write_text(SMALL)
    path = tmp_path / "sweep.toml"
    path.write_text('base = "small.toml"\n[grid]\n"prism.apex_deg" = [1.0, 2.0]\n'
                    '"prism.power_prism_dioptres" = [3.0, 5.0]\n')
    rc, _, err = _run(capfd, ["sweep", path, "--out", tmp_path / "out"])
    _one_line(rc, err, "prism.apex_deg", "prism.power_prism_dioptres")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("grid, fragment", [
    ('"render.threads" = [1, 2]', "render.threads"),
    ('"prism.base_azimuth_deg" = [10, 370]', "prism.base_azimuth_deg"),
])
def test_6_a_varied_key_the_item_would_not_keep_is_refused(tmp_path, capfd, grid, fragment):
    (tmp_path / "small.toml").write_text(SMALL)
    path = tmp_path / "sweep.toml"
    path.write_text(f'base = "small.toml"\n[grid]\n{grid}\n')
    rc, _, err = _run(capfd, ["sweep", path, "--out", tmp_path / "out"])
    _one_line(rc, err, fragment)


def test_6_samples_on_top_and_in_the_grid_contradict(tmp_path, capfd):
    (tmp_path / "small.toml").write_text(SMALL)
    path = tmp_path / "sweep.toml"
    path.write_text('base = "small.toml"\nsamples = 8\n[grid]\n"render.samples" = [4, 16]\n')
    rc, _, err = _run(capfd, ["sweep", path, "--out", tmp_path / "out"])
    _one_line(rc, err, "samples", "grid.render.samples")


def test_6_an_item_whose_analysis_warns_is_marked_warn(tmp_path):
    out, sweep = _sweep_dir(tmp_path)
    bad, good = sweep.items
    for item, analysis in ((bad, {"rms_before_px": 4.02, "rms_after_px": 3.0, "worst_px": 19.1, "found_before": 9,
                                  "found_after": 9, "targets": 12, "warnings": ["before: 3 of 12 targets not found"]}),
                           (good, {"rms_before_px": 0.002, "rms_after_px": 0.003, "worst_px": 0.005,
                                   "found_before": 12, "found_after": 12, "targets": 12, "warnings": []})):
        (out / ITEMS_DIR / item.id / ITEM_JSON).write_text(json.dumps(
            {"digest": item.digest, "varied": item.varied, "seconds": 1.0, "analysis": {"exr": analysis}}))
    rows = manifest_csv(out, sweep, {}).splitlines()
    header = rows[0].split(",")
    status = {r.split(",")[0]: r.split(",")[header.index("status")] for r in rows[1:]}
    assert status == {bad.id: "warn", good.id: "done"}
    # the manifest's error and score's are two numbers with two names (labelled targets vs nearest matches)
    assert "rms_before_px" not in header and "labelled_rms_before_px" in header


def test_6_a_sweep_inside_another_sweeps_folder_is_refused(tmp_path, capfd):
    out, sweep = _sweep_dir(tmp_path)
    inner = out / ITEMS_DIR / sweep.items[0].id / "nested"
    rc, _, err = _run(capfd, ["sweep", tmp_path / "sweep.toml", "--out", inner])
    _one_line(rc, err, str(out), "inside")
    assert not inner.exists()


# --------------------------------------------------------------------------- 7. other unreasonable accepts


def test_7_a_scene_file_named_dot_dot_toml_does_not_render_into_the_current_folder(tmp_path):
    from prismlab.outputs.commit import default_out_dir

    for name in ("...toml", "..toml", ".toml"):
        with pytest.raises(InputError, match="--out"):
            default_out_dir(tmp_path / name)
    assert default_out_dir(tmp_path / "fig6.toml") == Path("renders") / "fig6"


@pytest.mark.parametrize("table, key, value", [("prism", "base_azimuth_deg", 1e300),
                                                ("camera", "tip_azimuth_deg", -1e20)])
def test_7_an_azimuth_beyond_its_bound_is_refused(tmp_path, capfd, table, key, value):
    data = tomllib.loads(FIG6)
    data[table][key] = value
    path = tmp_path / "scene.toml"
    path.write_text(toml_text.dumps(data))
    rc, out, err = _run(capfd, ["truth", path])
    _one_line(rc, err, f"{table}.{key}")


# --------------------------------------------------------------------------- 8. output hygiene


def test_8_control_characters_in_key_names_are_shown_escaped(tmp_path, capfd):
    path = tmp_path / "scene.toml"
    path.write_text(FIG6.replace("[render]\n", '[render]\n"\\u001b[2Jx" = 1\n'))
    rc, out, err = _run(capfd, ["truth", path])
    _one_line(rc, err, "\\x1b[2Jx")
    assert "\x1b" not in err


def test_8_a_nul_in_a_title_is_refused(tmp_path, capfd):
    path = tmp_path / "scene.toml"
    path.write_text('title = "a\\u0000b"\n' + FIG6.split("\n", 1)[1])
    rc, out, err = _run(capfd, ["truth", path])
    _one_line(rc, err, str(path), "title", "NUL")
    assert "\x00" not in err


def test_8_an_escape_sequence_in_a_title_is_shown_escaped_on_stdout(tmp_path, capfd):
    path = tmp_path / "scene.toml"
    path.write_text('title = "a\\u001b[2Jb"\n' + small_scenes.PLATE)
    rc, out, err = _run(capfd, ["truth", path])
    assert rc == 0, err
    assert "\x1b" not in out and "a\\x1b[2Jb" in out


def test_8_a_successful_score_prints_no_warning(tmp_path, capfd):
    out, sweep = _sweep_dir(tmp_path)
    good = tmp_path / "mine.csv"
    good.write_text(_detections(out, sweep, dx=0.0))  # exact detections: 0 px errors on a log axis
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rc, _, err = _run(capfd, ["score", out, "--detections", good])
    assert rc == 0 and err == ""
    assert [str(w.message) for w in caught] == []
    from prismlab.studies import scorecard  # the plot itself warns of nothing (exact detections: 0 px on a log axis)

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert scorecard.score_png(json.loads((out / "score.json").read_text().replace("null", "NaN")))[:4] == b"\x89PNG"
