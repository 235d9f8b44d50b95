"""File-system primitives: atomic writes, lock files, temporary siblings and reserved destinations.

The lowest part of the data layer, so every layer may use it: :func:`atomic_open` and
:func:`atomic_write_bytes` are the package's one way to replace a file so that a reader sees
the old file or the new one, whole, never a part (a temporary sibling, fsync, ``os.replace``).

A whole-dataset write builds the dataset in a hidden sibling directory and renames it into
place, holding a lock file beside DEST (``.<name>.lock``) from before the build until after
the rename (:func:`reserve_destination`), so that two writers of one DEST cannot both succeed.
Temporary names carry their writer's PID (``.<name>.new-<pid>-<token>``): what a killed writer
leaves is recognised and removed by the next writer of that DEST. ``--overwrite`` replaces
only a dataset of ours (or an empty directory), never a user's files.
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
from collections.abc import Callable, Iterator
from os import PathLike
from pathlib import Path
from typing import IO, Any

try:
    import fcntl
except ImportError:  # not POSIX: fall back to PID lock files without a kernel lock
    fcntl = None  # type: ignore[assignment]

from sensorimotor.data.store_layout import FORMAT_NAME, LOCK_FILE, SCHEMA_FILE
from sensorimotor.errors import SensorimotorError

#: A temporary name of ours beside a path: ``.<stem>.<tag>-<pid>-<token>``.
_TMP_NAME = re.compile(r"^\.(?P<stem>.+)\.(?P<tag>new|old|tmp)-(?P<pid>[0-9]+)-(?P<token>[0-9a-f]{8})$")
#: The same of versions before the PID was in the name (the owner cannot be told).
_LEGACY_TMP_NAME = re.compile(r"^\.(?P<stem>.+)\.(?P<tag>new|old)-(?P<token>[0-9a-f]{8})$")
#: Longer names are shortened in temporary names: a file name has at most 255 bytes.
_MAX_STEM_BYTES = 160


# -- temporary siblings and atomic writes -------------------------------------------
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


@contextlib.contextmanager
def atomic_open(path: Path, mode: str = "wb", *, encoding: str | None = None) -> Iterator[IO[Any]]:
    """Open a temporary sibling of ``path`` for writing; leaving the block replaces ``path`` with it.

    What is written goes to ``.<name>.tmp-<pid>-<token>`` beside ``path``. Leaving the block
    normally flushes it to disk (fsync) and renames it over ``path`` in one step
    (``os.replace``); leaving it by an error removes it, and ``path`` stays as it was. The
    directory of ``path`` must exist.

    Parameters
    ----------
    path : Path
        The file to write.
    mode : str
        ``"wb"`` (bytes) or ``"w"`` (text, in ``encoding``).
    """
    tmp = _tmp_sibling(path, "tmp")
    try:
        with open(tmp, mode, encoding=encoding) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` through a temporary file and a rename; its directory must exist."""
    with atomic_open(path, "w", encoding="utf-8") as f:
        f.write(text)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename, creating missing parents."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path) as f:
        f.write(data)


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


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True  # alive but not ours, or no PID at all: either way, not to be touched
    return True


# -- destinations -------------------------------------------------------------------
def _lstat(path: Path) -> os.stat_result | None:
    try:
        return os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None


def json_marker(path: Path, *, max_bytes: int) -> dict[str, Any] | None:
    """The JSON object in ``path`` if it is a regular file (not a link) of at most ``max_bytes``, else ``None``.

    What a marker file of ours must be (a dataset's ``schema.json``, a run's ``run.json``):
    anything else - missing, a link, a directory, too large, not JSON, not an object - is
    no marker, never an error.
    """
    try:
        st = os.lstat(path)
        if not stat.S_ISREG(st.st_mode) or st.st_size > max_bytes:
            return None
        content = json.loads(path.read_bytes())
    except (OSError, ValueError, RecursionError):
        return None
    return content if isinstance(content, dict) else None


def empty_or_marked(root: Path, marker: str, format_name: str, *, max_bytes: int) -> bool:
    """Whether directory ``root`` is empty, or holds our JSON ``marker`` file of ``format_name``.

    The marker must be a regular file (not a link) of at most ``max_bytes`` holding a JSON
    object whose ``"format"`` is ``format_name`` (:func:`json_marker`): what says a directory
    is one of ours that ``--overwrite`` may replace (a dataset's ``schema.json``, an export's
    ``export.json``).
    """
    if not any(root.iterdir()):
        return True
    content = json_marker(root / marker, max_bytes=max_bytes)
    return content is not None and content.get("format") == format_name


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


def check_not_source(dest: str | PathLike[str], src: str | PathLike[str], *, src_is_dataset: bool = False) -> None:
    """Raise unless ``dest`` is neither ``src`` nor a directory that holds it (nor, for a dataset, inside it).

    Writing a dataset there would replace (with ``overwrite``, delete) what it is made from.
    Inside a stored dataset (``src_is_dataset``), the next writer of ``src`` would remove it
    as a file that no manifest names.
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
    if src_is_dataset and src_resolved in dest_resolved.parents:
        raise SensorimotorError(f"{dest}: is inside the source {src}; refusing to write there (choose another DEST)")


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


# -- moving a finished directory into place -----------------------------------------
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
