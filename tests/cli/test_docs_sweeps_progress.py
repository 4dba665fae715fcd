"""What a user of the installed wheel gets besides the code: ``prismlab docs [TOPIC]`` prints the shipped
pages, ``prismlab sweeps [--copy DIR]`` the example sweep files; and the progress the CLI shows (a line
per 10 % of a task off a terminal, a tqdm bar on one, nothing with --quiet)."""
from __future__ import annotations

import io
import subprocess
import sys
import tomllib

import pytest

from conftest import DOCS, ROOT
from prismlab import cli
from prismlab.outputs.progress import Step
from prismlab.scene.shipped import DOCS_DIR, SWEEPS_DIR


def test_docs_lists_every_page_and_prints_each_as_shipped(capsys):
    assert DOCS_DIR.resolve() == DOCS.resolve() and SWEEPS_DIR.resolve() == (ROOT / "sweeps").resolve()
    assert cli.main(["docs"]) == 0
    listed = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert listed == sorted(p.stem for p in DOCS.glob("*.md")) and "sweeps" in listed
    for topic in ("sweeps", "scene-format.md"):
        assert cli.main(["docs", topic]) == 0
        assert capsys.readouterr().out == (DOCS / f"{topic.removesuffix('.md')}.md").read_text(encoding="utf-8")


@pytest.mark.parametrize("topic", ["nosuch", "../README", "/etc/passwd"])
def test_docs_refuses_an_unknown_page_naming_the_pages(topic, capsys):
    assert cli.main(["docs", topic]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"prismlab: error: {topic}: no such documentation page (pages: ") and "sweeps" in err


def test_help_texts_name_prismlab_docs_not_repository_paths(capsys):
    for command in ("sweep", "render", "analyze"):
        with pytest.raises(SystemExit):
            cli.main([command, "--help"])
        out = capsys.readouterr().out
        assert "docs/" not in out.replace("prismlab docs", "")
    with pytest.raises(SystemExit):
        cli.main(["sweep", "--help"])
    assert "prismlab docs sweeps" in capsys.readouterr().out


def test_sweeps_lists_and_copies_the_examples(tmp_path, capsys):
    assert cli.main(["sweeps"]) == 0
    names = sorted(p.stem for p in SWEEPS_DIR.glob("*.toml"))
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == names and len(names) >= 3
    for name, line in zip(names, lines):
        assert line.endswith(tomllib.loads((SWEEPS_DIR / f"{name}.toml").read_text())["title"])
    out = tmp_path / "mine"
    assert cli.main(["sweeps", "--copy", str(out)]) == 0
    assert capsys.readouterr().out.split() == [str(out / f"{n}.toml") for n in names]
    for name in names:
        assert (out / f"{name}.toml").read_bytes() == (SWEEPS_DIR / f"{name}.toml").read_bytes()
    (out / "noise_blur.toml").write_text("# mine\n")
    assert cli.main(["sweeps", "--copy", str(out)]) == 2  # nothing overwritten without --force
    assert "--force" in capsys.readouterr().err and (out / "noise_blur.toml").read_text() == "# mine\n"
    assert cli.main(["sweeps", "--copy", str(out), "--force"]) == 0
    assert (out / "noise_blur.toml").read_bytes() == (SWEEPS_DIR / "noise_blur.toml").read_bytes()


class _Stream(io.StringIO):
    def __init__(self, tty: bool):
        super().__init__()
        self.tty = tty

    def isatty(self) -> bool:
        return self.tty


def _feed(reporter, total: int = 49) -> None:
    reporter(Step("render before", 0, total, "windows"))
    for k in range(1, total + 1):
        reporter(Step("render before", k - 0.5, total, "windows"))
        reporter(Step("render before", k, total, "windows"))
    reporter(Step("render before", total, total, "windows"))  # the renderer's closing step, again all done
    reporter("dashboard: http://127.0.0.1:8787/status")


def test_off_a_terminal_a_line_per_10_percent():
    stream = _Stream(tty=False)
    _feed(cli._Progress(stream=stream))
    lines = stream.getvalue().splitlines()
    assert [line.split(":")[0] for line in lines[:-1]] == ["render before"] * 10
    assert [int(line.split()[2].rstrip("%")) for line in lines[:-1]] == list(range(10, 101, 10))
    assert lines[0].startswith("render before:  10% (5/49 windows, ") and "(49/49 windows" in lines[9]
    assert lines[-1] == "dashboard: http://127.0.0.1:8787/status"
    stream = _Stream(tty=False)
    reporter = cli._Progress(stream=stream)
    _feed(reporter)
    _feed(reporter)  # the same task again (the after exposure of a report's next photograph): shown again
    assert len(stream.getvalue().splitlines()) == 22


def test_on_a_terminal_a_bar_and_with_quiet_nothing():
    stream = _Stream(tty=True)
    _feed(cli._Progress(stream=stream))
    text = stream.getvalue()
    assert "\r" in text and "render before: 100%" in text and "49/49" in text
    assert "dashboard: http://127.0.0.1:8787/status" in text
    stream = _Stream(tty=True)
    _feed(cli._Progress(quiet=True, stream=stream))
    assert stream.getvalue() == ""


def test_a_step_reads_as_a_line():
    assert str(Step("sweep", 4, 4, "done", "0 failed, 12.0 items/h")) == "sweep: 4/4 done, 0 failed, 12.0 items/h"
    assert Step("x", 5, 0).fraction == 1.0 and Step("x", 1, 4).fraction == 0.25


def test_a_step_of_its_own_gets_its_line_as_it_is():
    stream = _Stream(tty=False)
    reporter = cli._Progress(stream=stream)
    for k in range(1, 4):
        reporter(Step("report", k, 3, "steps", f"[{k}/3] Tables: step {k} … 2 s", each=True))
    assert stream.getvalue().splitlines() == [f"[{k}/3] Tables: step {k} … 2 s" for k in range(1, 4)]
    stream = _Stream(tty=True)
    reporter = cli._Progress(stream=stream)
    for k in range(1, 4):
        reporter(Step("report", k, 3, "steps", f"[{k}/3] Tables: step {k} … 2 s", each=True))
    assert "[2/3] Tables: step 2 … 2 s" in stream.getvalue() and "report: 100%" in stream.getvalue()


def test_a_reader_that_leaves_early_gets_no_traceback():
    # `prismlab docs sweeps | head -1`: the reader has gone before the command writes; it ends without a traceback
    proc = subprocess.Popen([sys.executable, "-m", "prismlab", "docs", "sweeps"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()  # long before the command has imported itself and written its first line
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 1
    assert err == "", err
