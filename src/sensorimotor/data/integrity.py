"""Full re-check of a stored dataset: schema, manifests, shapes and every array's checksum.

Unlike :func:`~sensorimotor.data.store.open_dataset`, which stops at the first problem,
:func:`validate_dataset` keeps going and reports every problem it finds.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from sensorimotor.data.checksums import array_sha256, file_sha256
from sensorimotor.data.records import ModalitySpec
from sensorimotor.data.store import (
    GENERATION_RETRIES,
    INTERACTIONS_SCHEMA,
    LOCK_FILE,
    SCHEMA_FILE,
    PackMaps,
    committed_checksum,
    legacy_temp_paths,
    lock_holder,
    orphaned_paths,
    read_feature_part,
    read_schema,
    specs_from_schema,
    stale_temp_paths,
    verify_schema_checksum,
)
from sensorimotor.data.store_reader import read_zarr_signal
from sensorimotor.data.store_schema import parse_log
from sensorimotor.errors import SensorimotorError


@dataclass(frozen=True)
class ValidationReport:
    """What :func:`validate_dataset` found."""

    path: str
    problems: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    arrays_checked: int = 0
    interactions: int = 0

    @property
    def ok(self) -> bool:
        return not self.problems

    def to_json(self) -> dict[str, Any]:
        return {
            "path": self.path,
            "ok": self.ok,
            "problems": list(self.problems),
            "warnings": list(self.warnings),
            "arrays_checked": self.arrays_checked,
            "interactions": self.interactions,
        }


@dataclass
class _Collector:
    root: Path
    problems: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    #: Format 2's packs, each array read into memory of its own (so the check holds one at a time).
    packs: PackMaps = field(init=False)

    def __post_init__(self) -> None:
        self.packs = PackMaps(self.root)

    def problem(self, where: str, message: str) -> None:
        self.problems.append(f"{where}: {message}")


def _read_table(c: _Collector, schema: dict[str, Any], key: str) -> pa.Table | None:
    """Manifest ``key``; a wrong checksum is a problem, and the table is still read if it can be."""
    files = schema["files"]
    f = c.root / files[key]
    if not f.is_file():
        c.problem(str(f), "missing (named in schema.json)")
        return None
    if key == "interactions" and int(schema["format_version"]) >= 2:
        n = int(files["interactions_bytes"])
        with f.open("rb") as fh:
            raw = fh.read(n)
        if len(raw) < n:
            c.problem(str(f), f"{len(raw)} bytes, fewer than the {n} that schema.json commits: it is truncated")
        elif hashlib.sha256(raw).hexdigest() != files["interactions_sha256"]:
            c.problem(str(f), f"SHA-256 of its first {n} bytes differs from the one recorded in schema.json")
        try:
            return parse_log(raw, f)
        except SensorimotorError as exc:
            c.problem(str(f), str(exc))
            return None
    if file_sha256(f) != files[f"{key}_sha256"]:
        c.problem(str(f), "SHA-256 differs from the one recorded in schema.json")
    try:
        return pq.read_table(f)
    except (pa.ArrowException, OSError) as exc:
        c.problem(str(f), f"not a readable Parquet file ({exc})")
        return None


def _check_objects(c: _Collector, table: pa.Table, rel: str, properties: Iterable[str]) -> set[str]:
    f = str(c.root / rel)
    cols = set(table.column_names)
    for col in ("name", "category", *properties):
        if col not in cols:
            c.problem(f, f"column {col!r} is missing")
    if "name" not in cols:
        return set()
    names = table.column("name").to_pylist()
    for name, n in Counter(names).items():
        if n > 1:
            c.problem(f, f"object {name!r} appears {n} times")
    if "category" in cols:
        for i, cat in enumerate(table.column("category").to_pylist()):
            if not cat:
                c.problem(f, f"row {i} ({names[i]!r}): empty category")
    return {n for n in names if n}


def _check_signal(c: _Collector, where: str, e: dict[str, Any], spec: ModalitySpec) -> None:
    path = c.root / e["path"]
    try:
        arr = c.packs.read(e, where) if e.get("offset") is not None else read_zarr_signal(path, where)
    except SensorimotorError as exc:
        c.problem(where, f"signal {path} is unreadable ({exc})")
        return
    if list(arr.shape) != list(e["shape"]):
        c.problem(where, f"signal shape {list(arr.shape)} differs from the manifest's {e['shape']}")
    if arr.ndim != 2 or (spec.channels is not None and arr.shape[1] != len(spec.channels)):
        c.problem(where, f"signal shape {list(arr.shape)}: expected (n_timepoints, {len(spec.channels or ())})")
    if arr.dtype.str != e["dtype"]:
        c.problem(where, f"signal dtype {arr.dtype.str} differs from the manifest's {e['dtype']}")
    if array_sha256(arr) != e["sha256"]:
        c.problem(where, "signal SHA-256 differs from the manifest")
    if not spec.allow_nan and np.issubdtype(arr.dtype, np.floating) and np.isnan(arr).any():
        c.problem(where, "signal has NaN values and the modality does not allow them")


def _check_beside(c: _Collector) -> None:
    """Warn of what killed writers left beside the dataset (temporary directories, a lock)."""
    moved_aside = not c.root.exists()
    for p in stale_temp_paths(c.root):
        if moved_aside and ".old-" in p.name:
            c.warnings.append(
                f"{p}: the dataset as it was before an interrupted overwrite; the next write of {c.root} moves it back"
            )
        else:
            c.warnings.append(f"{p}: left by an interrupted write (its process is gone); the next write removes it")
    for p in legacy_temp_paths(c.root):
        if moved_aside and ".old-" in p.name:
            c.warnings.append(
                f"{p}: the dataset as it was before an interrupted overwrite (by an earlier version); "
                f"rename it to {c.root} to get it back"
            )
        else:
            c.warnings.append(
                f"{p}: left by an interrupted write of an earlier version; remove it if no write is running"
            )


#: Feature parts read so far, by path relative to the dataset: the row index of each
#: interaction id and the matrix, or ``None`` for a part that could not be read.
_FeatureParts = dict[str, tuple[dict[str, int], np.ndarray] | None]


def _check_schema_checksum(c: _Collector, schema: dict[str, Any]) -> None:
    """A wrong checksum is a problem; no checksum at all (an older writer) only a warning."""
    try:
        if not verify_schema_checksum(c.root / SCHEMA_FILE, schema):
            c.warnings.append(
                f"{c.root / SCHEMA_FILE}: has no checksum (written by an earlier version), so an edit of it "
                "cannot be detected; the next write of this dataset adds one"
            )
    except SensorimotorError as exc:
        c.problems.append(str(exc))


def _check_counts(
    c: _Collector, schema: dict[str, Any], rows: list[dict[str, Any]], objects_table: pa.Table | None
) -> None:
    """Compare the counts recorded in schema.json with the manifests' row counts."""
    where = str(c.root / SCHEMA_FILE)
    if schema["counts"].get("interactions") != len(rows):
        c.problem(where, f"counts.interactions is {schema['counts'].get('interactions')}, manifest has {len(rows)}")
    if objects_table is not None and schema["counts"].get("objects") != objects_table.num_rows:
        c.problem(
            where,
            f"counts.objects is {schema['counts'].get('objects')}, manifest has {objects_table.num_rows}",
        )


def _check_unique_interactions(c: _Collector, f: str, rows: list[dict[str, Any]]) -> None:
    """Each interaction id, and each (object, behavior, trial), must appear once."""
    ids = Counter(r["id"] for r in rows)
    for iid, n in ids.items():
        if n > 1:
            c.problem(f, f"interaction id {iid!r} appears {n} times")
    triples = Counter((r["object"], r["behavior"], r["trial"]) for r in rows)
    for (o, b, t), n in triples.items():
        if n > 1:
            c.problem(f, f"({o!r}, {b!r}, trial {t}) appears {n} times")


def _check_row_fields(c: _Collector, where: str, r: dict[str, Any], objects: set[str], behaviors: set[str]) -> None:
    """The row's object, behavior and metadata, and that it has arrays at all."""
    if objects and r["object"] not in objects:
        c.problem(where, f"object {r['object']!r} is not in the objects manifest")
    if r["behavior"] not in behaviors:
        c.problem(where, f"behavior {r['behavior']!r} is not listed in schema.json")
    try:
        json.loads(r["metadata"] or "{}")
    except json.JSONDecodeError:
        c.problem(where, "metadata is not valid JSON")
    if not r["arrays"]:
        c.problem(where, "has no arrays")


def _feature_part(
    c: _Collector, where: str, rel: str, dimension: int, parts: _FeatureParts
) -> tuple[dict[str, int], np.ndarray] | None:
    """The feature part at ``rel``, read once; an unreadable part is reported at its first row."""
    if rel not in parts:
        try:
            part_ids, X = read_feature_part(c.root / rel, dimension)
            parts[rel] = ({iid: j for j, iid in enumerate(part_ids)}, X)
        except SensorimotorError as exc:
            c.problem(where, str(exc))
            parts[rel] = None
    return parts[rel]


def _check_feature_vector(
    c: _Collector, where: str, r: dict[str, Any], e: dict[str, Any], spec: ModalitySpec, parts: _FeatureParts
) -> None:
    """The interaction's row of its feature part: present, with the manifest's checksum, NaN only if allowed."""
    rel = e["path"]
    # The dimension of the vector's own context: a modality's behaviours may differ.
    packed = e.get("offset") is not None
    behavior = r["behavior"] if packed else (rel.split("/")[1] if rel.count("/") >= 3 else "")
    dimension = spec.feature_dimension(behavior)
    if dimension is None:
        c.problem(
            where, f"modality {e['modality']!r} has no feature dimension for behaviour {behavior!r} in schema.json"
        )
        return
    if list(e["shape"]) != [dimension]:
        c.problem(where, f"feature vector ({e['modality']}) shape {e['shape']} differs from the schema's [{dimension}]")
    if packed:
        try:
            v = c.packs.read(e, where)
        except SensorimotorError as exc:
            c.problem(where, f"feature vector ({e['modality']}) is unreadable ({exc})")
            return
        _check_vector(c, where, e, spec, v)
        return
    part = _feature_part(c, where, rel, dimension, parts)
    if part is None:
        return
    index, X = part
    if r["id"] not in index:
        c.problem(where, f"feature vector missing from {rel}")
        return
    _check_vector(c, where, e, spec, X[index[r["id"]]])


def _check_vector(c: _Collector, where: str, e: dict[str, Any], spec: ModalitySpec, v: np.ndarray) -> None:
    if array_sha256(v) != e["sha256"]:
        c.problem(where, f"feature vector ({e['modality']}) SHA-256 differs from the manifest")
    if not spec.allow_nan and np.isnan(v).any():
        c.problem(where, f"feature vector ({e['modality']}) has NaN values")


def _check_arrays(
    c: _Collector, where: str, r: dict[str, Any], modalities: dict[str, ModalitySpec], parts: _FeatureParts
) -> int:
    """Check every array entry of one interaction row; returns how many entries it has."""
    n_arrays = 0
    for e in r["arrays"] or []:
        n_arrays += 1
        spec = modalities.get(e["modality"])
        if spec is None:
            c.problem(where, f"modality {e['modality']!r} is not in schema.json")
            continue
        if e["kind"] == "signal":
            _check_signal(c, where, e, spec)
        elif e["kind"] == "features":
            _check_feature_vector(c, where, r, e, spec, parts)
        else:
            c.problem(where, f"unknown array kind {e['kind']!r}")
    return n_arrays


def _warn_orphans(c: _Collector, writer: int | None) -> None:
    """Warn of files inside the dataset that no manifest names (``writer``: the live writer's PID)."""
    try:
        orphans = orphaned_paths(c.root)
    except SensorimotorError as exc:
        c.warnings.append(str(exc))
        return
    if writer is not None:
        if orphans:
            c.warnings.append(
                f"{c.root}: {len(orphans)} files written since by the writer (PID {writer}) are not committed yet; "
                "they are not part of the dataset until it commits them"
            )
        return
    for p in orphans:
        c.warnings.append(f"{p}: not referenced by any manifest (left by an interrupted write; ignored)")


def validate_dataset(
    path: str | PathLike[str], *, progress: Callable[[Iterable[Any], int], Iterable[Any]] | None = None
) -> ValidationReport:
    """Re-check a stored dataset completely and report every problem found.

    A dataset that a live writer is appending to (``simulate`` running) is checked as one
    committed generation: the one ``schema.json`` names when the check starts, checked again
    on the newest generation if a commit replaced it meanwhile; the report says a writer is
    at work, and what it has written but not committed is not called an orphan.

    Parameters
    ----------
    path : path-like
        The dataset directory.
    progress : callable, optional
        ``progress(iterable, total)`` wraps the per-interaction loop (e.g. a progress bar).
    """
    root = Path(path)
    for _ in range(GENERATION_RETRIES):
        started = committed_checksum(root)
        report = _validate_once(root, progress)
        if report.ok or started is None or committed_checksum(root) == started:
            break  # a problem while a commit replaced the generation: check the new one
    writer = lock_holder(root / LOCK_FILE) if root.is_dir() else None
    if writer is not None:
        note = (
            f"{root}: a writer (PID {writer}) is appending to this dataset: this is its last committed "
            f"generation ({report.interactions} interactions), and it is still growing"
        )
        report = dataclasses.replace(report, warnings=(note, *report.warnings))
    return report


def _validate_once(
    root: Path, progress: Callable[[Iterable[Any], int], Iterable[Any]] | None
) -> ValidationReport:
    """One pass of :func:`validate_dataset` over the generation committed when it starts."""
    c = _Collector(root)
    _check_beside(c)
    try:
        # The checksum is checked below, as one problem among the others.
        schema = read_schema(root, verify_checksum=False)
        _, modalities, properties = specs_from_schema(schema, root / SCHEMA_FILE)
    except SensorimotorError as exc:
        return ValidationReport(str(root), problems=(str(exc),), warnings=tuple(c.warnings))
    _check_schema_checksum(c, schema)
    files = schema["files"]
    objects_table = _read_table(c, schema, "objects")
    objects = _check_objects(c, objects_table, files["objects"], properties) if objects_table is not None else set()
    table = _read_table(c, schema, "interactions")
    if table is None:
        return ValidationReport(str(root), tuple(c.problems), tuple(c.warnings))
    f = str(root / files["interactions"])
    missing = [col for col in INTERACTIONS_SCHEMA.names if col not in table.column_names]
    if missing:
        c.problem(f, f"columns {missing} are missing")
        return ValidationReport(str(root), tuple(c.problems), tuple(c.warnings))
    rows = table.to_pylist()
    _check_counts(c, schema, rows, objects_table)
    behaviors = set(schema["behaviors"])
    _check_unique_interactions(c, f, rows)
    parts: _FeatureParts = {}
    n_arrays = 0
    loop: Iterable[dict[str, Any]] = progress(rows, len(rows)) if progress else rows
    for i, r in enumerate(loop):
        where = f"{f}: row {i} (interaction {r['id']!r})"
        _check_row_fields(c, where, r, objects, behaviors)
        n_arrays += _check_arrays(c, where, r, modalities, parts)
    _warn_orphans(c, lock_holder(root / LOCK_FILE))
    return ValidationReport(str(root), tuple(c.problems), tuple(c.warnings), n_arrays, len(rows))
