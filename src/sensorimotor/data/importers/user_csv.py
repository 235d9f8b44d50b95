"""A user's own data: feature vectors as CSV (``features-csv``), raw recordings as CSV and WAV
(``csv-wav``).

Both formats share the object table, ``objects.csv``, read by :func:`read_objects_csv`::

    name,category,weight[g],material,words
    red_cup,cup,120,plastic,red;cup;light

``name`` and ``category`` are required. A column ``<property>[<unit>]`` is a number
property in that unit (``[1]`` for a unitless number), ``words`` holds ``;``-separated
word labels, and any other column is a string property. An empty cell means the object
lacks that property. The full specification, with examples, is ``docs/formats.md``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

import numpy as np

from sensorimotor.data.dataset import Dataset
from sensorimotor.data.importers._text import (
    MISSING,
    file_problem,
    optional_file,
    parse_float,
    parse_trial,
    require_file,
    warn_hidden,
)
from sensorimotor.data.importers._user_tables import (
    _UNIT_RE,
    CONTEXTS_FILE,
    MANIFEST_FILE,
    OBJECTS_FILE,
    _check_width,
    _checked_name,
    _finite_row,
    _outside,
    _outside_error,
    _read_header,
    read_objects_csv,
)
from sensorimotor.data.importers._user_tables import WORDS_COLUMN as WORDS_COLUMN
from sensorimotor.data.importers._user_tables import WORDS_SEPARATOR as WORDS_SEPARATOR
from sensorimotor.data.records import (
    DatasetInfo,
    Interaction,
    ModalitySpec,
    ObjectInfo,
    PropertySpec,
    Signal,
)
from sensorimotor.data.wav import read_wav
from sensorimotor.errors import DataFormatError

#: A time-series CSV's steps may differ from their median by at most this fraction.
UNIFORM_TOLERANCE = 0.25
#: Files of one CSV modality may differ in inferred rate by at most this fraction.
RATE_TOLERANCE = 0.01
#: An inferred rate this close (relatively) to a whole number of Hz is taken as that number.
_ROUND_RATE_TOLERANCE = 5e-4

_TIME_HEADERS = ("time", "time[s]")
_MANIFEST_KEYS = ("object", "behavior", "trial")
_MANIFEST_OPTIONAL = ("start", "end")


def _round_rate(rate: float) -> float:
    nearest = round(rate)
    return float(nearest) if nearest > 0 and abs(rate - nearest) <= _ROUND_RATE_TOLERANCE * rate else rate




# -- features-csv --------------------------------------------------------------------------
def _context_map(src: Path, allow_outside: bool) -> dict[Path, tuple[str, str, str]]:
    """File -> (behavior, modality, where the mapping came from), from ``contexts.csv``."""
    path = src / CONTEXTS_FILE
    if not optional_file(path):
        return {}
    line, header, rows = _read_header(path)
    wanted = ("file", "behavior", "modality")
    if sorted(header) != sorted(wanted):
        raise DataFormatError(
            path,
            f"line {line}",
            f"expected the columns file,behavior,modality, found {','.join(header)}",
        )
    idx = {h: header.index(h) for h in wanted}
    out: dict[Path, tuple[str, str, str]] = {}
    for row_line, cells in rows:
        _check_width(path, row_line, cells, header)
        file, behavior, modality = (cells[idx[h]].strip() for h in wanted)
        where = f"line {row_line}, column 'file'"
        if file and not allow_outside and _outside(file):
            raise _outside_error(path, where, file, "source folder")
        target = src / file
        problem = file_problem(target) if file else MISSING
        if problem == MISSING:
            raise DataFormatError(path, where, f"expected an existing CSV file, got {file!r}")
        if problem is not None:
            raise DataFormatError(path, where, f"{file!r}: {problem}")
        if target in out:
            raise DataFormatError(path, f"line {row_line}, column 'file'", f"file {file!r} is listed twice")
        _checked_name("behavior", behavior, path, f"line {row_line}, column 'behavior'")
        _checked_name("modality", modality, path, f"line {row_line}, column 'modality'")
        out[target] = (behavior, modality, f"{path.name} line {row_line}")
    return out


def _split_context(path: Path) -> tuple[str, str]:
    behavior, sep, modality = path.stem.partition("_")
    if not sep or not behavior or not modality:
        raise DataFormatError(
            path,
            None,
            "expected a context file named <behavior>_<modality>.csv (or listed in contexts.csv)",
        )
    _checked_name("behavior", behavior, path, "file name")
    _checked_name("modality", modality, path, "file name")
    return behavior, modality


def _read_feature_table(
    path: Path, objects: Mapping[str, ObjectInfo]
) -> tuple[int, list[str], dict[tuple[str, int], np.ndarray]]:
    """Header line, feature names and {(object, trial): vector} of one context file."""
    line, header, rows = _read_header(path)
    if header[:2] != ["object", "trial"]:
        raise DataFormatError(
            path,
            f"line {line}",
            f"expected the header to start with object,trial, found {','.join(header[:2])}",
        )
    names = header[2:]
    if not names:
        raise DataFormatError(path, f"line {line}", "expected at least one feature column after object,trial")
    table: dict[tuple[str, int], np.ndarray] = {}
    first_line: dict[tuple[str, int], int] = {}
    for row_line, cells in rows:
        _check_width(path, row_line, cells, header)
        obj = cells[0].strip()
        if obj not in objects:
            raise DataFormatError(
                path,
                f"line {row_line}, column 'object'",
                f"unknown object {obj!r}: expected a name from {OBJECTS_FILE}",
            )
        trial = parse_trial(cells[1], path, row_line, "trial")
        key = (obj, trial)
        if key in first_line:
            raise DataFormatError(
                path,
                f"line {row_line}",
                f"duplicate (object, trial) ({obj!r}, {trial}): also on line {first_line[key]}",
            )
        first_line[key] = row_line
        table[key] = _finite_row(cells[2:], names, path, row_line)
    if not table:
        raise DataFormatError(path, None, "expected at least one row of features after the header")
    return line, names, table


def _summarise_names(names: Sequence[str], limit: int = 12) -> str:
    shown = ", ".join(names[:limit])
    return shown + (f", ... ({len(names)} in all)" if len(names) > limit else "")


def load_features_csv(src: str | PathLike[str], *, allow_outside: bool = False) -> Dataset:
    """Load a user's own feature vectors.

    Parameters
    ----------
    src : path
        A directory holding ``objects.csv`` and one ``<behavior>_<modality>.csv`` per
        context, each with the header ``object,trial,<feature names...>`` and one row per
        (object, trial). The behaviour is the part of the file name before the first
        ``_``; an optional ``contexts.csv`` (``file,behavior,modality``) names the context
        of files for which that rule is wrong (a behaviour with ``_`` in its name).
    allow_outside : bool
        Let ``contexts.csv`` name files outside ``src`` (an absolute path, or one with
        ``..`` that climbs out of it). Refused by default, so that a source read from
        elsewhere cannot make the import read other files of the machine.

    Returns
    -------
    Dataset
        One interaction per (object, behaviour, trial), id ``<object>/<behavior>/<trial>``,
        holding a feature vector of shape (n_features,) for each modality of that
        behaviour recorded for that trial. Each context has its own feature list: a
        modality's behaviours may differ in their number of features (then the modality's
        spec has a dimension per behaviour, :attr:`ModalitySpec.dimensions`) and in their
        names. Feature names are in the modality description and in
        ``info.extra["feature_names"]`` (see :func:`context_feature_names`).

    Raises
    ------
    DataFormatError
        For a missing ``objects.csv`` or context file, a malformed header, an unknown
        object, a duplicate (object, trial), a non-numeric, empty or NaN cell, a row of the
        wrong width, a trial outside 0..1e9, two files of one context, a directory or
        symbolic link loop where a file belongs, or a file of ``contexts.csv`` outside
        ``src`` without ``allow_outside``.
    """
    root = Path(src)
    if not root.is_dir():
        raise DataFormatError(
            root,
            None,
            f"expected a directory with {OBJECTS_FILE} and <behavior>_<modality>.csv files",
        )
    objects_list, properties = read_objects_csv(root / OBJECTS_FILE)
    objects = {o.name: o for o in objects_list}
    mapping = _context_map(root, allow_outside)
    files = dict.fromkeys(mapping)
    hidden = []
    for p in sorted(root.glob("*.csv")):
        if p.name.startswith("."):
            hidden.append(p.name)
        elif p.name not in (OBJECTS_FILE, CONTEXTS_FILE):
            files.setdefault(p)
    warn_hidden(root, hidden)
    if not files:
        raise DataFormatError(root, None, "expected at least one context file <behavior>_<modality>.csv")

    context_file: dict[tuple[str, str], Path] = {}
    names_of: dict[tuple[str, str], list[str]] = {}
    values: dict[tuple[str, str, int], dict[str, np.ndarray]] = {}
    for path in files:
        behavior, modality = mapping[path][:2] if path in mapping else _split_context(path)
        if (behavior, modality) in context_file:
            raise DataFormatError(
                path,
                None,
                f"context {behavior}/{modality} is also read from {context_file[(behavior, modality)].name}",
            )
        context_file[(behavior, modality)] = path
        # Each context has its own feature list: a modality's behaviours may differ in
        # number and names of features (a feature set reduced per context).
        _, names_of[(behavior, modality)], table = _read_feature_table(path, objects)
        for (obj, trial), vector in table.items():
            values.setdefault((obj, behavior, trial), {})[modality] = vector

    order = {name: i for i, name in enumerate(objects)}
    interactions = [
        Interaction(
            id=f"{obj}/{behavior}/{trial}",
            object=obj,
            behavior=behavior,
            trial=trial,
            features=feats,
        )
        for (obj, behavior, trial), feats in sorted(
            values.items(), key=lambda kv: (kv[0][1], order[kv[0][0]], kv[0][2])
        )
    ]
    modalities, feature_names = _feature_specs(names_of)
    info = DatasetInfo(
        name=root.resolve().name or "features-csv",
        description=f"Feature vectors imported from {root.resolve().name}/ (features-csv format)",
        provenance=f"features-csv import: {OBJECTS_FILE} and {len(files)} context files",
        extra={"feature_names": feature_names},
    )
    return Dataset.from_interactions(
        interactions, objects_list, info=info, modalities=modalities, properties=properties
    )


FeatureNames = list[str] | dict[str, list[str]]


def _feature_specs(
    names_of: Mapping[tuple[str, str], list[str]],
) -> tuple[dict[str, ModalitySpec], dict[str, FeatureNames]]:
    """Each modality's spec and feature names, from the feature names of each context.

    A modality whose contexts all have the same feature names keeps one list of names (and
    one dimension); otherwise its names are given per behaviour, and its dimension is per
    behaviour where the numbers of features differ.
    """
    by_modality: dict[str, dict[str, list[str]]] = {}
    for (behavior, modality), names in names_of.items():
        by_modality.setdefault(modality, {})[behavior] = names
    specs: dict[str, ModalitySpec] = {}
    feature_names: dict[str, FeatureNames] = {}
    for m, per in by_modality.items():
        per = {b: per[b] for b in sorted(per)}
        lists = list(per.values())
        if all(names == lists[0] for names in lists):
            feature_names[m] = lists[0]
            description = f"{len(lists[0])} features per trial ({_summarise_names(lists[0])}), from features-csv"
        else:
            feature_names[m] = per
            described = "; ".join(
                f"{len(n)} in {b} ({', '.join(n[:3])}{', ...' if len(n) > 3 else ''})" for b, n in per.items()
            )
            description = f"features per trial by behaviour: {described}; from features-csv"
        specs[m] = ModalitySpec(m, dimensions={b: len(names) for b, names in per.items()}, description=description)
    return specs, feature_names


def context_feature_names(dataset: Dataset, behavior: str, modality: str) -> list[str] | None:
    """The feature names of a context as a features-csv import recorded them, or None.

    ``info.extra["feature_names"]`` holds, per modality, one list of names (every behaviour
    has those features) or a mapping of behaviour to its list (the contexts differ).
    Datasets from other sources record none.
    """
    names = dict(dataset.info.extra).get("feature_names")
    entry = names.get(modality) if isinstance(names, Mapping) else None
    if isinstance(entry, Mapping):
        entry = entry.get(behavior)
    return [str(n) for n in entry] if isinstance(entry, list) else None


# -- csv-wav -------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Stream:
    samples: np.ndarray
    rate: float
    channels: tuple[str, ...]
    units: tuple[str, ...]
    detail: str  # how the rate and values were obtained, for the modality description


def read_timeseries_csv(
    path: str | PathLike[str],
) -> tuple[np.ndarray, float, tuple[str, ...], tuple[str, ...]]:
    """Read a time-series CSV: a ``time`` column in seconds, then one column per channel.

    Parameters
    ----------
    path : path
        Header ``time`` (or ``time[s]``) then channel names, each optionally with a unit in
        brackets (``torque1[N*m]``); one row per sample. Time must increase strictly and
        near-uniformly (every step within :data:`UNIFORM_TOLERANCE` of the median step).

    Returns
    -------
    samples : ndarray of shape (n_timepoints, n_channels)
    rate : float
        ``(n - 1) / (t_last - t_first)``, rounded to a whole number of Hz when within 0.05 %.
    channels, units : tuple of str
        Channel names and units (``""`` where the header gives none).
    """
    path = Path(path)
    line, header, rows = _read_header(path)
    if header[0] not in _TIME_HEADERS:
        raise DataFormatError(path, f"line {line}, column 1", f"expected 'time' (seconds), found {header[0]!r}")
    if len(header) < 2:
        raise DataFormatError(path, f"line {line}", "expected at least one channel column after 'time'")
    channels: list[str] = []
    units: list[str] = []
    for h in header[1:]:
        match = _UNIT_RE.match(h)
        name, unit = (match["name"].strip(), match["unit"].strip()) if match else (h, "")
        if not name or "[" in name or "]" in name:
            raise DataFormatError(path, f"line {line}, column {h!r}", "expected a channel 'name' or 'name[unit]'")
        channels.append(name)
        units.append(unit)
    if len(rows) < 2:
        raise DataFormatError(path, None, f"expected at least 2 samples to infer the rate, found {len(rows)}")
    data = np.empty((len(rows), len(header)))
    for i, (row_line, cells) in enumerate(rows):
        _check_width(path, row_line, cells, header)
        data[i] = _finite_row(cells, header, path, row_line)
    time = data[:, 0]
    steps = np.diff(time)
    if (steps <= 0).any():
        i = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise DataFormatError(
            path,
            f"line {rows[i][0]}, column {header[0]!r}",
            f"expected time to increase strictly, got {time[i]!r} after {time[i - 1]!r}",
        )
    median = float(np.median(steps))
    off = np.abs(steps - median) > UNIFORM_TOLERANCE * median
    if off.any():
        i = int(np.flatnonzero(off)[0]) + 1
        raise DataFormatError(
            path,
            f"line {rows[i][0]}, column {header[0]!r}",
            f"expected uniform sampling (steps of {median:g} s within {UNIFORM_TOLERANCE:.0%}), "
            f"got a step of {steps[i - 1]:g} s",
        )
    rate = _round_rate((len(time) - 1) / float(time[-1] - time[0]))
    return data[:, 1:], rate, tuple(channels), tuple(units)


def _read_stream(path: Path, kind: str) -> _Stream:
    if kind == ".csv":
        samples, rate, channels, units = read_timeseries_csv(path)
        return _Stream(samples, rate, channels, units, "CSV time series; rate inferred from the time column")
    audio = read_wav(path)
    n = audio.samples.shape[1]
    channels = ("audio",) if n == 1 else tuple(f"audio{i}" for i in range(1, n + 1))
    return _Stream(
        audio.samples,
        audio.rate,
        channels,
        ("1",) * n,
        f"WAV audio ({audio.bits}-bit {audio.encoding}) as float32 in [-1, 1]",
    )


def _manifest_path(src: Path) -> Path:
    if src.is_dir():
        return require_file(
            src / MANIFEST_FILE, "expected a manifest object,behavior,trial,<modality>... in this directory"
        )
    return require_file(src, "expected a manifest CSV file or a directory holding manifest.csv")


@dataclass(frozen=True)
class _Manifest:
    """A csv-wav manifest's header, checked, and its rows."""

    path: Path
    line: int  # of the header
    header: list[str]
    rows: list[tuple[int, list[str]]]
    index: dict[str, int]  # column of each header name
    modalities: list[tuple[int, str]]  # (column, modality) of the file columns


def _read_manifest(manifest: Path) -> _Manifest:
    """The manifest's header with its required keys and at least one valid modality column."""
    line, header, rows = _read_header(manifest)
    for key in _MANIFEST_KEYS:
        if key not in header:
            raise DataFormatError(
                manifest,
                f"line {line}",
                f"expected a column {key!r} in the header, found {','.join(header)}",
            )
    mod_cols = [(j, h) for j, h in enumerate(header) if h not in _MANIFEST_KEYS + _MANIFEST_OPTIONAL]
    if not mod_cols:
        raise DataFormatError(
            manifest,
            f"line {line}",
            "expected at least one modality column after object,behavior,trial",
        )
    for j, h in mod_cols:
        _checked_name("modality", h, manifest, f"line {line}, column {j + 1}")
    return _Manifest(manifest, line, header, rows, {h: j for j, h in enumerate(header)}, mod_cols)


@dataclass
class _Objects:
    """The objects of a csv-wav import: from ``objects.csv``, or gathered from the manifest."""

    listed: bool  # whether objects.csv gave them (then the manifest may name no others)
    objects: list[ObjectInfo]
    properties: dict[str, PropertySpec]
    names: set[str] = field(init=False)  # of ``objects``, for a quick look-up per row

    def __post_init__(self) -> None:
        self.names = {o.name for o in self.objects}

    def check(self, name: str, manifest: Path, row_line: int) -> str:
        """``name`` if it is a known object; an object of its own name without objects.csv."""
        where = f"line {row_line}, column 'object'"
        if not name:
            raise DataFormatError(manifest, where, "expected an object name, found an empty cell")
        if name in self.names:
            return name
        if self.listed:
            raise DataFormatError(manifest, where, f"unknown object {name!r}: expected a name from {OBJECTS_FILE}")
        self.objects.append(ObjectInfo(name=name, category=name))
        self.names.add(name)
        return name


def _read_objects(base: Path) -> _Objects:
    objects_file = base / OBJECTS_FILE
    if optional_file(objects_file):
        return _Objects(True, *read_objects_csv(objects_file))
    return _Objects(False, [], {})


@dataclass(frozen=True)
class _Row:
    """One manifest row, read: its key, optional bounds and one stream per modality."""

    obj: str
    behavior: str
    trial: int
    start: float | None
    end: float | None
    streams: dict[str, _Stream]
    files: dict[str, str]  # the manifest's relative path of each stream


def _row_bounds(m: _Manifest, row_line: int, cells: list[str]) -> tuple[float | None, float | None]:
    """The row's optional ``start`` and ``end`` (seconds), with ``end >= start``."""
    bounds: list[float | None] = []
    for name in _MANIFEST_OPTIONAL:
        cell = cells[m.index[name]].strip() if name in m.index else ""
        bounds.append(parse_float(cell, m.path, row_line, name) if cell else None)
    start, end = bounds
    if start is not None and end is not None and end < start:
        raise DataFormatError(m.path, f"line {row_line}, column 'end'", f"expected end >= start ({start}), got {end}")
    return start, end


def _referenced_file(m: _Manifest, where: str, rel: str, modality: str, allow_outside: bool) -> tuple[Path, str]:
    """The path and kind (``.csv``/``.wav``) of a file a manifest cell names, checked to exist."""
    if not allow_outside and _outside(rel):
        raise _outside_error(m.path, where, rel, "manifest's folder")
    path = m.path.parent / rel
    kind = path.suffix.lower()
    if kind not in (".csv", ".wav"):
        raise DataFormatError(m.path, where, f"expected a .csv or .wav file for modality {modality!r}, got {rel!r}")
    problem = file_problem(path)
    if problem == MISSING:
        raise DataFormatError(m.path, where, f"expected the referenced file {rel!r} to exist")
    if problem is not None:
        raise DataFormatError(m.path, where, f"the referenced file {rel!r}: {problem}")
    return path, kind


class _StreamReader:
    """Reads a manifest's files; the first file of each modality is the reference the others
    must agree with (kind, channels, units, rate)."""

    def __init__(self, m: _Manifest, allow_outside: bool) -> None:
        self.manifest = m
        self.allow_outside = allow_outside
        self.reference: dict[str, tuple[str, _Stream, Path]] = {}
        self.csv_rates: dict[str, list[float]] = {}

    def read_row(self, row_line: int, cells: list[str]) -> tuple[dict[str, _Stream], dict[str, str]]:
        """The streams of one row's non-empty modality cells, and their relative paths."""
        streams: dict[str, _Stream] = {}
        files: dict[str, str] = {}
        for j, modality in self.manifest.modalities:
            rel = cells[j].strip()
            if not rel:
                continue
            where = f"line {row_line}, column {modality!r}"
            path, kind = _referenced_file(self.manifest, where, rel, modality, self.allow_outside)
            stream = _read_stream(path, kind)
            _check_against_reference(modality, kind, stream, path, self.reference)
            if kind == ".csv":
                self.csv_rates.setdefault(modality, []).append(stream.rate)
            streams[modality] = stream
            files[modality] = rel
        if not streams:
            raise DataFormatError(
                self.manifest.path,
                f"line {row_line}",
                "expected at least one file in the modality columns",
            )
        return streams, files

    def check_all_modalities_seen(self) -> None:
        """A declared modality with no file in any row would vanish from the dataset unsaid."""
        m = self.manifest
        for j, modality in m.modalities:
            if modality not in self.reference:
                raise DataFormatError(
                    m.path,
                    f"line {m.line}, column {j + 1}",
                    f"expected a file for modality {modality!r} in at least one row, found none",
                )

    def rates(self) -> dict[str, float]:
        """One rate per modality: a WAV modality's (all equal), a CSV modality's mean.

        Files of one CSV modality agree within RATE_TOLERANCE; they all get one rate.
        """
        rates = {m: _round_rate(float(np.mean(r))) for m, r in self.csv_rates.items()}
        rates.update({m: ref.rate for m, (kind, ref, _) in self.reference.items() if kind == ".wav"})
        return rates


def _read_rows(m: _Manifest, objects: _Objects, reader: _StreamReader) -> list[_Row]:
    """Every manifest row, checked: known object, valid names, unique key, bounds, files."""
    out: list[_Row] = []
    first_line: dict[tuple[str, str, int], int] = {}
    for row_line, cells in m.rows:
        _check_width(m.path, row_line, cells, m.header)
        obj = objects.check(cells[m.index["object"]].strip(), m.path, row_line)
        behavior = _checked_name(
            "behavior",
            cells[m.index["behavior"]].strip(),
            m.path,
            f"line {row_line}, column 'behavior'",
        )
        trial = parse_trial(cells[m.index["trial"]], m.path, row_line, "trial")
        key = (obj, behavior, trial)
        if key in first_line:
            raise DataFormatError(
                m.path,
                f"line {row_line}",
                f"duplicate (object, behavior, trial) {key}: also on line {first_line[key]}",
            )
        first_line[key] = row_line
        start, end = _row_bounds(m, row_line, cells)
        streams, files = reader.read_row(row_line, cells)
        out.append(_Row(obj, behavior, trial, start, end, streams, files))
    if not out:
        raise DataFormatError(m.path, None, "expected at least one row after the header")
    return out


def load_csv_wav(src: str | PathLike[str], *, allow_outside: bool = False) -> Dataset:
    """Load a user's own raw recordings: CSV time series and WAV audio listed in a manifest.

    Parameters
    ----------
    src : path
        The manifest CSV, or a directory holding ``manifest.csv``. Header:
        ``object,behavior,trial``, optionally ``start,end`` (seconds), then one column per
        modality whose cells are file paths relative to the manifest: ``.csv`` time series
        (see :func:`read_timeseries_csv`) or ``.wav`` audio (see :func:`read_wav`). An empty
        cell means that trial lacks the modality. An optional ``objects.csv`` beside the
        manifest gives categories and properties (see :func:`read_objects_csv`); without it
        each object's category is its name.
    allow_outside : bool
        Let the manifest name files outside its folder (an absolute path, or one with
        ``..`` that climbs out of it). Refused by default, so that a manifest read from
        elsewhere cannot make the import read other files of the machine.

    Returns
    -------
    Dataset
        One interaction per manifest row, id ``<object>/<behavior>/<trial>``, with a
        stream of shape (n_timepoints, n_channels) per modality. WAV audio is float32 in
        [-1, 1] with unit ``"1"``, channels ``audio`` (mono) or ``audio1``, ``audio2``...

    Raises
    ------
    DataFormatError
        For a missing or malformed manifest, a missing referenced file, an unknown file
        extension, a truncated WAV, one not PCM or float, or one of 0 Hz, a non-numeric CSV
        cell, time that does not increase (near-uniformly), a duplicate (object, behavior,
        trial), a trial outside 0..1e9, files of one modality that differ in kind, channels,
        units or sample rate, a directory or symbolic link loop where a file belongs, or a
        file outside the manifest's folder without ``allow_outside``.
    """
    manifest = _read_manifest(_manifest_path(Path(src)))
    base = manifest.path.parent
    objects = _read_objects(base)
    reader = _StreamReader(manifest, allow_outside)
    rows = _read_rows(manifest, objects, reader)
    reader.check_all_modalities_seen()
    rates = reader.rates()
    interactions = [
        Interaction(
            id=f"{r.obj}/{r.behavior}/{r.trial}",
            object=r.obj,
            behavior=r.behavior,
            trial=r.trial,
            signals={m: Signal(s.samples, rates[m], s.channels, s.units) for m, s in r.streams.items()},
            start=r.start,
            end=r.end,
            metadata={"files": r.files},
        )
        for r in rows
    ]
    modalities = {
        m: ModalitySpec(
            m,
            rate=rates[m],
            channels=ref.channels,
            units=ref.units,
            description=f"{ref.detail}, {rates[m]:g} Hz, from csv-wav",
        )
        for m, (_, ref, _) in reader.reference.items()
    }
    info = DatasetInfo(
        name=base.resolve().name or "csv-wav",
        description=f"Recordings imported from {manifest.path.name} (csv-wav format)",
        provenance=f"csv-wav import: {manifest.path.name}, {len(rows)} trials"
        + (f", objects from {OBJECTS_FILE}" if objects.listed else ""),
    )
    return Dataset.from_interactions(
        interactions,
        objects.objects,
        info=info,
        modalities=modalities,
        properties=objects.properties,
    )


def _check_against_reference(
    modality: str,
    kind: str,
    stream: _Stream,
    path: Path,
    reference: dict[str, tuple[str, _Stream, Path]],
) -> None:
    """Record the first file of a modality; check later ones agree with it."""
    if modality not in reference:
        reference[modality] = (kind, stream, path)
        return
    ref_kind, ref, ref_path = reference[modality]
    like = f"as in {ref_path.name}"
    if kind != ref_kind:
        raise DataFormatError(path, None, f"expected a {ref_kind} file for modality {modality!r} {like}, got {kind}")
    if len(stream.channels) != len(ref.channels):
        raise DataFormatError(
            path,
            None,
            f"expected {len(ref.channels)} channels for modality {modality!r} {like}, found {len(stream.channels)}",
        )
    if stream.channels != ref.channels or stream.units != ref.units:
        raise DataFormatError(
            path,
            "header",
            f"expected channels {_labels(ref)} for modality {modality!r} {like}, found {_labels(stream)}",
        )
    tolerance = 0.0 if kind == ".wav" else RATE_TOLERANCE
    if abs(stream.rate - ref.rate) > tolerance * ref.rate:
        raise DataFormatError(
            path,
            None,
            f"expected a sample rate of {ref.rate:g} Hz for modality {modality!r} {like}, found {stream.rate:g} Hz",
        )


def _labels(stream: _Stream) -> str:
    return ", ".join(f"{c}[{u}]" if u else c for c, u in zip(stream.channels, stream.units, strict=True))


__all__ = [
    "context_feature_names",
    "load_csv_wav",
    "load_features_csv",
    "read_objects_csv",
    "read_timeseries_csv",
    "read_wav",
]
