"""The on-disk dataset store.

A dataset is a directory::

    DATASET/
      schema.json                          format version, info, behaviours, modalities,
                                           properties, the current manifests and their sums
      objects-<generation>.parquet         one row per object: name, category, properties
      interactions-<generation>.parquet    one row per interaction, with every array's
                                           dtype, shape, location and SHA-256
      signals.zarr/<key>/<modality>        one chunked Zarr array (n_timepoints, n_channels)
                                           per interaction and modality
      features/<behavior>/<modality>/part-<token>.parquet
                                           feature vectors (id, values) of one context

``schema.json`` is the commit point. Every write goes to new files (temporary name,
then rename) and the last step replaces ``schema.json`` atomically, so a reader sees
either the old dataset or the new one, never a half-written one. A directory without
``schema.json`` (an interrupted first write) is not a dataset. Appending writes the new
interactions' arrays and a new generation of manifests; nothing already stored is
rewritten. Arrays left by an interrupted append are not in any manifest: readers ignore
them, ``validate`` reports them and the next writer removes them.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import asdict
from functools import lru_cache
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import zarr

from sensorimotor.data.checksums import array_sha256, file_sha256
from sensorimotor.data.dataset import Dataset, InteractionRecord
from sensorimotor.data.records import (
    FORMAT_VERSION,
    DatasetInfo,
    Interaction,
    ModalitySpec,
    ObjectInfo,
    PropertySpec,
    Quantity,
    Signal,
)
from sensorimotor.data.validation import SchemaBuilder
from sensorimotor.errors import DataFormatError, DatasetNotFoundError, SensorimotorError

SCHEMA_FILE = "schema.json"
SIGNALS_DIR = "signals.zarr"
FEATURES_DIR = "features"
TMP_DIR = ".tmp"
LOCK_FILE = ".lock"
FORMAT_NAME = "sensorimotor-dataset"
OBJECTS_TEMPLATE = "objects-{generation:06d}.parquet"
INTERACTIONS_TEMPLATE = "interactions-{generation:06d}.parquet"
FEATURE_PART_TEMPLATE = FEATURES_DIR + "/{behavior}/{modality}/part-{token}.parquet"

#: Signals are chunked along time in blocks of this many samples: one interaction reads
#: without touching another, and a long stream can be read in part.
SIGNAL_CHUNK = 1 << 16

_ARRAY_STRUCT = pa.struct(
    [
        ("modality", pa.string()),
        ("kind", pa.string()),
        ("dtype", pa.string()),
        ("shape", pa.list_(pa.int64())),
        ("path", pa.string()),
        ("sha256", pa.string()),
        ("nan_count", pa.int64()),
    ]
)
INTERACTIONS_SCHEMA = pa.schema(
    [
        ("id", pa.string()),
        ("key", pa.string()),
        ("object", pa.string()),
        ("behavior", pa.string()),
        ("trial", pa.int64()),
        ("start", pa.float64()),
        ("end", pa.float64()),
        ("metadata", pa.string()),
        ("arrays", pa.list_(_ARRAY_STRUCT)),
    ]
)


# -- small file helpers -------------------------------------------------------------
def _tmp_sibling(path: Path, tag: str) -> Path:
    return path.with_name(f".{path.name}.{tag}-{secrets.token_hex(4)}")


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _tmp_sibling(path, "tmp")
    try:
        with tmp.open("wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def _atomic_write_table(path: Path, table: pa.Table) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _tmp_sibling(path, "tmp")
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def _json_dumps(obj: Any) -> str:
    return json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n"


# -- schema -------------------------------------------------------------------------
def _schema_json(
    *,
    info: DatasetInfo,
    generation: int,
    behaviors: Iterable[str],
    modalities: Mapping[str, ModalitySpec],
    properties: Mapping[str, PropertySpec],
    files: Mapping[str, str],
    counts: Mapping[str, int],
) -> dict[str, Any]:
    return {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "generation": generation,
        "info": {**asdict(info), "extra": dict(info.extra)},
        "behaviors": list(behaviors),
        "modalities": [m.to_json() for m in modalities.values()],
        "properties": [asdict(p) for p in properties.values()],
        "files": dict(files),
        "counts": dict(counts),
    }


def read_schema(path: str | PathLike[str]) -> dict[str, Any]:
    """The parsed ``schema.json`` of the dataset at ``path``, checked for its required keys."""
    root = Path(path)
    f = root / SCHEMA_FILE
    if not root.exists():
        raise DatasetNotFoundError(f"{root}: no such dataset directory")
    if not f.is_file():
        raise DatasetNotFoundError(
            f"{root}: not a sensorimotor dataset (no {SCHEMA_FILE}; an interrupted write leaves none)"
        )
    try:
        schema = json.loads(f.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataFormatError(f, None, f"expected valid JSON ({exc})") from None
    if not isinstance(schema, dict):
        raise DataFormatError(f, None, "expected a JSON object")
    if schema.get("format") != FORMAT_NAME:
        raise DataFormatError(f, "key 'format'", f"expected {FORMAT_NAME!r}, got {schema.get('format')!r}")
    version = schema.get("format_version")
    if version != FORMAT_VERSION:
        raise DataFormatError(
            f, "key 'format_version'", f"expected {FORMAT_VERSION} (this version of sensorimotor), got {version!r}"
        )
    for key, kind in (
        ("generation", int),
        ("info", dict),
        ("behaviors", list),
        ("modalities", list),
        ("properties", list),
        ("files", dict),
        ("counts", dict),
    ):
        if not isinstance(schema.get(key), kind):
            raise DataFormatError(f, f"key {key!r}", f"expected a {kind.__name__}")
    for key in ("objects", "interactions", "objects_sha256", "interactions_sha256"):
        if not isinstance(schema["files"].get(key), str):
            raise DataFormatError(f, f"key 'files.{key}'", "expected a string")
    return schema


def specs_from_schema(
    schema: Mapping[str, Any], f: Path
) -> tuple[DatasetInfo, dict[str, ModalitySpec], dict[str, PropertySpec]]:
    try:
        info_obj = dict(schema["info"])
        info = DatasetInfo(
            name=str(info_obj.get("name", "")),
            description=str(info_obj.get("description", "")),
            provenance=str(info_obj.get("provenance", "")),
            license=str(info_obj.get("license", "")),
            citation=str(info_obj.get("citation", "")),
            extra=dict(info_obj.get("extra") or {}),
        )
        modalities = {m["name"]: ModalitySpec.from_json(m) for m in schema["modalities"]}
        properties = {
            p["name"]: PropertySpec(p["name"], p["type"], p.get("unit"), p.get("description", ""))
            for p in schema["properties"]
        }
    except (KeyError, TypeError, ValueError) as exc:
        raise DataFormatError(f, "key 'modalities' or 'properties'", f"expected well-formed specs ({exc})") from None
    return info, modalities, properties


# -- manifests ----------------------------------------------------------------------
def _objects_table(objects: Iterable[ObjectInfo], properties: Mapping[str, PropertySpec]) -> pa.Table:
    objs = list(objects)
    cols: dict[str, pa.Array] = {
        "name": pa.array([o.name for o in objs], pa.string()),
        "category": pa.array([o.category for o in objs], pa.string()),
    }
    for name, spec in properties.items():
        values = [o.properties.get(name) for o in objs]
        if spec.type == "number":
            cols[name] = pa.array([None if v is None else v.value for v in values], pa.float64())  # type: ignore[union-attr]
        elif spec.type == "string":
            cols[name] = pa.array(values, pa.string())
        else:
            cols[name] = pa.array([None if v is None else list(v) for v in values], pa.list_(pa.string()))
    return pa.table(cols)


def _objects_from_table(table: pa.Table, properties: Mapping[str, PropertySpec], f: Path) -> dict[str, ObjectInfo]:
    for col in ("name", "category", *properties):
        if col not in table.column_names:
            raise DataFormatError(f, f"column {col!r}", "expected this column in the objects manifest")
    data = table.to_pydict()
    out: dict[str, ObjectInfo] = {}
    for i, name in enumerate(data["name"]):
        props: dict[str, Any] = {}
        for p, spec in properties.items():
            v = data[p][i]
            if v is None:
                continue
            props[p] = Quantity(v, spec.unit or "") if spec.type == "number" else v
        if name in out:
            raise DataFormatError(f, f"row {i}, column 'name'", f"expected unique object names, {name!r} repeats")
        out[name] = ObjectInfo(name, data["category"][i], props)
    return out


def _records_from_table(table: pa.Table, f: Path) -> tuple[list[InteractionRecord], dict[str, list[dict[str, Any]]]]:
    missing = [c for c in INTERACTIONS_SCHEMA.names if c not in table.column_names]
    if missing:
        raise DataFormatError(f, f"column {missing[0]!r}", "expected this column in the interactions manifest")
    data = table.to_pydict()
    records: list[InteractionRecord] = []
    arrays: dict[str, list[dict[str, Any]]] = {}
    for i, iid in enumerate(data["id"]):
        entries = data["arrays"][i] or []
        try:
            meta = json.loads(data["metadata"][i] or "{}")
        except json.JSONDecodeError:
            raise DataFormatError(f, f"row {i}, column 'metadata'", "expected a JSON object") from None
        records.append(
            InteractionRecord(
                id=iid,
                object=data["object"][i],
                behavior=data["behavior"][i],
                trial=int(data["trial"][i]),
                signal_modalities=tuple(sorted(e["modality"] for e in entries if e["kind"] == "signal")),
                feature_modalities=tuple(sorted(e["modality"] for e in entries if e["kind"] == "features")),
                start=data["start"][i],
                end=data["end"][i],
                metadata=meta,
            )
        )
        arrays[iid] = [{**e, "key": data["key"][i]} for e in entries]
    return records, arrays


def _read_manifest(root: Path, name: str, expected_sha: str) -> pa.Table:
    f = root / name
    if not f.is_file():
        raise DataFormatError(f, None, "expected this manifest file (named in schema.json)")
    actual = file_sha256(f)
    if actual != expected_sha:
        raise DataFormatError(f, None, f"expected SHA-256 {expected_sha} (from schema.json), got {actual}")
    try:
        return pq.read_table(f)
    except (pa.ArrowException, OSError) as exc:
        raise DataFormatError(f, None, f"expected a readable Parquet file ({exc})") from None


# -- reading ------------------------------------------------------------------------
class StoreSource:
    """Reads a stored dataset's arrays lazily: one signal or one context at a time."""

    def __init__(
        self, root: Path, modalities: Mapping[str, ModalitySpec], arrays: Mapping[str, list[dict[str, Any]]]
    ) -> None:
        self._root = root
        self._modalities = modalities
        self._arrays = arrays
        self._feature_parts: dict[tuple[str, str], set[str]] = {}
        for entries in arrays.values():
            for e in entries:
                if e["kind"] == "features":
                    behavior = e["path"].split("/")[1]
                    self._feature_parts.setdefault((behavior, e["modality"]), set()).add(e["path"])
        self.load_features = lru_cache(maxsize=64)(self._load_features)  # type: ignore[method-assign]

    def _entry(self, interaction_id: str, modality: str, kind: str) -> dict[str, Any]:
        for e in self._arrays.get(interaction_id, ()):
            if e["modality"] == modality and e["kind"] == kind:
                return e
        raise SensorimotorError(f"interaction {interaction_id!r} has no {kind} for modality {modality!r}")

    def array_stats(self, interaction_id: str, modality: str, kind: str) -> tuple[str, int]:
        e = self._entry(interaction_id, modality, kind)
        return e["sha256"], int(e.get("nan_count") or 0)

    def load_signal(self, interaction_id: str, modality: str) -> Signal:
        e = self._entry(interaction_id, modality, "signal")
        path = self._root / e["path"]
        try:
            arr = zarr.open_array(str(path), mode="r")[...]
        except (FileNotFoundError, KeyError, ValueError, OSError) as exc:
            raise DataFormatError(path, None, f"expected a readable Zarr array ({exc})") from None
        spec = self._modalities[modality]
        return Signal(arr, spec.rate or 1.0, spec.channels or (), spec.units or ())

    def _load_features(self, behavior: str, modality: str) -> Mapping[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        dim = self._modalities[modality].dimension or 0
        for rel in sorted(self._feature_parts.get((behavior, modality), ())):
            path = self._root / rel
            ids, X = read_feature_part(path, dim)
            for i, iid in enumerate(ids):
                out[iid] = X[i]
        return out


def read_feature_part(path: Path, dimension: int) -> tuple[list[str], np.ndarray]:
    """Read one feature part file: its ids and the ``(n, dimension)`` matrix."""
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        raise DataFormatError(path, None, f"expected a readable Parquet file ({exc})") from None
    if table.column_names[:2] != ["id", "values"]:
        raise DataFormatError(path, None, f"expected columns ['id', 'values'], got {table.column_names}")
    values = table.column("values").combine_chunks()
    flat = values.flatten().to_numpy(zero_copy_only=False).astype(np.float64, copy=False)
    n = table.num_rows
    if flat.size != n * dimension:
        raise DataFormatError(path, "column 'values'", f"expected {n} vectors of {dimension} values")
    X = flat.reshape(n, dimension)
    X.flags.writeable = False
    return table.column("id").to_pylist(), X


def open_dataset(path: str | PathLike[str]) -> Dataset:
    """Open a stored dataset. Arrays are read on demand.

    Raises
    ------
    DatasetNotFoundError
        If ``path`` is not a dataset directory.
    DataFormatError
        If its schema or manifests are malformed (use :func:`validate_dataset` for a full
        check of every array).
    """
    root = Path(path)
    schema = read_schema(root)
    info, modalities, properties = specs_from_schema(schema, root / SCHEMA_FILE)
    files = schema["files"]
    objects = _objects_from_table(
        _read_manifest(root, files["objects"], files["objects_sha256"]), properties, root / files["objects"]
    )
    records, arrays = _records_from_table(
        _read_manifest(root, files["interactions"], files["interactions_sha256"]), root / files["interactions"]
    )
    return Dataset(
        info=info,
        objects=objects,
        records=records,
        modalities=modalities,
        properties=properties,
        source=StoreSource(root, modalities, arrays),
        behaviors=schema["behaviors"],
    )


# -- writing ------------------------------------------------------------------------
def create_dataset(
    path: str | PathLike[str],
    *,
    info: DatasetInfo,
    modalities: Mapping[str, ModalitySpec] | None = None,
    properties: Mapping[str, PropertySpec] | None = None,
    behaviors: Iterable[str] = (),
    overwrite: bool = False,
) -> Path:
    """Create an empty dataset at ``path`` (atomically) and return its path."""
    root = Path(path)
    if root.exists() and not overwrite:
        raise SensorimotorError(f"{root}: already exists (pass overwrite to replace it)")
    tmp = _tmp_sibling(root, "new")
    try:
        tmp.mkdir(parents=True)
        _commit(
            tmp,
            info=info,
            generation=0,
            behaviors=list(behaviors),
            modalities=dict(modalities or {}),
            properties=dict(properties or {}),
            objects=[],
            rows=[],
        )
        _replace_dir(tmp, root)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return root


def _replace_dir(new: Path, dest: Path) -> None:
    if dest.exists():
        old = _tmp_sibling(dest, "old")
        os.replace(dest, old)
        os.replace(new, dest)
        shutil.rmtree(old, ignore_errors=True)
    else:
        dest.parent.mkdir(parents=True, exist_ok=True)
        os.replace(new, dest)


def _commit(
    root: Path,
    *,
    info: DatasetInfo,
    generation: int,
    behaviors: list[str],
    modalities: Mapping[str, ModalitySpec],
    properties: Mapping[str, PropertySpec],
    objects: list[ObjectInfo],
    rows: list[dict[str, Any]],
) -> None:
    obj_name = OBJECTS_TEMPLATE.format(generation=generation)
    int_name = INTERACTIONS_TEMPLATE.format(generation=generation)
    _atomic_write_table(root / obj_name, _objects_table(objects, properties))
    _atomic_write_table(root / int_name, pa.Table.from_pylist(rows, schema=INTERACTIONS_SCHEMA))
    schema = _schema_json(
        info=info,
        generation=generation,
        behaviors=behaviors,
        modalities=modalities,
        properties=properties,
        files={
            "objects": obj_name,
            "interactions": int_name,
            "objects_sha256": file_sha256(root / obj_name),
            "interactions_sha256": file_sha256(root / int_name),
        },
        counts={"objects": len(objects), "interactions": len(rows)},
    )
    atomic_write_bytes(root / SCHEMA_FILE, _json_dumps(schema).encode())


class DatasetWriter:
    """Appends objects and interactions to a stored dataset.

    Arrays are written as interactions are added; :meth:`commit` makes them part of the
    dataset in one atomic step. Use it as a context manager: leaving the block normally
    commits, leaving it by an exception commits nothing (the dataset stays as it was).

    Parameters
    ----------
    path : path-like
        An existing dataset (see :func:`create_dataset`).
    commit_every : int or None
        Commit automatically after this many added interactions (for long generations
        that should resume where they stopped).
    """

    def __init__(self, path: str | PathLike[str], *, commit_every: int | None = None) -> None:
        self.root = Path(path)
        schema = read_schema(self.root)
        self._lock = self.root / LOCK_FILE
        self._acquire_lock()
        try:
            ds = open_dataset(self.root)
            self._cleanup_orphans()
        except BaseException:
            self._release_lock()
            raise
        self.info = ds.info
        self._generation = int(schema["generation"])
        self._behaviors = list(schema["behaviors"])
        self._builder = SchemaBuilder(modalities=ds.modality_specs, properties=ds.property_specs)
        self._objects: dict[str, ObjectInfo] = dict(ds.objects)
        table = pq.read_table(self.root / schema["files"]["interactions"])
        self._rows: list[dict[str, Any]] = table.to_pylist()
        self._ids: set[str] = {r["id"] for r in self._rows}
        self._pending_rows: list[dict[str, Any]] = []
        self._pending_features: dict[tuple[str, str], list[tuple[str, np.ndarray]]] = {}
        self._pending_objects = False
        self._commit_every = commit_every
        self._closed = False

    # -- locking and cleanup ---------------------------------------------------------
    def _acquire_lock(self) -> None:
        try:
            fd = os.open(self._lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                pid = int(self._lock.read_text().strip() or "0")
            except (OSError, ValueError):
                pid = 0
            if pid and _pid_alive(pid):
                raise SensorimotorError(f"{self.root}: another process (pid {pid}) is writing this dataset") from None
            self._lock.unlink(missing_ok=True)
            fd = os.open(self._lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        with os.fdopen(fd, "w") as f:
            f.write(str(os.getpid()))

    def _release_lock(self) -> None:
        self._lock.unlink(missing_ok=True)

    def _cleanup_orphans(self) -> None:
        """Remove arrays and manifests that no committed manifest refers to."""
        for p in orphaned_paths(self.root):
            if p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink(missing_ok=True)

    # -- public API ------------------------------------------------------------------
    @property
    def ids(self) -> frozenset[str]:
        """Ids of the interactions already in the dataset or added since opening it."""
        return frozenset(self._ids)

    @property
    def objects(self) -> Mapping[str, ObjectInfo]:
        return dict(self._objects)

    def add_objects(self, objects: Iterable[ObjectInfo]) -> None:
        """Add objects (names must be new)."""
        self._check_open()
        objects = list(objects)
        if not objects:
            return  # nothing to commit: a finished dataset reopened stays byte-for-byte as it was
        self._objects = self._builder.add_objects(objects, self._objects)
        self._pending_objects = True

    def add(self, interaction: Interaction) -> None:
        """Add one interaction; its object must already be in the dataset."""
        self._check_open()
        self._builder.check_interaction(interaction, self._objects, self._ids)
        key = secrets.token_hex(8)
        entries: list[dict[str, Any]] = []
        if interaction.signals:
            entries.extend(self._write_signals(key, interaction))
        for m, v in interaction.features.items():
            self._pending_features.setdefault((interaction.behavior, m), []).append((interaction.id, v))
            entries.append(
                {
                    "modality": m,
                    "kind": "features",
                    "dtype": "float64",
                    "shape": [int(v.shape[0])],
                    "path": "",
                    "sha256": array_sha256(v),
                    "nan_count": _nan_count(v),
                }
            )
        try:
            metadata = json.dumps(dict(interaction.metadata), sort_keys=True, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise DataFormatError(
                None, f"interaction {interaction.id!r}, metadata", f"expected JSON-serialisable values ({exc})"
            ) from None
        self._pending_rows.append(
            {
                "id": interaction.id,
                "key": key,
                "object": interaction.object,
                "behavior": interaction.behavior,
                "trial": interaction.trial,
                "start": interaction.start,
                "end": interaction.end,
                "metadata": metadata,
                "arrays": entries,
            }
        )
        if interaction.behavior not in self._behaviors:
            self._behaviors.append(interaction.behavior)
        if self._commit_every and len(self._pending_rows) >= self._commit_every:
            self.commit()

    def add_all(self, interactions: Iterable[Interaction]) -> int:
        """Add every interaction of an iterable; return how many were added."""
        n = 0
        for it in interactions:
            self.add(it)
            n += 1
        return n

    def _write_signals(self, key: str, interaction: Interaction) -> list[dict[str, Any]]:
        tmp = self.root / TMP_DIR / key
        if tmp.exists():
            shutil.rmtree(tmp)
        group = zarr.open_group(str(tmp), mode="w")
        entries = []
        for m, s in sorted(interaction.signals.items()):
            arr = np.ascontiguousarray(s.samples)
            chunks = (max(1, min(arr.shape[0], SIGNAL_CHUNK)), max(1, arr.shape[1]))
            z = group.create_array(m, shape=arr.shape, chunks=chunks, dtype=arr.dtype)
            if arr.size:
                z[...] = arr
            entries.append(
                {
                    "modality": m,
                    "kind": "signal",
                    "dtype": arr.dtype.str,
                    "shape": list(arr.shape),
                    "path": f"{SIGNALS_DIR}/{key}/{m}",
                    "sha256": array_sha256(arr),
                    "nan_count": _nan_count(arr),
                }
            )
        dest = self.root / SIGNALS_DIR / key
        dest.parent.mkdir(parents=True, exist_ok=True)
        if not (self.root / SIGNALS_DIR / "zarr.json").exists():
            zarr.open_group(str(self.root / SIGNALS_DIR), mode="a")
        os.replace(tmp, dest)
        return entries

    def commit(self) -> None:
        """Make everything added so far part of the dataset (atomically)."""
        self._check_open()
        if not self._pending_rows and not self._pending_objects:
            return
        parts: dict[tuple[str, str], str] = {}
        for (behavior, modality), items in self._pending_features.items():
            rel = FEATURE_PART_TEMPLATE.format(behavior=behavior, modality=modality, token=secrets.token_hex(8))
            dim = int(items[0][1].shape[0])
            flat = np.concatenate([v for _, v in items]).astype(np.float64)
            values = pa.FixedSizeListArray.from_arrays(pa.array(flat, pa.float64()), dim)
            table = pa.table({"id": pa.array([i for i, _ in items], pa.string()), "values": values})
            _atomic_write_table(self.root / rel, table)
            parts[(behavior, modality)] = rel
        for row in self._pending_rows:
            for e in row["arrays"]:
                if e["kind"] == "features":
                    e["path"] = parts[(row["behavior"], e["modality"])]
        old = read_schema(self.root)["files"]
        self._generation += 1
        rows = self._rows + self._pending_rows
        _commit(
            self.root,
            info=self.info,
            generation=self._generation,
            behaviors=self._behaviors,
            modalities=self._builder.modalities,
            properties=self._builder.properties,
            objects=list(self._objects.values()),
            rows=rows,
        )
        self._rows = rows
        self._pending_rows = []
        self._pending_features = {}
        self._pending_objects = False
        for name in (old["objects"], old["interactions"]):
            (self.root / name).unlink(missing_ok=True)

    def close(self, *, commit: bool = True) -> None:
        """Commit (unless ``commit`` is false) and release the dataset."""
        if self._closed:
            return
        try:
            if commit:
                self.commit()
        finally:
            self._closed = True
            shutil.rmtree(self.root / TMP_DIR, ignore_errors=True)
            self._release_lock()

    def _check_open(self) -> None:
        if self._closed:
            raise SensorimotorError(f"{self.root}: this writer is closed")

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        self.close(commit=exc_type is None)


def _nan_count(arr: np.ndarray) -> int:
    return int(np.isnan(arr).sum()) if np.issubdtype(arr.dtype, np.floating) else 0


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def orphaned_paths(path: str | PathLike[str]) -> list[Path]:
    """Files and directories in a dataset that no committed manifest refers to.

    They are what an interrupted write leaves behind; they never affect reading.
    """
    root = Path(path)
    schema = read_schema(root)
    files = schema["files"]
    table = pq.read_table(root / files["interactions"])
    referenced: set[str] = {SCHEMA_FILE, files["objects"], files["interactions"], LOCK_FILE}
    keys: set[str] = set()
    for row in table.column("arrays").to_pylist():
        for e in row or []:
            referenced.add(e["path"])
            if e["kind"] == "signal":
                keys.add(e["path"].split("/")[1])
    out: list[Path] = []
    for p in sorted(root.iterdir()):
        if p.name in (SIGNALS_DIR, FEATURES_DIR) or p.name in referenced:
            continue
        out.append(p)
    sig = root / SIGNALS_DIR
    if sig.is_dir():
        out.extend(p for p in sorted(sig.iterdir()) if p.is_dir() and p.name not in keys)
    feat = root / FEATURES_DIR
    if feat.is_dir():
        out.extend(p for p in sorted(feat.rglob("*.parquet")) if p.relative_to(root).as_posix() not in referenced)
    return out


def write_dataset(
    path: str | PathLike[str],
    *,
    info: DatasetInfo,
    objects: Iterable[ObjectInfo],
    interactions: Iterable[Interaction],
    modalities: Mapping[str, ModalitySpec] | None = None,
    properties: Mapping[str, PropertySpec] | None = None,
    behaviors: Iterable[str] = (),
    overwrite: bool = False,
) -> Path:
    """Write a whole dataset at once. Nothing appears at ``path`` unless every record was valid.

    The dataset is built in a temporary sibling directory and renamed into place at the
    end; on any error the temporary directory is removed and ``path`` is untouched.
    """
    root = Path(path)
    if root.exists() and not overwrite:
        raise SensorimotorError(f"{root}: already exists (pass overwrite to replace it)")
    tmp = _tmp_sibling(root, "new")
    try:
        create_dataset(tmp, info=info, modalities=modalities, properties=properties, behaviors=behaviors)
        with DatasetWriter(tmp) as writer:
            writer.add_objects(objects)
            writer.add_all(interactions)
        _replace_dir(tmp, root)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return root


def save_dataset(dataset: Dataset, path: str | PathLike[str], *, overwrite: bool = False) -> Path:
    """Write an in-memory (or another stored) dataset to ``path``."""
    return write_dataset(
        path,
        info=dataset.info,
        objects=dataset.objects.values(),
        interactions=iter(dataset),
        modalities=dataset.modality_specs,
        properties=dataset.property_specs,
        behaviors=dataset.behaviors,
        overwrite=overwrite,
    )


def iter_array_entries(path: str | PathLike[str]) -> Iterator[tuple[str, dict[str, Any]]]:
    """(interaction id, array entry) for every array in the committed manifest."""
    root = Path(path)
    schema = read_schema(root)
    table = pq.read_table(root / schema["files"]["interactions"])
    for iid, entries in zip(table.column("id").to_pylist(), table.column("arrays").to_pylist(), strict=True):
        for e in entries or []:
            yield iid, e
