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
rewritten. The generation before stays on disk for readers that read the previous
``schema.json`` (the one before that is removed), and a reader that finds its generation
gone all the same starts again on the newest (:func:`read_one_generation`), so a reader of a
dataset that ``simulate`` is growing sees one committed generation, whole. Arrays left by
an interrupted append are not in any manifest: readers ignore them, ``validate`` reports
them and the next writer removes them.

Every byte a reader sees is covered by a SHA-256: ``schema.json`` carries the checksum of
its own canonical JSON, the sums of the two manifests, and the manifests the sum of every
array; readers verify each array the first time they read it.

A whole-dataset write (:func:`write_dataset`, :func:`create_dataset`) builds the dataset in
a hidden sibling directory and renames it into place, holding a lock file beside DEST
(``.<name>.lock``) from before the build until after the rename, so that two writers of one
DEST cannot both succeed. Temporary names carry their writer's PID
(``.<name>.new-<pid>-<token>``): what a killed writer leaves is recognised and removed by
the next writer of that DEST. ``--overwrite`` replaces only a dataset of ours (or an empty
directory), never a user's files.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import secrets
import shutil
import stat
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import asdict
from functools import lru_cache
from os import PathLike
from pathlib import Path
from typing import Any, TypeVar, cast

try:
    import fcntl
except ImportError:  # not POSIX: fall back to PID lock files without a kernel lock
    fcntl = None  # type: ignore[assignment]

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
from sensorimotor.errors import ChecksumError, DataFormatError, DatasetNotFoundError, SensorimotorError, one_line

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


#: A temporary name of ours beside a path: ``.<stem>.<tag>-<pid>-<token>``.
_TMP_NAME = re.compile(r"^\.(?P<stem>.+)\.(?P<tag>new|old|tmp)-(?P<pid>[0-9]+)-(?P<token>[0-9a-f]{8})$")
#: The same of versions before the PID was in the name (the owner cannot be told).
_LEGACY_TMP_NAME = re.compile(r"^\.(?P<stem>.+)\.(?P<tag>new|old)-(?P<token>[0-9a-f]{8})$")
#: Longer names are shortened in temporary names: a file name has at most 255 bytes.
_MAX_STEM_BYTES = 160


# -- small file helpers -------------------------------------------------------------
def _sibling_stem(name: str) -> str:
    """``name`` as it appears in its temporary siblings' names: shortened, but still unique."""
    raw = name.encode()
    if len(raw) <= _MAX_STEM_BYTES:
        return name
    return raw[:64].decode(errors="ignore") + "~" + hashlib.sha256(raw).hexdigest()[:16]


def _tmp_sibling(path: Path, tag: str) -> Path:
    # The writer's PID in the name lets a later writer tell a killed writer's leftovers
    # (removed) from a live writer's (kept).
    return path.with_name(f".{_sibling_stem(path.name)}.{tag}-{os.getpid()}-{secrets.token_hex(4)}")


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


# -- locks --------------------------------------------------------------------------
class _LockFile:
    """An exclusive lock on a file that holds its owner's PID.

    The lock itself is the kernel's (``flock``): it is released when its owner dies, however
    it dies, so a killed writer's lock never blocks the next one and two writers that both
    find a stale lock cannot both take it over. The PID is only for the message.
    """

    def __init__(self, path: Path, owner: str | PathLike[str]) -> None:
        self.path = path
        self.owner = owner  # what the lock protects, for the message
        self._fd: int | None = None

    def acquire(self) -> None:
        """Take the lock, or raise :class:`SensorimotorError` naming the live holder's PID."""
        if fcntl is None:
            self._acquire_by_pid()
            return
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                pid = _read_pid(fd)
                os.close(fd)
                raise self._busy(pid) from None
            # The holder may have released (unlinked) the file between our open and our
            # flock: then we hold a lock on a file nobody else will open, and must retry.
            try:
                current = os.stat(self.path).st_ino
            except FileNotFoundError:
                current = None
            if current != os.fstat(fd).st_ino:
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.write(fd, str(os.getpid()).encode())
            self._fd = fd
            return

    def _acquire_by_pid(self) -> None:
        try:
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            pid = lock_holder(self.path)
            if pid is not None:
                raise self._busy(pid) from None
            self.path.unlink(missing_ok=True)
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        os.write(fd, str(os.getpid()).encode())
        self._fd = fd

    def _busy(self, pid: int) -> SensorimotorError:
        who = f"another process (pid {pid})" if pid else "another process"
        return SensorimotorError(f"{self.owner}: {who} is writing this dataset; try again when it has finished")

    def release(self) -> None:
        """Give the lock back and remove its file (unless the file is no longer ours)."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            if os.stat(self.path).st_ino == os.fstat(fd).st_ino:
                self.path.unlink()
        except FileNotFoundError:
            pass  # moved away with its directory (a replaced dataset) or removed
        finally:
            os.close(fd)


def _read_pid(fd: int) -> int:
    try:
        return int(os.pread(fd, 32, 0).decode().strip() or "0")
    except (OSError, ValueError, UnicodeDecodeError):
        return 0


def lock_holder(path: str | PathLike[str]) -> int | None:
    """The PID of the live process that holds the lock file at ``path``, or None if it is free.

    A lock file left by a process that died is free. The PID is 0 when the holder is alive
    but its PID could not be read.
    """
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None
    try:
        pid = _read_pid(fd)
        if fcntl is None:
            return pid if pid and _pid_alive(pid) else None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return pid
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


#: Destination locks this process holds, by lock path: the holding thread's id. A writer
#: that holds DEST (import_dataset, around loading and saving) may call another (save_dataset).
_HELD_DESTINATIONS: dict[str, int] = {}


# -- destinations -------------------------------------------------------------------
def _lstat(path: Path) -> os.stat_result | None:
    try:
        return os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None


def empty_or_marked(root: Path, marker: str, format_name: str, *, max_bytes: int) -> bool:
    """Whether directory ``root`` is empty, or holds our JSON ``marker`` file of ``format_name``.

    The marker must be a regular file (not a link) of at most ``max_bytes`` holding a JSON
    object whose ``"format"`` is ``format_name``: what says a directory is one of ours that
    ``--overwrite`` may replace (a dataset's ``schema.json``, an export's ``export.json``).
    """
    if not any(root.iterdir()):
        return True
    f = root / marker
    st = _lstat(f)
    if st is None or not stat.S_ISREG(st.st_mode) or st.st_size > max_bytes:
        return False
    try:
        content = json.loads(f.read_bytes())
    except (OSError, ValueError):
        return False
    return isinstance(content, dict) and content.get("format") == format_name


def _is_replaceable(root: Path) -> bool:
    """Whether ``--overwrite`` may replace the directory ``root``: a dataset of ours, or empty."""
    return empty_or_marked(root, SCHEMA_FILE, FORMAT_NAME, max_bytes=64 << 20)


#: What ``overwrite`` refuses to replace, after "<path>: " (see :func:`_check_destination`).
DATASET_REFUSAL = (
    f"not a sensorimotor dataset (no {SCHEMA_FILE} of ours); "
    "refusing to overwrite it: overwrite replaces only a dataset or an empty directory"
)


def _check_destination(
    root: Path,
    shown: str | PathLike[str],
    *,
    overwrite: bool,
    replaceable: Callable[[Path], bool] = _is_replaceable,
    refusal: str = DATASET_REFUSAL,
) -> None:
    """Raise unless a dataset may be written at ``root``: a new path, or (with ``overwrite``) ours.

    ``shown`` is the path as the user gave it, for the messages. ``replaceable`` says which
    existing directories ``overwrite`` may replace (by default a dataset of ours or an empty
    one), and ``refusal`` the message for the others. OSError (a name too long, no
    permission) propagates for the caller to report.
    """
    st = _lstat(root)
    if st is not None:
        if stat.S_ISLNK(st.st_mode):
            if overwrite:
                raise SensorimotorError(
                    f"{shown}: is a symbolic link; refusing to replace it (give the directory it points to)"
                )
            raise SensorimotorError(f"{shown}: already exists (pass overwrite to replace it)")
        if not stat.S_ISDIR(st.st_mode):
            raise SensorimotorError(
                f"{shown}: is a file, not a dataset directory; expected a new path (or a dataset to overwrite)"
            )
        if not overwrite:
            raise SensorimotorError(f"{shown}: already exists (pass overwrite to replace it)")
        if not replaceable(root):
            raise SensorimotorError(f"{shown}: {refusal}")
        return
    for parent in root.parents:
        try:
            pst = os.stat(parent)
        except (FileNotFoundError, NotADirectoryError):
            continue
        if not stat.S_ISDIR(pst.st_mode):
            raise SensorimotorError(f"{shown}: cannot be created: {parent} is a file, not a directory")
        return


def _make_dirs(path: Path) -> list[Path]:
    """Create ``path`` and its missing parents; return those created, outermost first."""
    missing: list[Path] = []
    for p in (path, *path.parents):
        if os.path.lexists(p):
            break
        missing.append(p)
    made: list[Path] = []
    for p in reversed(missing):
        try:
            p.mkdir()
        except FileExistsError:
            continue
        made.append(p)
    return made


def _remove_dirs(made: list[Path]) -> None:
    for p in reversed(made):
        with contextlib.suppress(OSError):
            p.rmdir()  # only if still empty: something else may have been put there since


def _our_temp_siblings(root: Path) -> Iterator[tuple[Path, re.Match[str]]]:
    stem = _sibling_stem(root.name)
    try:
        entries = list(root.parent.iterdir())
    except OSError:
        return
    for p in sorted(entries):
        m = _TMP_NAME.match(p.name)
        if m and m["stem"] == stem:
            yield p, m


def stale_temp_paths(path: str | PathLike[str]) -> list[Path]:
    """What killed writers of the dataset at ``path`` left beside it.

    Temporary directories of ours whose writer (the PID in their name) is dead, and a lock
    file nobody holds. The next write of this dataset removes them (a dataset moved aside by a
    killed overwrite is moved back if nothing replaced it); they never affect reading.
    """
    root = Path(os.path.abspath(path))
    if not root.name:
        return []
    out = [p for p, m in _our_temp_siblings(root) if not _pid_alive(int(m["pid"]))]
    lock = _destination_lock_path(root)
    if lock.is_file() and lock_holder(lock) is None:
        out.append(lock)
    return sorted(out)


def legacy_temp_paths(path: str | PathLike[str]) -> list[Path]:
    """Temporary directories beside ``path`` named by versions that did not record their writer."""
    root = Path(os.path.abspath(path))
    if not root.name:
        return []
    stem = _sibling_stem(root.name)
    try:
        entries = sorted(root.parent.iterdir())
    except OSError:
        return []
    return [p for p in entries if (m := _LEGACY_TMP_NAME.match(p.name)) and m["stem"] == stem]


def _remove_stale_temps(root: Path) -> None:
    """Remove what killed writers of ``root`` left beside it (the caller holds its lock)."""
    for p, m in _our_temp_siblings(root):
        if _pid_alive(int(m["pid"])):
            continue
        if m["tag"] == "old" and not os.path.lexists(root):
            # Killed between moving the old dataset aside and moving the new one in: the
            # old one is the user's dataset, so it goes back (or, failing that, stays).
            with contextlib.suppress(OSError):
                os.replace(p, root)
            continue
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                p.unlink()


def _destination_lock_path(root: Path) -> Path:
    return root.with_name(f".{_sibling_stem(root.name)}.lock")


def check_not_source(dest: str | PathLike[str], src: str | PathLike[str]) -> None:
    """Raise unless ``dest`` is neither ``src`` nor a directory that holds it.

    Writing a dataset there would replace (with ``overwrite``, delete) what it is made from.
    """

    def resolved(p: str | PathLike[str]) -> Path:
        # Resolved, so that another spelling of the same directory (a symlink, "..") is caught;
        # a symlink loop cannot be resolved (RuntimeError) and is left for its reader to report.
        try:
            return Path(p).resolve()
        except (OSError, RuntimeError):
            return Path(os.path.abspath(p))

    src_resolved, dest_resolved = resolved(src), resolved(dest)
    if dest_resolved == src_resolved or dest_resolved in src_resolved.parents:
        raise SensorimotorError(
            f"{dest}: is the source {src} or holds it; refusing to write the dataset there (choose another DEST)"
        )


def _create_error(shown: str | PathLike[str], exc: OSError) -> SensorimotorError:
    return SensorimotorError(f"{shown}: cannot be created ({exc.strerror or exc})")


@contextlib.contextmanager
def reserve_destination(
    path: str | PathLike[str],
    *,
    overwrite: bool = False,
    replaceable: Callable[[Path], bool] = _is_replaceable,
    refusal: str = DATASET_REFUSAL,
) -> Iterator[Path]:
    """Hold a dataset destination for one writer, from before its build until after its rename.

    ``replaceable`` and ``refusal`` say what ``overwrite`` may replace (see
    :func:`_check_destination`): another kind of directory of ours, such as an export, gives
    its own. On entering: check that a dataset may be written at ``path`` (see :func:`write_dataset`),
    create its missing parents, take the lock beside it and remove what killed writers of it
    left. On leaving by an error, the parents it created are removed again. A thread that
    holds a destination may reserve it again (``import_dataset`` holds it while it loads and
    saves).

    Yields
    ------
    Path
        ``path`` made absolute (not resolved: a symlink in it stays).

    Raises
    ------
    SensorimotorError
        ``path`` may not be written (it exists, is a file, is under a file, cannot be created,
        or is not a dataset of ours to overwrite), or another process is writing it.
    """
    shown = path
    root = Path(os.path.abspath(path))
    try:
        _check_destination(root, shown, overwrite=overwrite, replaceable=replaceable, refusal=refusal)
        if not root.name:  # "/" of all things, and not a dataset of ours
            raise SensorimotorError(f"{shown}: expected a directory that a dataset can be written to")
        lock = _LockFile(_destination_lock_path(root), shown)
        key = str(lock.path)
        nested = _HELD_DESTINATIONS.get(key) == threading.get_ident()
        made = [] if nested else _make_dirs(root.parent)
    except OSError as exc:
        raise _create_error(shown, exc) from None
    if nested:
        yield root
        return
    try:
        try:
            lock.acquire()
        except OSError as exc:
            raise _create_error(shown, exc) from None
        _HELD_DESTINATIONS[key] = threading.get_ident()
        try:
            try:
                _remove_stale_temps(root)
                # Again, under the lock: another writer may have finished in the meantime,
                # and a name too long shows only once its parent exists.
                _check_destination(root, shown, overwrite=overwrite, replaceable=replaceable, refusal=refusal)
            except OSError as exc:
                raise _create_error(shown, exc) from None
            # An appending writer holds the dataset's own lock: fail now, not after the build
            # (the final rename checks again, holding that lock).
            pid = lock_holder(root / LOCK_FILE) if overwrite and root.is_dir() else None
            if pid is not None:
                raise _LockFile(root / LOCK_FILE, shown)._busy(pid)
            yield root
        finally:
            del _HELD_DESTINATIONS[key]
            lock.release()
    except BaseException:
        if not os.path.lexists(root):
            _remove_dirs(made)
        raise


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
    if version != FORMAT_VERSION:
        raise DataFormatError(
            f, "key 'format_version'", f"expected {FORMAT_VERSION} (this version of sensorimotor), got {version!r}"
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
        raise ChecksumError(f, None, f"expected SHA-256 {expected_sha} (from schema.json), got {actual}")
    try:
        return pq.read_table(f)
    except (pa.ArrowException, OSError) as exc:
        raise DataFormatError(f, None, f"expected a readable Parquet file ({exc})") from None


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
        for iid, entries in arrays.items():
            for e in entries:
                if e["kind"] == "features":
                    behavior = e["path"].split("/")[1]
                    self._feature_entries.setdefault((behavior, e["modality"]), {})[iid] = (e["path"], e["sha256"])
        # Signals whose SHA-256 was checked: each is hashed once however often it is read.
        self._verified: set[tuple[str, str]] = set()
        self.load_features = lru_cache(maxsize=64)(self._load_features)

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
        try:
            arr = cast(np.ndarray, zarr.open_array(str(path), mode="r")[...])  # a 2-D signal: an ndarray
        except MemoryError:
            raise
        except Exception as exc:  # zarr and its codecs raise many types for a damaged store (Zstd: RuntimeError)
            raise DataFormatError(path, where, f"expected a readable Zarr array ({one_line(exc)})") from None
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
                actual = array_sha256(X[i])
                if actual != want[1]:
                    raise ChecksumError(
                        path,
                        f"interaction {iid!r}, modality {modality!r}",
                        f"expected SHA-256 {want[1]} (from the manifest), got {actual}: the stored vector is damaged",
                    )
                out[iid] = X[i]
        for iid, (rel, _) in expected.items():
            if iid not in out:
                raise DataFormatError(
                    self._root / rel,
                    f"interaction {iid!r}, modality {modality!r}",
                    "expected its feature vector in this part file (the manifest names it)",
                )
        return out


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
        return str(read_schema(root, verify_checksum=False).get("checksum"))
    except (SensorimotorError, OSError):
        return None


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


def _write_error(shown: str | PathLike[str], exc: OSError) -> SensorimotorError:
    where = f": {exc.filename}" if exc.filename else ""
    return SensorimotorError(f"{shown}: cannot be written ({exc.strerror or exc}{where}); it was left as it was")


def _replace_dir(new: Path, dest: Path, shown: str | PathLike[str]) -> None:
    """Move the finished dataset ``new`` to ``dest`` (replacing a dataset there)."""
    if not os.path.lexists(dest):
        os.replace(new, dest)
        return
    # An appending writer holds the dataset's own lock: it must not see its directory vanish.
    lock = _LockFile(dest / LOCK_FILE, shown)
    lock.acquire()
    try:
        old = _tmp_sibling(dest, "old")
        os.replace(dest, old)
        try:
            os.replace(new, dest)
        except BaseException:
            os.replace(old, dest)
            raise
    finally:
        lock.release()
    shutil.rmtree(old, ignore_errors=True)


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
        # The generation just replaced stays for readers that read its schema.json (see
        # read_one_generation); the one before it goes.
        for name in _previous_manifests(self._generation - 1):
            if name not in (old["objects"], old["interactions"]):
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
    except (PermissionError, OverflowError):
        return True  # alive but not ours, or no PID at all: either way, not to be touched
    return True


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


def iter_array_entries(path: str | PathLike[str]) -> Iterator[tuple[str, dict[str, Any]]]:
    """(interaction id, array entry) for every array in the committed manifest."""
    root = Path(path)
    schema = read_schema(root)
    table = pq.read_table(root / schema["files"]["interactions"])
    for iid, entries in zip(table.column("id").to_pylist(), table.column("arrays").to_pylist(), strict=True):
        for e in entries or []:
            yield iid, e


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
    """
    root = Path(path)
    schema = read_schema(root)
    files = schema["files"]
    h = hashlib.sha256(b"sensorimotor-dataset-fingerprint/2\n")
    h.update(_canonical_json({k: v for k, v in schema.items() if k not in _STORAGE_SCHEMA_KEYS}))
    for key in ("objects", "interactions"):
        f = root / files[key]
        if not f.is_file():
            raise DataFormatError(f, None, "expected this manifest file (named in schema.json)")
        raw = f.read_bytes()  # one read: hashed, then parsed
        actual = hashlib.sha256(raw).hexdigest()
        if actual != files[f"{key}_sha256"]:
            raise ChecksumError(f, None, f"expected SHA-256 {files[key + '_sha256']} (from schema.json), got {actual}")
        rows = pq.read_table(pa.BufferReader(raw)).to_pylist()
        if key == "interactions":
            rows = sorted((_content_row(r) for r in rows), key=lambda r: str(r["id"]))
        else:
            rows = sorted(rows, key=lambda r: str(r["name"]))
        h.update(json.dumps(rows, sort_keys=True, separators=(",", ":"), ensure_ascii=False, default=str).encode())
    return h.hexdigest()


def legacy_dataset_fingerprint(path: str | PathLike[str]) -> str:
    """The fingerprint of sensorimotor before content-only fingerprints (of the files as stored).

    Kept so that a run started before the change still resumes: the runner accepts a run
    directory whose ``run.json`` holds this value for the same dataset (and then records
    :func:`dataset_fingerprint` in its place).
    """
    root = Path(path)
    schema = read_schema(root)
    files = schema["files"]
    h = hashlib.sha256(b"sensorimotor-dataset-fingerprint/1\n")
    h.update(_canonical_json({k: v for k, v in schema.items() if k != "checksum"}))
    for key in ("objects", "interactions"):
        h.update(file_sha256(root / files[key]).encode())
    return h.hexdigest()


#: Schema keys that say where the data are stored, not what they are (:func:`dataset_fingerprint`).
_STORAGE_SCHEMA_KEYS = frozenset({"checksum", "files", "generation"})


def _content_row(row: Mapping[str, Any]) -> dict[str, Any]:
    """An interaction's manifest row without its storage key and array paths, arrays in a fixed order."""
    arrays = [{k: v for k, v in a.items() if k != "path"} for a in row.get("arrays") or ()]
    return {k: v for k, v in row.items() if k not in ("key", "arrays")} | {
        "arrays": sorted(arrays, key=lambda a: (str(a.get("modality")), str(a.get("kind"))))
    }
