"""Atomic output: temp name then rename; an interrupted write leaves nothing; ordinary permissions."""
from __future__ import annotations

import os

import pytest

from prismlab.outputs import atomic


def test_write_text_renames_into_place_with_umask_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        atomic.write_text(tmp_path / "a" / "t.csv", "x\n")
    finally:
        os.umask(old)
    path = tmp_path / "a" / "t.csv"
    assert path.read_text() == "x\n"
    assert path.stat().st_mode & 0o777 == 0o644
    assert os.listdir(tmp_path / "a") == ["t.csv"]


def test_interrupted_write_leaves_no_file(tmp_path):
    with pytest.raises(RuntimeError):
        with atomic.atomic_path(tmp_path / "out.exr") as tmp:
            tmp.write_bytes(b"half")
            raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []
