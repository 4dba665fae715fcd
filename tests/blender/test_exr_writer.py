"""``prismlab.blender.exr.write_rgb`` (pure Python, no Blender): the region render's frame writer.

OpenEXR reads back every bit of every pixel (-0.0, denormals, NaN included), the file has the layout
``exr.stamp`` takes and the analysis reads (single part, scanline, R G B float32, ZIP), chunks of
zeros are shared, and a frame that is not (H, W, 3) float32 is refused.
"""
from __future__ import annotations

import numpy as np
import OpenEXR
import pytest

from prismlab.blender import exr


def _read(path):
    f = OpenEXR.File(str(path), separate_channels=True)
    return np.stack([np.asarray(f.channels()[c].pixels) for c in "RGB"], axis=-1), f.header()


def test_written_frame_reads_back_bit_for_bit_and_stamps(tmp_path):
    rng = np.random.default_rng(3)
    frame = np.zeros((53, 41, 4), np.float32)  # 53 rows: 4 chunks of 16 and one of 5
    frame[20:26, 3:9, :3] = rng.random((6, 6, 3), dtype=np.float32)  # a window, two chunks
    frame[52, 40, 0] = -0.0
    frame[0, 0, 2] = np.float32(1e-42)  # a denormal in an otherwise zero chunk
    frame[51, 1, 1] = np.nan
    rgb = frame[..., :3]  # not contiguous, as the renderer passes it
    extra = [("colorInteropID", "string", b"lin_rec709_scene")]
    exr.write_rgb(tmp_path / "f.exr", rgb, extra)
    back, header = _read(tmp_path / "f.exr")
    assert np.array_equal(back.view(np.uint32), np.ascontiguousarray(rgb).view(np.uint32))
    assert header["compression"] == OpenEXR.ZIP_COMPRESSION and header["type"] == OpenEXR.scanlineimage
    assert header["colorInteropID"] == "lin_rec709_scene"
    exr.stamp(tmp_path / "f.exr", tmp_path / "s.exr", {"prismlab:exposure": "before"})
    stamped, header = _read(tmp_path / "s.exr")
    assert np.array_equal(stamped.view(np.uint32), back.view(np.uint32)) and header["prismlab:exposure"] == "before"


def test_zero_chunks_are_compressed_once_and_a_wrong_frame_is_refused(tmp_path):
    zeros = np.zeros((160, 300, 3), np.float32)
    exr.write_rgb(tmp_path / "z.exr", zeros)
    data = (tmp_path / "z.exr").read_bytes()
    _, _, end = exr.read_header(data)
    offsets = [int(o) for o in np.frombuffer(data, "<u8", 10, end)]
    chunks = {data[o + 8:o + 8 + int.from_bytes(data[o + 4:o + 8], "little")] for o in offsets}
    assert len(chunks) == 1 and len(data) < 2000  # 10 chunks, one compressed chunk of zeros
    assert np.array_equal(_read(tmp_path / "z.exr")[0], zeros)
    for bad in (np.zeros((4, 4, 4), np.float32), np.zeros((4, 4, 3), np.float64)):
        with pytest.raises(ValueError):
            exr.write_rgb(tmp_path / "bad.exr", bad)
