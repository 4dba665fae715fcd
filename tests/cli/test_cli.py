"""The command line: both entry points, --help everywhere, argument errors exit 2."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from prismlab import __version__, cli

BIN = Path(sys.executable).parent


@pytest.mark.parametrize("argv", [[sys.executable, "-m", "prismlab"], [str(BIN / "prismlab")]])
def test_entry_points_run(argv):
    out = subprocess.run(argv + ["--version"], capture_output=True, text=True, check=True).stdout
    assert out.strip() == f"prismlab {__version__}"


@pytest.mark.parametrize("command", [[], ["model"], ["truth"], ["render"], ["analyze"]])
def test_help_everywhere(capsys, command):
    with pytest.raises(SystemExit) as exc:
        cli.main(command + ["--help"])
    assert exc.value.code == 0
    assert "usage: prismlab" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv", [["model", "table99"], ["render", "x.toml", "--samples", "0"], ["render", "x.toml", "--resolution", "10"], []]
)
def test_bad_arguments_exit_2(capsys, argv):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    assert "error:" in capsys.readouterr().err
