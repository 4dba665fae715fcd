"""Property-based fuzzing (Hypothesis) of scene files and render folders, without Blender.

Whatever the input, ``prismlab truth`` and ``prismlab analyze`` end in exit 0,
or in exit 2 with exactly one line on stderr and nothing written: no
traceback, no hang, no other outcome.  The examples are derandomized (the same
corpus on every run) and bounded so the module stays well under 60 s.
"""
from __future__ import annotations

import json
import math
import shutil
import tempfile
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import small_scenes
import toml_text
from prismlab import cli
from prismlab.analysis import synthetic
from prismlab.optics import trace
from prismlab.report import figures
from prismlab.scene import reader

def fuzz(max_examples: int) -> settings:
    return settings(max_examples=max_examples, derandomize=True, database=None, deadline=None, print_blob=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

PLATE = tomllib.loads(small_scenes.PLATE + "[render]\nsamples = 4\n")
COLLIMATORS = tomllib.loads(small_scenes.COLLIMATORS + "[collimators]\nangles_deg = [0, 5, 10]\ndiameter_arcmin = 60.0\n")

HOSTILE_NUMBERS = [0, -1, 1, 7, 8, 16, 2**31 - 1, 2**31, 2**40, 2**63, 10**300, -(10**300), 65536, 65537,
                   0.0, -0.0, 1e-12, 1e-300, 5e-324, 1e308, -1e308, math.inf, -math.inf, math.nan,
                   0.5, 89.999, 90.0, 179.0, 360.0, 725.0, 1e30, 4.0]

scalars = st.one_of(
    st.sampled_from(HOSTILE_NUMBERS),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.text(max_size=12),
)
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text(max_size=6), inner, max_size=3)),
                      max_leaves=8)


@st.composite
def mutated_scenes(draw):
    data = json.loads(json.dumps(draw(st.sampled_from([PLATE, COLLIMATORS]))))
    for _ in range(draw(st.integers(1, 3))):
        table = draw(st.sampled_from(sorted(data) + ["render", "plate", "prism", "extra"]))
        kind = draw(st.sampled_from(["set", "set", "scale", "scale", "delete", "drop_table", "junk_key"]))
        if kind == "drop_table":
            data.pop(table, None)
            continue
        target = data.setdefault(table, {})
        if not isinstance(target, dict):
            continue
        if kind == "junk_key":
            target[draw(st.text(min_size=1, max_size=8))] = draw(values)
            continue
        keys = sorted(target) or ["x"]
        key = draw(st.sampled_from(keys))
        if kind == "delete":
            target.pop(key, None)
        elif kind == "scale":  # a plausible value: most scenes stay valid, some geometry breaks
            old = target.get(key)
            if isinstance(old, (int, float)) and not isinstance(old, bool):
                factor = draw(st.sampled_from([0.5, 0.9, 1.1, 1.5, 2.0, 3.0]))
                target[key] = type(old)(old * factor) if isinstance(old, float) else int(old * factor)
        else:
            target[key] = draw(values)
    return toml_text.dumps(data)


raw_files = st.one_of(
    st.binary(max_size=200),
    st.text(max_size=200),
    st.builds(lambda d: "a = " + "[" * d + "]" * d, st.integers(100, 3000)),
    st.builds(lambda n: "a = " + "9" * n, st.integers(4000, 5000)),
)


def _run(capfd, argv: list[str]) -> tuple[int, str, str]:
    """Exit status, stdout and stderr of the command, captured at the file descriptors (C libraries too)."""
    capfd.readouterr()
    rc = cli.main(argv)
    out, err = capfd.readouterr()
    return rc, out, err


def _listing(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else b"<dir>") for p in sorted(folder.rglob("*"))}


def _assert_clean_refusal_or_success(rc: int, out: str, err: str, name: str) -> None:
    event(f"exit {rc}")  # pytest --hypothesis-show-statistics shows the mix
    if rc == 0:
        return
    assert rc == 2, (rc, err)
    assert err.startswith("prismlab: error: ") and err.count("\n") == 1, err
    assert name in err, err


@fuzz(100)
@given(text=st.one_of(mutated_scenes(), raw_files.map(lambda b: b)))
def test_fuzzed_scene_files_are_accepted_or_refused_in_one_line(capfd, text):
    with tempfile.TemporaryDirectory(prefix="prismlab-fuzz-") as tmp:
        path = Path(tmp) / "scene.toml"
        path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))
        before = _listing(Path(tmp))
        rc, out, err = _run(capfd, ["truth", str(path)])
        _assert_clean_refusal_or_success(rc, out, err, str(path))
        if rc == 0:
            assert out.count("\n") > 3 and err == ""
        else:
            assert out == ""
        assert _listing(Path(tmp)) == before


# --------------------------------------------------------------------------- render folders


@pytest.fixture(scope="module")
def good_folder(tmp_path_factory):
    scene = reader.from_dict(PLATE, source="small")
    truth = trace.truth(scene)
    return synthetic.write_render_folder(tmp_path_factory.mktemp("good") / "render", scene,
                                         [t.centroid_before for t in truth], [t.centroid_after for t in truth],
                                         scene_file="small.toml")


FILES = ("before.exr", "after.exr", "scene.json")


@st.composite
def corruptions(draw):
    name = draw(st.sampled_from(FILES))
    kind = draw(st.sampled_from(["truncate", "flip", "garbage", "delete", "folder", "swap", "json", "json", "deep"]))
    if kind == "truncate":
        return name, kind, draw(st.integers(0, 6000))
    if kind == "flip":
        return name, kind, draw(st.lists(st.tuples(st.integers(0, 6000), st.integers(1, 255)), min_size=1, max_size=4))
    if kind == "garbage":
        return name, kind, draw(st.binary(max_size=300))
    if kind == "json":
        return "scene.json", kind, (draw(st.lists(st.sampled_from(
            ["scene", "camera", "plate", "prism", "render", "derived", "format", "image_size", "resolution_px",
             "samples", "seed", "reduction", "exposures"]), min_size=1, max_size=3)), draw(values))
    if kind == "deep":
        return "scene.json", kind, draw(st.integers(1000, 100000))
    return name, kind, None


def _corrupt(folder: Path, name: str, kind: str, arg) -> None:
    path = folder / name
    if kind == "truncate":
        path.write_bytes(path.read_bytes()[:arg])
    elif kind == "flip":
        data = bytearray(path.read_bytes())
        for offset, mask in arg:
            if data:
                data[offset % len(data)] ^= mask
        path.write_bytes(bytes(data))
    elif kind == "garbage":
        path.write_bytes(arg)
    elif kind == "delete":
        path.unlink()
    elif kind == "folder":
        path.unlink()
        path.mkdir()
    elif kind == "swap":
        other = folder / ("after.exr" if name != "after.exr" else "before.exr")
        a, b = path.read_bytes(), other.read_bytes()
        path.write_bytes(b)
        other.write_bytes(a)
    elif kind == "json":
        keys, value = arg
        try:
            data = json.loads(path.read_text())
        except (ValueError, RecursionError):
            return
        if not isinstance(data, dict):
            return
        node = data
        for key in keys[:-1]:
            if not isinstance(node.get(key), dict):
                node[key] = {}
            node = node[key]
        node[keys[-1]] = value
        path.write_text(json.dumps(data, allow_nan=True))
    elif kind == "deep":
        path.write_text("[" * arg + "]" * arg)


@fuzz(60)
@given(damage=st.lists(corruptions(), min_size=1, max_size=2))
def test_corrupted_render_folders_are_analyzed_or_refused_in_one_line(good_folder, capfd, monkeypatch, damage):
    # The figures are drawn from the validated analysis, not from the folder, and cost seconds each: not drawn here.
    monkeypatch.setattr(figures, "double_exposure_png", lambda analysis: b"not drawn")
    monkeypatch.setattr(figures, "distortion_png", lambda analysis: b"not drawn")
    with tempfile.TemporaryDirectory(prefix="prismlab-fuzz-") as tmp:
        folder = Path(tmp) / "render"
        shutil.copytree(good_folder, folder)
        for name, kind, arg in damage:
            if (folder / name).is_file():
                _corrupt(folder, name, kind, arg)
        before = _listing(Path(tmp))
        rc, out, err = _run(capfd, ["analyze", str(folder)])
        _assert_clean_refusal_or_success(rc, out, err, str(folder))
        if rc == 2:
            assert _listing(Path(tmp)) == before
        else:
            assert (folder / "summary.json").is_file()
