"""LeRobot datasets: a local directory of Parquet frames and ``meta/info.json``, read with pyarrow.

LeRobot (Hugging Face's robot-learning library) records an arm's episodes as a dataset that
describes itself: ``meta/info.json`` gives the ``codebase_version``, the ``fps`` and every
feature as ``{dtype, shape, names}``; the frames are Parquet rows, one per time step, with
the bookkeeping columns ``timestamp``, ``frame_index``, ``episode_index``, ``index`` and
``task_index``. Two layouts are read (``lerobot`` itself is never imported):

- ``v2.1`` (lerobot 0.1-0.3): one Parquet file per episode at ``info.json``'s ``data_path``
  (``data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet``), the episodes in
  ``meta/episodes.jsonl`` (``episode_index``, ``tasks``, ``length``), tasks in
  ``meta/tasks.jsonl``, per-episode statistics in ``meta/episodes_stats.jsonl``;
- ``v3.0`` (lerobot 0.4 on): many episodes per file
  (``data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet``), the episodes as Parquet
  tables under ``meta/episodes/`` whose ``data/chunk_index`` and ``data/file_index`` say
  which data file holds each, tasks in ``meta/tasks.parquet``.

Each episode becomes one :class:`~sensorimotor.data.records.Interaction`. LeRobot knows an
episode's *task* (a sentence such as ``"squeeze the red sponge"``), not the object and the
behaviour, so the user says how to get them (see :func:`load_lerobot`): a mapping CSV
(``episode_index,object,behavior[,trial]``), a field of the episode (``task`` or a column of
the episodes table), a regular expression over the task with named groups, or one behaviour
for every episode. Every float feature with a shape (joint positions
``observation.state``, efforts, currents, force/torque, ``action``) becomes a stream at the
dataset's ``fps``, modality key the feature's name, channels from its ``names``; image and
video features and non-float ones are skipped and listed in the dataset's description and
``info.extra["skipped_features"]``.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from sensorimotor.data.dataset import Dataset
from sensorimotor.data.importers._lerobot_meta import BOOKKEEPING_FEATURES as BOOKKEEPING_FEATURES
from sensorimotor.data.importers._lerobot_meta import (
    CODEBASE_VERSIONS,
    INFO_PATH,
    MAPPING_COLUMNS,
    TASK_FIELD,
    _check_episodes,
    _Episode,
    _Info,
    _info_error,
    _parquet_columns,
    _read_episodes_v21,
    _read_episodes_v30,
    _read_info,
    _read_parquet,
    _Stream,
    modality_key,
)
from sensorimotor.data.importers._lerobot_meta import DEFAULT_CHUNK_SIZE as DEFAULT_CHUNK_SIZE
from sensorimotor.data.importers._lerobot_meta import DEFAULT_DATA_PATHS as DEFAULT_DATA_PATHS
from sensorimotor.data.importers._lerobot_meta import EPISODES_DIR as EPISODES_DIR
from sensorimotor.data.importers._lerobot_meta import FLOAT_DTYPES as FLOAT_DTYPES
from sensorimotor.data.importers._lerobot_meta import LEGACY_EPISODES_PATH as LEGACY_EPISODES_PATH
from sensorimotor.data.importers._lerobot_meta import VIDEO_DTYPES as VIDEO_DTYPES
from sensorimotor.data.importers._text import (
    MAX_PERIOD_DEVIATION,
    iter_csv_rows,
    parse_int,
    parse_trial,
    require_file,
    shown,
)
from sensorimotor.data.importers.user_csv import read_objects_csv
from sensorimotor.data.records import DatasetInfo, Interaction, ModalitySpec, ObjectInfo, Signal, check_name
from sensorimotor.errors import DataFormatError, SensorimotorError


# -- the frames ----------------------------------------------------------------------------
def _data_file(root: Path, info: _Info, ep: _Episode) -> Path:
    """The data file of an episode, from ``info.json``'s ``data_path`` template."""
    if ep.data_file is None:
        keys = {"episode_chunk": ep.index // info.chunks_size, "episode_index": ep.index}
    else:
        keys = {"chunk_index": ep.data_file[0], "file_index": ep.data_file[1]}
    try:
        rel = info.data_path.format(**keys)
    except (KeyError, IndexError, ValueError):
        raise _info_error(
            info.path, "data_path", f"expected a template of the fields {', '.join(keys)}, got {info.data_path!r}"
        ) from None
    if Path(rel).is_absolute() or ".." in Path(rel).parts:
        raise _info_error(info.path, "data_path", f"expected paths inside the dataset, got {rel!r}")
    return root / rel


def _read_data_file(path: Path, info: _Info, ep: _Episode) -> pa.Table:
    """The columns of a data file the import needs, once its columns are checked against info.json."""
    require_file(path, f"expected the data file of episode {ep.index} ({info.data_path!r} of {INFO_PATH})")
    names = [c for c in _parquet_columns(path) if c != "__index_level_0__"]  # a pandas index
    missing = [c for c in info.columns if c not in names]
    extra = [c for c in names if c not in info.columns]
    if missing or extra:
        found = "; ".join(
            part
            for part in (
                f"missing {', '.join(missing)}" if missing else "",
                f"not in info.json: {', '.join(extra)}" if extra else "",
            )
            if part
        )
        raise DataFormatError(
            path, "columns", f"expected a column per feature of {INFO_PATH} (video features have none); {found}"
        )
    return _read_parquet(path, ["timestamp", "frame_index", "episode_index", *(s.feature for s in info.streams)])


def _is_list(t: pa.DataType) -> bool:
    return pa.types.is_list(t) or pa.types.is_large_list(t) or pa.types.is_fixed_size_list(t)


def _stream_values(rows: pa.Table, stream: _Stream, path: Path, ep: _Episode) -> np.ndarray:
    """A float feature's values in an episode's rows, shape (n_frames, prod(shape)), float64."""
    where = f"column {stream.feature!r}, episode {ep.index}"
    arr: pa.Array = rows.column(stream.feature).combine_chunks()
    dims = stream.shape
    level = 0
    while _is_list(arr.type):
        lengths = pc.list_value_length(arr).to_numpy(zero_copy_only=False)
        if arr.null_count or level >= len(dims) or (lengths != dims[level]).any():
            raise DataFormatError(path, where, f"expected values of shape {list(dims)} in each frame ({INFO_PATH})")
        arr = arr.flatten()
        level += 1
    # LeRobot stores a feature of shape (1,) as a plain value, not a list of one.
    if level != len(dims) and not (level == 0 and dims == (1,)):
        raise DataFormatError(path, where, f"expected values of shape {list(dims)} in each frame ({INFO_PATH})")
    if not pa.types.is_floating(arr.type):
        raise DataFormatError(path, where, f"expected {stream.dtype} values ({INFO_PATH}), got {arr.type}")
    if arr.null_count:
        raise DataFormatError(path, where, "expected a value in every frame, found nulls")
    values = np.asarray(arr.to_numpy(zero_copy_only=False), dtype=np.float64).reshape(rows.num_rows, -1)
    bad = np.argwhere(~np.isfinite(values))
    if bad.size:
        k, j = (int(x) for x in bad[0])
        raise DataFormatError(
            path,
            f"{where}, frame_index {k}",
            f"expected finite values, got {values[k, j]} in channel {stream.channels[j]!r}",
        )
    return values


def _check_timestamps(path: Path, info: _Info, ep: _Episode, timestamps: np.ndarray) -> None:
    period = 1.0 / info.fps
    d = np.diff(timestamps)
    where = f"column 'timestamp', episode {ep.index}"
    if not np.isfinite(timestamps).all():
        k = int(np.flatnonzero(~np.isfinite(timestamps))[0])
        raise DataFormatError(path, f"{where}, frame_index {k}", f"expected a finite timestamp, got {timestamps[k]}")
    if (d <= 0).any():
        k = int(np.flatnonzero(d <= 0)[0])
        raise DataFormatError(
            path,
            f"{where}, frame_index {k + 1}",
            f"expected increasing timestamps, got {timestamps[k]:.6g} s then {timestamps[k + 1]:.6g} s",
        )
    bad = np.flatnonzero(np.abs(d - period) > MAX_PERIOD_DEVIATION * period)
    if bad.size:
        k = int(bad[0])
        raise DataFormatError(
            path,
            f"{where}, frame_index {k + 1}",
            f"expected timestamps 1/fps = {period:.6g} s apart (+/- {MAX_PERIOD_DEVIATION:.0%}), "
            f"got {d[k]:.6g} s after frame_index {k}",
        )


def _episode_signals(rows: pa.Table, path: Path, info: _Info, ep: _Episode) -> dict[str, Signal]:
    """The streams of one episode from its rows of its data file (in file order)."""
    if rows.num_rows != ep.length:
        raise DataFormatError(
            path,
            f"episode {ep.index}",
            f"expected {ep.length} frames (its length at {ep.where} of {ep.source.name}), found {rows.num_rows}",
        )
    frame_index = rows.column("frame_index").to_numpy(zero_copy_only=False)
    wrong = np.flatnonzero(frame_index != np.arange(ep.length))
    if wrong.size:
        k = int(wrong[0])
        raise DataFormatError(
            path,
            f"episode {ep.index}, row {k} of its frames",
            f"expected frame_index 0..{ep.length - 1} in order, got {frame_index[k]} (frames missing or out of order)",
        )
    timestamps = np.asarray(rows.column("timestamp").to_numpy(zero_copy_only=False), dtype=np.float64)
    _check_timestamps(path, info, ep, timestamps)
    return {
        s.key: Signal(_stream_values(rows, s, path, ep), info.fps, s.channels, ("",) * len(s.channels))
        for s in info.streams
    }


def _read_signals(root: Path, info: _Info, episodes: Sequence[_Episode]) -> list[dict[str, Signal]]:
    """Every episode's streams, in episode order; each data file is read once."""
    by_file: dict[Path, list[_Episode]] = {}
    for ep in episodes:
        by_file.setdefault(_data_file(root, info, ep), []).append(ep)
    signals: dict[int, dict[str, Signal]] = {}
    for path, eps in by_file.items():
        table = _read_data_file(path, info, eps[0])
        # One stable sort groups each episode's rows in file order (a filter per episode
        # would scan a file of many episodes once for each).
        episode_index = np.asarray(table.column("episode_index").to_numpy(zero_copy_only=False))
        order = np.argsort(episode_index, kind="stable")
        sorted_index = episode_index[order]
        for ep in eps:
            lo, hi = np.searchsorted(sorted_index, [ep.index, ep.index + 1])
            rows = table.take(pa.array(order[lo:hi]))
            signals[ep.index] = _episode_signals(rows, path, info, ep)
        # Each episode has its own frames now; rows of any other episode are left.
        expected = sum(ep.length for ep in eps)
        if table.num_rows != expected:
            listed = ", ".join(str(ep.index) for ep in eps)
            raise DataFormatError(
                path,
                "column 'episode_index'",
                f"expected only frames of episodes {listed} (those the episode table places in this file), "
                f"found {table.num_rows - expected} rows of others",
            )
    return [signals[ep.index] for ep in episodes]


# -- objects, behaviours and trials --------------------------------------------------------
@dataclass(frozen=True)
class _MappingRow:
    line: int
    episode: int
    object: str | None
    behavior: str | None
    trial: int | None


@dataclass(frozen=True)
class _Mapping:
    path: Path
    columns: tuple[str, ...]
    rows: Mapping[int, _MappingRow]  # by episode index


def _mapping_cell(path: Path, line: int, cells: Sequence[str], col: Mapping[str, int], name: str) -> str | None:
    if name not in col:
        return None
    value = cells[col[name]].strip()
    if not value:
        raise DataFormatError(path, f"line {line}, column {name!r}", f"expected a {name}, found an empty cell")
    if name == "behavior":
        try:
            check_name("behavior", value)
        except DataFormatError as exc:
            raise DataFormatError(path, f"line {line}, column 'behavior'", exc.expected) from None
    return value


def _read_mapping(path: str | PathLike[str]) -> _Mapping:
    """Read a mapping CSV: ``episode_index`` and ``object`` and/or ``behavior``, optionally ``trial``."""
    path = require_file(Path(path), "expected this mapping CSV to exist (header episode_index,object,behavior)")
    rows_iter = iter_csv_rows(path)
    header_line, header = next(rows_iter, (1, []))
    names = [c.strip() for c in header]
    if "episode_index" not in names or not ({"object", "behavior"} & set(names)):
        raise DataFormatError(
            path,
            f"line {header_line}",
            f"expected a header episode_index,object,behavior[,trial] (object or behavior may come from an "
            f"option), got {names}",
        )
    col = {c: names.index(c) for c in MAPPING_COLUMNS if c in names}
    rows: dict[int, _MappingRow] = {}
    for line, cells in rows_iter:
        if len(cells) != len(names):
            raise DataFormatError(
                path, f"line {line}", f"expected {len(names)} cells like the header, got {len(cells)}"
            )
        episode = parse_int(cells[col["episode_index"]], path, line, "episode_index", minimum=0)
        if episode in rows:
            raise DataFormatError(
                path,
                f"line {line}",
                f"expected each episode once, episode {episode} is also on line {rows[episode].line}",
            )
        trial = parse_trial(cells[col["trial"]], path, line, "trial") if "trial" in col else None
        obj = _mapping_cell(path, line, cells, col, "object")
        behavior = _mapping_cell(path, line, cells, col, "behavior")
        rows[episode] = _MappingRow(line, episode, obj, behavior, trial)
    if not rows:
        raise DataFormatError(path, None, "expected at least one row after the header")
    return _Mapping(path, tuple(c for c in MAPPING_COLUMNS if c in col), rows)


def _check_mapping_covers(mapping: _Mapping, episodes: Sequence[_Episode]) -> None:
    n = len(episodes)
    for row in mapping.rows.values():
        if row.episode >= n:
            raise DataFormatError(
                mapping.path,
                f"line {row.line}, column 'episode_index'",
                f"expected an episode of the dataset (0..{n - 1}), got {row.episode}",
            )
    unmapped = next((ep for ep in episodes if ep.index not in mapping.rows), None)
    if unmapped is not None:
        raise DataFormatError(
            mapping.path, None, f"expected a row for every episode (0..{n - 1}), episode {unmapped.index} has none"
        )


def _episode_field(ep: _Episode, name: str, flag: str) -> str:
    """The value of an episode's field ``name``: its task, or a column of the episodes table."""
    if name == TASK_FIELD:
        if len(ep.tasks) != 1:
            raise DataFormatError(
                ep.source,
                f"{ep.where}, 'tasks'",
                f"expected one task per episode for {flag} task, got {list(ep.tasks)}",
            )
        return ep.tasks[0]
    if name not in ep.fields:
        raise DataFormatError(
            ep.source,
            ep.where,
            f"expected a column {name!r} ({flag}) holding a string or number; the columns are "
            f"{TASK_FIELD!r} (the task), {', '.join(repr(c) for c in ep.fields)}",
        )
    return str(ep.fields[name]).strip()


def _slug(text: str) -> str:
    """A behaviour key from free text: ``"pick up"`` -> ``pick_up``."""
    key = re.sub(r"[^A-Za-z0-9_.\-]+", "_", text.strip())
    return re.sub(r"^[^A-Za-z0-9]+", "", key).rstrip("_")


def _a(kind: str) -> str:
    """``"an object"``, ``"a behavior"``."""
    return f"an {kind}" if kind[0] in "aeiou" else f"a {kind}"


@dataclass(frozen=True)
class _Labeller:
    """Where the objects and behaviours come from (one source each, checked up front)."""

    mapping: _Mapping | None
    object_from: str | None
    behavior_from: str | None
    behavior: str | None
    pattern: re.Pattern[str] | None

    def sources(self, kind: str) -> list[str]:
        """The given sources of ``kind`` ("object" or "behavior"), as flags."""
        out = []
        if self.mapping is not None and kind in self.mapping.columns:
            out.append(f"--mapping column {kind!r}")
        if (self.object_from if kind == "object" else self.behavior_from) is not None:
            out.append(f"--{kind}-from")
        if self.pattern is not None and kind in self.pattern.groupindex:
            out.append(f"--task-pattern group {kind!r}")
        if kind == "behavior" and self.behavior is not None:
            out.append("--behavior")
        return out

    def check(self) -> None:
        for kind in ("object", "behavior"):
            given = self.sources(kind)
            if not given:
                more = ", --behavior NAME" if kind == "behavior" else ""
                raise SensorimotorError(
                    f"the lerobot importer needs each episode's {kind}: --mapping M.csv with {_a(kind)} column, "
                    f"--{kind}-from task|COLUMN, --task-pattern REGEX with a group (?P<{kind}>...){more} "
                    f"(docs/formats.md)"
                )
            if len(given) > 1:
                raise SensorimotorError(f"the lerobot importer got each episode's {kind} twice: {' and '.join(given)}")

    def _from_pattern(self, ep: _Episode, kind: str) -> str:
        assert self.pattern is not None
        task = _episode_field(ep, TASK_FIELD, "--task-pattern")
        match = self.pattern.fullmatch(task)
        if match is None or not (match.group(kind) or "").strip():
            raise DataFormatError(
                ep.source,
                f"{ep.where}, 'tasks'",
                f"expected a task matching --task-pattern {self.pattern.pattern!r} with {_a(kind)}, got {shown(task)}",
            )
        return match.group(kind).strip()

    def label(self, ep: _Episode, kind: str) -> str:
        """The object or behaviour of an episode."""
        source = self.sources(kind)[0]
        if source.startswith("--mapping"):
            assert self.mapping is not None
            value = getattr(self.mapping.rows[ep.index], kind)
            return str(value)
        if source == "--behavior":
            return str(self.behavior)
        if source.startswith("--task-pattern"):
            text = self._from_pattern(ep, kind)
        else:
            text = _episode_field(ep, str(self.object_from if kind == "object" else self.behavior_from), source)
        if kind == "object":
            if not text:
                raise DataFormatError(ep.source, ep.where, f"expected an object name from {source}, got an empty one")
            return text
        key = _slug(text)
        if not key:
            raise DataFormatError(ep.source, ep.where, f"expected a behaviour from {source}, got {shown(text)}")
        return key


def _compile_pattern(pattern: str | None) -> re.Pattern[str] | None:
    if pattern is None:
        return None
    try:
        compiled = re.compile(pattern)
    except re.error as exc:
        raise SensorimotorError(f"--task-pattern {pattern!r}: expected a regular expression ({exc})") from None
    if not {"object", "behavior"} & set(compiled.groupindex):
        raise SensorimotorError(
            f"--task-pattern {pattern!r}: expected a named group (?P<object>...) or (?P<behavior>...)"
        )
    return compiled


def _labels(labeller: _Labeller, episodes: Sequence[_Episode]) -> list[tuple[str, str, int]]:
    """(object, behaviour, trial) of every episode; trials count each (object, behaviour) from 1
    in episode order unless the mapping numbers them."""
    counts: dict[tuple[str, str], int] = {}
    seen: dict[tuple[str, str, int], int] = {}
    out = []
    mapped_trials = labeller.mapping is not None and "trial" in labeller.mapping.columns
    for ep in episodes:
        obj, behavior = labeller.label(ep, "object"), labeller.label(ep, "behavior")
        if mapped_trials:
            assert labeller.mapping is not None
            trial = labeller.mapping.rows[ep.index].trial
            assert trial is not None
        else:
            trial = counts[(obj, behavior)] = counts.get((obj, behavior), 0) + 1
        ident = (obj, behavior, trial)
        if ident in seen:
            assert labeller.mapping is not None  # counted trials are distinct
            raise DataFormatError(
                labeller.mapping.path,
                f"line {labeller.mapping.rows[ep.index].line}",
                f"expected a unique (object, behavior, trial), but {ident} is also that of episode {seen[ident]}",
            )
        seen[ident] = ep.index
        out.append(ident)
    return out


def _objects(
    objects: str | PathLike[str] | None, labels: Iterable[tuple[str, str, int]], episodes: Sequence[_Episode]
) -> tuple[list[ObjectInfo], dict[str, Any]]:
    """The objects (from objects.csv, or each its own category) and their property specs."""
    names = list(dict.fromkeys(obj for obj, _, _ in labels))
    if objects is None:
        return [ObjectInfo(name, name) for name in names], {}
    object_list, properties = read_objects_csv(Path(objects))
    known = {o.name for o in object_list}
    for ep, (obj, _, _) in zip(episodes, labels, strict=True):
        if obj not in known:
            raise DataFormatError(objects, None, f"expected a row for object {obj!r} (episode {ep.index}), found none")
    return object_list, properties


# -- the loader ----------------------------------------------------------------------------
def _describe(root: Path, info: _Info, n: int, labeller: _Labeller) -> DatasetInfo:
    skipped = "; ".join(f"{name} ({why})" for name, why in info.skipped.items())
    description = (
        f"{n} episodes of the LeRobot dataset {root.name} (codebase_version {info.version}, "
        f"robot_type {info.robot_type or 'unknown'}, fps {info.fps:g}); streams "
        f"{', '.join(s.key for s in info.streams)}" + (f"; not imported: {skipped}" if skipped else "")
    )
    how = [f"{flag}" for kind in ("object", "behavior") for flag in labeller.sources(kind)]
    return DatasetInfo(
        name=root.name or "lerobot",
        description=description,
        provenance=f"sensorimotor lerobot import of {root} ({', '.join(how)})"
        + (f" with mapping {labeller.mapping.path}" if labeller.mapping is not None else ""),
        extra={
            "codebase_version": info.version,
            "fps": info.fps,
            "robot_type": info.robot_type,
            "episodes": n,
            "skipped_features": dict(info.skipped),
        },
    )


def load_lerobot(
    src: str | PathLike[str],
    *,
    mapping: str | PathLike[str] | None = None,
    object_from: str | None = None,
    behavior_from: str | None = None,
    task_pattern: str | None = None,
    behavior: str | None = None,
    objects: str | PathLike[str] | None = None,
) -> Dataset:
    """Read a local LeRobot dataset (``codebase_version`` v2.1 or v3.0), one interaction per episode.

    Each episode's object and behaviour come from exactly one source each:

    - ``mapping``: a CSV ``episode_index,object,behavior[,trial]`` with a row for every
      episode (either of ``object``/``behavior`` may be left to an option instead);
    - ``object_from`` / ``behavior_from``: a field of the episode, ``"task"`` (its one task
      string) or a column of the episodes table (``meta/episodes.jsonl`` in v2.1,
      ``meta/episodes/`` in v3.0);
    - ``task_pattern``: a regular expression that the whole task string matches, with a
      named group ``object`` and/or ``behavior`` (``"(?P<behavior>\\w+) the (?P<object>.+)"``);
    - ``behavior``: one behaviour for every episode.

    A behaviour taken from free text becomes a key: runs of characters other than letters,
    digits, ``_``, ``.`` and ``-`` become ``_`` (``"pick up"`` -> ``pick_up``).

    Parameters
    ----------
    src : path-like
        The dataset directory (holding ``meta/info.json``).
    mapping, object_from, behavior_from, task_pattern, behavior
        See above.
    objects : path-like, optional
        ``objects.csv`` (``name,category`` and properties, docs/formats.md). Without it, each
        object is its own category.

    Returns
    -------
    Dataset
        One interaction per episode, in episode order, id ``object/behavior/trial``; trials
        number each (object, behaviour) from 1 in episode order unless the mapping gives
        them. Each float feature of ``info.json`` is a stream of shape
        (n_frames, prod(shape)) at ``fps``, modality key its name, channels its ``names``
        (``<feature>_<i>`` without), units ``""`` (LeRobot records none). Metadata: the
        episode's ``episode_index`` and ``tasks``. ``info.extra["skipped_features"]`` says
        which features were not imported and why (images, videos, non-float dtypes).

    Raises
    ------
    DataFormatError
        Naming the file and the field: no ``meta/info.json``, an unsupported
        ``codebase_version``, a feature's ``names`` that do not fit its shape, an episode
        index gap or repeat, a data file whose columns, types or shapes do not match
        ``info.json``, an episode whose frames are missing, timestamps that do not increase
        by 1/fps, NaN or inf, an episode the mapping does not cover or a mapping row naming
        no episode, a task that does not match ``task_pattern``, a duplicate
        (object, behaviour, trial), an object missing from ``objects``.
    SensorimotorError
        When an object or a behaviour has no source, or two.
    """
    root = Path(src)
    pattern = _compile_pattern(task_pattern)
    labeller = _Labeller(
        mapping=None if mapping is None else _read_mapping(mapping),
        object_from=object_from,
        behavior_from=behavior_from,
        behavior=behavior,
        pattern=pattern,
    )
    labeller.check()
    if behavior is not None:
        check_name("behavior", behavior)
    info = _read_info(root)
    raw = _read_episodes_v21(root) if info.version == "v2.1" else _read_episodes_v30(root)
    episodes = _check_episodes(root, info, raw)
    if labeller.mapping is not None:
        _check_mapping_covers(labeller.mapping, episodes)
    labels = _labels(labeller, episodes)
    object_list, properties = _objects(objects, labels, episodes)
    signals = _read_signals(root, info, episodes)
    interactions = [
        Interaction(
            id=f"{obj}/{beh}/{trial}",
            object=obj,
            behavior=beh,
            trial=trial,
            signals=sig,
            metadata={"episode_index": ep.index, "tasks": list(ep.tasks)},
        )
        for ep, (obj, beh, trial), sig in zip(episodes, labels, signals, strict=True)
    ]
    modalities = {
        s.key: ModalitySpec(
            s.key,
            rate=info.fps,
            channels=s.channels,
            units=("",) * len(s.channels),
            description=f"LeRobot feature {s.feature!r} ({s.dtype}, shape {list(s.shape)})",
        )
        for s in info.streams
    }
    return Dataset.from_interactions(
        interactions,
        object_list,
        info=_describe(root, info, len(episodes), labeller),
        modalities=modalities,
        properties=properties,
    )


__all__ = [
    "CODEBASE_VERSIONS",
    "load_lerobot",
    "modality_key",
]
