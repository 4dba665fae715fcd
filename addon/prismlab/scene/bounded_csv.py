"""The bounded reader's CSV files: detections and truth tables (``csv_chunks``, ``csv_rows``), read about 1 MiB of
whole lines at a time, each chunk bounded (lines, their length, UTF-8, NUL) before it is parsed; a plain chunk's
cells found and its numbers read in whole-array passes (``PlainCells``, ``plain_floats``: as ``float`` reads
them).  The bounds and the refusals are ``bounded``'s."""
from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any, Iterator

from .bounded import Bounds, open_regular, refusal


CSV_CHUNK_BYTES = 1 << 20


def csv_chunks(path: str | Path, bounds: Bounds) -> Iterator[CsvChunk]:
    """A CSV file about 1 MiB of whole lines at a time (``CsvChunk``): each chunk is bounded (lines, their
    length, UTF-8, NUL) before it is parsed, in C-speed passes, so memory stays small and time linear
    whatever the file."""
    fd = open_regular(path, bounds)
    with os.fdopen(fd, "rb") as fh:
        number, rest, first = 0, b"", True
        while True:
            try:
                block = fh.read(CSV_CHUNK_BYTES)
            except OSError as exc:
                raise refusal(path, f"cannot read the {bounds.what} ({exc.strerror})") from None
            data = rest + block
            cut = data.rfind(b"\n") + 1 if block else len(data)
            if block and cut == 0 and len(data) > 4 * bounds.max_line_chars:
                raise refusal(path, f"line {number + 1} is longer than {bounds.max_line_chars} characters")
            piece, rest = data[:cut], data[cut:]
            if not piece:
                if not block:
                    return
                continue
            if first:
                piece, first = piece.removeprefix(b"\xef\xbb\xbf"), False  # a byte-order mark is not text
            chunk = _ascii_chunk(piece, number, path, bounds)
            if chunk is None:
                chunk = CsvChunk(_csv_lines(piece, number, path, bounds), number, path)
            yield chunk
            number += chunk.count


def _ascii_chunk(piece: bytes, number: int, path: Any, bounds: Bounds) -> CsvChunk | None:
    """The chunk of an ASCII ``piece`` without NUL or CR, bounded as ``_csv_lines`` bounds it, from its bytes
    (newlines found in one numpy pass; the text split into lines only if a reader asks for them); None for any
    other piece (``_csv_lines`` then reads it, and names what is wrong)."""
    import numpy as np

    if not piece.isascii() or b"\x00" in piece or b"\r" in piece:
        return None
    data = np.frombuffer(piece, np.uint8)
    ends = np.flatnonzero(data == 10)
    if not piece.endswith(b"\n"):
        ends = np.append(ends, len(piece))
    count = len(ends)
    if number + count > bounds.max_lines:
        raise refusal(path, f"the {bounds.what} has more than {bounds.max_lines} lines")
    widths = np.diff(ends, prepend=-1) - 1
    if count and int(widths.max()) > bounds.max_line_chars:
        k = int(np.argmax(widths > bounds.max_line_chars))
        raise refusal(path, f"line {number + k + 1} is longer than {bounds.max_line_chars} characters")
    return CsvChunk(None, number, path, piece, count)


class CsvChunk:
    """Whole lines of a CSV file that start after line ``number``: its ``rows`` (blank lines and ``#`` comments
    left out) with their line ``numbers``; and, when the chunk is *plain* (no quote, comment, blank line or CR:
    the rows are the lines split at commas, as ``csv`` would split them), its ``cells`` without a list per
    row, for a reader that checks each column whole."""

    def __init__(self, lines: list[str] | None, number: int, path: Any, data: bytes | None = None,
                 count: int | None = None):
        """From its ``lines``, or from the ``data`` of ``count`` ASCII lines (``_ascii_chunk``; the lines then
        split from it only when asked for)."""
        self.number, self.path, self._lines = number, path, lines
        if data is None:
            joined = "\n".join(lines or [])
            self.count, self._ascii = len(lines or []), None
            self.plain = ('"' not in joined and "#" not in joined and "\n\n" not in joined and "\r" not in joined
                          and bool(not lines or lines[0] and lines[-1]) and not joined.isspace())
        else:
            body = data.removesuffix(b"\n")
            self.count, self._ascii = int(count or 0), body
            self.plain = (b'"' not in body and b"#" not in body and b"\n\n" not in body and b"\r" not in body
                          and not body.startswith(b"\n") and not body.isspace() and bool(body))
        self._parsed: tuple[list[int], list[list[str]]] | None = None

    @property
    def lines(self) -> list[str]:
        if self._lines is None:
            self._lines = self._ascii.decode("ascii").split("\n") if self.count else []
        return self._lines

    def _parse(self) -> tuple[list[int], list[list[str]]]:
        if self._parsed is None:
            if self.plain:
                self._parsed = (list(range(self.number + 1, self.number + len(self.lines) + 1)),
                                [line.split(",") for line in self.lines])
            else:
                self._parsed = _csv_parse(self.lines, self.number, self.path)
        return self._parsed

    @property
    def numbers(self) -> list[int]:
        return self._parse()[0]

    @property
    def rows(self) -> list[list[str]]:
        return self._parse()[1]

    def first_row(self) -> tuple[int, list[str]] | None:
        """(line number, cells) of the chunk's first row, if it has one."""
        if self.plain:
            if self._ascii is not None:
                return (self.number + 1, self._ascii.split(b"\n", 1)[0].decode("ascii").split(","))
            return (self.number + 1, self.lines[0].split(",")) if self.lines else None
        return (self.numbers[0], self.rows[0]) if self.rows else None

    def cells(self, skip: int = 0) -> PlainCells | None:
        """The cells of the rows after the first ``skip`` (``PlainCells``), if the chunk is plain ASCII and each
        of those rows has as many cells as the first; else None (read ``rows``)."""
        if not self.plain or self.count <= skip:
            return None
        if self._ascii is not None:
            body = self._ascii
            for _ in range(skip):
                body = body[body.index(b"\n") + 1:]
            return PlainCells.of(body)
        return PlainCells.of("\n".join(self.lines[skip:]))


class PlainCells:
    """The cells of plain ASCII rows of as many cells each, as byte ranges of their text (``start``, ``end``:
    rows x cells), found in whole-array passes: for a reader that checks each column whole."""

    MAX_CELL = 64  # wider cells are left to the rows

    def __init__(self, data: Any, start: Any, end: Any):
        self.data, self.start, self.end = data, start, end

    @classmethod
    def of(cls, text: str | bytes) -> PlainCells | None:
        import numpy as np

        if not text.isascii():
            return None
        raw = (text.encode("ascii") if isinstance(text, str) else text) + b"\n"
        data = np.frombuffer(raw, np.uint8)
        sep = np.flatnonzero((data == ord(",")) | (data == ord("\n")))
        rows = raw.count(b"\n")
        if len(sep) % rows:
            return None
        kinds = data[sep].reshape(rows, -1)
        if not ((kinds[:, :-1] == ord(",")).all() and (kinds[:, -1] == ord("\n")).all()):
            return None
        start = np.concatenate(([0], sep[:-1] + 1))
        return cls(data, start.reshape(kinds.shape), sep.reshape(kinds.shape))

    @property
    def fields(self) -> int:
        return self.start.shape[1]

    def _column(self, c: int) -> tuple[Any, Any, Any, int] | None:
        """Column ``c``'s (text padded past its end, starts, widths, the widest), None if wider than MAX_CELL."""
        import numpy as np

        start, end = self.start[:, c], self.end[:, c]
        widths = end - start
        width = max(int(widths.max(initial=0)), 1)
        if width > self.MAX_CELL:
            return None
        return np.concatenate((self.data, np.zeros(width, np.uint8))), start, widths, width

    def _byte_columns(self, c: int, rows: Any = None) -> Any:
        """Column ``c``'s cells (its ``rows``: all by default) as byte columns (width x cells: the j-th byte of
        every cell, 0 past its end), None if a cell is wider than ``MAX_CELL``: gathered a byte column at a time
        (whole-array passes)."""
        import numpy as np

        column = self._column(c)
        if column is None:
            return None
        padded, start, widths, width = column
        if rows is not None:
            start, widths = start[rows], widths[rows]
        cells = np.zeros((width, len(start)), np.uint8)
        for j in range(width):
            np.copyto(cells[j], padded[start + j], where=widths > j)
        return cells

    def texts(self, c: int, rows: Any = None) -> Any:
        """Column ``c`` (its ``rows``: all by default) as fixed-width bytes (numpy ``S``: ``astype(float)``
        reads each as ``float`` reads the cell), None if a cell is wider than ``MAX_CELL``, the bytes past each
        cell's end zeroed."""
        columns = self._byte_columns(c, rows)
        return None if columns is None else _fixed_width(columns)

    def floats(self, c: int) -> Any:
        """``plain_floats`` of column ``c`` (``float``'s value of every cell bit for bit; ``ValueError`` where
        ``float`` refuses one), None if a cell is wider than ``MAX_CELL``: read from its byte columns as they are
        gathered (no transpose to fixed-width cells and back)."""
        columns = self._byte_columns(c)
        if columns is None:
            return None
        return _clinger(columns, columns.shape[1], lambda rows: _fixed_width(columns[:, rows]))


def _fixed_width(columns: Any) -> Any:
    """Byte ``columns`` (width x cells) as fixed-width bytes (numpy ``S``), one per cell."""
    import numpy as np

    return np.ascontiguousarray(columns.T).view(f"S{len(columns)}").ravel()


def plain_floats(texts: Any) -> Any:
    """``texts.astype(float)`` (fixed-width ASCII cells; ``ValueError`` where ``float`` refuses one), read
    faster where it is exact: a cell of an optional sign, at most 15 digits and at most one point is the
    integer of its digits (exact: < 2**53) divided by a power of ten <= 10**15 (exact), one correctly rounded
    division, which is the correctly rounded value ``float`` gives (Clinger's fast path); every other cell
    (exponents, spaces, ``inf``, more digits, junk) goes to ``astype(float)``."""
    import numpy as np

    columns = np.ascontiguousarray(np.frombuffer(texts.tobytes(), np.uint8).reshape(len(texts), texts.dtype.itemsize).T)
    return _clinger(columns, len(texts), lambda rows: texts[rows])


def _clinger(columns: Any, n: int, cells_of: Any) -> Any:
    """``plain_floats`` of ``n`` cells given as their byte ``columns`` (the j-th bytes of every cell, 0 past its
    end), ``cells_of(rows)`` their fixed-width bytes for the cells not on the fast path."""
    import numpy as np

    fast, ended, seen_point = np.ones(n, bool), np.zeros(n, bool), np.zeros(n, bool)
    digits, after_point = np.zeros(n, np.int16), np.zeros(n, np.int16)
    mantissa, negative = np.zeros(n), np.zeros(n, bool)
    for j, byte in enumerate(columns):  # one byte column at a time: whole-array passes of n bytes
        value = byte - np.uint8(ord("0"))
        is_digit = value < 10
        is_point = byte == ord(".")
        is_end = byte == 0
        allowed = is_digit | is_point | is_end
        if j == 0:
            negative = byte == ord("-")
            allowed |= negative | (byte == ord("+"))
        fast &= allowed & ~(ended & ~is_end) & ~(is_point & seen_point)
        ended |= is_end
        seen_point |= is_point
        digits += is_digit
        after_point += is_digit & seen_point
        mantissa = np.where(is_digit, mantissa * 10.0 + value, mantissa)
        if j >= 15:  # a cell of more than 15 digits is read by astype: stop once no cell is still fast
            fast &= digits <= 15
            if not fast.any():
                break
    fast &= (digits >= 1) & (digits <= 15)
    values = mantissa / (10.0 ** np.arange(16))[np.minimum(after_point, 15)]
    values = np.where(negative, -values, values)
    slow = np.flatnonzero(~fast)
    if len(slow):
        values[slow] = cells_of(slow).astype(float)
    return values


def _csv_parse(lines: list[str], number: int, path: Any) -> tuple[list[int], list[list[str]]]:
    """(line numbers, rows) of a chunk's lines that is not plain (``CsvChunk``): blank lines and comments left
    out, quoted fields read by ``csv``."""
    keep = [k for k, line in enumerate(lines) if line and not line.startswith("#") and not line.isspace()]
    try:
        rows = list(csv.reader([lines[k] for k in keep], strict=True))
    except csv.Error as exc:
        raise refusal(path, f"not a CSV table ({exc})") from None
    if len(rows) != len(keep):  # a quoted field across lines
        raise refusal(path, f"a quoted field spans lines after line {number + 1}; not a table of rows")
    return [number + k + 1 for k in keep], rows


def _csv_lines(piece: bytes, number: int, path: Any, bounds: Bounds) -> list[str]:
    """The lines of a chunk of whole lines that starts after line ``number``, each within the bounds."""
    newline, nul = b"\n", b"\x00"
    if nul in piece:
        line = number + piece.count(newline, 0, piece.index(nul)) + 1
        raise refusal(path, f"line {line}: a NUL character; the {bounds.what} must be text")
    try:
        text = piece.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = number + piece.count(newline, 0, exc.start) + 1
        raise refusal(path, f"line {line}: not UTF-8 text ({exc.reason})") from None
    lines = text.replace("\r\n", "\n").split("\n")
    if lines[-1] == "":
        lines.pop()
    if number + len(lines) > bounds.max_lines:
        raise refusal(path, f"the {bounds.what} has more than {bounds.max_lines} lines")
    if max(map(len, lines), default=0) > bounds.max_line_chars:
        k = next(k for k, line in enumerate(lines) if len(line) > bounds.max_line_chars)
        raise refusal(path, f"line {number + k + 1} is longer than {bounds.max_line_chars} characters")
    return lines


def csv_rows(path: str | Path, bounds: Bounds) -> Iterator[tuple[int, list[str]]]:
    """(line number, cells) of every row of a CSV file that is not blank or a ``#`` comment (``csv_chunks``)."""
    for chunk in csv_chunks(path, bounds):
        yield from zip(chunk.numbers, chunk.rows)
