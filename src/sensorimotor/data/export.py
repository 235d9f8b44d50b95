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

import io
from collections.abc import Callable, Mapping, Sequence
from os import PathLike
from pathlib import Path

import numpy as np

from sensorimotor.data._export_common import (
    AUDIO_RATE_HZ,
    ExportReport,
    _check_out,
    _check_unique_keys,
    _export_directory,
    _interactions,
    _modalities_by_kind,
    _safe,
    _skip,
    _write_marker,
    _write_text,
    csv_text,
    format_number,
    objects_csv_text,
)
from sensorimotor.data._export_common import EXPORT_FORMAT_NAME as EXPORT_FORMAT_NAME
from sensorimotor.data._export_common import EXPORT_MARKER as EXPORT_MARKER
from sensorimotor.data._export_common import EXPORT_REFUSAL as EXPORT_REFUSAL
from sensorimotor.data._export_rosbag2 import AUDIO_CHUNK_FRAMES as AUDIO_CHUNK_FRAMES
from sensorimotor.data._export_rosbag2 import BAG_DIR as BAG_DIR
from sensorimotor.data._export_rosbag2 import BAG_GAP_NS as BAG_GAP_NS
from sensorimotor.data._export_rosbag2 import BAG_START_NS as BAG_START_NS
from sensorimotor.data._export_rosbag2 import MARKER_TOPIC as MARKER_TOPIC
from sensorimotor.data._export_rosbag2 import MODALITIES_FILE as MODALITIES_FILE
from sensorimotor.data._export_rosbag2 import TopicPlan, export_rosbag2, rosbag2_plan
from sensorimotor.data.dataset import Dataset, InteractionRecord
from sensorimotor.data.importers.user_csv import CONTEXTS_FILE, MANIFEST_FILE, OBJECTS_FILE
from sensorimotor.data.records import Signal
from sensorimotor.data.store import open_dataset
from sensorimotor.data.wav import encode_wav
from sensorimotor.errors import InvalidOptionError, SensorimotorError

#: The formats :func:`export_dataset` writes.
EXPORT_FORMATS: tuple[str, ...] = ("features-csv", "csv-wav", "rosbag2")

_MANIFEST_COLUMNS = ("object", "behavior", "trial", "start", "end")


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
