"""Re-stamp the header of a single-part scanline OpenEXR file that Blender wrote (pure Python).

Blender's own header carries render times and host facts that change from run
to run; ``stamp`` keeps only the attributes the format requires (plus the
colour-space id), adds ``prismlab:*`` string attributes, and copies the pixel
data byte for byte, shifting the offset table by the change in header length.
It refuses anything but R, G, B channels of 32-bit float.  ``write_rgb`` writes such a
file from numpy (a region render's frame, much faster than Blender's own writer), ``read_uncompressed``
reads the uncompressed multilayer files of its windows.
"""
from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

MAGIC = 20000630
KEEP = {
    "channels", "compression", "dataWindow", "displayWindow", "lineOrder",
    "pixelAspectRatio", "screenWindowCenter", "screenWindowWidth", "colorInteropID",
}
# Scanlines per chunk of each compression (OpenEXR file layout, "Scan Line Offset Tables").
LINES_PER_CHUNK = {0: 1, 1: 1, 2: 1, 3: 16, 4: 32, 5: 16, 6: 32, 7: 32, 8: 32, 9: 256}
_TILED, _LONG_NAMES, _DEEP, _MULTIPART = 0x200, 0x400, 0x800, 0x1000
FLOAT = 2


class ExrLayoutError(RuntimeError):
    """The file is not the single-part scanline R, G, B float EXR this module handles."""


def _cstring(data: bytes, pos: int) -> tuple[str, int]:
    end = data.index(b"\0", pos)
    return data[pos:end].decode("latin-1"), end + 1


def read_header(data: bytes) -> tuple[int, list[tuple[str, str, bytes]], int]:
    """(version field, [(name, type, value bytes)], offset just past the header's terminating null)."""
    magic, version = struct.unpack_from("<ii", data, 0)
    if magic != MAGIC:
        raise ExrLayoutError("not an OpenEXR file")
    if version & (_TILED | _DEEP | _MULTIPART):
        raise ExrLayoutError("not a single-part scanline OpenEXR file")
    pos, attrs = 8, []
    while data[pos] != 0:
        name, pos = _cstring(data, pos)
        kind, pos = _cstring(data, pos)
        (size,) = struct.unpack_from("<i", data, pos)
        pos += 4
        attrs.append((name, kind, data[pos:pos + size]))
        pos += size
    return version, attrs, pos + 1


def channels(value: bytes) -> list[tuple[str, int]]:
    """(name, pixel type) of a ``chlist`` attribute value."""
    out, pos = [], 0
    while value[pos] != 0:
        name, pos = _cstring(value, pos)
        (pixel_type,) = struct.unpack_from("<i", value, pos)
        out.append((name, pixel_type))
        pos += 16
    return out


def _attribute(name: str, kind: str, value: bytes) -> bytes:
    return name.encode("latin-1") + b"\0" + kind.encode("latin-1") + b"\0" + struct.pack("<i", len(value)) + value


def stamp(src: str | Path, dst: str | Path, strings: dict[str, str]) -> None:
    """Write ``src`` to ``dst`` with Blender's volatile attributes dropped and ``strings`` added."""
    data = Path(src).read_bytes()
    version, attrs, header_end = read_header(data)
    found = {name: value for name, _, value in attrs}
    chans = channels(found["channels"])
    if sorted(chans) != [("B", FLOAT), ("G", FLOAT), ("R", FLOAT)]:
        raise ExrLayoutError(f"expected channels R, G, B of 32-bit float, found {chans}")
    compression = found["compression"][0]
    if compression not in LINES_PER_CHUNK:
        raise ExrLayoutError(f"unknown compression {compression}")
    _, ymin, _, ymax = struct.unpack("<iiii", found["dataWindow"])
    lines = LINES_PER_CHUNK[compression]
    chunks = (ymax - ymin + lines) // lines
    offsets = struct.unpack_from(f"<{chunks}Q", data, header_end)
    if offsets[0] != header_end + 8 * chunks:
        raise ExrLayoutError("the offset table does not follow the header")
    for name in strings:
        if len(name) > 31:
            raise ValueError(f"attribute name longer than 31 characters: {name}")
    header = b"".join(_attribute(n, k, v) for n, k, v in attrs if n in KEEP)
    header += b"".join(_attribute(n, "string", s.encode("utf-8")) for n, s in strings.items())
    new_end = 8 + len(header) + 1
    shift = new_end - header_end
    table = struct.pack(f"<{chunks}Q", *(o + shift for o in offsets))
    out = struct.pack("<ii", MAGIC, version & ~_LONG_NAMES) + header + b"\0" + table
    Path(dst).write_bytes(out + data[header_end + 8 * chunks:])


CHANNEL_BYTES = {0: 4, 1: 2, 2: 4}  # UINT, HALF, FLOAT
_DTYPES = {0: "<u4", 1: "<f2", 2: "<f4"}


def read_uncompressed(path: str | Path) -> dict[str, np.ndarray]:
    """Every channel (name -> (height, width) array, row 0 at the top) of an uncompressed scanline
    OpenEXR file, single- or multi-part (Blender's multilayer EXR with codec NONE: one part per pass in
    5.0, one part for all in 4.x).  Refuses tiled, deep or compressed files."""
    data = Path(path).read_bytes()
    magic, version = struct.unpack_from("<ii", data, 0)
    if magic != MAGIC:
        raise ExrLayoutError(f"{path}: not an OpenEXR file")
    if version & (_TILED | _DEEP):
        raise ExrLayoutError(f"{path}: not a scanline OpenEXR file")
    multipart = bool(version & _MULTIPART)
    pos, parts = 8, []
    while True:
        attrs = {}
        while data[pos] != 0:
            name, pos = _cstring(data, pos)
            _, pos = _cstring(data, pos)
            (size,) = struct.unpack_from("<i", data, pos)
            attrs[name] = data[pos + 4:pos + 4 + size]
            pos += 4 + size
        pos += 1
        parts.append(attrs)
        if not multipart or data[pos] == 0:
            pos += multipart
            break
    out: dict[str, np.ndarray] = {}
    tables = []
    for attrs in parts:
        if attrs["compression"][0] != 0:
            raise ExrLayoutError(f"{path}: compressed (only uncompressed files are read here)")
        xmin, ymin, xmax, ymax = struct.unpack("<iiii", attrs["dataWindow"])
        tables.append(struct.unpack_from(f"<{ymax - ymin + 1}Q", data, pos))
        pos += 8 * (ymax - ymin + 1)
    for attrs, table in zip(parts, tables):
        xmin, ymin, xmax, ymax = struct.unpack("<iiii", attrs["dataWindow"])
        width, height = xmax - xmin + 1, ymax - ymin + 1
        chans = channels(attrs["channels"])  # sorted by name, as stored in every scanline
        line = sum(CHANNEL_BYTES[t] for _, t in chans) * width
        rows = np.empty((height, line), np.uint8)
        filled = np.zeros(height, bool)
        for offset in table:
            at = offset + 4 * multipart
            y, size = struct.unpack_from("<ii", data, at)
            if size != line or not 0 <= y - ymin < height:
                raise ExrLayoutError(f"{path}: scanline {y} of {size} bytes, expected rows {ymin}..{ymax} of {line}")
            rows[y - ymin] = np.frombuffer(data, np.uint8, line, at + 8)
            filled[y - ymin] = True
        if not filled.all():
            raise ExrLayoutError(f"{path}: {int((~filled).sum())} scanlines missing")
        start = 0
        for name, kind in chans:
            if name in out:
                raise ExrLayoutError(f"{path}: channel {name} stored twice")
            stop = start + CHANNEL_BYTES[kind] * width
            out[name] = rows[:, start:stop].copy().view(_DTYPES[kind]).reshape(height, width)
            start = stop
    return out


ZIP = 3  # OpenEXR's ZIP_COMPRESSION: zlib over 16 scanlines, bytes split in halves and delta-coded
ZIP_LEVEL = 4  # OpenEXR's default zlib level (as fast as any with the run-length strategy)


def _zip_chunk(raw: np.ndarray) -> bytes:
    """One chunk's pixel data (``raw``: its bytes, uint8) as OpenEXR's ZIP compression stores it (ImfZip.cpp):
    the even-indexed bytes, then the odd-indexed ones, each replaced by its difference to the byte
    before + 128 (mod 256), deflated (zlib); the raw bytes themselves where that is no smaller."""
    half = (raw.size + 1) // 2
    t = np.empty_like(raw)
    t[:half], t[half:] = raw[0::2], raw[1::2]
    d = np.empty_like(t)
    d[0] = t[0]
    np.subtract(t[1:], t[:-1], out=d[1:])
    d[1:] += np.uint8(128)  # uint8 wraps: mod 256
    # the run-length strategy with the least memory: 1.5 x faster than level 4's default on a frame's
    # chunks (mostly zeros), files 1.9 x larger (fig6: 150 kB)
    z = zlib.compressobj(ZIP_LEVEL, zlib.DEFLATED, 15, 1, zlib.Z_RLE)
    packed = z.compress(d) + z.flush()
    return packed if len(packed) < raw.size else raw.tobytes()


def write_rgb(path: str | Path, rgb: np.ndarray, extra: list[tuple[str, str, bytes]] = ()) -> None:
    """Write ``rgb`` (H, W, 3) float32 (any strides), row 0 at the top, as a single-part scanline OpenEXR file of channels
    R, G, B 32-bit float, ZIP-compressed (lossless), with the attributes ``extra`` ((name, type, value
    bytes), as ``read_header`` gives them) beside the required ones: what Blender's ``Image.save_render``
    writes for the scene's image format, pixel for pixel.  Only the chunks of 16 scanlines holding a
    non-zero bit are compressed; one chunk of zeros (most of a region render's frame) is compressed once
    and repeated."""
    h, w, channels_ = rgb.shape
    if channels_ != 3 or rgb.dtype != np.float32:
        raise ValueError(f"expected (height, width, 3) float32 pixels, got {rgb.shape} {rgb.dtype}")
    lines = LINES_PER_CHUNK[ZIP]
    busy = np.zeros((h + lines - 1) // lines, bool)
    busy[np.flatnonzero(rgb.view(np.uint32).max(axis=(1, 2))) // lines] = True  # by bits: -0.0 too
    chunks, zero = [], {}
    for k, y in enumerate(range(0, h, lines)):
        n = min(lines, h - y)
        if busy[k]:
            # each scanline stores its channels one after another, in the channel list's order (B, G, R)
            planar = np.ascontiguousarray(rgb[y:y + n, :, ::-1].transpose(0, 2, 1), "<f4")
            data = _zip_chunk(planar.reshape(-1).view(np.uint8))
        else:
            if n not in zero:
                zero[n] = _zip_chunk(np.zeros(12 * w * n, np.uint8))
            data = zero[n]
        chunks.append(struct.pack("<ii", y, len(data)) + data)
    box = struct.pack("<iiii", 0, 0, w - 1, h - 1)
    chlist = b"".join(c + b"\0" + struct.pack("<iB3xii", FLOAT, 0, 1, 1) for c in (b"B", b"G", b"R")) + b"\0"
    attrs = {
        "channels": ("chlist", chlist),
        "compression": ("compression", bytes([ZIP])),
        "dataWindow": ("box2i", box),
        "displayWindow": ("box2i", box),
        "lineOrder": ("lineOrder", b"\0"),  # increasing y
        "pixelAspectRatio": ("float", struct.pack("<f", 1.0)),
        "screenWindowCenter": ("v2f", struct.pack("<ff", 0.0, 0.0)),
        "screenWindowWidth": ("float", struct.pack("<f", 1.0)),
    }
    for name, kind, value in extra:
        attrs.setdefault(name, (kind, value))
    header = b"".join(_attribute(n, *attrs[n]) for n in sorted(attrs)) + b"\0"
    at = 8 + len(header) + 8 * len(chunks)
    offsets = []
    for chunk in chunks:
        offsets.append(at)
        at += len(chunk)
    Path(path).write_bytes(struct.pack("<ii", MAGIC, 2) + header + struct.pack(f"<{len(chunks)}Q", *offsets)
                           + b"".join(chunks))
