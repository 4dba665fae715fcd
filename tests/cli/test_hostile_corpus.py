"""A generated corpus of hostile inputs (issue 18) over scene files, sweep files, render folders and detection
files, each run in-process through ``cli.main`` as a user would, under a 20 s alarm.

Every run must end in exit 0 or in exit 2 with exactly one line on stderr (no traceback, no warning, no
hang); the user's files beside the input are byte-identical afterwards (none lost); a refusal writes
nothing; and an output set is old or new, never mixed (``score``'s three files; ``analyze``'s and ``fit``'s
set in a render folder).  Sweeps are given a scheduler where nothing listens, so a sweep file that passes
every check is refused there, before anything is written, instead of rendering.  ``CORPUS`` counts the
inputs (docs/reliability.md).
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import tomllib
from pathlib import Path
from typing import Callable

import pytest

import small_scenes
import toml_text
from prismlab import cli
from prismlab.analysis import synthetic
from prismlab.optics import trace
from prismlab.scene import reader
from prismlab.studies.sweep import ITEM_JSON, ITEMS_DIR, SWEEP_JSON, TRUTH_CSV, load_sweep, truth_csv
from prismlab.studies import score as score_module

BASE = 'title = "small"\n' + small_scenes.PLATE  # the base of the scene cases: 12 targets, traced in ms
SMALL = 'title = "small"\n' + small_scenes.PLATE + "[render]\nsamples = 4\nregions = true\n"
USER_FILES = {"NOTES.txt": b"my notes\n", "mydata/x.csv": b"1,2\n"}
SCORE_SET = ("score.json", "score.md", "score.png")

# --------------------------------------------------------------------------- the corpus


def _scene_texts() -> dict[str, str | bytes]:
    body = BASE.split("\n", 1)[1]
    data = tomllib.loads(BASE)

    def with_value(table: str, key: str, value) -> str:
        d = json.loads(json.dumps(data))
        d.setdefault(table, {})[key] = value
        return toml_text.dumps(d)

    return {
        "dotted-5000": BASE + "[render]\n" + "a." * 5000 + "b = 1\n",
        "dotted-17": BASE + "[render]\n" + "a." * 16 + "b = 1\n",
        "dotted-16": BASE + "x." * 15 + "y = 1\n",
        "dotted-quoted": BASE + "[render]\n" + ".".join(['"a.b"'] * 40) + " = 1\n",
        "header-parts": BASE + "[" + ".".join(["t"] * 3000) + "]\n",
        "inline-dotted": BASE + "x = { " + "a." * 100 + "b = 1 }\n",
        "deep-array": "a = " + "[" * 40 + "]" * 40,
        "deep-inline": "a = " + "{b = " * 40 + "1" + "}" * 40,
        "deep-unclosed": "a = " + "[" * 5000,
        "deep-in-string": BASE + 'x = "' + "[" * 5000 + '"\n',
        "many-lines": BASE + "\n" * 3000,
        "big": BASE + "# " + "x" * (70 << 10) + "\n",
        "nul-raw": BASE.replace("[camera]", "[cam\x00era]"),
        "nul-escaped-title": 'title = "a\\u0000b"\n' + body,
        "nul-key": BASE + '"k\\u0000" = 1\n',
        "esc-title": 'title = "\\u001b[2J\\u001b[31mred"\n' + body,
        "esc-key": BASE + '[render]\n"\\u001b]0;pwned\\u0007" = 1\n',
        "bidi-title": 'title = "abc\\u202edcba"\n' + body,
        "cr-title": 'title = "line\\rover"\n' + body,
        "latin1": BASE.encode("utf-8") + b"# caf\xe9\n",
        "utf16": BASE.encode("utf-16"),
        "bom": b"\xef\xbb\xbf" + BASE.encode(),
        "azimuth-1e300": with_value("prism", "base_azimuth_deg", 1e300),
        "azimuth-361": with_value("prism", "base_azimuth_deg", 361.0),
        "tip-azimuth-inf": with_value("camera", "tip_azimuth_deg", float("inf")),
        "tip-azimuth-nan": with_value("camera", "tip_azimuth_deg", float("nan")),
        "tip-azimuth-neg": with_value("camera", "tip_azimuth_deg", -1e20),
        "huge-int": with_value("render", "samples", 10**4000),
        "huge-float": BASE + "x = 1e99999\n",
        "title-long": 'title = "' + "t" * 60000 + '"\n' + body,
        "key-long": BASE + "[render]\n" + "k" * 60000 + " = 1\n",
        "empty": "",
        "only-comment": "# nothing\n",
        "binary": bytes(range(256)),
        "crlf": BASE.replace("\n", "\r\n"),
        "ok": BASE,
    }


def _sweep_texts(base: Path) -> dict[str, str | bytes]:
    head = f'base = "{base}"\n'
    return {
        "deep-500": 'base = "fig6"\nseed = ' + "[" * 500 + "]" * 500 + "\n",
        "deep-grid": head + '[grid]\n"prism.base_azimuth_deg" = ' + "[" * 100 + "1" + "]" * 100 + "\n",
        "dotted-grid": head + "[grid]\n" + "a." * 3000 + "b = [1]\n",
        "big": head + "# " + "x" * (200 << 10) + "\n",
        "nul": head.replace("base", "ba\x00se"),
        "nul-title": head + 'title = "\\u0000"\n',
        "esc-key": head + '"\\u001b[2J" = 1\n',
        "latin1": head.encode() + b"title = \"caf\xe9\"\n",
        "apex-and-power": head + '[grid]\n"prism.apex_deg" = [1.0, 2.0]\n"prism.power_prism_dioptres" = [3.0, 5.0]\n',
        "apex-grid-power-random": head + '[grid]\n"prism.apex_deg" = [1.0]\n[random]\n'
                                         '"prism.power_prism_dioptres" = [1.0, 2.0]\n',
        "samples-twice": head + 'samples = 8\n[grid]\n"render.samples" = [4, 16]\n',
        "resolution-twice": head + 'resolution_px = [64, 64]\n[grid]\n"camera.resolution_px" = [[64, 64]]\n',
        "regions-twice": head + 'regions = true\n[random]\n"render.regions" = [0, 1]\n',
        "threads": head + '[grid]\n"render.threads" = [1, 2]\n',
        "azimuth-normalised": head + '[grid]\n"prism.base_azimuth_deg" = [10, 370]\n',
        "azimuth-random-beyond": head + '[random]\ncount = 3\n"prism.base_azimuth_deg" = [300, 420]\n',
        "tip-azimuth-normalised": head + '[grid]\n"camera.tip_azimuth_deg" = [-30]\n',
        "samples-beyond": head + f"samples = {2**25}\n",
        "samples-65537": head + "samples = 65537\n",
        "seed-beyond": head + "seed = 2147483648\n",
        "resolution-beyond": head + "resolution_px = [100000, 8]\n",
        "too-many-items": head + "[grid]\n" + "".join(f'"prism.{k}" = [{", ".join(["1.0"] * 200)}]\n'
                                                    for k in ("distance_mm", "axial_thickness_mm")),
        "unknown-top": head + "colour = 1\n",
        "no-base": "seed = 1\n",
        "base-not-string": "base = 5\n",
        "bad-key": head + '[grid]\n"lens.x" = [1]\n',
        "random-inverted": head + '[random]\n"camera.tip_deg" = [1.0, 0.0]\n',
        "random-nan": head + '[random]\n"camera.tip_deg" = [0.0, nan]\n',
        "sensor-not-table": head + "sensor = 3\n",
        "ok": head + '[grid]\n"prism.base_azimuth_deg" = [0, 90]\n',
    }


def _detection_texts(first: str) -> dict[str, str | bytes]:
    header = "item,exposure,x,y\n"
    return {
        "header-only": header,
        "empty": "",
        "blank-lines": "\n\n\n",
        "comment-only": "# nothing\n",
        "field-200000": header + f"{first},before,1.0,{'9' * 200_000}\n",
        "line-1001": header + f"{first},before,1.0,2.0," + "z" * 1000 + "\n",
        "nul": header + f"{first},before,1.0,2\x00.0\n",
        "latin1": header.encode() + f"{first},before,1.0,2.0\n".encode() + b"caf\xe9,before,1,2\n",
        "utf16": (header + f"{first},before,1.0,2.0\n").encode("utf-16"),
        "missing-column": "item,x,y\n",
        "unknown-item": header + "9999,before,1,2\n",
        "item-esc": header + "\x1b[2J,before,1,2\n",
        "exposure-bad": header + f"{first},during,1,2\n",
        "x-nan": header + f"{first},before,nan,2\n",
        "x-inf": header + f"{first},before,1,-inf\n",
        "x-text": header + f"{first},before,one,2\n",
        "x-huge": header + f"{first},before,1e999,2\n",
        "short-row": header + f"{first},before,1\n",
        "quote-open": header + f'{first},before,"1.0,2.0\n',
        "quote-multiline": header + f'{first},before,"1\n2",3\n',
        "many-columns": "item,exposure,x,y," + ",".join(f"c{i}" for i in range(300)) + "\n",
        "duplicate-header": header + header,
        "crlf": (header + f"{first},before,100.0,80.0\n").replace("\n", "\r\n"),
        "extra-columns": "item,exposure,x,y,score\n" + f"{first},after,100.0,80.0,0.9\n",
        "ok": header + f"{first},before,100.0,80.0\n",
    }


def _folder_damages() -> dict[str, Callable[[Path], None]]:
    def deep_header(folder: Path, depth: int = 100_000) -> None:
        head = {"prismlab:exposure": "after", "prismlab:scene": "[" * depth + "]" * depth}
        synthetic.write_exr(folder / "after.exr", _after_image(folder), head)

    def header(value: str) -> Callable[[Path], None]:
        return lambda folder: synthetic.write_exr(folder / "after.exr", _after_image(folder),
                                                  {"prismlab:exposure": "after", "prismlab:scene": value})

    def scene_json(text: str | bytes) -> Callable[[Path], None]:
        return lambda folder: (folder / "scene.json").write_bytes(text if isinstance(text, bytes) else text.encode())

    def edit_scene(change: Callable[[dict], None]) -> Callable[[Path], None]:
        def apply(folder: Path) -> None:
            record = json.loads((folder / "scene.json").read_text())
            change(record)
            (folder / "scene.json").write_text(json.dumps(record))
        return apply

    def fifo(name: str) -> Callable[[Path], None]:
        def apply(folder: Path) -> None:
            (folder / name).unlink()
            os.mkfifo(folder / name)
        return apply

    return {
        "exr-header-deep": deep_header,
        "exr-header-deep-40": lambda f: deep_header(f, 40),
        "exr-header-nul": header('{"title": "a\\u0000"}'),
        "exr-header-not-json": header("{not json"),
        "exr-header-huge-int": header("9" * 5000),
        "scene-json-deep": scene_json("[" * 100_000 + "]" * 100_000),
        "scene-json-huge": scene_json(b" " * ((8 << 20) + 1)),
        "scene-json-nul": scene_json(b'{"format": "prismlab-scene/1\x00"}'),
        "scene-json-latin1": scene_json(b'{"format": "caf\xe9"}'),
        "scene-json-fifo": fifo("scene.json"),
        "exr-fifo": fifo("after.exr"),
        "scene-json-azimuth": edit_scene(lambda r: r["scene"]["prism"].__setitem__("base_azimuth_deg", 1e300)),
        "scene-json-title-esc": edit_scene(lambda r: r["scene"].__setitem__("title", "\x1b[2J")),
        "scene-json-title-nul": edit_scene(lambda r: r["scene"].__setitem__("title", "a\x00b")),
        "scene-json-key-esc": edit_scene(lambda r: r["scene"]["render"].__setitem__("\x1b[31m", 1)),
        "scene-json-dotted": scene_json('{"' + "a." * 50_000 + '": 1}'),
        "summary-lists-user-files": lambda f: (f / "summary.json").write_text(
            json.dumps({"outputs": ["NOTES.txt", "mydata"]})),
        "none": lambda folder: None,
    }


# --------------------------------------------------------------------------- running one input


def _after_image(folder: Path):
    record = json.loads((folder / "scene.json").read_text()) if (folder / "scene.json").is_file() else None
    scene = reader.from_dict(record["scene"]) if record else reader.from_dict(tomllib.loads(small_scenes.PLATE))
    return synthetic.paint_discs(tuple(reversed(scene.camera.resolution_px)),
                                 [t.centroid_after for t in trace.truth(scene)], 4.0)


def _snapshot(root: Path) -> dict[str, bytes]:
    out = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        if p.is_symlink() or p.is_fifo():
            out[rel] = b"<special>"
        elif p.is_file():  # a large (sparse) input by its size and mtime: reading it is not the test
            st = p.stat()
            out[rel] = p.read_bytes() if st.st_size < 1 << 20 else f"{st.st_size} {st.st_mtime_ns}".encode()
        else:
            out[rel] = b"<dir>"
    return out


def _hung(signum, frame):
    raise AssertionError("hung: no outcome within 20 s")


def _run(capfd, argv: list[str]) -> tuple[int, str, str]:
    capfd.readouterr()
    old = signal.signal(signal.SIGALRM, _hung)
    signal.alarm(20)
    try:
        rc = cli.main([str(a) for a in argv])
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    out, err = capfd.readouterr()
    return rc, out, err


def _outcome(rc: int, out: str, err: str) -> None:
    assert rc in (0, 2), (rc, err)
    assert "Traceback" not in err and "Warning" not in err, err
    assert "\x1b" not in out + err and "\x00" not in out + err, (out, err)
    if rc == 2:
        assert err.startswith("prismlab: error: ") and err.count("\n") == 1 and len(err) < 700, err


def _write_user_files(folder: Path) -> None:
    for name, data in USER_FILES.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(data)


def _user_files_kept(folder: Path) -> None:
    for name, data in USER_FILES.items():
        assert (folder / name).read_bytes() == data, f"{name} lost"


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --------------------------------------------------------------------------- the tests

SCENE_CASES = sorted(_scene_texts())
ACCEPTED_SCENES = ("ok", "crlf", "esc-title", "bidi-title", "cr-title", "bom", "title-long")
VALID_SWEEPS = ("ok", "samples-65537")  # refused only at the scheduler (samples: the scene's limit, 2^24)
SWEEP_CASES = sorted(_sweep_texts(Path("small.toml")))
DETECTION_CASES = sorted(_detection_texts("0000")) + ["fifo", "folder", "sparse-1GiB", "missing"]
FOLDER_CASES = sorted(_folder_damages())
CORPUS = {"scene files": len(SCENE_CASES) + 2, "sweep files": len(SWEEP_CASES) + 2,
          "detection files": len(DETECTION_CASES), "render folders (analyze and fit)": len(FOLDER_CASES)}


def test_the_corpus_has_at_least_100_inputs():
    assert sum(CORPUS.values()) >= 100, CORPUS


@pytest.mark.parametrize("name", SCENE_CASES + ["fifo", "folder"])
def test_hostile_scene_files(tmp_path, capfd, name):
    path = tmp_path / "scene.toml"
    if name == "fifo":
        os.mkfifo(path)
    elif name == "folder":
        path.mkdir()
    else:
        text = _scene_texts()[name]
        path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))
    _write_user_files(tmp_path)
    before = _snapshot(tmp_path)
    rc, out, err = _run(capfd, ["truth", path])
    _outcome(rc, out, err)
    assert _snapshot(tmp_path) == before  # truth writes nothing
    if rc == 2:
        assert out == "" and str(path) in err
    assert (rc == 0) == (name in ACCEPTED_SCENES), (name, err)


@pytest.fixture(scope="module")
def sweep_folder(tmp_path_factory) -> tuple[Path, object]:
    """A sweep folder as the runner writes it, without images (truth.csv, item.json), and a previous score."""
    tmp = tmp_path_factory.mktemp("corpus_sweep")
    (tmp / "small.toml").write_text(SMALL)
    (tmp / "sweep.toml").write_text('base = "small.toml"\n[grid]\n"prism.base_azimuth_deg" = [0, 90]\n')
    sweep = load_sweep(tmp / "sweep.toml")
    out = tmp / "out"
    for item in sweep.items:
        folder = out / ITEMS_DIR / item.id
        folder.mkdir(parents=True)
        (folder / TRUTH_CSV).write_text(truth_csv(reader.from_dict(item.scene)))
        (folder / ITEM_JSON).write_text(json.dumps({"digest": item.digest, "varied": item.varied}))
    (out / SWEEP_JSON).write_text(json.dumps({"sweep": sweep.to_dict()}))
    for name in SCORE_SET:
        (out / name).write_text("old score\n")
    return out, sweep


@pytest.mark.parametrize("name", SWEEP_CASES + ["fifo", "folder"])
def test_hostile_sweep_files(tmp_path, capfd, name):
    (tmp_path / "small.toml").write_text(SMALL)
    path = tmp_path / "sweep.toml"
    if name == "fifo":
        os.mkfifo(path)
    elif name == "folder":
        path.mkdir()
    else:
        text = _sweep_texts(tmp_path / "small.toml")[name]
        path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))
    _write_user_files(tmp_path)
    before = _snapshot(tmp_path)
    rc, out, err = _run(capfd, ["sweep", path, "--out", tmp_path / "out",
                                "--scheduler", f"tcp://127.0.0.1:{_closed_port()}"])
    _outcome(rc, out, err)
    assert rc == 2, err  # a valid file is refused at the scheduler where nothing listens
    assert ("--scheduler" in err) == (name in VALID_SWEEPS), err
    assert _snapshot(tmp_path) == before  # nothing written: no out/, no lock, no manifest


@pytest.mark.parametrize("name", DETECTION_CASES)
def test_hostile_detection_files(sweep_folder, tmp_path, capfd, monkeypatch, name):
    monkeypatch.setattr(score_module, "score_png", lambda data: b"\x89PNG new")  # the plot's cost, not its input
    out = tmp_path / "out"
    shutil.copytree(sweep_folder[0], out)
    path = tmp_path / "mine.csv"
    if name == "fifo":
        os.mkfifo(path)
    elif name == "folder":
        path.mkdir()
    elif name == "sparse-1GiB":
        with path.open("wb") as fh:
            fh.truncate(1 << 30)
    elif name != "missing":
        text = _detection_texts(sweep_folder[1].items[0].id)[name]
        path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))
    _write_user_files(out)
    before = _snapshot(tmp_path)
    rc, stdout, err = _run(capfd, ["score", out, "--detections", path])
    _outcome(rc, stdout, err)
    _user_files_kept(out)
    new = [(out / n).read_bytes() != b"old score\n" for n in SCORE_SET]
    assert all(new) if rc == 0 else not any(new), (name, new)  # one set: old or new, never mixed
    if rc == 2:
        assert _snapshot(tmp_path) == before and str(path) in err
    else:
        assert json.loads((out / "score.json").read_text())["pipelines"]["mine"]["overall"]["targets"] > 0


@pytest.fixture(scope="module")
def render_folder(tmp_path_factory) -> Path:
    scene = reader.from_dict(tomllib.loads(small_scenes.PLATE + "[render]\nsamples = 4\n"), source="small")
    truth = trace.truth(scene)
    folder = synthetic.write_render_folder(tmp_path_factory.mktemp("corpus_render") / "render", scene,
                                           [t.centroid_before for t in truth], [t.centroid_after for t in truth],
                                           scene_file="small.toml")
    return folder


ANALYSIS_SET = ("measurements.csv", "summary.json", "table1.md")


@pytest.mark.parametrize("command", ["analyze", "fit"])
@pytest.mark.parametrize("name", FOLDER_CASES)
def test_hostile_render_folders(render_folder, tmp_path, capfd, monkeypatch, name, command):
    from prismlab.report import figures

    monkeypatch.setattr(figures, "double_exposure_png", lambda analysis: b"not drawn")
    monkeypatch.setattr(figures, "distortion_png", lambda analysis: b"not drawn")
    folder = tmp_path / "render"
    shutil.copytree(render_folder, folder)
    for n in (*ANALYSIS_SET, "opencv_fit.json", "opencv_fit.md"):
        (folder / n).write_text("old\n")
    _write_user_files(folder)
    _folder_damages()[name](folder)
    before = _snapshot(tmp_path)
    rc, out, err = _run(capfd, [command, folder])
    _outcome(rc, out, err)
    _user_files_kept(folder)
    outputs = ANALYSIS_SET if command == "analyze" else ("opencv_fit.json", "opencv_fit.md")
    new = [(folder / n).read_bytes() != b"old\n" for n in outputs]
    assert all(new) if rc == 0 else not any(new), (name, new)
    if rc == 2:
        assert _snapshot(tmp_path) == before and str(folder) in err
