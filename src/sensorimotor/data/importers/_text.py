"""Parsing helpers for text sources that report the file, line and column of a problem."""

from __future__ import annotations

import csv
import errno
import io
import math
import os
import stat
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from sensorimotor.errors import DataFormatError, SensorimotorWarning

#: The largest trial number accepted: far above any real count of trials, far below int64
#: (which the store writes), so that a typo such as ``1e20`` is caught where it is read.
MAX_TRIAL = 1_000_000_000
#: A stream's consecutive time stamps may differ from its period by at most this fraction of
#: it (0.5: intervals in [0.5, 1.5] x the period); beyond it the stream is not at its rate.
#: Shared by the importers that read stamped samples (rosbag2, lerobot).
MAX_PERIOD_DEVIATION = 0.5
_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1
#: Cell values longer than this are shortened in error messages.
_SHOWN_CHARS = 40
#: What ``file_problem`` says of a path that holds nothing.
MISSING = "expected this file to exist"


def shown(value: str) -> str:
    """``repr`` of a stripped cell, shortened, so that one huge cell cannot flood an error line."""
    text = value.strip()
    if len(text) <= _SHOWN_CHARS:
        return repr(text)
    return f"{text[:_SHOWN_CHARS]!r}... ({len(text)} characters)"


def describe(path: Path) -> str:
    """What is at ``path``: "a file", "a directory", "a symbolic link loop", "nothing", ...

    ``Path.is_file()`` and ``is_dir()`` say ``False`` for a link loop as for nothing at all;
    this tells them apart, for error messages.
    """
    try:
        mode = path.stat().st_mode
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return "a symbolic link loop"
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            return "a symbolic link to nothing" if path.is_symlink() else "nothing"
        return f"a path that cannot be examined ({exc.strerror})"
    if stat.S_ISDIR(mode):
        return "a directory"
    return "a file" if stat.S_ISREG(mode) else "a special file (a pipe, socket or device)"


def file_problem(path: Path) -> str | None:
    """Why ``path`` cannot be read as a regular file (``None`` if it can); :data:`MISSING` if nothing is there."""
    found = describe(path)
    if found == "nothing":
        return MISSING
    if found == "a symbolic link to nothing":
        return f"{MISSING}, found {found}"
    if found != "a file":
        return f"expected a file, found {found}"
    if not os.access(path, os.R_OK):
        return "expected a readable file (permission denied)"
    return None


def exists_at_all(path: Path) -> bool:
    """Whether anything is at ``path``, a broken or looping symbolic link included."""
    return path.is_symlink() or path.exists()


def require_file(path: Path, missing: str = MISSING) -> Path:
    """``path``, or a :class:`DataFormatError` saying why it is not a readable file.

    ``missing`` is the message for a path that holds nothing.
    """
    problem = file_problem(path)
    if problem == MISSING:
        raise DataFormatError(path, None, missing)
    if problem is not None:
        raise DataFormatError(path, None, problem)
    return path


def optional_file(path: Path) -> bool:
    """Whether an optional file is there: ``False`` if nothing is, an error if something else is.

    A directory or a symbolic link loop where an optional file belongs is a mistake, not the
    file's absence; reading past it would silently import something else.
    """
    if not exists_at_all(path):
        return False
    require_file(path)
    return True


def read_text(path: Path, *, newline: str | None = None) -> str:
    """A file's text as UTF-8 (with a clear error for binary or mis-encoded files).

    ``newline`` as :func:`open`'s: None turns CR and CRLF into LF; ``""`` keeps them as they
    are (a CSV reader, which must see a CR inside a quoted cell as it is).
    """
    require_file(path)
    try:
        with path.open(encoding="utf-8-sig", newline=newline) as f:
            return f.read()
    except UnicodeDecodeError as exc:
        raise DataFormatError(path, f"byte {exc.start}", "expected UTF-8 text") from None
    except OSError as exc:  # removed or made unreadable since the check, or an I/O error
        raise DataFormatError(path, None, f"expected a readable file ({exc.strerror or exc})") from None


def _column(column: int | str) -> str:
    return f"column {column}" if isinstance(column, int) else f"column {column!r}"


def parse_float(value: str, path: Path, line: int, column: int | str, *, allow_nan: bool = False) -> float:
    """``float(value)``, or a :class:`DataFormatError` naming the file, line and column."""
    where = f"line {line}, {_column(column)}"
    try:
        x = float(value)
    except ValueError:
        raise DataFormatError(path, where, f"expected a number, got {shown(value)}") from None
    if not allow_nan and not math.isfinite(x):
        raise DataFormatError(path, where, f"expected a finite number, got {shown(value)}")
    return x


def parse_int(
    value: str,
    path: Path,
    line: int,
    column: int | str,
    *,
    minimum: int = _INT64_MIN,
    maximum: int = _INT64_MAX,
) -> int:
    """``int(value)`` (also accepting ``"3.0"`` and ``"1e3"``) in [minimum, maximum], or an error.

    The default range is int64's, what the store can write; the error names file, line and column.
    """
    text = value.strip()
    x: int | None
    try:
        x = int(text)
    except ValueError:  # "3.0", "1e3"; also a number too long for int()
        try:
            f = float(text)
        except ValueError:
            f = math.nan
        x = int(f) if math.isfinite(f) and f == int(f) else None
    where = f"line {line}, {_column(column)}"
    if x is None:
        raise DataFormatError(path, where, f"expected an integer, got {shown(value)}")
    if not minimum <= x <= maximum:
        default = (minimum, maximum) == (_INT64_MIN, _INT64_MAX)
        bounds = "in the int64 range" if default else f"from {minimum} to {maximum}"
        raise DataFormatError(path, where, f"expected an integer {bounds}, got {shown(value)}")
    return x


def parse_trial(value: str, path: Path, line: int, column: int | str) -> int:
    """A trial number: an integer from 0 to :data:`MAX_TRIAL` (see :func:`parse_int`)."""
    return parse_int(value, path, line, column, minimum=0, maximum=MAX_TRIAL)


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
            path, f"line {line}, column {first_column + j + 1}", f"expected a finite number, got {shown(values[j])}"
        )
    return arr


def iter_csv_rows(path: Path, *, delimiter: str = ",", skip_blank: bool = True) -> Iterator[tuple[int, list[str]]]:
    """(1-based number of its first line, cells) for each row of a CSV file."""
    text = read_text(path, newline="")
    # The csv module splits the rows itself: a quoted cell keeps its newline, and only CR and LF
    # end a row (str.splitlines also breaks at U+2028, U+0085, \x0c, \x1e..., inside quotes too).
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=delimiter)
    while True:
        start = reader.line_num + 1
        try:
            row = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            # The one csv.Error that text lines can raise is the field size limit: a cell over
            # 131,072 characters, or an unclosed quote that swallowed the rest of the file.
            limit = csv.field_size_limit()
            expected = (
                f"expected cells of at most {limit} characters, found a longer one (an unclosed quote?)"
                if "field limit" in str(exc)
                else f"expected CSV ({exc})"
            )
            raise DataFormatError(path, f"line {start}", expected) from None
        if skip_blank and not any(c.strip() for c in row):
            continue
        yield start, row


def warn_hidden(folder: Path, names: Sequence[str]) -> None:
    """Say, as one warning line, which hidden entries (names starting with ``.``) of ``folder`` an importer skips."""
    if not names:
        return
    import warnings

    from sensorimotor.wording import plural, printable

    shown = ", ".join(printable(n) for n in names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")
    warnings.warn(
        f"{printable(str(folder))}: skipped {plural(len(names), 'hidden entry')} (a name starting with '.'): {shown}",
        SensorimotorWarning,
        stacklevel=3,
    )
