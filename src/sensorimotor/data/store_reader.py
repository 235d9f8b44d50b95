"""Reading a stored dataset: :func:`open_dataset`, its lazy :class:`StoreSource`, and fingerprints.

A reader reads one committed generation, whole (:func:`read_one_generation`), and verifies each
array against its manifest SHA-256 the first time it reads it.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Mapping
from functools import lru_cache
from os import PathLike
from pathlib import Path
from typing import Any, TypeVar, cast

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from sensorimotor.data.checksums import array_sha256, file_sha256
from sensorimotor.data.dataset import Dataset
from sensorimotor.data.records import ModalitySpec, Signal
from sensorimotor.data.store_layout import SCHEMA_FILE
from sensorimotor.data.store_packs import PackMaps
from sensorimotor.data.store_schema import (
    _canonical_json,
    _objects_from_table,
    _records_from_table,
    read_manifest,
    read_schema,
    specs_from_schema,
)
from sensorimotor.errors import ChecksumError, DataFormatError, SensorimotorError, one_line


# -- reading ------------------------------------------------------------------------
class StoreSource:
    """Reads a stored dataset's arrays lazily: one signal or one context at a time.

    Attributes
    ----------
    root : Path
        The dataset directory.
    """

    def __init__(
        self, root: Path, modalities: Mapping[str, ModalitySpec], arrays: Mapping[str, list[dict[str, Any]]]
    ) -> None:
        self.root = root
        self._root = root
        self._modalities = modalities
        self._arrays = arrays
        # Per context: interaction id -> (its part file, its vector's SHA-256).
        self._feature_entries: dict[tuple[str, str], dict[str, tuple[str, str]]] = {}
        # Format 2's entries, by context: views of their packs (PackMaps).
        self._packed_features: dict[tuple[str, str], list[tuple[str, dict[str, Any]]]] = {}
        for iid, entries in arrays.items():
            for e in entries:
                if e["kind"] != "features":
                    continue
                context = (e["behavior"], e["modality"])
                if e.get("offset") is None:
                    self._feature_entries.setdefault(context, {})[iid] = (e["path"], e["sha256"])
                else:
                    self._packed_features.setdefault(context, []).append((iid, e))
        # Signals whose SHA-256 was checked: each is hashed once however often it is read.
        self._verified: set[tuple[str, str]] = set()
        self.load_features = lru_cache(maxsize=64)(self._load_features)
        self._maps = PackMaps(root)

    def _entry(self, interaction_id: str, modality: str, kind: str) -> dict[str, Any]:
        for e in self._arrays.get(interaction_id, ()):
            if e["modality"] == modality and e["kind"] == kind:
                return e
        raise SensorimotorError(f"interaction {interaction_id!r} has no {kind} for modality {modality!r}")

    def array_stats(self, interaction_id: str, modality: str, kind: str) -> tuple[str, int]:
        e = self._entry(interaction_id, modality, kind)
        return e["sha256"], int(e.get("nan_count") or 0)

    def load_signal(self, interaction_id: str, modality: str) -> Signal:
        """Read one stream; the first read of each is verified against its manifest SHA-256.

        Raises
        ------
        ChecksumError
            The stored array differs from the one written (a changed byte, a deleted chunk
            that Zarr would read back as zeros).
        DataFormatError
            The array cannot be read (a truncated chunk, missing metadata).
        """
        e = self._entry(interaction_id, modality, "signal")
        path = self._root / e["path"]
        where = f"interaction {interaction_id!r}, modality {modality!r}"
        arr = self._maps.read(e, where) if e.get("offset") is not None else read_zarr_signal(path, where)
        if (interaction_id, modality) not in self._verified:
            actual = array_sha256(arr)
            if actual != e["sha256"]:
                raise ChecksumError(
                    path,
                    where,
                    f"expected SHA-256 {e['sha256']} (from the manifest), got {actual}: the stored array is damaged",
                )
            self._verified.add((interaction_id, modality))
        spec = self._modalities[modality]
        return Signal(arr, spec.rate or 1.0, spec.channels or (), spec.units or ())

    def _load_features(self, behavior: str, modality: str) -> Mapping[str, np.ndarray]:
        """All committed feature vectors of a context, each verified against its manifest SHA-256."""
        packed = self._packed_features.get((behavior, modality), [])
        if packed:
            self._check_dimension(behavior, modality, packed)
            out: dict[str, np.ndarray] = {}
            for iid, e in packed:
                where = f"interaction {iid!r}, modality {modality!r}"
                v = self._maps.array(e, where)
                _verify_vector(self._root / e["path"], where, v, e["sha256"])
                v.flags.writeable = False
                out[iid] = v
            return out
        return self._load_feature_parts(behavior, modality)

    def _check_dimension(self, behavior: str, modality: str, packed: list[tuple[str, dict[str, Any]]]) -> None:
        """The context's vectors have the dimension ``schema.json`` gives its behaviour."""
        dim = self._modalities[modality].feature_dimension(behavior)
        f = self._root / SCHEMA_FILE
        if dim is None:
            raise DataFormatError(
                f,
                f"modality {modality!r}",
                f"expected a feature dimension for behaviour {behavior!r} (its manifest rows have feature vectors)",
            )
        for iid, e in packed:
            if list(e["shape"]) != [dim]:
                raise DataFormatError(
                    f,
                    f"modality {modality!r}",
                    f"expected vectors of {dim} values for behaviour {behavior!r} (as it says), "
                    f"interaction {iid!r} has shape {list(e['shape'])}",
                )

    def _load_feature_parts(self, behavior: str, modality: str) -> Mapping[str, np.ndarray]:
        """Format 1: a context's feature vectors from its Parquet parts."""
        out: dict[str, np.ndarray] = {}
        # Per context: a modality's behaviours may each have their own number of features.
        dim = self._modalities[modality].feature_dimension(behavior)
        expected = self._feature_entries.get((behavior, modality), {})
        if dim is None and expected:
            raise DataFormatError(
                self._root / SCHEMA_FILE,
                f"modality {modality!r}",
                f"expected a feature dimension for behaviour {behavior!r} (its manifest rows have feature vectors)",
            )
        for rel in sorted({rel for rel, _ in expected.values()}):
            path = self._root / rel
            ids, X = read_feature_part(path, dim or 0)
            for i, iid in enumerate(ids):
                want = expected.get(iid)
                if want is None or want[0] != rel:
                    continue  # not committed in this part: ignored, as every uncommitted array is
                _verify_vector(path, f"interaction {iid!r}, modality {modality!r}", X[i], want[1])
                out[iid] = X[i]
        for iid, (rel, _) in expected.items():
            if iid not in out:
                raise DataFormatError(
                    self._root / rel,
                    f"interaction {iid!r}, modality {modality!r}",
                    "expected its feature vector in this part file (the manifest names it)",
                )
        return out


def _verify_vector(path: Path, where: str, v: np.ndarray, expected: str) -> None:
    actual = array_sha256(v)
    if actual != expected:
        raise ChecksumError(
            path, where, f"expected SHA-256 {expected} (from the manifest), got {actual}: the stored vector is damaged"
        )


def read_zarr_signal(path: Path, where: str) -> np.ndarray:
    """Format 1: one signal, a Zarr array (zarr is imported here: a format 2 dataset is read without it)."""
    import zarr

    try:
        return cast(np.ndarray, zarr.open_array(str(path), mode="r")[...])  # a 2-D signal: an ndarray
    except MemoryError:
        raise
    except Exception as exc:  # zarr and its codecs raise many types for a damaged store (Zstd: RuntimeError)
        raise DataFormatError(path, where, f"expected a readable Zarr array ({one_line(exc)})") from None


def read_feature_part(path: Path, dimension: int) -> tuple[list[str], np.ndarray]:
    """Read one feature part file: its ids and the ``(n, dimension)`` matrix.

    ``dimension`` is the length of the vectors of the part's context
    (:meth:`ModalitySpec.feature_dimension` of its behaviour).
    """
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


_T = TypeVar("_T")

#: How many times a reader starts again on the newest generation when the one it started on
#: was replaced while it read (by a writer appending much faster than it reads).
GENERATION_RETRIES = 20


def committed_checksum(root: Path) -> str | None:
    """The ``checksum`` of the schema committed at ``root`` now (``None`` if it cannot be read)."""
    try:
        checksum = read_schema(root, verify_checksum=False).get("checksum")
    except (SensorimotorError, OSError):
        return None
    # A schema of an earlier version has none: None, as the reader's schema.get("checksum") says.
    return None if checksum is None else str(checksum)


def read_one_generation(root: Path, read: Callable[[dict[str, Any]], _T]) -> _T:
    """``read(schema)`` of one committed generation of the dataset at ``root``, whole.

    An appending writer (``simulate``, an import that resumes) commits a new generation while
    others read: a new ``schema.json`` naming new manifests. It keeps the generation before
    for the readers that read the previous ``schema.json``, and removes the one before that.
    A reader slower than two commits finds its manifests gone: then it starts again on the
    generation committed now. An error that is not such a change is raised as it is.

    Raises
    ------
    SensorimotorError
        What ``read`` raised, when the dataset did not change meanwhile; or the dataset
        changed :data:`GENERATION_RETRIES` times while it was read.
    """
    for _ in range(GENERATION_RETRIES):
        schema = read_schema(root)
        try:
            return read(schema)
        except SensorimotorError:
            if committed_checksum(root) == schema.get("checksum"):
                raise
    raise SensorimotorError(
        f"{root}: the dataset changed {GENERATION_RETRIES} times while it was read (a writer is appending to it); "
        "try again, or when the writer has finished"
    )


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
    return read_one_generation(root, lambda schema: _open_generation(root, schema))


def _open_generation(root: Path, schema: dict[str, Any]) -> Dataset:
    """The dataset of the committed generation ``schema`` describes (see :func:`open_dataset`)."""
    info, modalities, properties = specs_from_schema(schema, root / SCHEMA_FILE)
    files = schema["files"]
    objects = _objects_from_table(read_manifest(root, schema, "objects"), properties, root / files["objects"])
    records, arrays = _records_from_table(read_manifest(root, schema, "interactions"), root / files["interactions"])
    return Dataset(
        info=info,
        objects=objects,
        records=records,
        modalities=modalities,
        properties=properties,
        source=StoreSource(root, modalities, arrays),
        behaviors=schema["behaviors"],
    )


def dataset_fingerprint(path: str | PathLike[str]) -> str:
    """A SHA-256 of the data a reader of the dataset at ``path`` sees, and of nothing else.

    It covers the schema's content (info, behaviours, modality and property specs, counts)
    and every manifest row: each object, and each interaction with its arrays' dtypes, shapes
    and SHA-256 sums. Where the data are stored is left out (the manifests' file names, the
    generation number, the random keys of the Zarr groups), so two bit-identical datasets,
    written apart, have one fingerprint. Readers verify each array against its sum as they
    read it, so two runs with one fingerprint read the same data.

    Raises
    ------
    ChecksumError
        ``schema.json`` or a manifest differs from its recorded checksum.
    DatasetNotFoundError, DataFormatError
        ``path`` is not a (readable) dataset.
    SensorimotorError
        A writer committed :data:`GENERATION_RETRIES` generations while it was read.
    """
    root = Path(path)
    # One generation, whole: a writer appending meanwhile cannot mix two generations' manifests.
    return read_one_generation(root, lambda schema: _fingerprint(root, schema))


def _fingerprint(root: Path, schema: dict[str, Any], *, version: int = 3) -> str:
    """:func:`dataset_fingerprint` of the generation that ``schema`` names.

    ``version`` 2 is the definition before format 2: it covered the format version too.
    """
    storage = _STORAGE_SCHEMA_KEYS if version >= 3 else _STORAGE_SCHEMA_KEYS - {"format_version"}
    h = hashlib.sha256(f"sensorimotor-dataset-fingerprint/{version}\n".encode())
    h.update(_canonical_json({k: v for k, v in schema.items() if k not in storage}))
    for key in ("objects", "interactions"):
        rows = read_manifest(root, schema, key).to_pylist()
        if key == "interactions":
            rows = sorted((_content_row(r) for r in rows), key=lambda r: str(r["id"]))
        else:
            rows = sorted(rows, key=lambda r: str(r["name"]))
        h.update(json.dumps(rows, sort_keys=True, separators=(",", ":"), ensure_ascii=False, default=str).encode())
    return h.hexdigest()


def earlier_dataset_fingerprints(path: str | PathLike[str]) -> frozenset[str]:
    """The fingerprints earlier versions of sensorimotor gave the dataset at ``path``.

    Kept so that a run started before a change of definition still resumes: the runner
    accepts a run directory whose ``run.json`` holds one of these for the same dataset (and
    then records :func:`dataset_fingerprint` in its place). They are the content fingerprint
    that covered the format version (before format 2) and, for a format 1 dataset, the sum of
    its files as stored (before content-only fingerprints).
    """
    root = Path(path)
    schema = read_schema(root)
    out = {_fingerprint(root, schema, version=2)}
    if int(schema["format_version"]) == 1:
        files = schema["files"]
        h = hashlib.sha256(b"sensorimotor-dataset-fingerprint/1\n")
        h.update(_canonical_json({k: v for k, v in schema.items() if k != "checksum"}))
        for key in ("objects", "interactions"):
            h.update(file_sha256(root / files[key]).encode())
        out.add(h.hexdigest())
    return frozenset(out)


#: Schema keys that say how and where the data are stored, not what they are
#: (:func:`dataset_fingerprint`): a dataset converted to another format keeps its fingerprint.
_STORAGE_SCHEMA_KEYS = frozenset({"checksum", "files", "generation", "format_version"})


#: What an array entry says of where it is stored, not of what it holds (:func:`dataset_fingerprint`):
#: a dataset converted from format 1 has the fingerprint it had.
_STORAGE_ARRAY_KEYS = frozenset({"path", "offset", "nbytes"})


def _content_row(row: Mapping[str, Any]) -> dict[str, Any]:
    """An interaction's manifest row without its storage key and array places, arrays in a fixed order."""
    arrays = [{k: v for k, v in a.items() if k not in _STORAGE_ARRAY_KEYS} for a in row.get("arrays") or ()]
    return {k: v for k, v in row.items() if k not in ("key", "arrays")} | {
        "arrays": sorted(arrays, key=lambda a: (str(a.get("modality")), str(a.get("kind"))))
    }
