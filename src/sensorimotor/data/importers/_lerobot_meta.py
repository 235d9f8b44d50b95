"""A LeRobot dataset's metadata: ``meta/info.json`` and the episode tables of v2.1 and v3.0.

Part of the LeRobot importer (:mod:`sensorimotor.data.importers.lerobot`, which re-exports the
public names): what the dataset says of itself, read and checked before any frame is.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from sensorimotor.data.importers._text import read_text, require_file
from sensorimotor.errors import DataFormatError, one_line

#: The format versions read (``info.json``'s ``codebase_version``).
CODEBASE_VERSIONS: tuple[str, ...] = ("v2.1", "v3.0")
INFO_PATH = "meta/info.json"
#: v2.1's episode table, one JSON object a line.
LEGACY_EPISODES_PATH = "meta/episodes.jsonl"
#: v3.0's episode tables: ``chunk-XXX/file-XXX.parquet`` under this folder.
EPISODES_DIR = "meta/episodes"
#: The data file templates LeRobot writes when ``info.json`` names none.
DEFAULT_DATA_PATHS: Mapping[str, str] = {
    "v2.1": "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet",
    "v3.0": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
}
#: LeRobot's episodes per chunk folder when ``info.json`` gives no ``chunks_size``.
DEFAULT_CHUNK_SIZE = 1000
#: The per-frame columns every LeRobot dataset has; they are read, not imported as streams.
BOOKKEEPING_FEATURES: tuple[str, ...] = ("timestamp", "frame_index", "episode_index", "index", "task_index")
#: Feature dtypes imported as streams.
FLOAT_DTYPES: tuple[str, ...] = ("float16", "float32", "float64")
#: Feature dtypes that have no Parquet column (the frames are in video files).
VIDEO_DTYPES: tuple[str, ...] = ("video",)
#: The episode field that is its task string.
TASK_FIELD = "task"
#: The columns of the mapping CSV.
MAPPING_COLUMNS: tuple[str, ...] = ("episode_index", "object", "behavior", "trial")


# -- meta/info.json ------------------------------------------------------------------------
@dataclass(frozen=True)
class _Stream:
    """A float feature imported as a stream."""

    feature: str  # the name in info.json (the Parquet column)
    key: str  # the modality key
    shape: tuple[int, ...]
    dtype: str
    channels: tuple[str, ...]


@dataclass(frozen=True)
class _Info:
    """What the importer needs of ``meta/info.json``."""

    path: Path
    version: str
    fps: float
    robot_type: str | None
    total_episodes: int
    total_frames: int | None
    chunks_size: int
    data_path: str
    columns: tuple[str, ...]  # the features with a Parquet column, in info.json order
    streams: tuple[_Stream, ...]
    skipped: Mapping[str, str]  # feature -> why it is not imported


def _info_error(info: Path, key: str, expected: str) -> DataFormatError:
    return DataFormatError(info, f"key {key!r}", expected)


def _number(info: Path, raw: Mapping[str, Any], key: str, *, integer: bool, minimum: int) -> Any:
    """``raw[key]``, checked: an integer >= ``minimum``, or (``integer=False``) a positive number."""
    value: Any = raw.get(key)  # JSON: any type, checked below
    ok_type = isinstance(value, int) if integer else isinstance(value, int | float)
    ok = not isinstance(value, bool) and ok_type and math.isfinite(value)
    if integer and not (ok and value >= minimum):
        raise _info_error(info, key, f"expected an integer >= {minimum}, got {value!r}")
    if not integer and not (ok and value > 0):
        raise _info_error(info, key, f"expected a positive number, got {value!r}")
    return value


def _channel_names(info: Path, feature: str, names: Any, size: int) -> tuple[str, ...]:
    """Channel names of a feature of ``size`` values from its ``names`` entry.

    LeRobot writes a list (``["shoulder", "elbow"]``), a dict of lists
    (``{"motors": ["shoulder", "elbow"]}``: their concatenation, in order) or ``null``
    (then ``<feature>_<i>``).
    """
    where = f"features[{feature!r}].names"
    if names is None:
        return tuple(f"{feature}_{i}" for i in range(size))
    if isinstance(names, Mapping):
        lists = list(names.values())
        if not all(isinstance(v, list) for v in lists):
            raise DataFormatError(info, where, "expected a list of names, a dict of lists of names, or null")
        flat = [n for v in lists for n in v]
    elif isinstance(names, list):
        flat = list(names)
    else:
        raise DataFormatError(
            info, where, f"expected a list of names, a dict of lists of names, or null, got {names!r}"
        )
    if not all(isinstance(n, str) and n.strip() for n in flat):
        raise DataFormatError(info, where, f"expected non-empty strings, got {flat!r}")
    if len(flat) != size:
        raise DataFormatError(info, where, f"expected {size} names (the feature's shape), got {len(flat)}")
    if len(set(flat)) != len(flat):
        twice = next(n for n in flat if flat.count(n) > 1)
        raise DataFormatError(info, where, f"expected distinct names, {twice!r} is there twice")
    return tuple(n.strip() for n in flat)


def modality_key(feature: str) -> str:
    """The modality key of a feature: its name, with characters outside ``[A-Za-z0-9_.-]`` as ``_``."""
    key = re.sub(r"[^A-Za-z0-9_.\-]", "_", feature.strip())
    return re.sub(r"^[^A-Za-z0-9]+", "", key)


def _feature(info: Path, name: str, spec: Any) -> tuple[str, tuple[int, ...]]:
    """A feature's dtype and shape, checked."""
    if not isinstance(spec, Mapping) or not isinstance(spec.get("dtype"), str):
        raise DataFormatError(info, f"features[{name!r}]", "expected an object with a 'dtype' string")
    shape = spec.get("shape")
    if (
        not isinstance(shape, list)
        or not shape
        or not all(isinstance(d, int) and not isinstance(d, bool) and d >= 1 for d in shape)
    ):
        raise DataFormatError(info, f"features[{name!r}].shape", f"expected a list of positive integers, got {shape!r}")
    return spec["dtype"], tuple(shape)


def _read_features(info: Path, features: Any) -> tuple[tuple[str, ...], tuple[_Stream, ...], dict[str, str]]:
    """The Parquet columns, the streams and the skipped features of ``features``."""
    if not isinstance(features, Mapping) or not features:
        raise _info_error(info, "features", "expected an object of features")
    missing = [f for f in ("timestamp", "frame_index", "episode_index") if f not in features]
    if missing:
        raise _info_error(info, "features", f"expected the features {', '.join(missing)} of every LeRobot dataset")
    columns: list[str] = []
    streams: list[_Stream] = []
    skipped: dict[str, str] = {}
    keys: dict[str, str] = {}
    for name, spec in features.items():
        dtype, shape = _feature(info, name, spec)
        if dtype not in VIDEO_DTYPES:
            columns.append(name)
        if name in BOOKKEEPING_FEATURES:
            continue
        if dtype in ("video", "image"):
            skipped[name] = f"{dtype} frames are not imported"
            continue
        if dtype not in FLOAT_DTYPES:
            skipped[name] = f"dtype {dtype} is not a float"
            continue
        key = modality_key(name)
        if not key:
            raise DataFormatError(info, f"features[{name!r}]", "expected a feature name with a letter or digit")
        if key in keys:
            raise DataFormatError(
                info, f"features[{name!r}]", f"expected distinct modality keys, {key!r} is also that of {keys[key]!r}"
            )
        keys[key] = name
        size = math.prod(shape)
        streams.append(_Stream(name, key, shape, dtype, _channel_names(info, name, spec.get("names"), size)))
    if not streams:
        raise _info_error(info, "features", f"expected a float feature to import as a stream, found none ({skipped})")
    return tuple(columns), tuple(streams), skipped


def _read_info(root: str | PathLike[str]) -> _Info:
    """Read and check ``meta/info.json`` of the dataset at ``root``."""
    root = Path(root)
    path = require_file(
        root / INFO_PATH,
        f"expected this file, the metadata of a LeRobot dataset (is {root} a LeRobot dataset directory?)",
    )
    try:
        raw = json.loads(read_text(path))
    except json.JSONDecodeError as exc:
        raise DataFormatError(path, f"line {exc.lineno}", f"expected JSON ({exc.msg})") from None
    if not isinstance(raw, Mapping):
        raise DataFormatError(path, None, "expected a JSON object")
    version = raw.get("codebase_version")
    if version not in CODEBASE_VERSIONS:
        raise _info_error(path, "codebase_version", f"expected one of {', '.join(CODEBASE_VERSIONS)}, got {version!r}")
    data_path = raw.get("data_path", DEFAULT_DATA_PATHS[version])
    if not isinstance(data_path, str) or not data_path.endswith(".parquet"):
        raise _info_error(path, "data_path", f"expected a template of .parquet paths, got {data_path!r}")
    total_frames = raw.get("total_frames")
    columns, streams, skipped = _read_features(path, raw.get("features"))
    return _Info(
        path=path,
        version=version,
        fps=float(_number(path, raw, "fps", integer=False, minimum=0)),
        robot_type=raw.get("robot_type") if isinstance(raw.get("robot_type"), str) else None,
        total_episodes=int(_number(path, raw, "total_episodes", integer=True, minimum=1)),
        total_frames=None if total_frames is None else int(_number(path, raw, "total_frames", integer=True, minimum=0)),
        chunks_size=int(
            _number(path, {"chunks_size": DEFAULT_CHUNK_SIZE, **raw}, "chunks_size", integer=True, minimum=1)
        ),
        data_path=data_path,
        columns=columns,
        streams=streams,
        skipped=skipped,
    )


# -- the episode tables --------------------------------------------------------------------
@dataclass(frozen=True)
class _Episode:
    """One episode as its table gives it."""

    index: int
    length: int
    tasks: tuple[str, ...]
    fields: Mapping[str, Any]  # every scalar column of its row (for --object-from COLUMN)
    source: Path  # the episodes file
    where: str  # its line or row there
    data_file: tuple[int, int] | None = None  # v3.0: (data/chunk_index, data/file_index)


def _episode_int(source: Path, where: str, row: Mapping[str, Any], key: str, minimum: int) -> int:
    value = row.get(key)
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise DataFormatError(source, f"{where}, {key!r}", f"expected an integer >= {minimum}, got {value!r}")
    return value


def _episode_of(source: Path, where: str, row: Any, *, v30: bool) -> _Episode:
    """An episode from one row of its table (a JSON line or a Parquet row)."""
    if not isinstance(row, Mapping):
        raise DataFormatError(source, where, "expected an object with episode_index, tasks and length")
    tasks = row.get("tasks")
    if not isinstance(tasks, list) or not all(isinstance(t, str) for t in tasks):
        raise DataFormatError(source, f"{where}, 'tasks'", f"expected a list of task strings, got {tasks!r}")
    data_file = None
    if v30:
        data_file = tuple(_episode_int(source, where, row, k, 0) for k in ("data/chunk_index", "data/file_index"))
    fields = {k: v for k, v in row.items() if isinstance(v, str | int | float) and not isinstance(v, bool)}
    return _Episode(
        index=_episode_int(source, where, row, "episode_index", 0),
        length=_episode_int(source, where, row, "length", 1),
        tasks=tuple(tasks),
        fields=fields,
        source=source,
        where=where,
        data_file=data_file,  # type: ignore[arg-type]
    )


def _read_episodes_v21(root: Path) -> list[_Episode]:
    path = require_file(root / LEGACY_EPISODES_PATH, f"expected {LEGACY_EPISODES_PATH}, the episodes of a v2.1 dataset")
    episodes = []
    for line, text in enumerate(read_text(path).splitlines(), start=1):
        if not text.strip():
            continue
        try:
            row = json.loads(text)
        except json.JSONDecodeError as exc:
            raise DataFormatError(path, f"line {line}", f"expected a JSON object ({exc.msg})") from None
        episodes.append(_episode_of(path, f"line {line}", row, v30=False))
    return episodes


def _read_parquet(path: Path, columns: Sequence[str] | None = None) -> pa.Table:
    try:
        return pq.read_table(path, columns=None if columns is None else list(columns))
    except (pa.ArrowException, OSError) as exc:
        raise DataFormatError(path, None, f"expected a readable Parquet file ({one_line(exc)})") from None


def _parquet_columns(path: Path) -> list[str]:
    try:
        return list(pq.read_schema(path).names)
    except (pa.ArrowException, OSError) as exc:
        raise DataFormatError(path, None, f"expected a readable Parquet file ({one_line(exc)})") from None


def _read_episodes_v30(root: Path) -> list[_Episode]:
    folder = root / EPISODES_DIR
    files = sorted(folder.glob("chunk-*/file-*.parquet"))
    if not files:
        raise DataFormatError(folder, None, "expected the episode tables chunk-XXX/file-XXX.parquet of a v3.0 dataset")
    episodes = []
    for path in files:
        # The stats/ columns (several per feature) are not needed; they are most of the file.
        names = [c for c in _parquet_columns(require_file(path)) if not c.startswith("stats/")]
        for k, row in enumerate(_read_parquet(path, names).to_pylist()):
            episodes.append(_episode_of(path, f"row {k}", row, v30=True))
    return episodes


def _check_episodes(root: Path, info: _Info, episodes: list[_Episode]) -> list[_Episode]:
    """The episodes in index order, checked to be 0..total_episodes-1 without gaps or repeats."""
    where = root / (LEGACY_EPISODES_PATH if info.version == "v2.1" else EPISODES_DIR)
    by_index: dict[int, _Episode] = {}
    for ep in episodes:
        if ep.index in by_index:
            first = by_index[ep.index]
            raise DataFormatError(
                ep.source,
                ep.where,
                f"expected each episode once, episode {ep.index} is also at {first.where} of {first.source}",
            )
        by_index[ep.index] = ep
    n = info.total_episodes
    gap = next((i for i in range(n) if i not in by_index), None)
    if gap is not None:
        raise DataFormatError(
            where, None, f"expected episodes 0..{n - 1} (total_episodes of {INFO_PATH}), episode {gap} is missing"
        )
    if len(by_index) != n:
        extra = min(i for i in by_index if i >= n)
        raise DataFormatError(
            where, None, f"expected episodes 0..{n - 1} (total_episodes of {INFO_PATH}), found episode {extra}"
        )
    ordered = [by_index[i] for i in range(n)]
    frames = sum(ep.length for ep in ordered)
    if info.total_frames is not None and frames != info.total_frames:
        raise _info_error(
            info.path, "total_frames", f"expected the sum of the episodes' lengths, {frames}, got {info.total_frames}"
        )
    return ordered

