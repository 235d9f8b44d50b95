"""Writing a stored dataset: whole (:func:`write_dataset`, :func:`save_dataset`) or by appending.

:func:`create_dataset` makes an empty one, :class:`DatasetWriter` appends to one.
A writer appends: arrays to its packs, each commit's rows to the interactions log, and the last
step replaces ``schema.json`` atomically (:func:`_commit_schema`), which names how many bytes of
the log are committed, so a reader sees either the old dataset or the new one. An appending
writer keeps the objects manifest of the generation before for its readers; what an
interrupted append wrote is past every committed offset or in no manifest
(:func:`orphaned_paths`), and the next writer cuts it off or removes it.
"""

from __future__ import annotations

import hashlib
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
from sensorimotor.data.records import FORMAT_VERSION, DatasetInfo, Interaction, ModalitySpec, ObjectInfo, PropertySpec
from sensorimotor.data.store_layout import (
    FEATURES_DIR,
    INTERACTIONS_LOG,
    INTERACTIONS_TEMPLATE,
    LOCK_FILE,
    OBJECTS_TEMPLATE,
    PACKS_DIR,
    SCHEMA_FILE,
    SIGNALS_DIR,
)
from sensorimotor.data.store_packs import PackAppender, committed_extents
from sensorimotor.data.store_reader import read_one_generation
from sensorimotor.data.store_schema import (
    _json_dumps,
    _objects_from_table,
    _objects_table,
    _schema_json,
    log_batch,
    log_header,
    parse_log,
    read_log_prefix,
    read_manifest,
    read_schema,
    schema_checksum,
    specs_from_schema,
)
from sensorimotor.data.validation import SchemaBuilder
from sensorimotor.errors import DataFormatError, SensorimotorError

#: A whole-dataset write (:func:`write_dataset`) commits after every this many interactions.
WRITE_COMMIT_EVERY = 1000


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
    properties = dict(properties or {})
    header = log_header()
    atomic_write_bytes(tmp / INTERACTIONS_LOG, header)
    objects_name = OBJECTS_TEMPLATE.format(generation=0)
    _atomic_write_table(tmp / objects_name, _objects_table([], properties))
    files: dict[str, str | int] = {
        "objects": objects_name,
        "objects_sha256": file_sha256(tmp / objects_name),
        "previous_objects": objects_name,
        "interactions": INTERACTIONS_LOG,
        "interactions_bytes": len(header),
        "interactions_sha256": hashlib.sha256(header).hexdigest(),
    }
    _commit_schema(
        tmp,
        info=info,
        generation=0,
        behaviors=list(behaviors),
        modalities=dict(modalities or {}),
        properties=properties,
        files=files,
        counts={"objects": 0, "interactions": 0},
    )


def _commit_schema(
    root: Path,
    *,
    info: DatasetInfo,
    generation: int,
    behaviors: list[str],
    modalities: Mapping[str, ModalitySpec],
    properties: Mapping[str, PropertySpec],
    files: Mapping[str, str | int],
    counts: Mapping[str, int],
) -> None:
    """Replace ``schema.json`` (atomically): the step that commits a generation."""
    schema = _schema_json(
        info=info,
        generation=generation,
        behaviors=behaviors,
        modalities=modalities,
        properties=properties,
        files=files,
        counts=counts,
    )
    # Over the schema as a reader will parse it: JSON turns tuples into lists and int keys
    # (in info.extra) into strings, which sort differently.
    schema["checksum"] = schema_checksum(json.loads(_json_dumps(schema)))
    atomic_write_bytes(root / SCHEMA_FILE, _json_dumps(schema).encode())


def _refuse_old_format(root: Path, schema: Mapping[str, Any]) -> None:
    version = schema["format_version"]
    if version != FORMAT_VERSION:
        raise DataFormatError(
            root / SCHEMA_FILE,
            "key 'format_version'",
            f"expected format {FORMAT_VERSION} to append to, found {version} (written by an earlier version of "
            f"sensorimotor, which this version reads but does not extend); convert it with "
            f"`sensorimotor data migrate {root} NEW_DIR`",
        )


class DatasetWriter:
    """Appends objects and interactions to a stored dataset.

    Arrays are written as interactions are added (appended to the dataset's packs);
    :meth:`commit` makes them part of the dataset in one atomic step. A commit writes only
    what is new: the added rows, appended to the interactions log, the objects manifest when
    objects were added, and ``schema.json``; its cost does not grow with the dataset. Use it as
    a context manager: leaving the block normally commits, leaving it by an exception commits
    nothing (the dataset stays as it was).

    Parameters
    ----------
    path : path-like
        An existing dataset of the current format (see :func:`create_dataset`; an older one is
        converted by :func:`~sensorimotor.data.migrate.migrate_dataset`).
    commit_every : int or None
        Commit automatically after this many added interactions (for long generations
        that should resume where they stopped).
    """

    def __init__(self, path: str | PathLike[str], *, commit_every: int | None = None) -> None:
        self.root = Path(path)
        _refuse_old_format(self.root, read_schema(self.root))
        self._lock = _LockFile(self.root / LOCK_FILE, self.root)
        self._acquire_lock()
        try:
            self._open_committed()
        except BaseException:
            self._release_lock()
            raise
        self._packs = PackAppender(self.root)
        self._pending_rows: list[dict[str, Any]] = []
        self._pending_objects = False
        self._commit_every = commit_every
        self._closed = False

    def _open_committed(self) -> None:
        """Read the generation committed now (once), and remove what uncommitted writes left."""
        schema = read_schema(self.root)  # again, under the lock: no writer can commit meanwhile
        _refuse_old_format(self.root, schema)
        info, modalities, properties = specs_from_schema(schema, self.root / SCHEMA_FILE)
        files = schema["files"]
        objects_table = read_manifest(self.root, schema, "objects")
        objects = _objects_from_table(objects_table, properties, self.root / files["objects"])
        log = self.root / files["interactions"]
        raw = read_log_prefix(log, int(files["interactions_bytes"]), files["interactions_sha256"])
        table = parse_log(raw, log)
        entries = table.column("arrays").combine_chunks().flatten().to_pylist()
        _remove_uncommitted(self.root, schema, log, len(raw), committed_extents(entries))
        self.info = info
        self._generation = int(schema["generation"])
        self._behaviors = list(schema["behaviors"])
        self._builder = SchemaBuilder(modalities=modalities, properties=properties)
        self._objects: dict[str, ObjectInfo] = objects
        self._files: dict[str, Any] = dict(files)
        self._ids: set[str] = set(table.column("id").to_pylist())
        self._log_hash = hashlib.sha256(raw)

    # -- locking ---------------------------------------------------------------------
    def _acquire_lock(self) -> None:
        self._lock.acquire()

    def _release_lock(self) -> None:
        self._lock.release()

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
        # Every check before the first byte is appended: a refused interaction leaves no array.
        try:
            metadata = json.dumps(dict(interaction.metadata), sort_keys=True, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise DataFormatError(
                None, f"interaction {interaction.id!r}, metadata", f"expected JSON-serialisable values ({exc})"
            ) from None
        self._builder.check_interaction(interaction, self._objects, self._ids)  # adds its id to self._ids
        entries: list[dict[str, Any]] = []
        try:
            for m, s in sorted(interaction.signals.items()):
                entries.append(self._append("signal", interaction.behavior, m, np.asarray(s.samples)))
            for m, v in interaction.features.items():
                entries.append(self._append("features", interaction.behavior, m, np.asarray(v, dtype="<f8")))
        except BaseException:
            # Not added: self._ids stays the committed and pending ids (the count a commit writes).
            self._ids.discard(interaction.id)
            raise
        self._pending_rows.append(
            {
                "id": interaction.id,
                "key": secrets.token_hex(8),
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

    def _append(self, kind: str, behavior: str, modality: str, arr: np.ndarray) -> dict[str, Any]:
        """Append one array to its context's pack; its manifest entry."""
        arr = np.ascontiguousarray(arr)
        try:
            rel, offset, nbytes = self._packs.append(
                "signals" if kind == "signal" else "features", behavior, modality, arr
            )
        except OSError as exc:
            raise _write_error(self.root, exc) from None
        return {
            "modality": modality,
            "kind": kind,
            # Feature vectors: float64, packed little-endian (as format 1 recorded them).
            "dtype": arr.dtype.str if kind == "signal" else "float64",
            "shape": list(arr.shape),
            "path": rel,
            "sha256": array_sha256(arr),
            "nan_count": _nan_count(arr),
            "offset": offset,
            "nbytes": nbytes,
        }

    def add_all(self, interactions: Iterable[Interaction]) -> int:
        """Add every interaction of an iterable; return how many were added."""
        n = 0
        for it in interactions:
            self.add(it)
            n += 1
        return n

    def commit(self) -> None:
        """Make everything added so far part of the dataset (atomically)."""
        self._check_open()
        if not self._pending_rows and not self._pending_objects:
            return
        try:
            self._commit_pending()
        except OSError as exc:
            raise _write_error(self.root, exc) from None

    def _commit_pending(self) -> None:
        self._packs.sync()
        generation = self._generation + 1
        files = dict(self._files)
        files["previous_objects"] = self._files["objects"]  # kept for readers of the generation before
        if self._pending_objects:
            name = OBJECTS_TEMPLATE.format(generation=generation)
            _atomic_write_table(self.root / name, _objects_table(self._objects.values(), self._builder.properties))
            files["objects"] = name
            files["objects_sha256"] = file_sha256(self.root / name)
        log_hash = self._log_hash.copy()
        if self._pending_rows:
            batch = log_batch(self._pending_rows)
            # Written at the committed end: a commit that failed before leaves nothing in the way.
            with (self.root / files["interactions"]).open("r+b") as f:
                f.seek(int(files["interactions_bytes"]))
                f.write(batch)
                f.truncate()
                f.flush()
                os.fsync(f.fileno())
            log_hash.update(batch)
            files["interactions_bytes"] = int(files["interactions_bytes"]) + len(batch)
            files["interactions_sha256"] = log_hash.hexdigest()
        _commit_schema(
            self.root,
            info=self.info,
            generation=generation,
            behaviors=self._behaviors,
            modalities=self._builder.modalities,
            properties=self._builder.properties,
            files=files,
            # Every id added is pending or committed: after this commit, all are committed.
            counts={"objects": len(self._objects), "interactions": len(self._ids)},
        )
        dropped = self._files["previous_objects"]
        self._generation, self._files, self._log_hash = generation, files, log_hash
        self._pending_rows = []
        self._pending_objects = False
        # The objects of the generation just replaced stay for its readers (read_one_generation);
        # those of the one before it go.
        if dropped not in (files["objects"], files["previous_objects"]):
            (self.root / dropped).unlink(missing_ok=True)

    def close(self, *, commit: bool = True) -> None:
        """Commit (unless ``commit`` is false) and release the dataset."""
        if self._closed:
            return
        try:
            if commit:
                self.commit()
        finally:
            self._closed = True
            self._packs.close()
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


def _remove_uncommitted(
    root: Path, schema: Mapping[str, Any], log: Path, log_bytes: int, extents: Mapping[str, int]
) -> None:
    """Cut what uncommitted writes appended (to the log and the packs) and remove unreferenced files.

    Called by a writer that holds the lock, so no other writer is appending; readers read only
    committed bytes, which stay.
    """
    if log.stat().st_size > log_bytes:
        os.truncate(log, log_bytes)
    for p in _orphans_v2(root, schema, extents):
        if p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
        else:
            p.unlink(missing_ok=True)
    for rel, end in extents.items():
        pack = root / rel
        if pack.is_file() and pack.stat().st_size > end:
            os.truncate(pack, end)


def _previous_manifests(generation: int) -> tuple[str, str]:
    """Format 1: the manifest names of the generation before ``generation`` (kept for readers)."""
    return (OBJECTS_TEMPLATE.format(generation=generation - 1), INTERACTIONS_TEMPLATE.format(generation=generation - 1))


def orphaned_paths(path: str | PathLike[str]) -> list[Path]:
    """Files and directories in a dataset that no committed manifest refers to.

    They are what an interrupted write leaves behind; they never affect reading.
    """
    root = Path(path)
    return read_one_generation(root, lambda schema: _orphans_of(root, schema))


def _orphans_of(root: Path, schema: dict[str, Any]) -> list[Path]:
    """What :func:`orphaned_paths` finds beside the generation ``schema`` describes."""
    if int(schema["format_version"]) >= 2:
        table = read_manifest(root, schema, "interactions")
        entries = table.column("arrays").combine_chunks().flatten().to_pylist()
        return _orphans_v2(root, schema, committed_extents(entries))
    return _orphans_v1(root, schema)


def _orphans_v2(root: Path, schema: Mapping[str, Any], extents: Mapping[str, int]) -> list[Path]:
    """Format 2's orphans: files beside the manifests and packs that no committed entry names."""
    files = schema["files"]
    referenced = {SCHEMA_FILE, LOCK_FILE, files["objects"], files["previous_objects"], files["interactions"]}
    out = [p for p in sorted(root.iterdir()) if p.name != PACKS_DIR and p.name not in referenced]
    packs = root / PACKS_DIR
    if packs.is_dir():
        out.extend(
            p for p in sorted(packs.rglob("*")) if p.is_file() and p.relative_to(root).as_posix() not in extents
        )
    return out


def _orphans_v1(root: Path, schema: dict[str, Any]) -> list[Path]:
    """Format 1's orphans: Zarr groups and feature parts that no manifest names."""
    files = schema["files"]
    table = read_manifest(root, schema, "interactions")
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
        # Committed in parts: the rows waiting for a commit stay few however large the dataset.
        with DatasetWriter(tmp, commit_every=WRITE_COMMIT_EVERY) as writer:
            writer.add_objects(objects)
            writer.add_all(interactions)
        # No reader can have seen the generations of a dataset not yet in place.
        files = read_schema(tmp)["files"]
        if files["previous_objects"] != files["objects"]:
            (tmp / files["previous_objects"]).unlink(missing_ok=True)

    _build_into(root, build, overwrite=overwrite)
    return root


def save_dataset(
    dataset: Dataset,
    path: str | PathLike[str],
    *,
    overwrite: bool = False,
    wrap: Callable[[Iterable[Interaction]], Iterable[Interaction]] | None = None,
) -> Path:
    """Write an in-memory (or another stored) dataset to ``path``, one interaction at a time.

    ``path`` is checked and locked as by :func:`write_dataset`; for a stored dataset it may be
    neither the dataset's own directory nor one that holds it. ``wrap`` wraps the iterator of
    interactions (a progress bar).
    """
    if dataset.stored_at is not None:
        check_not_source(path, dataset.stored_at, src_is_dataset=True)
    return write_dataset(
        path,
        info=dataset.info,
        objects=dataset.objects.values(),
        interactions=iter(dataset) if wrap is None else wrap(iter(dataset)),
        # A selection keeps the per-behaviour dimensions of its own behaviours only.
        modalities={m: spec.restricted_to(dataset.behaviors) for m, spec in dataset.modality_specs.items()},
        properties=dataset.property_specs,
        behaviors=dataset.behaviors,
        overwrite=overwrite,
    )
