"""What the user-CSV formats share: their file names, the table-reading helpers, and ``objects.csv``.

Part of :mod:`sensorimotor.data.importers.user_csv` (which re-exports :func:`read_objects_csv`
and the file names): the object table is also read by the rosbag2 and LeRobot importers.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

from sensorimotor.data.importers._text import iter_csv_rows, parse_float, require_file
from sensorimotor.data.records import ObjectInfo, PropertySpec, PropertyType, PropertyValue, Quantity, check_name
from sensorimotor.errors import DataFormatError

OBJECTS_FILE = "objects.csv"
CONTEXTS_FILE = "contexts.csv"
MANIFEST_FILE = "manifest.csv"
#: The column of ``objects.csv`` that holds ``;``-separated word labels.
WORDS_COLUMN = "words"
WORDS_SEPARATOR = ";"

_UNIT_RE = re.compile(r"^(?P<name>[^\[\]]*?)\s*\[(?P<unit>[^\[\]]*)\]$")


# -- shared helpers ------------------------------------------------------------------------
def _read_header(path: Path) -> tuple[int, list[str], list[tuple[int, list[str]]]]:
    """(header line number, stripped column names, remaining rows); checks names are unique."""
    rows = list(iter_csv_rows(path))
    if not rows:
        raise DataFormatError(path, None, "expected a header line, found an empty file")
    line, cells = rows[0]
    names = [c.strip() for c in cells]
    seen: dict[str, int] = {}
    for j, name in enumerate(names, start=1):
        if not name:
            raise DataFormatError(path, f"line {line}, column {j}", "expected a column name, found an empty cell")
        if name in seen:
            raise DataFormatError(
                path,
                f"line {line}, column {j}",
                f"duplicate column {name!r} (also column {seen[name]})",
            )
        seen[name] = j
    return line, names, rows[1:]


def _check_width(path: Path, line: int, cells: Sequence[str], header: Sequence[str]) -> None:
    if len(cells) != len(header):
        raise DataFormatError(
            path,
            f"line {line}",
            f"expected {len(header)} columns as in the header, found {len(cells)}",
        )


def _checked_name(kind: str, name: str, path: Path, where: str) -> str:
    """``name`` if it is a valid behaviour/modality/property key, else an error at ``where``."""
    try:
        return check_name(kind, name)
    except DataFormatError as exc:
        raise DataFormatError(path, where, f"{exc.expected}, got {kind} {name!r}") from None


def _finite_row(cells: Sequence[str], names: Sequence[str], path: Path, line: int) -> np.ndarray:
    """Parse numeric cells, errors naming the column by its header name."""
    try:
        arr = np.array(cells, dtype=np.float64)
        if np.isfinite(arr).all():
            return arr
    except ValueError:
        pass
    # The slow path finds the offending cell (and accepts what float() accepts).
    out = []
    for value, name in zip(cells, names, strict=True):
        if not value.strip():
            raise DataFormatError(path, f"line {line}, column {name!r}", "expected a number, found an empty cell")
        out.append(parse_float(value, path, line, name))
    return np.array(out, dtype=np.float64)



def _outside(rel: str) -> bool:
    """Whether a path named in a source file leads outside the folder it is relative to.

    Lexical, on purpose: an absolute path or one that climbs out with ``..`` is refused, but a
    symbolic link inside the folder is the user's own arrangement and is followed.
    """
    return os.path.isabs(rel) or os.path.normpath(rel).split(os.sep)[0] == os.pardir


def _outside_error(path: Path, where: str, rel: str, folder: str) -> DataFormatError:
    return DataFormatError(
        path,
        where,
        f"expected a path inside the {folder}, got {rel!r}, which is outside the {folder} "
        "(give --allow-outside to read it anyway)",
    )


# -- objects.csv ---------------------------------------------------------------------------
@dataclass(frozen=True)
class _Column:
    header: str
    prop: str
    type: PropertyType
    unit: str | None = None


def _object_column(header: str, path: Path, line: int, j: int) -> _Column:
    where = f"line {line}, column {j} ({header!r})"
    match = _UNIT_RE.match(header)
    if match is not None:
        prop, unit = match["name"].strip(), match["unit"].strip()
        if not unit:
            raise DataFormatError(path, where, "expected a unit inside the brackets, e.g. weight[g] or ratio[1]")
        return _Column(header, _checked_name("property", prop, path, where), "number", unit)
    if "[" in header or "]" in header:
        raise DataFormatError(path, where, "expected a property column 'name' or 'name[unit]'")
    kind: PropertyType = "words" if header == WORDS_COLUMN else "string"
    return _Column(header, _checked_name("property", header, path, where), kind)


def read_objects_csv(path: str | PathLike[str]) -> tuple[list[ObjectInfo], dict[str, PropertySpec]]:
    """Read an ``objects.csv`` table of objects and their properties.

    Parameters
    ----------
    path : path
        The CSV file. Header: ``name``, ``category``, then property columns:
        ``<property>[<unit>]`` for numbers, ``words`` for ``;``-separated word labels,
        any other name for strings. An empty property cell means "unknown".

    Returns
    -------
    objects : list of ObjectInfo
        In file order.
    properties : dict of str to PropertySpec
        One spec per property column, in column order.

    Raises
    ------
    DataFormatError
        For a missing file, a missing ``name``/``category`` column, a duplicated or
        malformed column, a row with the wrong number of cells, an empty name or
        category, a duplicate object, or a non-numeric cell in a number column.
    """
    path = require_file(Path(path), "expected this objects table to exist (header name,category,...)")
    line, header, rows = _read_header(path)
    for required in ("name", "category"):
        if required not in header:
            raise DataFormatError(
                path,
                f"line {line}",
                f"expected a column {required!r} in the header, found {', '.join(header)}",
            )
    i_name, i_cat = header.index("name"), header.index("category")
    columns = {j: _object_column(h, path, line, j + 1) for j, h in enumerate(header) if j not in (i_name, i_cat)}
    properties = {
        c.prop: PropertySpec(
            c.prop,
            c.type,
            c.unit,
            description=f"column {c.header!r} of {path.name}",
        )
        for c in columns.values()
    }
    if len(properties) != len(columns):
        prop = next(p for p in properties if sum(c.prop == p for c in columns.values()) > 1)
        raise DataFormatError(path, f"line {line}", f"expected one column per property, {prop!r} has two")
    objects: list[ObjectInfo] = []
    first_line: dict[str, int] = {}
    for row_line, cells in rows:
        _check_width(path, row_line, cells, header)
        name, category = cells[i_name].strip(), cells[i_cat].strip()
        if not name:
            raise DataFormatError(
                path,
                f"line {row_line}, column 'name'",
                "expected an object name, found an empty cell",
            )
        if name in first_line:
            raise DataFormatError(
                path,
                f"line {row_line}, column 'name'",
                f"duplicate object {name!r} (also on line {first_line[name]})",
            )
        if not category:
            raise DataFormatError(
                path,
                f"line {row_line}, column 'category'",
                "expected a category, found an empty cell",
            )
        first_line[name] = row_line
        props: dict[str, PropertyValue] = {}
        for j, col in columns.items():
            cell = cells[j].strip()
            if not cell:
                continue
            if col.type == "number":
                props[col.prop] = Quantity(parse_float(cell, path, row_line, col.header), col.unit or "")
            elif col.type == "words":
                words = tuple(w.strip() for w in cell.split(WORDS_SEPARATOR) if w.strip())
                if words:
                    props[col.prop] = words
            else:
                props[col.prop] = cell
        objects.append(ObjectInfo(name=name, category=category, properties=props))
    if not objects:
        raise DataFormatError(path, None, "expected at least one object after the header")
    return objects, properties

