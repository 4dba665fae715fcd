"""``prismlab`` command line: a thin front end over the package's layers.

Bad input (scene file, arguments, images) prints one message naming the file
or key and exits with status 2.  ``main`` (the ``prismlab`` entry point) parses with
``parser``, runs one of ``commands`` and shows the progress with ``progress``.
"""
from __future__ import annotations

import contextlib
import os
import sys
import warnings
from typing import Any

from ..scene.errors import InputError, printable, shorten
from .parser import build_parser
from .progress import _Progress


class _Printable:
    """A text stream whose writes show control characters escaped (``scene.errors.printable``; line breaks
    and tabs kept): a title, a key name or a path a user wrote cannot drive the terminal."""

    def __init__(self, stream: Any):
        self._stream = stream

    def write(self, text: str) -> int:
        return self._stream.write(printable(text, keep="\n\t"))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def main(argv: list[str] | None = None) -> int:
    progress = _Progress()
    with contextlib.redirect_stdout(_Printable(sys.stdout)), contextlib.redirect_stderr(_Printable(sys.stderr)):
        args = build_parser().parse_args(argv)
        # progress is drawn on the real stderr (a tqdm bar redraws with a carriage return); its lines are
        # made printable by _Progress itself
        args.progress = progress
        progress.quiet = getattr(args, "quiet", False)
        with warnings.catch_warnings():
            # A Python warning is a message to prismlab's developers (the tests show them), never to its user:
            # bad values are refused with an InputError instead, and numpy's overflow chatter is expected.
            warnings.simplefilter("ignore")
            try:
                return args.func(args)
            except InputError as exc:
                progress.close()
                print(f"prismlab: error: {shorten(str(exc), 400)}", file=sys.stderr)
                return 2
            except BrokenPipeError:  # `prismlab docs | head`: the reader left; no traceback, as cat does
                _stdout_gone()
                return 1
            finally:
                progress.close()


def _stdout_gone() -> None:
    """Point stdout at /dev/null so that Python's flush at exit does not raise again (Python's docs, signal)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, sys.__stdout__.fileno())
    except (OSError, ValueError):
        pass
    finally:
        os.close(devnull)
