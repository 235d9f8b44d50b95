"""The schema of a stored dataset: ``schema.json``, its checksum, its specs, and the manifests' tables.

``schema.json`` holds the format version, the dataset's info, behaviours, modality and property
specs, the current manifests (objects and interactions, Parquet) with their SHA-256, and the
checksum of its own canonical JSON, so that every byte a reader sees is covered by a sum.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping
from dataclasses import asdict
from os import PathLike
from pathlib import Path
from typing import Any, cast

import pyarrow as pa
import pyarrow.parquet as pq

from sensorimotor.data.dataset import InteractionRecord
from sensorimotor.data.records import (
    FORMAT_VERSION,
    READABLE_FORMAT_VERSIONS,
    DatasetInfo,
    ModalitySpec,
    ObjectInfo,
    PropertySpec,
    Quantity,
)
from sensorimotor.data.store_layout import FORMAT_NAME, SCHEMA_FILE
from sensorimotor.errors import ChecksumError, DataFormatError, DatasetNotFoundError

_ARRAY_STRUCT = pa.struct(
    [
        ("modality", pa.string()),
        ("kind", pa.string()),
        ("dtype", pa.string()),
        ("shape", pa.list_(pa.int64())),
        ("path", pa.string()),
        ("sha256", pa.string()),
        ("nan_count", pa.int64()),
        # Format 2: where in its pack the array lies (null in format 1, where path names a Zarr array).
        ("offset", pa.int64()),
        ("nbytes", pa.int64()),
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
    files: Mapping[str, str | int],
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


def _canonical_json(obj: Any) -> bytes:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False).encode()


def schema_checksum(schema: Mapping[str, Any]) -> str:
    """The checksum of a schema: ``"sha256:"`` and the SHA-256 of its canonical JSON.

    Canonical: keys sorted, no whitespace, the ``checksum`` key left out. A change of any
    value (a rate, a channel name, a unit) changes it; reformatting the file does not.
    """
    return "sha256:" + hashlib.sha256(_canonical_json({k: v for k, v in schema.items() if k != "checksum"})).hexdigest()


def verify_schema_checksum(f: Path, schema: Mapping[str, Any]) -> bool:
    """Check a parsed ``schema.json`` against the checksum it carries.

    Returns
    -------
    bool
        True if it was verified, False if it has no checksum (written by an earlier version).

    Raises
    ------
    ChecksumError
        The schema was changed after it was written.
    """
    recorded = schema.get("checksum")
    if recorded is None:
        return False
    try:
        actual = schema_checksum(schema)
    except ValueError:  # NaN or inf edited in: no canonical JSON, and certainly not what was written
        actual = "(none: the file holds NaN or infinity)"
    if recorded != actual:
        raise ChecksumError(
            f,
            "key 'checksum'",
            f"expected {actual} (the checksum of the file's content), got {recorded!r}: "
            f"{SCHEMA_FILE} was changed after it was written; restore it or import the dataset again",
        )
    return True


def read_schema(path: str | PathLike[str], *, verify_checksum: bool = True) -> dict[str, Any]:
    """The parsed ``schema.json`` of the dataset at ``path``, checked for its required keys.

    Unless ``verify_checksum`` is false, a schema that carries a checksum is verified against
    it (:class:`ChecksumError` on a mismatch); one without (from an earlier version) is accepted.
    """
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
    if version not in READABLE_FORMAT_VERSIONS:
        raise DataFormatError(
            f,
            "key 'format_version'",
            f"expected one of {list(READABLE_FORMAT_VERSIONS)} (the formats this version of sensorimotor reads), "
            f"got {version!r}",
        )
    if verify_checksum:
        verify_schema_checksum(f, schema)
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
    if version >= 2:
        if not isinstance(schema["files"].get("previous_objects"), str):
            raise DataFormatError(f, "key 'files.previous_objects'", "expected a string")
        n = schema["files"].get("interactions_bytes")
        if not isinstance(n, int) or isinstance(n, bool) or n < 0:
            raise DataFormatError(f, "key 'files.interactions_bytes'", "expected a non-negative integer")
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
            words = [None if v is None else list(cast("tuple[str, ...]", v)) for v in values]
            cols[name] = pa.array(words, pa.list_(pa.string()))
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
        text = data["metadata"][i]
        try:
            meta = json.loads(text) if text and text != "{}" else {}
        except json.JSONDecodeError:
            raise DataFormatError(f, f"row {i}, column 'metadata'", "expected a JSON object") from None
        behavior, key = data["behavior"][i], data["key"][i]
        signals: list[str] = []
        features: list[str] = []
        for e in entries:
            if e["kind"] == "signal":
                signals.append(e["modality"])
            elif e["kind"] == "features":
                features.append(e["modality"])
            e["key"], e["behavior"] = key, behavior  # each entry is a dict of its own (to_pydict)
        records.append(
            InteractionRecord(
                id=iid,
                object=data["object"][i],
                behavior=behavior,
                trial=int(data["trial"][i]),
                signal_modalities=tuple(sorted(signals)),
                feature_modalities=tuple(sorted(features)),
                start=data["start"][i],
                end=data["end"][i],
                metadata=meta,
            )
        )
        arrays[iid] = entries
    return records, arrays


def log_header() -> bytes:
    """The start of an empty interactions log: the Arrow IPC stream's schema message."""
    return INTERACTIONS_SCHEMA.serialize().to_pybytes()


def log_batch(rows: list[dict[str, Any]]) -> bytes:
    """One commit's rows as the record-batch message it appends to the interactions log."""
    return pa.RecordBatch.from_pylist(rows, schema=INTERACTIONS_SCHEMA).serialize().to_pybytes()


def read_log_prefix(f: Path, nbytes: int, expected_sha: str) -> bytes:
    """The committed ``nbytes`` of the interactions log ``f``, checked against their SHA-256.

    What lies past them (a batch appended by a writer that did not commit it) is not read.
    """
    if not f.is_file():
        raise DataFormatError(f, None, "expected this manifest file (named in schema.json)")
    with f.open("rb") as fh:
        raw = fh.read(nbytes)
    if len(raw) < nbytes:
        raise DataFormatError(f, None, f"expected at least {nbytes} bytes (schema.json says so), found {len(raw)}")
    actual = hashlib.sha256(raw).hexdigest()
    if actual != expected_sha:
        raise ChecksumError(
            f, None, f"expected SHA-256 {expected_sha} of its first {nbytes} bytes (from schema.json), got {actual}"
        )
    return raw


def parse_log(raw: bytes, f: Path) -> pa.Table:
    """The interactions log's committed bytes as one table."""
    try:
        return pa.ipc.open_stream(pa.BufferReader(raw)).read_all()
    except (pa.ArrowException, OSError) as exc:
        raise DataFormatError(f, None, f"expected a readable Arrow IPC stream ({exc})") from None


def manifest_bytes(root: Path, schema: Mapping[str, Any], key: str) -> bytes:
    """The verified bytes of manifest ``key`` (``objects`` or ``interactions``) of one generation."""
    files = schema["files"]
    f = root / files[key]
    if key == "interactions" and int(schema["format_version"]) >= 2:
        return read_log_prefix(f, int(files["interactions_bytes"]), files["interactions_sha256"])
    if not f.is_file():
        raise DataFormatError(f, None, "expected this manifest file (named in schema.json)")
    raw = f.read_bytes()
    actual = hashlib.sha256(raw).hexdigest()
    if actual != files[f"{key}_sha256"]:
        raise ChecksumError(f, None, f"expected SHA-256 {files[key + '_sha256']} (from schema.json), got {actual}")
    return raw


def read_manifest(root: Path, schema: Mapping[str, Any], key: str) -> pa.Table:
    """Manifest ``key`` (``objects`` or ``interactions``) of the generation ``schema`` names, verified.

    Format 2's interactions manifest is an Arrow IPC stream (``interactions.arrows``), of which
    ``schema.json`` commits the first ``interactions_bytes``; the rest are Parquet files.
    """
    f = root / schema["files"][key]
    raw = manifest_bytes(root, schema, key)
    if key == "interactions" and int(schema["format_version"]) >= 2:
        return parse_log(raw, f)
    try:
        return pq.read_table(pa.BufferReader(raw))
    except (pa.ArrowException, OSError) as exc:
        raise DataFormatError(f, None, f"expected a readable Parquet file ({exc})") from None
