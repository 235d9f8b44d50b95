"""Parsing helpers for text sources that report the file, line and column of a problem."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from sensorimotor.errors import DataFormatError


def read_text(path: Path) -> str:
    """A file's text as UTF-8 (with a clear error for binary or mis-encoded files)."""
    try:
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataFormatError(path, f"byte {exc.start}", "expected UTF-8 text") from None
    except FileNotFoundError:
        raise DataFormatError(path, None, "expected this file to exist") from None


def parse_float(value: str, path: Path, line: int, column: int | str, *, allow_nan: bool = False) -> float:
    """``float(value)``, or a :class:`DataFormatError` naming the file, line and column."""
    col = f"column {column}" if isinstance(column, int) else f"column {column!r}"
    try:
        x = float(value)
    except ValueError:
        raise DataFormatError(path, f"line {line}, {col}", f"expected a number, got {value.strip()!r}") from None
    if not allow_nan and not math.isfinite(x):
        raise DataFormatError(path, f"line {line}, {col}", f"expected a finite number, got {value.strip()!r}")
    return x


def parse_int(value: str, path: Path, line: int, column: int | str) -> int:
    """``int(value)`` (also accepting ``"3.0"``), or an error naming file, line and column."""
    col = f"column {column}" if isinstance(column, int) else f"column {column!r}"
    try:
        x = float(value)
    except ValueError:
        x = math.nan
    if not math.isfinite(x) or x != int(x):
        raise DataFormatError(path, f"line {line}, {col}", f"expected an integer, got {value.strip()!r}")
    return int(x)


def parse_floats(
    values: Sequence[str], path: Path, line: int, *, first_column: int = 0, allow_nan: bool = False
) -> np.ndarray:
    """Parse a row of numbers; columns in errors are 1-based, counted from ``first_column``."""
    try:
        arr = np.array(values, dtype=np.float64)
    except ValueError:
        for j, v in enumerate(values):
            parse_float(v, path, line, first_column + j + 1, allow_nan=allow_nan)
        raise
    if not allow_nan and not np.isfinite(arr).all():
        j = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise DataFormatError(
            path, f"line {line}, column {first_column + j + 1}", f"expected a finite number, got {values[j].strip()!r}"
        )
    return arr


def iter_csv_rows(path: Path, *, delimiter: str = ",", skip_blank: bool = True) -> Iterator[tuple[int, list[str]]]:
    """(1-based line number, cells) for each row of a CSV file."""
    text = read_text(path)
    reader = csv.reader(text.splitlines(), delimiter=delimiter)
    for i, row in enumerate(reader, start=1):
        if skip_blank and not any(c.strip() for c in row):
            continue
        yield i, row
