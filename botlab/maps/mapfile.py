"""The botlab `.map` text format (COMPAT.md): header line, then `height` rows of `width` int8 values.

Header: `origin_x origin_y width height meters_per_cell`. Row y=0 comes first. The
writer reproduces the original C++ output byte for byte (iostream default float
formatting, a space after every value), so a read then write leaves files unchanged.
"""

from __future__ import annotations

import math
import os
import warnings

import numpy as np

from botlab.maps.errors import MapFormatError
from botlab.maps.grid import OccupancyGrid


def _format_number(value: float) -> str:
    """Like C++ `ostream << double` with default precision 6 (%g)."""
    return f"{value:g}"


def _parse_header(path: str, line: str) -> tuple[float, float, int, int, float]:
    fields = line.split()
    if len(fields) != 5:
        raise MapFormatError(path, f"header must be 'origin_x origin_y width height meters_per_cell', "
                                   f"got {len(fields)} field(s): {line.strip()[:80]!r}", 1)
    try:
        ox, oy, mpc = float(fields[0]), float(fields[1]), float(fields[4])
    except ValueError:
        raise MapFormatError(path, f"header origin and meters_per_cell must be numbers: {line.strip()[:80]!r}", 1) from None
    try:
        width, height = int(fields[2]), int(fields[3])
    except ValueError:
        raise MapFormatError(path, f"header width and height must be integers, got {fields[2]!r} {fields[3]!r}", 1) from None
    if width <= 0 or height <= 0:
        raise MapFormatError(path, f"header width and height must be positive, got {width} x {height}", 1)
    if not (math.isfinite(ox) and math.isfinite(oy)):
        raise MapFormatError(path, "header origin must be finite", 1)
    if not (math.isfinite(mpc) and mpc > 0):
        raise MapFormatError(path, f"header meters_per_cell must be a finite positive number, got {fields[4]!r}", 1)
    return ox, oy, width, height, mpc


def _row_values(path: str, line_no: int, parts: list[str], width: int) -> np.ndarray:
    if len(parts) != width:
        kind = "short" if len(parts) < width else "long"
        raise MapFormatError(path, f"{kind} row: {len(parts)} value(s), the header says width {width}", line_no)
    try:
        values = np.array([int(p) for p in parts], dtype=np.int64)
    except ValueError:
        bad = next(p for p in parts if not _is_int(p))
        raise MapFormatError(path, f"value {bad!r} (column {parts.index(bad) + 1}) is not an integer", line_no) from None
    if values.min() < -128 or values.max() > 127:
        col = int(np.argmax((values < -128) | (values > 127)))
        raise MapFormatError(path, f"value {values[col]} (column {col + 1}) is outside int8 log-odds -128..127", line_no)
    return values


def _parse_row(path: str, line_no: int, line: str, width: int) -> np.ndarray:
    """One row's values: numpy's C parser first; on any doubt the exact Python check, which names the fault."""
    try:
        values = np.fromstring(line, dtype=np.int64, sep=" ")
    except Exception:  # ValueError/DeprecationWarning on a bad token; anything else: take the slow path
        values = None
    if values is None or values.size != width or values.min() < -128 or values.max() > 127:
        return _row_values(path, line_no, line.split(), width)
    return values


def _is_int(text: str) -> bool:
    try:
        int(text)
    except ValueError:
        return False
    return True


def read_map(path: str | os.PathLike) -> OccupancyGrid:
    """Read a `.map` file; MapFormatError names the line of a bad header, row or value."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except FileNotFoundError:
        raise MapFormatError(path, "no such map file") from None
    except IsADirectoryError:
        raise MapFormatError(path, "is a directory, not a map file") from None
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise MapFormatError(path, "not a text .map file (non-ASCII bytes)", line) from None
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()  # trailing blank lines are harmless
    if not lines:
        raise MapFormatError(path, "empty file; a .map starts with 'origin_x origin_y width height meters_per_cell'", 1)
    ox, oy, width, height, mpc = _parse_header(path, lines[0])
    if width * height * 2 > len(raw):  # every value takes at least two bytes ("0 ")
        raise MapFormatError(path, f"header says {width} x {height} = {width * height} cells, but the file has "
                                   f"only {len(raw)} bytes: too few values", 1)
    rows = lines[1:]
    cells = np.empty((height, width), dtype=np.int8)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's parser warns (here: raises) where a row stops parsing
        for y in range(min(height, len(rows))):
            cells[y] = _parse_row(path, y + 2, rows[y], width)
    if len(rows) != height:
        raise MapFormatError(
            path, f"{len(rows)} row(s) of cells, the header says height {height}",
            len(lines) + 1 if len(rows) < height else height + 2,
        )
    return OccupancyGrid(cells, ox, oy, mpc)


def format_map(grid: OccupancyGrid) -> str:
    """The `.map` text of a grid, formatted as the original botlab writes it."""
    header = " ".join(_format_number(v) for v in (grid.origin_x, grid.origin_y)) + \
        f" {grid.width} {grid.height} {_format_number(grid.meters_per_cell)}\n"
    body = "".join(" ".join(map(str, row)) + " \n" for row in grid.cells.tolist())
    return header + body


def write_map(grid: OccupancyGrid, path: str | os.PathLike) -> None:
    """Write a `.map` file (to a temporary name first, so a failure leaves no half file)."""
    path = os.fspath(path)
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        with open(tmp, "w", encoding="ascii", newline="\n") as f:
            f.write(format_map(grid))
        os.replace(tmp, path)
    except OSError as exc:
        raise MapFormatError(path, f"cannot write: {exc.strerror or exc}") from None
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
