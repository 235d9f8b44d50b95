"""The text files beside a ROS 2 bag: the manifest of windows and the names CSV.

Part of the rosbag2 importer (:mod:`sensorimotor.data.importers.rosbag2`, which re-exports
:func:`read_names_csv`): these are read and checked before the bag, so that their mistakes
are found without reading a large bag.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from decimal import Decimal, InvalidOperation
from pathlib import Path

from sensorimotor.data.importers._rosbag2_streams import _NS
from sensorimotor.data.importers._text import iter_csv_rows, parse_float, parse_trial
from sensorimotor.data.records import check_name
from sensorimotor.errors import DataFormatError

_RELATIVE_COLUMNS = ("start", "end")
_ABSOLUTE_COLUMNS = ("start_abs", "end_abs")
_ID_COLUMNS = ("object", "behavior", "trial")


@dataclass(frozen=True)
class _Window:
    """One manifest row. Its times are integer nanoseconds: from the bag's first message,
    or since the epoch when ``absolute`` (until :func:`_place_windows` puts them on the
    bag's clock)."""

    line: int
    object: str
    behavior: str
    trial: int
    start_ns: int
    end_ns: int
    absolute: bool = True


def _parse_seconds_ns(value: str, path: Path, line: int, column: str) -> int:
    # Via Decimal so that epoch seconds keep their nanoseconds (a float would not).
    parse_float(value, path, line, column)
    try:
        return int(Decimal(value.strip()) * _NS)
    except InvalidOperation:  # pragma: no cover - parse_float already rejected it
        raise DataFormatError(
            path, f"line {line}, column {column!r}", "expected a number"
        ) from None


def _read_manifest(path: Path) -> list[_Window]:
    """The manifest's rows, checked for everything that does not need the bag."""
    rows = iter_csv_rows(path)
    try:
        header_line, header = next(rows)
    except StopIteration:
        raise DataFormatError(
            path, None, "expected a header row: start,end,object,behavior,trial"
        ) from None
    names = [c.strip() for c in header]
    has_rel = all(c in names for c in _RELATIVE_COLUMNS)
    has_abs = all(c in names for c in _ABSOLUTE_COLUMNS)
    if has_rel and has_abs:
        raise DataFormatError(
            path,
            f"line {header_line}",
            "expected either start,end or start_abs,end_abs columns, not both",
        )
    time_cols = _ABSOLUTE_COLUMNS if has_abs else _RELATIVE_COLUMNS
    missing = [c for c in (*time_cols, *_ID_COLUMNS) if c not in names]
    if missing:
        raise DataFormatError(
            path,
            f"line {header_line}",
            "expected columns start,end,object,behavior,trial (or start_abs,end_abs instead of "
            f"start,end); missing {', '.join(missing)} in header {names}",
        )
    col = {c: names.index(c) for c in (*time_cols, *_ID_COLUMNS)}
    windows: list[_Window] = []
    seen: dict[tuple[str, str, int], int] = {}
    for line, cells in rows:
        if len(cells) != len(names):
            raise DataFormatError(
                path,
                f"line {line}",
                f"expected {len(names)} cells like the header, got {len(cells)}",
            )
        start, end = cells[col[time_cols[0]]], cells[col[time_cols[1]]]
        start_ns = _parse_seconds_ns(start, path, line, time_cols[0])
        end_ns = _parse_seconds_ns(end, path, line, time_cols[1])
        if end_ns <= start_ns:
            raise DataFormatError(
                path,
                f"line {line}",
                f"expected {time_cols[1]} > {time_cols[0]}, got {start.strip()} and {end.strip()}",
            )
        obj = cells[col["object"]].strip()
        if not obj:
            raise DataFormatError(path, f"line {line}, column 'object'", "expected an object name")
        behavior = cells[col["behavior"]].strip()
        try:
            check_name("behavior", behavior)
        except DataFormatError as exc:
            raise DataFormatError(path, f"line {line}, column 'behavior'", exc.expected) from None
        trial = parse_trial(cells[col["trial"]], path, line, "trial")
        ident = (obj, behavior, trial)
        if ident in seen:
            raise DataFormatError(
                path,
                f"line {line}",
                f"expected a unique (object, behavior, trial), but {ident} is also on line "
                f"{seen[ident]}",
            )
        seen[ident] = line
        windows.append(_Window(line, obj, behavior, trial, start_ns, end_ns, has_abs))
    if not windows:
        raise DataFormatError(path, None, "expected at least one row after the header")
    return windows


def _place_windows(
    windows: Sequence[_Window], path: Path, bag_start_ns: int, bag_last_ns: int
) -> list[_Window]:
    """The windows on the bag's clock (epoch ns), each checked to lie in the bag's span."""
    out: list[_Window] = []
    span = (bag_last_ns - bag_start_ns) / _NS
    for w in windows:
        shift = 0 if w.absolute else bag_start_ns
        placed = replace(w, start_ns=w.start_ns + shift, end_ns=w.end_ns + shift, absolute=True)
        if placed.start_ns < bag_start_ns or placed.end_ns > bag_last_ns:
            rel = (
                f"[{(placed.start_ns - bag_start_ns) / _NS:.9g}, "
                f"{(placed.end_ns - bag_start_ns) / _NS:.9g}]"
            )
            raise DataFormatError(
                path,
                f"line {w.line}",
                f"expected a window inside the bag's time span [0, {span:.9g}] s from its first "
                f"message (epoch [{bag_start_ns / _NS:.9f}, {bag_last_ns / _NS:.9f}]), "
                f"got {rel} s",
            )
        out.append(placed)
    return out


def read_names_csv(path: Path, imported: Sequence[str]) -> dict[str, str]:
    """The renames of a names CSV: ``{imported modality: modality}``.

    Parameters
    ----------
    path : Path
        CSV with columns ``imported_as`` and ``modality`` (others are ignored), such as the
        ``modalities.csv`` that ``sensorimotor data export --format rosbag2`` writes.
    imported : sequence of str
        The modalities the bag gives (every ``imported_as`` must be one of them).

    Returns
    -------
    dict of str to str
        Only the rows that rename; a stream not listed keeps its name.
    """
    rows = iter_csv_rows(path)
    first = next(rows, None)
    if first is None:
        raise DataFormatError(path, "line 1", "expected a header with columns imported_as,modality")
    header = [c.strip() for c in first[1]]
    if "imported_as" not in header or "modality" not in header:
        raise DataFormatError(path, "line 1", f"expected columns imported_as and modality, found {header}")
    i, j = header.index("imported_as"), header.index("modality")
    names: dict[str, str] = {}
    for line, cells in rows:
        if len(cells) <= max(i, j):
            raise DataFormatError(path, f"line {line}", f"expected {len(header)} cells, found {len(cells)}")
        src, dst = cells[i].strip(), cells[j].strip()
        if src not in imported:
            expected = f"expected one of the bag's streams {list(imported)}, got {src!r}"
            raise DataFormatError(path, f"line {line}, column 'imported_as'", expected)
        if not dst or src in names:
            what = "a modality name" if not dst else f"{src!r} once"
            raise DataFormatError(path, f"line {line}", f"expected {what}")
        names[src] = dst
    final = [names.get(m, m) for m in imported]
    dup = next((m for m in final if final.count(m) > 1), None)
    if dup is not None:
        raise DataFormatError(path, None, f"expected distinct modality names; two streams would be {dup!r}")
    return {k: v for k, v in names.items() if k != v}
