"""Converting a stored dataset of an earlier format to the current one (``sensorimotor data migrate``).

The source is read as it is (every array verified against its SHA-256 as it is read), written
to the destination in the current format one interaction at a time, in bounded memory, and
the destination is then checked whole: its fingerprint (every row, every array's dtype, shape
and SHA-256) must equal the source's, and every array it stores must match its sum. The source
is never changed.
"""

from __future__ import annotations

import dataclasses
import shutil
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from os import PathLike
from typing import Any, TypeVar

from sensorimotor.data.integrity import validate_dataset
from sensorimotor.data.records import FORMAT_VERSION
from sensorimotor.data.store import dataset_fingerprint, open_dataset, read_schema, save_dataset
from sensorimotor.errors import SensorimotorError

_T = TypeVar("_T")


@dataclass(frozen=True)
class MigrationReport:
    """What :func:`migrate_dataset` wrote.

    Attributes
    ----------
    source, dest : str
        The two dataset directories.
    from_version, to_version : int
        The source's format version and the destination's.
    interactions, arrays : int
        How many interactions were converted, and how many arrays the destination's check read.
    fingerprint : str
        The content fingerprint both datasets share (:func:`~sensorimotor.data.store.dataset_fingerprint`).
    """

    source: str
    dest: str
    from_version: int
    to_version: int
    interactions: int
    arrays: int
    fingerprint: str

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def _passthrough(items: Iterable[_T], total: int, desc: str) -> Iterable[_T]:
    return items


def migrate_dataset(
    src: str | PathLike[str],
    dest: str | PathLike[str],
    *,
    overwrite: bool = False,
    progress: Callable[[Iterable[Any], int, str], Iterable[Any]] = _passthrough,
) -> MigrationReport:
    """Write the dataset at ``src`` to ``dest`` in the current format, and check that nothing changed.

    A dataset already in the current format is copied the same way (a compaction: one pack
    per context and ~256 MiB, the interactions log in large batches).

    Parameters
    ----------
    src : path-like
        A stored dataset, of any format this version reads.
    dest : path-like
        A new directory (or, with ``overwrite``, a dataset of ours); never ``src`` or a
        directory inside it.
    progress : callable, optional
        ``progress(iterable, total, description)`` wraps the copy and the check.

    Raises
    ------
    SensorimotorError
        ``dest`` may not be written, an array of ``src`` is damaged (nothing is then left at
        ``dest``), or the written dataset differs from the source.
    """
    version = int(read_schema(src)["format_version"])
    source = open_dataset(src)
    expected = dataset_fingerprint(src)

    save_dataset(source, dest, overwrite=overwrite, wrap=lambda items: progress(items, len(source), "migrating"))
    got = dataset_fingerprint(dest)
    report = validate_dataset(dest, progress=lambda items, total: progress(items, total, "checking"))
    if got != expected or not report.ok:
        shutil.rmtree(dest, ignore_errors=True)  # what we wrote, and it is wrong: the source stays as it was
        why = report.problems[0] if not report.ok else f"its fingerprint {got[:16]} is not the source's {expected[:16]}"
        raise SensorimotorError(
            f"{dest}: the converted dataset differs from {src} ({why}), so it was removed; "
            "this is a bug in sensorimotor: keep the source and report it"
        )
    return MigrationReport(
        source=str(src),
        dest=str(dest),
        from_version=version,
        to_version=FORMAT_VERSION,
        interactions=len(source),
        arrays=report.arrays_checked,
        fingerprint=got,
    )


__all__ = ["MigrationReport", "migrate_dataset"]
