"""What every export format shares: the report, numbers and the object table, the destination.

Part of :mod:`sensorimotor.data.export` (which re-exports the public names): an export is built
in a hidden sibling of its destination and renamed into place, with an ``export.json`` marking
it as ours.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import re
import shutil
import warnings
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

from sensorimotor.data.dataset import Dataset, InteractionRecord
from sensorimotor.data.fs import (
    _check_destination,
    _replace_dir,
    _tmp_sibling,
    check_not_source,
    empty_or_marked,
    reserve_destination,
)
from sensorimotor.data.importers.user_csv import WORDS_COLUMN
from sensorimotor.data.records import Interaction, PropertySpec, Quantity
from sensorimotor.errors import SensorimotorError, SensorimotorWarning
from sensorimotor.progress import progress as progress_bar

#: The file that marks a directory as an export of ours (what ``overwrite`` may replace).
EXPORT_MARKER = "export.json"
EXPORT_FORMAT_NAME = "sensorimotor-export"
#: Streams at or above this rate are audio-like (WAV in csv-wav, AudioData in rosbag2):
#: the threshold the recognition features use for a spectrogram.
AUDIO_RATE_HZ = 4000.0
#: The bag's first message, epoch ns: any fixed time; 0 would read as an unset stamp.

_SAFE_RE = re.compile(r"[^A-Za-z0-9_.\-]")


@dataclass(frozen=True)
class ExportReport:
    """What an export wrote.

    Attributes
    ----------
    path : Path
        The export directory.
    format : str
        ``features-csv``, ``csv-wav`` or ``rosbag2``.
    interactions : int
        Interactions written (rows of the manifest, or interactions with features).
    files : int
        Files written (the marker included).
    skipped : tuple of str
        What the format cannot carry and was left out, one line each (also warned).
    modalities : mapping of str to str
        Each exported modality and the name the format's importer gives it back.
    import_command : str
        The ``sensorimotor data import`` command that reads the export back.
    """

    path: Path
    format: str
    interactions: int
    files: int
    skipped: tuple[str, ...] = ()
    modalities: Mapping[str, str] = field(default_factory=dict)
    import_command: str = ""


# -- numbers and the object table ------------------------------------------------------------
def format_number(value: float) -> str:
    """A float as text that parses back to the same float64 (``repr``: shortest exact)."""
    return repr(float(value))


def csv_text(rows: Iterable[Sequence[str]]) -> str:
    """``rows`` as CSV text with LF line ends that every CSV reader splits back into the same cells.

    The csv module quotes a cell holding a character of its line terminator, so with ``\n``
    a lone ``\r`` would go out bare and split the row when read back (any reader, ours
    included, ends a line at CR): a row with a CR anywhere is written with every cell quoted.
    """
    buf = io.StringIO()
    plain = csv.writer(buf, lineterminator="\n")
    quoted = csv.writer(buf, lineterminator="\n", quoting=csv.QUOTE_ALL)
    for row in rows:
        cells = [str(c) for c in row]
        (quoted if any("\r" in c for c in cells) else plain).writerow(cells)
    return buf.getvalue()


def _check_cell(text: str, what: str) -> str:
    """``text`` if a CSV cell gives it back as it is (cells are stripped, empty means absent)."""
    if not text or text != text.strip():
        raise SensorimotorError(f"{what}: {text!r} cannot be written to CSV (empty, or spaces at its ends)")
    return text


def _property_column(spec: PropertySpec) -> str:
    """The ``objects.csv`` header of one property: ``name[unit]``, ``words`` or ``name``."""
    where = f"property {spec.name!r}"
    if spec.name in ("name", "category"):
        raise SensorimotorError(f"{where}: objects.csv cannot hold a property named {spec.name!r}")
    if spec.type == "words":
        if spec.name != WORDS_COLUMN:
            raise SensorimotorError(f"{where}: objects.csv holds word labels only in the column {WORDS_COLUMN!r}")
        return spec.name
    if spec.type == "string":
        if spec.name == WORDS_COLUMN:
            raise SensorimotorError(f"{where}: a string property named {WORDS_COLUMN!r} would be read as words")
        return spec.name
    unit = str(spec.unit)  # a dataset's numbers of one property share its unit
    if not unit or "[" in unit or "]" in unit or unit != unit.strip():
        raise SensorimotorError(f"{where}: unit {unit!r} cannot be written as {spec.name}[unit]")
    return f"{spec.name}[{unit}]"


def _property_cell(value: Any, spec: PropertySpec, obj: str) -> str:
    where = f"object {obj!r}, property {spec.name!r}"
    if value is None:
        return ""
    if isinstance(value, Quantity):
        return format_number(value.value)  # finite: a dataset holds no NaN property
    if isinstance(value, str):
        return _check_cell(value, where)
    for word in value:
        if ";" in _check_cell(word, where):
            raise SensorimotorError(f"{where}: the word {word!r} holds ';', the separator of objects.csv")
    return ";".join(value)


def objects_csv_text(dataset: Dataset) -> str:
    """The dataset's objects as an ``objects.csv`` table (every property, with its unit).

    Raises
    ------
    SensorimotorError
        A property the table cannot hold: named ``name``/``category``, words outside the
        ``words`` column, a string in it, a unit with brackets, or a cell that would not
        read back the same.
    """
    objects = list(dataset.objects.values())
    specs = list(dataset.property_specs.values())
    header = ["name", "category", *(_property_column(s) for s in specs)]
    rows = [header]
    for o in objects:
        cells = [_check_cell(o.name, "object name"), _check_cell(o.category, f"object {o.name!r}, category")]
        cells += [_property_cell(o.properties.get(s.name), s, o.name) for s in specs]
        rows.append(cells)
    return csv_text(rows)


# -- the destination -------------------------------------------------------------------------
def _is_our_export(root: Path) -> bool:
    """Whether ``overwrite`` may replace the directory ``root``: an export of ours, or empty."""
    return empty_or_marked(root, EXPORT_MARKER, EXPORT_FORMAT_NAME, max_bytes=1 << 20)


#: Why ``--overwrite`` refuses a directory that is not an export of ours.
EXPORT_REFUSAL = (
    f"not an export of ours (no {EXPORT_MARKER}); refusing to overwrite it: "
    "--overwrite replaces only an earlier export or an empty directory"
)


def _check_out(out: Path, source: Path | None, *, overwrite: bool) -> None:
    """Refuse at once what :func:`_export_directory` would refuse after the work, and the source."""
    if source is not None:
        check_not_source(out, source)
        if Path(os.path.abspath(source)).resolve() in Path(os.path.abspath(out)).resolve().parents:
            raise SensorimotorError(f"{out}: is inside the dataset {source}; refusing to write an export there")
    root = Path(os.path.abspath(out))
    try:
        _check_destination(root, out, overwrite=overwrite, replaceable=_is_our_export, refusal=EXPORT_REFUSAL)
    except OSError as exc:
        raise SensorimotorError(f"{out}: cannot be created ({exc.strerror or exc})") from None


@contextlib.contextmanager
def _export_directory(out: str | PathLike[str], *, overwrite: bool) -> Iterator[Path]:
    """Reserve ``out`` as the store reserves a dataset's destination, yield a hidden sibling to build in,
    and rename it into place."""
    with reserve_destination(out, overwrite=overwrite, replaceable=_is_our_export, refusal=EXPORT_REFUSAL) as root:
        tmp = _tmp_sibling(root, "new")
        try:
            tmp.mkdir()
            yield tmp
            _replace_dir(tmp, root, out)
        except OSError as exc:
            where = f": {exc.filename}" if exc.filename else ""
            raise SensorimotorError(
                f"{out}: cannot be written ({exc.strerror or exc}{where}); it was left as it was"
            ) from None
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)


def _write_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")


def _write_marker(tmp: Path, dataset: Dataset, fmt: str, report: ExportReport) -> None:
    marker = {
        "format": EXPORT_FORMAT_NAME,
        "export_format": fmt,
        "dataset": dataset.info.name,
        "source": str(dataset.stored_at) if dataset.stored_at is not None else None,
        "interactions": report.interactions,
        "modalities": dict(report.modalities),
        "skipped": list(report.skipped),
        "import_command": report.import_command,
    }
    _write_text(tmp / EXPORT_MARKER, json.dumps(marker, indent=2) + "\n")


# -- shared helpers ------------------------------------------------------------------------
def _skip(skipped: list[str], message: str) -> None:
    skipped.append(message)
    warnings.warn(message, SensorimotorWarning, stacklevel=3)


def _modalities_by_kind(dataset: Dataset) -> tuple[list[str], list[str]]:
    """The stream modalities and the feature modalities with data, in schema order."""
    streams = {m for r in dataset.records for m in r.signal_modalities}
    feats = {m for r in dataset.records for m in r.feature_modalities}
    order = list(dataset.modality_specs)
    return [m for m in order if m in streams], [m for m in order if m in feats]


def _check_unique_keys(records: Sequence[InteractionRecord]) -> None:
    seen: dict[tuple[str, str, int], str] = {}
    for r in records:
        key = (r.object, r.behavior, r.trial)
        if key in seen:
            raise SensorimotorError(
                f"interactions {seen[key]!r} and {r.id!r}: the formats key an interaction by "
                f"(object, behavior, trial), and both are {key}"
            )
        seen[key] = r.id


def _interactions(
    dataset: Dataset, records: Sequence[InteractionRecord], desc: str, show: bool
) -> Iterator[Interaction]:
    for r in progress_bar(records, total=len(records), desc=desc, enabled=show):
        yield dataset.interaction(r.id)


def _safe(text: str) -> str:
    return _SAFE_RE.sub("_", text)[:60]

