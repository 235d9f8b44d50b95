"""Writing a stored dataset: whole (:func:`write_dataset`, :func:`save_dataset`) or by appending.

:func:`create_dataset` makes an empty one, :class:`DatasetWriter` appends to one.
Every write goes to new files and the last step replaces ``schema.json`` atomically
(:func:`_commit`), so a reader sees either the old dataset or the new one. An appending writer
keeps the generation before for its readers and removes the one before that; arrays left by an
interrupted append are in no manifest (:func:`orphaned_paths`) and the next writer removes them.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
from collections.abc import Callable, Iterable, Mapping
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import zarr

from sensorimotor.data.checksums import array_sha256, file_sha256
from sensorimotor.data.dataset import Dataset
from sensorimotor.data.fs import (
    _LockFile,
    _replace_dir,
    _tmp_sibling,
    _write_error,
    atomic_open,
    atomic_write_bytes,
    check_not_source,
    reserve_destination,
)
from sensorimotor.data.records import DatasetInfo, Interaction, ModalitySpec, ObjectInfo, PropertySpec
from sensorimotor.data.store_layout import (
    FEATURE_PART_TEMPLATE,
    FEATURES_DIR,
    INTERACTIONS_TEMPLATE,
    LOCK_FILE,
    OBJECTS_TEMPLATE,
    SCHEMA_FILE,
    SIGNAL_CHUNK,
    SIGNALS_DIR,
    TMP_DIR,
)
from sensorimotor.data.store_reader import open_dataset, read_one_generation
from sensorimotor.data.store_schema import (
    INTERACTIONS_SCHEMA,
    _json_dumps,
    _objects_table,
    _read_manifest,
    _schema_json,
    read_schema,
    schema_checksum,
)
from sensorimotor.data.validation import SchemaBuilder
from sensorimotor.errors import DataFormatError, SensorimotorError


def _atomic_write_table(path: Path, table: pa.Table) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path) as f:
        pq.write_table(table, f)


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
    """Create an empty dataset at ``path`` (atomically) and return its path.

    ``path`` is checked and locked as by :func:`write_dataset`.
    """
    root = Path(path)

    def build(tmp: Path) -> None:
        _create_empty(tmp, info=info, modalities=modalities, properties=properties, behaviors=behaviors)

    _build_into(root, build, overwrite=overwrite)
    return root


def _build_into(root: Path, build: Callable[[Path], None], *, overwrite: bool) -> None:
    """Reserve ``root``, ``build`` a dataset in a hidden sibling, and rename it into place."""
    with reserve_destination(root, overwrite=overwrite) as target:
        tmp = _tmp_sibling(target, "new")
        try:
            build(tmp)
            _replace_dir(tmp, target, root)
        except OSError as exc:
            raise _write_error(root, exc) from None
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)


def _create_empty(
    tmp: Path,
    *,
    info: DatasetInfo,
    modalities: Mapping[str, ModalitySpec] | None,
    properties: Mapping[str, PropertySpec] | None,
    behaviors: Iterable[str],
) -> None:
    tmp.mkdir()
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
    # Over the schema as a reader will parse it: JSON turns tuples into lists and int keys
    # (in info.extra) into strings, which sort differently.
    schema["checksum"] = schema_checksum(json.loads(_json_dumps(schema)))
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
        self._lock = _LockFile(self.root / LOCK_FILE, self.root)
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
        self._lock.acquire()

    def _release_lock(self) -> None:
        self._lock.release()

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
        # The generation just replaced stays for readers that read its schema.json (see
        # read_one_generation); the one before it goes.
        # (Its names come from the templates, so they are never the replaced generation's.)
        for name in _previous_manifests(self._generation - 1):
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


def _previous_manifests(generation: int) -> tuple[str, str]:
    """The manifest names of the generation before ``generation`` (which a writer keeps for readers)."""
    return (OBJECTS_TEMPLATE.format(generation=generation - 1), INTERACTIONS_TEMPLATE.format(generation=generation - 1))


def orphaned_paths(path: str | PathLike[str]) -> list[Path]:
    """Files and directories in a dataset that no committed manifest refers to.

    They are what an interrupted write leaves behind; they never affect reading.
    """
    root = Path(path)
    return read_one_generation(root, lambda schema: _orphans_of(root, schema))


def _orphans_of(root: Path, schema: dict[str, Any]) -> list[Path]:
    """What :func:`orphaned_paths` finds beside the generation ``schema`` describes."""
    files = schema["files"]
    table = _read_manifest(root, files["interactions"], files["interactions_sha256"])
    referenced: set[str] = {SCHEMA_FILE, files["objects"], files["interactions"], LOCK_FILE}
    referenced.update(_previous_manifests(int(schema["generation"])))  # kept for readers of the one before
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

    Parameters
    ----------
    path : path-like
        A new path (its missing parents are created), or with ``overwrite`` a dataset of
        ours or an empty directory. Never a file, a symbolic link or a directory of other files.
    overwrite : bool
        Replace the dataset at ``path``.

    Raises
    ------
    SensorimotorError
        ``path`` may not be written (see above, or it cannot be created), or another process
        is writing it: a lock beside it (``.<name>.lock``) is held from before the build until
        after the rename, and the dataset's own lock (held by appending writers) is respected.
    DataFormatError
        A record is invalid.
    """
    root = Path(path)

    def build(tmp: Path) -> None:
        _create_empty(tmp, info=info, modalities=modalities, properties=properties, behaviors=behaviors)
        with DatasetWriter(tmp) as writer:
            writer.add_objects(objects)
            writer.add_all(interactions)
        # No reader can have seen the empty generation of a dataset not yet in place.
        for name in _previous_manifests(int(read_schema(tmp)["generation"])):
            (tmp / name).unlink(missing_ok=True)

    _build_into(root, build, overwrite=overwrite)
    return root


def save_dataset(dataset: Dataset, path: str | PathLike[str], *, overwrite: bool = False) -> Path:
    """Write an in-memory (or another stored) dataset to ``path``.

    ``path`` is checked and locked as by :func:`write_dataset`; for a stored dataset it may be
    neither the dataset's own directory nor one that holds it.
    """
    if dataset.stored_at is not None:
        check_not_source(path, dataset.stored_at)
    return write_dataset(
        path,
        info=dataset.info,
        objects=dataset.objects.values(),
        interactions=iter(dataset),
        # A selection keeps the per-behaviour dimensions of its own behaviours only.
        modalities={m: spec.restricted_to(dataset.behaviors) for m, spec in dataset.modality_specs.items()},
        properties=dataset.property_specs,
        behaviors=dataset.behaviors,
        overwrite=overwrite,
    )
