"""Export a dataset in the formats we import: ``features-csv``, ``csv-wav`` and ``rosbag2``.

Each export is a directory, written atomically (built in a hidden sibling, then renamed
into place) beside a lock, like the store. It holds an ``export.json`` that marks it as
ours: ``overwrite`` replaces only such a directory or an empty one, never a dataset, the
source, a directory that holds the source, a file or a symbolic link.

What each format carries, and what it cannot (see docs/formats.md, "Export"):

- ``features-csv``: ``objects.csv`` and one ``<behavior>_<modality>.csv`` per context with
  feature vectors (``contexts.csv`` names the files whose behaviour has a ``_``). Numbers
  are written with ``repr``, so float64 values come back exactly. Streams are skipped with
  a warning.
- ``csv-wav``: ``manifest.csv``, ``objects.csv`` and one file per stream: WAV (16-bit PCM)
  for int16 streams at audio rates (>= 4 kHz, a whole number of Hz), CSV time series for
  every other stream (exact values, channel names and units). Feature vectors are skipped
  with a warning.
- ``rosbag2``: a bag (``bag/``), its ``manifest.csv`` and ``objects.csv``, and
  ``modalities.csv``, the modality each stream comes back as. Every stream becomes a topic
  of a message type the importer reads (WrenchStamped, JointState or AudioData, see
  :func:`rosbag2_plan`). Feature vectors are skipped with a warning.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import re
import shutil
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from sensorimotor.data.dataset import Dataset, InteractionRecord
from sensorimotor.data.importers.user_csv import CONTEXTS_FILE, MANIFEST_FILE, OBJECTS_FILE, WORDS_COLUMN
from sensorimotor.data.records import Interaction, PropertySpec, Quantity, Signal
from sensorimotor.data.store import (
    _check_destination,
    _replace_dir,
    _tmp_sibling,
    check_not_source,
    empty_or_marked,
    open_dataset,
    reserve_destination,
)
from sensorimotor.data.wav import encode_wav
from sensorimotor.errors import InvalidOptionError, SensorimotorError, SensorimotorWarning
from sensorimotor.progress import progress as progress_bar

#: The formats :func:`export_dataset` writes.
EXPORT_FORMATS: tuple[str, ...] = ("features-csv", "csv-wav", "rosbag2")
#: The file that marks a directory as an export of ours (what ``overwrite`` may replace).
EXPORT_MARKER = "export.json"
EXPORT_FORMAT_NAME = "sensorimotor-export"
#: Streams at or above this rate are audio-like (WAV in csv-wav, AudioData in rosbag2):
#: the threshold the recognition features use for a spectrogram.
AUDIO_RATE_HZ = 4000.0
#: The bag's first message, epoch ns: any fixed time; 0 would read as an unset stamp.
BAG_START_NS = 1_700_000_000 * 1_000_000_000
#: Silence between two interactions' windows in the bag, ns.
BAG_GAP_NS = 1_000_000_000
#: Audio frames per AudioData message (what a driver publishes at a time).
AUDIO_CHUNK_FRAMES = 4096
#: Topic of the marker messages (std_msgs/String, the interaction's key) at each window's end.
MARKER_TOPIC = "/sensorimotor/interaction"
BAG_DIR = "bag"
MODALITIES_FILE = "modalities.csv"

_NS = 1_000_000_000
_SAFE_RE = re.compile(r"[^A-Za-z0-9_.\-]")
_MANIFEST_COLUMNS = ("object", "behavior", "trial", "start", "end")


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


# -- features-csv ----------------------------------------------------------------------------
def _feature_names(dataset: Dataset, behavior: str, modality: str, dimension: int) -> list[str]:
    """The stored feature names of a context when they fit its dimension, else ``feature_1``..."""
    stored = (dataset.info.extra.get("feature_names") or {}).get(modality)
    if isinstance(stored, Mapping):  # per behaviour
        stored = stored.get(behavior)
    if (
        isinstance(stored, Sequence)
        and not isinstance(stored, str)
        and len(stored) == dimension
        and len(set(map(str, stored))) == dimension
        and not {"object", "trial"} & set(map(str, stored))
        and all(str(n) and str(n) == str(n).strip() for n in stored)
    ):
        return [str(n) for n in stored]
    return [f"feature_{i}" for i in range(1, dimension + 1)]


def _context_file_names(contexts: Sequence[tuple[str, str]]) -> tuple[dict[tuple[str, str], str], list[list[str]]]:
    """A file per context and the ``contexts.csv`` rows of those the name rule would misread."""
    names: dict[tuple[str, str], str] = {}
    taken: set[str] = {OBJECTS_FILE, CONTEXTS_FILE}
    listed: list[list[str]] = []
    # Rule-named files first: a behaviour without "_" is read back from the name alone.
    for b, m in sorted(contexts, key=lambda c: "_" in c[0]):
        name = f"{b}_{m}.csv"
        k = 2
        while name in taken:
            name = f"{b}_{m}-{k}.csv"
            k += 1
        taken.add(name)
        names[(b, m)] = name
        if "_" in b or name != f"{b}_{m}.csv":
            listed.append([name, b, m])
    return names, listed


def export_features_csv(
    dataset: Dataset | str | PathLike[str],
    out: str | PathLike[str],
    *,
    overwrite: bool = False,
    progress: bool = False,
) -> ExportReport:
    """Write a dataset's feature vectors as a ``features-csv`` directory.

    Parameters
    ----------
    dataset : Dataset or path
        A dataset, or the directory of a stored one.
    out : path
        The directory to write: ``objects.csv``, one ``<behavior>_<modality>.csv`` per
        context holding feature vectors (header ``object,trial,<feature names>``, one row
        per trial, the dimension read from the context's own vectors, so it may differ
        from one behaviour to the next), ``contexts.csv`` for the files whose behaviour
        holds a ``_``, and ``export.json``.
    overwrite : bool
        Replace ``out`` if it is an earlier export (or an empty directory).
    progress : bool
        Show a progress bar on a terminal.

    Returns
    -------
    ExportReport

    Raises
    ------
    SensorimotorError
        No feature vectors; a non-finite feature value; two interactions with one
        (object, behaviour, trial); vectors of one context of different lengths; an object
        table the format cannot hold; a destination that may not be written.
    """
    ds = dataset if isinstance(dataset, Dataset) else open_dataset(dataset)
    _check_out(Path(out), ds.stored_at, overwrite=overwrite)
    stream_mods, feature_mods = _modalities_by_kind(ds)
    if not feature_mods:
        raise SensorimotorError(
            f"dataset {ds.info.name!r} has no feature vectors for features-csv (export its streams as csv-wav)"
        )
    _check_unique_keys(ds.records)
    skipped: list[str] = []
    if stream_mods:
        _skip(skipped, f"features-csv carries feature vectors: streams {', '.join(stream_mods)} not exported")
    objects_text = objects_csv_text(ds)
    # Only the features: a dataset's streams would be read for nothing.
    view = ds.select(modality=feature_mods)
    tables: dict[tuple[str, str], list[tuple[str, int, np.ndarray, str]]] = {}
    for it in _interactions(view, view.records, "exporting features-csv", progress):
        for m, v in it.features.items():
            tables.setdefault((it.behavior, m), []).append((it.object, it.trial, v, it.id))
    return _write_features_csv(ds, out, tables, objects_text, skipped, overwrite=overwrite)


def _write_features_csv(
    ds: Dataset,
    out: str | PathLike[str],
    tables: Mapping[tuple[str, str], list[tuple[str, int, np.ndarray, str]]],
    objects_text: str,
    skipped: list[str],
    *,
    overwrite: bool,
) -> ExportReport:
    names, listed = _context_file_names(list(tables))
    texts: dict[str, str] = {OBJECTS_FILE: objects_text}
    if listed:
        texts[CONTEXTS_FILE] = csv_text([["file", "behavior", "modality"], *listed])
    for (b, m), rows in tables.items():
        dims = {v.shape[0] for _, _, v, _ in rows}
        if len(dims) != 1:
            raise SensorimotorError(f"context {b}/{m}: feature vectors of different lengths {sorted(dims)}")
        header = ["object", "trial", *_feature_names(ds, b, m, dims.pop())]
        lines = [header]
        for obj, trial, v, ident in rows:
            if not np.isfinite(v).all():
                raise SensorimotorError(
                    f"interaction {ident!r}, modality {m!r}: features-csv holds finite numbers only, found NaN or inf"
                )
            lines.append([obj, str(trial), *map(format_number, v)])
        texts[names[(b, m)]] = csv_text(lines)
    n = len({ident for rows in tables.values() for *_, ident in rows})
    mods = dict.fromkeys(m for _, m in tables)
    with _export_directory(out, overwrite=overwrite) as tmp:
        report = ExportReport(
            Path(out),
            "features-csv",
            n,
            len(texts) + 1,
            tuple(skipped),
            {m: m for m in mods},
            f"sensorimotor data import features-csv {out} DEST",
        )
        for name, text in texts.items():
            _write_text(tmp / name, text)
        _write_marker(tmp, ds, "features-csv", report)
    return report


# -- csv-wav ---------------------------------------------------------------------------------
def _is_wav_stream(signal: Signal) -> bool:
    """Whether a stream goes to WAV: int16 samples (16-bit PCM holds them exactly) at an audio
    rate that is a whole number of Hz (a WAV header's)."""
    return signal.samples.dtype == np.int16 and signal.rate >= AUDIO_RATE_HZ and signal.rate == round(signal.rate)


def _timeseries_header(signal: Signal, modality: str) -> list[str]:
    header = ["time"]
    for c, u in zip(signal.channels, signal.units, strict=True):
        what = f"modality {modality!r}, channel {c!r}"
        if not c or c != c.strip() or "[" in c or "]" in c:
            raise SensorimotorError(f"{what}: a CSV time series cannot name a channel so (empty, brackets, spaces)")
        if "[" in u or "]" in u or u != u.strip():
            raise SensorimotorError(f"{what}: unit {u!r} cannot be written as name[unit]")
        header.append(f"{c}[{u}]" if u else c)
    if len(set(header)) != len(header):
        raise SensorimotorError(
            f"modality {modality!r}: a CSV time series needs distinct channel names, got {header[1:]}"
        )
    return header


def timeseries_csv_text(signal: Signal, modality: str) -> str:
    """A stream as a time-series CSV: ``time`` (``k / rate`` seconds), then its channels.

    Every value is written exactly (``repr``); the importer infers the rate back from the
    time column.
    """
    if signal.n_timepoints < 2:
        raise SensorimotorError(
            f"modality {modality!r}: a CSV time series needs at least 2 samples to give its rate, "
            f"got {signal.n_timepoints}"
        )
    header = _timeseries_header(signal, modality)
    time = np.arange(signal.n_timepoints) / signal.rate
    values = np.asarray(signal.samples, dtype=np.float64)
    if not np.isfinite(values).all():
        raise SensorimotorError(f"modality {modality!r}: csv-wav holds finite samples only, found NaN or inf")
    out = io.StringIO()
    out.write(csv_text([header]))
    for t, row in zip(time, values, strict=True):
        out.write(",".join([repr(float(t)), *map(repr, row.tolist())]))
        out.write("\n")
    return out.getvalue()


def _stream_files(
    dataset: Dataset, records: Sequence[InteractionRecord], modalities: Sequence[str], tmp: Path, show: bool
) -> list[list[str]]:
    """Write every stream file; return the manifest's rows."""
    kinds: dict[str, bool] = {}  # modality -> WAV?
    rows: list[list[str]] = []
    for k, it in enumerate(_interactions(dataset, records, "exporting csv-wav", show), start=1):
        stem = f"{k:06d}_{_safe(it.object)}_{it.behavior}_{it.trial}"
        row = [it.object, it.behavior, str(it.trial)]
        row += ["" if v is None else format_number(v) for v in (it.start, it.end)]
        for m in modalities:
            s = it.signals.get(m)
            if s is None:
                row.append("")
                continue
            wav = kinds.setdefault(m, _is_wav_stream(s))
            if wav != _is_wav_stream(s):
                raise SensorimotorError(
                    f"interaction {it.id!r}, modality {m!r}: csv-wav writes a modality's files of one kind, "
                    "and this stream is not int16 audio like the others (or the other way round)"
                )
            rel = f"{m}/{stem}.{'wav' if wav else 'csv'}"
            if wav:
                (tmp / m).mkdir(exist_ok=True)
                (tmp / rel).write_bytes(encode_wav(s.samples, s.rate))
            else:
                _write_text(tmp / rel, timeseries_csv_text(s, m))
            row.append(rel)
        rows.append(row)
    return rows


def export_csv_wav(
    dataset: Dataset | str | PathLike[str],
    out: str | PathLike[str],
    *,
    overwrite: bool = False,
    progress: bool = False,
) -> ExportReport:
    """Write a dataset's streams as a ``csv-wav`` directory.

    Parameters
    ----------
    dataset : Dataset or path
        A dataset, or the directory of a stored one.
    out : path
        The directory to write: ``manifest.csv`` (``object,behavior,trial,start,end`` and a
        column per stream modality), ``objects.csv``, and ``<modality>/<n>_<object>_<behavior>_<trial>``
        files: ``.wav`` (16-bit PCM) for int16 streams at >= 4 kHz and a whole number of Hz,
        ``.csv`` time series (exact values, channel names and units) for the others.
    overwrite, progress : bool
        As for :func:`export_features_csv`.

    Returns
    -------
    ExportReport

    Raises
    ------
    SensorimotorError
        No streams; a stream of fewer than 2 samples, with NaN or inf, or with channel names
        or units a CSV header cannot hold; a modality name that is a manifest column; two
        interactions with one (object, behaviour, trial); an object table the format cannot
        hold; a destination that may not be written.
    """
    ds = dataset if isinstance(dataset, Dataset) else open_dataset(dataset)
    _check_out(Path(out), ds.stored_at, overwrite=overwrite)
    stream_mods, feature_mods = _modalities_by_kind(ds)
    if not stream_mods:
        raise SensorimotorError(f"dataset {ds.info.name!r} has no streams for csv-wav (export it as features-csv)")
    clash = [m for m in stream_mods if m in _MANIFEST_COLUMNS]
    if clash:
        raise SensorimotorError(f"modality {clash[0]!r}: its name is a column of the csv-wav manifest")
    _check_unique_keys(ds.records)
    skipped: list[str] = []
    if feature_mods:
        _skip(skipped, f"csv-wav carries streams: feature vectors of {', '.join(feature_mods)} not exported")
    view = ds.select(modality=stream_mods)  # the streams only: features are not read
    if len(view) < len(ds):
        _skip(skipped, f"csv-wav carries streams: {len(ds) - len(view)} interactions without one not exported")
    objects_text = objects_csv_text(ds)
    with _export_directory(out, overwrite=overwrite) as tmp:
        rows = _stream_files(view, view.records, stream_mods, tmp, progress)
        _write_text(tmp / MANIFEST_FILE, csv_text([[*_MANIFEST_COLUMNS, *stream_mods], *rows]))
        _write_text(tmp / OBJECTS_FILE, objects_text)
        n_files = sum(1 for row in rows for cell in row[5:] if cell) + 3
        report = ExportReport(
            Path(out),
            "csv-wav",
            len(rows),
            n_files,
            tuple(skipped),
            {m: m for m in stream_mods},
            f"sensorimotor data import csv-wav {Path(out) / MANIFEST_FILE} DEST",
        )
        _write_marker(tmp, ds, "csv-wav", report)
    return report


# -- rosbag2 ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class TopicPlan:
    """How one or two stream modalities travel in the bag.

    Attributes
    ----------
    topic : str
        The topic (``.`` in a modality key becomes ``/``: ROS names have no dots).
    msgtype : str
        The message type.
    fields : mapping of str to str
        Message field -> the dataset's modality it carries (``position``/``effort`` of a
        JointState, ``wrench`` of a WrenchStamped, ``data`` of AudioData).
    imported : mapping of str to str
        The dataset's modality -> the modality the rosbag2 importer gives it back as.
    sample_format : str
        For audio: ``S16LE`` (int16 samples) or ``F32LE`` (float32 samples).
    """

    topic: str
    msgtype: str
    fields: Mapping[str, str]
    imported: Mapping[str, str]
    sample_format: str = ""


def _topic_of(key: str) -> str:
    return "/" + key.replace(".", "/")


def _first_signals(dataset: Dataset, modalities: Sequence[str]) -> dict[str, Signal]:
    """One stream per modality (from the first interaction that has it), to plan the topics."""
    first: dict[str, Signal] = {}
    for r in dataset.records:
        wanted = [m for m in r.signal_modalities if m in modalities and m not in first]
        if wanted:
            it = dataset.interaction(r.id)
            first.update({m: it.signals[m] for m in wanted})
        if len(first) == len(modalities):
            break
    return first


def _plan_one(modality: str, s: Signal, imp: Any) -> TopicPlan:
    """The topic of a modality on its own (see :func:`rosbag2_plan`)."""
    whole = s.rate == round(s.rate)
    if s.rate >= AUDIO_RATE_HZ and whole and s.samples.dtype in (np.int16, np.float32):
        fmt = "S16LE" if s.samples.dtype == np.int16 else "F32LE"
        return TopicPlan(_topic_of(modality), imp.AUDIO_DATA, {"data": modality}, {modality: modality}, fmt)
    if s.channels == imp.WRENCH_CHANNELS and s.units == imp.WRENCH_UNITS:
        return TopicPlan(_topic_of(modality), imp.WRENCH_STAMPED, {"wrench": modality}, {modality: modality})
    base, _, suffix = modality.rpartition(".")
    unit = {"position": "rad", "effort": "N*m"}.get(suffix)
    if base and unit is not None and set(s.units) == {unit}:
        return TopicPlan(_topic_of(base), imp.JOINT_STATE, {suffix: modality}, {modality: modality})
    # Any other stream: JointState positions (the generic field), or efforts for torques.
    suffix = "effort" if set(s.units) == {"N*m"} else "position"
    return TopicPlan(_topic_of(modality), imp.JOINT_STATE, {suffix: modality}, {modality: f"{modality}.{suffix}"})


def rosbag2_plan(dataset: Dataset) -> list[TopicPlan]:
    """How each stream modality of ``dataset`` is written to a bag, and its name back.

    - **Audio** (>= 4 kHz, a whole number of Hz, int16 or float32 samples): AudioData with an
      AudioInfo companion (``S16LE`` or ``F32LE``), back as the same modality with channels
      ``ch0``... and unit ``1`` (int16 divided by 32768).
    - **Wrench** (channels ``force.x`` .. ``torque.z`` in N and N*m): WrenchStamped, back as
      itself.
    - ``<key>.position`` in rad and ``<key>.effort`` in N*m: a JointState on ``<key>``
      (both fields in one message when both exist), back as themselves.
    - **Any other stream**: a JointState on the modality's topic, ``effort`` when every unit
      is N*m, else ``position``; back as ``<modality>.effort`` or ``<modality>.position``
      with units N*m or rad, channel names as joint names.

    Raises
    ------
    SensorimotorError
        Two modalities that would share a topic or come back under one name, or a modality
        whose topic would come back under another name (an empty part: ``a..b``, ``x.``).
    """
    from sensorimotor.data.importers import rosbag2 as imp

    stream_mods, _ = _modalities_by_kind(dataset)
    first = _first_signals(dataset, stream_mods)
    plans: dict[str, TopicPlan] = {}
    for m in stream_mods:
        p = _plan_one(m, first[m], imp)
        key = imp.modality_key(p.topic)
        if _topic_of(key) != p.topic:  # "0." is /0/, back as "0"; "-x" is /-x, back as "x"
            raise SensorimotorError(
                f"modality {m!r}: its ROS topic {p.topic!r} would come back from the bag as {key!r}; "
                "rename it (letters, digits, '_' and '-', parts joined by single dots, starting with a letter or digit)"
            )
        have = plans.get(p.topic)
        if have is None:
            plans[p.topic] = p
            continue
        # Only <key>.position and <key>.effort, which come back as themselves, share a JointState.
        exact = set(have.imported.values()) == set(have.fields.values()) and p.imported[m] == m
        paired = exact and have.msgtype == p.msgtype == imp.JOINT_STATE
        a, b = first[next(iter(have.fields.values()))], first[m]
        if paired and not set(have.fields) & set(p.fields) and a.channels == b.channels and a.rate == b.rate:
            plans[p.topic] = TopicPlan(p.topic, p.msgtype, {**have.fields, **p.fields}, {**have.imported, **p.imported})
            continue
        raise SensorimotorError(
            f"modalities {', '.join(map(repr, have.fields.values()))} and {m!r} would share the ROS topic {p.topic!r}; "
            "rename one (a position/effort pair needs the same joints and rate)"
        )
    back = [v for p in plans.values() for v in p.imported.values()]
    if len(set(back)) != len(back):
        dup = next(v for v in back if back.count(v) > 1)
        raise SensorimotorError(f"two modalities would both come back from the bag as {dup!r}; rename one")
    return list(plans.values())


class _BagWriter:
    """Writes interactions one after another into a bag, each in its own window."""

    def __init__(self, writer: Any, store: Any, plans: Sequence[TopicPlan], imp: Any) -> None:
        self.writer, self.store, self.plans, self.imp = writer, store, plans, imp
        self.types = store.types
        self.conns = {p.topic: writer.add_connection(p.topic, p.msgtype, typestore=store) for p in plans}
        self.info_conns = {
            p.topic: writer.add_connection(f"{p.topic}_info", imp.AUDIO_INFO, typestore=store)
            for p in plans
            if p.msgtype == imp.AUDIO_DATA
        }
        self.marker = writer.add_connection(MARKER_TOPIC, "std_msgs/msg/String", typestore=store)
        self.audio = {p.fields["data"] for p in plans if p.msgtype == imp.AUDIO_DATA}
        self.t = BAG_START_NS

    def _header(self, ns: int) -> Any:
        stamp = self.types["builtin_interfaces/msg/Time"](sec=ns // _NS, nanosec=ns % _NS)
        return self.types["std_msgs/msg/Header"](stamp=stamp, frame_id="")

    def _window(self, it: Interaction) -> int:
        """The window's length in ns: its longest stream's; every stream must fill it."""
        lengths = {m: s.n_timepoints * _NS / s.rate for m, s in it.signals.items()}
        span = math.ceil(max(lengths.values()))
        for m, s in it.signals.items():
            short = span - lengths[m]
            # The importer's bounds: a stamped stream's last sample within 1.5 periods of the
            # window's end; audio's length within 5 % (plus a chunk) of the window's.
            if m in self.audio:
                slack = 0.05 * span + min(s.n_timepoints, AUDIO_CHUNK_FRAMES) * _NS / s.rate
            else:  # less 2 ns: stamps and the importer's median period are whole ns
                slack = 0.5 * _NS / s.rate - 2
            if short > slack:
                raise SensorimotorError(
                    f"interaction {it.id!r}: rosbag2 cuts every stream to one window, but {m!r} lasts "
                    f"{lengths[m] / _NS:.6g} s of the window's {span / _NS:.6g} s"
                )
        return span

    def _messages(self, plan: TopicPlan, it: Interaction, w0: int) -> list[tuple[int, Any, bytes]]:
        conn = self.conns[plan.topic]
        if plan.msgtype == self.imp.AUDIO_DATA:
            return self._audio(plan, it.signals[plan.fields["data"]], w0, it.id)
        signals = {f: it.signals[m] for f, m in plan.fields.items()}
        s = next(iter(signals.values()))
        if len({x.n_timepoints for x in signals.values()}) != 1:
            raise SensorimotorError(
                f"interaction {it.id!r}: {', '.join(plan.fields.values())} share a JointState and need as many samples"
            )
        stamps = w0 + np.round(np.arange(s.n_timepoints) * (_NS / s.rate)).astype(np.int64)
        values = {f: np.asarray(x.samples, dtype=np.float64) for f, x in signals.items()}
        out: list[tuple[int, Any, bytes]] = []
        empty = np.zeros(0)
        for k, t in enumerate(stamps.tolist()):
            if plan.msgtype == self.imp.WRENCH_STAMPED:
                v = values["wrench"][k]
                vec = self.types["geometry_msgs/msg/Vector3"]
                wrench = self.types["geometry_msgs/msg/Wrench"](force=vec(*v[:3]), torque=vec(*v[3:]))
                msg = self.types[plan.msgtype](header=self._header(t), wrench=wrench)
            else:
                msg = self.types[plan.msgtype](
                    header=self._header(t),
                    name=list(s.channels),
                    position=values["position"][k] if "position" in values else empty,
                    velocity=empty,
                    effort=values["effort"][k] if "effort" in values else empty,
                )
            out.append((t, conn, self.store.serialize_cdr(msg, plan.msgtype)))
        return out

    def _audio(self, plan: TopicPlan, s: Signal, w0: int, ident: str) -> list[tuple[int, Any, bytes]]:
        dtype = "<i2" if plan.sample_format == "S16LE" else "<f4"
        samples = np.asarray(s.samples)
        pcm = samples.astype(dtype)
        if not np.array_equal(pcm, samples):
            raise SensorimotorError(
                f"interaction {ident!r}, modality {plan.fields['data']!r}: samples that {plan.sample_format} "
                "does not hold exactly (the modality's first stream set the format)"
            )
        out: list[tuple[int, Any, bytes]] = []
        # AudioInfo in every window, as a driver repeats it: a reader may start anywhere.
        info = self.types[self.imp.AUDIO_INFO](
            channels=s.n_channels,
            sample_rate=round(s.rate),
            sample_format=plan.sample_format,
            bitrate=0,
            coding_format="wave",
        )
        out.append((w0, self.info_conns[plan.topic], self.store.serialize_cdr(info, self.imp.AUDIO_INFO)))
        for start in range(0, s.n_timepoints, AUDIO_CHUNK_FRAMES):
            data = np.ascontiguousarray(pcm[start : start + AUDIO_CHUNK_FRAMES]).view(np.uint8).reshape(-1)
            t = w0 + round(start * _NS / s.rate)
            msg = self.types[self.imp.AUDIO_DATA](data=data)
            out.append((t, self.conns[plan.topic], self.store.serialize_cdr(msg, self.imp.AUDIO_DATA)))
        return out

    def add(self, it: Interaction) -> tuple[int, int]:
        """Write one interaction; return its window (start, end) in ns from the bag's start."""
        w0 = self.t
        span = self._window(it)
        messages: list[tuple[int, Any, bytes]] = []
        for plan in self.plans:
            messages.extend(self._messages(plan, it, w0))
        key = self.types["std_msgs/msg/String"](data=f"{it.object}/{it.behavior}/{it.trial}")
        # At the window's end: the bag then reaches the last window's end, as the importer needs.
        messages.append((w0 + span, self.marker, self.store.serialize_cdr(key, "std_msgs/msg/String")))
        messages.sort(key=lambda m: m[0])
        for t, conn, raw in messages:
            self.writer.write(conn, t, raw)
        self.t = w0 + span + BAG_GAP_NS
        return w0 - BAG_START_NS, w0 + span - BAG_START_NS


def _seconds(ns: int) -> str:
    """Integer ns as exact decimal seconds (the importer reads them to the nanosecond)."""
    return f"{ns // _NS}.{ns % _NS:09d}"


def _check_bag_modalities(dataset: Dataset, modalities: Sequence[str]) -> None:
    for r in dataset.records:
        missing = [m for m in modalities if m not in r.signal_modalities]
        if missing:
            raise SensorimotorError(
                f"interaction {r.id!r} lacks the stream {missing[0]!r}: every rosbag2 window holds every "
                "stream of the bag (select the interactions that have it)"
            )


def export_rosbag2(
    dataset: Dataset | str | PathLike[str],
    out: str | PathLike[str],
    *,
    overwrite: bool = False,
    progress: bool = False,
) -> ExportReport:
    """Write a dataset's streams as a ROS 2 bag with its manifest and object table.

    Parameters
    ----------
    dataset : Dataset or path
        A dataset, or the directory of a stored one.
    out : path
        The directory to write: ``bag/`` (sqlite3 storage), ``manifest.csv``
        (``start,end,object,behavior,trial``, seconds from the bag's first message, exact to
        the nanosecond), ``objects.csv``, ``modalities.csv`` (each modality, its topic, type,
        field and the name it comes back as) and ``export.json``. Interactions follow one
        another on the bag's clock, one window each, 1 s apart; every sample is stamped
        ``window start + round(k / rate)`` ns.
    overwrite, progress : bool
        As for :func:`export_features_csv`.

    Returns
    -------
    ExportReport

    Raises
    ------
    SensorimotorError
        No streams; an interaction that lacks a stream modality, or whose streams last
        different times; two modalities on one topic (see :func:`rosbag2_plan`); audio the
        modality's sample format does not hold; an object table the format cannot hold.
    MissingExtraError
        When ``rosbags`` (the ``ros`` extra) is not installed.
    """
    from sensorimotor.data.importers import rosbag2 as imp

    rosbag2 = imp._rosbags("rosbags.rosbag2")
    ds = dataset if isinstance(dataset, Dataset) else open_dataset(dataset)
    _check_out(Path(out), ds.stored_at, overwrite=overwrite)
    stream_mods, feature_mods = _modalities_by_kind(ds)
    if not stream_mods:
        raise SensorimotorError(f"dataset {ds.info.name!r} has no streams for rosbag2 (export it as features-csv)")
    _check_bag_modalities(ds, stream_mods)
    _check_unique_keys(ds.records)
    skipped: list[str] = []
    if feature_mods:
        _skip(skipped, f"rosbag2 carries streams: feature vectors of {', '.join(feature_mods)} not exported")
    plans = rosbag2_plan(ds)
    objects_text = objects_csv_text(ds)
    rows: list[list[str]] = [["start", "end", "object", "behavior", "trial"]]
    with _export_directory(out, overwrite=overwrite) as tmp:
        with rosbag2.Writer(tmp / BAG_DIR, version=9) as w:
            bag = _BagWriter(w, imp._typestore(), plans, imp)
            view = ds.select(modality=stream_mods)  # the streams only: features are not read
            for it in _interactions(view, view.records, "exporting rosbag2", progress):
                start, end = bag.add(it)
                rows.append([_seconds(start), _seconds(end), it.object, it.behavior, str(it.trial)])
        _write_text(tmp / MANIFEST_FILE, csv_text(rows))
        _write_text(tmp / OBJECTS_FILE, objects_text)
        mapping = [["modality", "topic", "type", "field", "imported_as"]]
        mapping += [[m, p.topic, p.msgtype, f, p.imported[m]] for p in plans for f, m in p.fields.items()]
        _write_text(tmp / MODALITIES_FILE, csv_text(mapping))
        o = Path(out)
        report = ExportReport(
            o,
            "rosbag2",
            len(rows) - 1,
            len(list((tmp / BAG_DIR).iterdir())) + 4,
            tuple(skipped),
            {m: n for p in plans for m, n in p.imported.items()},
            f"sensorimotor data import rosbag2 {o / BAG_DIR} DEST --manifest {o / MANIFEST_FILE} "
            f"--objects {o / OBJECTS_FILE}",
        )
        _write_marker(tmp, ds, "rosbag2", report)
    return report


_EXPORTERS: Mapping[str, Callable[..., ExportReport]] = {
    "features-csv": export_features_csv,
    "csv-wav": export_csv_wav,
    "rosbag2": export_rosbag2,
}


def export_dataset(
    dataset: Dataset | str | PathLike[str],
    out: str | PathLike[str],
    format: str,
    *,
    overwrite: bool = False,
    progress: bool = False,
) -> ExportReport:
    """Export a dataset in one of :data:`EXPORT_FORMATS` (see the format's own function).

    Raises
    ------
    InvalidOptionError
        An unknown format (the message lists the formats).
    """
    if format not in _EXPORTERS:
        raise InvalidOptionError("--format", format, EXPORT_FORMATS)
    return _EXPORTERS[format](dataset, out, overwrite=overwrite, progress=progress)


__all__ = [
    "AUDIO_RATE_HZ",
    "EXPORT_FORMATS",
    "ExportReport",
    "TopicPlan",
    "csv_text",
    "export_csv_wav",
    "export_dataset",
    "export_features_csv",
    "export_rosbag2",
    "format_number",
    "objects_csv_text",
    "rosbag2_plan",
    "timeseries_csv_text",
]
