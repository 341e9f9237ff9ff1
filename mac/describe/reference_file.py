"""``simulate.reference``: a CSV file of the reference's times and outputs (and optionally their
rates and accelerations), read when the system file is (mac.planning interpolates it)."""
from __future__ import annotations

import csv
import math
import stat
from pathlib import Path

import numpy as np

__all__ = ["CsvError", "read_reference_csv", "MAX_BYTES", "MAX_ROWS"]

#: the largest reference file read (a 1 kHz table of 12 outputs with rates and accelerations
#: over an hour is about 40 MiB)
MAX_BYTES = 64 << 20
#: the most data rows
MAX_ROWS = 10 ** 6


class CsvError(ValueError):
    """A bad reference file: the message names the file, the row and column, and what was expected."""


def read_reference_csv(path: str | Path, ny: int, *, most_rows: int = MAX_ROWS) -> tuple[np.ndarray, np.ndarray]:
    """Read a reference file: comma-separated rows ``t, y_1..y_ny[, y_1'..y_ny'[, y_1''..]]``.

    Lines that are empty or start with '#' are skipped; the first other line is a header when
    its first cell is not a number.  Times strictly increase; every value is finite.

    Returns
    -------
    times : ndarray (N,), s
    data : ndarray (N, m + 1, ny): block k the outputs' k-th derivatives (m = 0, 1 or 2)

    Raises
    ------
    CsvError
        One line naming the file, the row (1-based line number) and column (1-based), and what
        was expected.
    """
    p = Path(path)
    name = str(path)
    allowed = [ny * (m + 1) + 1 for m in range(3)]
    want = (f"{allowed[0]} (t and the {ny} outputs), {allowed[1]} (with their rates) or "
            f"{allowed[2]} (and accelerations) columns")
    try:
        st = p.stat()
        if not stat.S_ISREG(st.st_mode):  # a FIFO or device is refused unread (it could block)
            raise CsvError(f"{name}: expected a regular file (comma-separated t and outputs); it is a "
                           f"{'folder' if stat.S_ISDIR(st.st_mode) else 'device, FIFO or socket'}")
        if st.st_size > MAX_BYTES:
            raise CsvError(f"{name}: expected a file of at most {MAX_BYTES >> 20} MiB; it has {st.st_size} bytes")
        text = p.read_text()
    except FileNotFoundError:
        raise CsvError(f"{name}: expected a reference file (comma-separated t and outputs); no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CsvError(f"{name}: expected a readable text file; {getattr(exc, 'strerror', None) or exc}") from None
    rows, cols, header_done = [], None, False
    for ln, cells in enumerate(csv.reader(text.splitlines()), start=1):
        if not cells or not "".join(cells).strip() or cells[0].lstrip().startswith("#"):
            continue
        cells = [c.strip() for c in cells]
        if not header_done:
            header_done = True
            try:
                float(cells[0])
            except ValueError:
                continue  # a header row
        if cols is None:
            if len(cells) not in allowed:
                raise CsvError(f"{name}: row {ln}: expected {want}; got {len(cells)}")
            cols = len(cells)
        elif len(cells) != cols:
            raise CsvError(f"{name}: row {ln}: expected {cols} columns, as the first data row; got {len(cells)}")
        vals = []
        for c, cell in enumerate(cells, start=1):
            try:
                v = float(cell)
            except ValueError:
                raise CsvError(f"{name}: row {ln}, column {c}: expected a number; got {cell[:40]!r}") from None
            if not math.isfinite(v):
                raise CsvError(f"{name}: row {ln}, column {c}: expected a finite number; got {cell[:40]}")
            vals.append(v)
        if rows and not vals[0] > rows[-1][1][0]:
            raise CsvError(f"{name}: row {ln}, column 1: expected a time after the previous row's "
                           f"{rows[-1][1][0]:g} s (strictly increasing); got {vals[0]:g}")
        rows.append((ln, vals))
        if len(rows) > most_rows:
            raise CsvError(f"{name}: row {ln}: expected at most {most_rows} rows")
    if len(rows) < 4:
        raise CsvError(f"{name}: row {rows[-1][0] if rows else 1}: expected at least 4 data rows "
                       f"(t and the outputs); got {len(rows)}")
    A = np.array([v for _, v in rows])
    m = (A.shape[1] - 1) // ny - 1
    return A[:, 0], A[:, 1:].reshape(len(rows), m + 1, ny)
