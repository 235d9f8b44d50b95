"""Pack files (format 2): many interactions' arrays, one after another, in one file per context.

A pack holds the arrays of one context and kind (``packs/signals/<behavior>+<modality>+<token>.bin``
or ``packs/features/...``) as their raw C-order bytes, back to back, in the dtype the manifest
records. The interactions manifest gives each array its pack, ``offset`` and ``nbytes`` besides
its dtype, shape and SHA-256. A reader reads a signal into memory of its own, one read of its
bytes, and maps a context's feature vectors' packs into memory once, a vector being a view of its
bytes (:class:`PackMaps`). A writer only appends: an array written and not yet
committed lies past every committed offset, where no reader looks, and the next writer cuts
it off (:func:`committed_extents`). A pack is closed once it passes :data:`PACK_BYTES` and the next
array of its context starts a new one, so the dataset has a file per ~256 MiB, not one per
interaction (format 1 had 16 file-system entries per interaction).

Raw bytes, not a container format: an array is read at the disk's speed, with no copy, and the
manifest (Arrow IPC) is what says where each array is; any tool reads an array with
``numpy.fromfile(pack, dtype, count, offset=offset)``.
"""

from __future__ import annotations

import contextlib
import math
import os
import secrets
from collections import OrderedDict
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

from sensorimotor.data.store_layout import PACK_TEMPLATE
from sensorimotor.errors import DataFormatError

#: A pack is closed once it holds this many bytes; the next array of its context starts a new one.
PACK_BYTES = 256 << 20


def stored_dtype(name: str) -> np.dtype[Any]:
    """The dtype of a manifest's ``dtype``: with its byte order (``<f8``), or little-endian (``float64``).

    Feature vectors are recorded as ``float64`` (as format 1 did, so a converted dataset keeps
    its fingerprint) and packed little-endian; a signal keeps the byte order it was given.
    """
    dtype = np.dtype(name)
    return dtype if name[:1] in "<>|=" else dtype.newbyteorder("<")


def _expected_nbytes(e: Mapping[str, Any]) -> int:
    return int(stored_dtype(e["dtype"]).itemsize * math.prod(int(s) for s in e["shape"]))


def _checked_extent(
    path: Path, e: Mapping[str, Any], where: str, size: int
) -> tuple[np.dtype[Any], list[int], int, int]:
    """Entry ``e``'s dtype, shape, offset and length, checked against each other and the pack's ``size``."""
    dtype = stored_dtype(e["dtype"])
    shape = [int(s) for s in e["shape"]]
    off, n = int(e["offset"]), int(e["nbytes"])
    if n != _expected_nbytes(e):
        raise DataFormatError(
            path,
            where,
            f"expected nbytes {_expected_nbytes(e)} for dtype {e['dtype']} and shape {shape}, the manifest says {n}",
        )
    if off + n > size:
        raise DataFormatError(
            path, where, f"expected {n} bytes at offset {off}, the pack ends at {size}: it is truncated"
        )
    return dtype, shape, off, n


#: Pack files a :class:`PackMaps` keeps open for :meth:`PackMaps.read` (the most recently read).
OPEN_PACKS = 16


class PackMaps:
    """Packed arrays: read into memory of their own, or as views of their pack mapped once.

    :meth:`read` (signals) reads an array's bytes into a new array, so what a reader holds
    is what it keeps: a context's streams featurised one at a time stay in bounded memory
    however large the dataset. :meth:`array` (feature vectors, a few hundred bytes each)
    gives a view of a copy-on-write memory map of the whole pack, mapped once: a write to a
    view changes a private copy, never the pack. A reader's arrays lie within the bytes
    committed before it read the manifest, which no writer changes, so a pack that grows
    meanwhile is mapped again only for arrays past its mapped length.

    Parameters
    ----------
    root : Path
        The dataset directory.
    """

    def __init__(self, root: Path) -> None:
        self.root = root
        self._maps: dict[str, np.ndarray] = {}
        self._files: OrderedDict[str, int] = OrderedDict()

    def array(self, e: Mapping[str, Any], where: str) -> np.ndarray:
        """Entry ``e``'s array as a view of its mapped pack (not yet checked against its SHA-256).

        Raises
        ------
        DataFormatError
            The pack is missing or shorter than the entry says, or the entry's ``nbytes``
            does not match its dtype and shape.
        """
        rel = str(e["path"])
        path = self.root / rel
        end = int(e["offset"]) + int(e["nbytes"])
        mapped = self._maps.get(rel)
        if mapped is None or mapped.size < end:
            try:
                size = path.stat().st_size
                mapped = np.memmap(path, dtype=np.uint8, mode="c") if size else np.empty(0, dtype=np.uint8)
            except (OSError, ValueError) as exc:
                raise DataFormatError(path, where, f"expected a readable pack file ({exc})") from None
            self._maps[rel] = mapped
        dtype, shape, off, n = _checked_extent(path, e, where, mapped.size)
        if n == 0:
            return np.empty(shape, dtype=dtype)
        return mapped[off : off + n].view(dtype).reshape(shape)

    def read(self, e: Mapping[str, Any], where: str) -> np.ndarray:
        """Entry ``e``'s array, read from its pack into a new, writable array (not yet checked against its SHA-256).

        Raises
        ------
        DataFormatError
            As :meth:`array`.
        """
        rel = str(e["path"])
        path = self.root / rel
        try:
            fd = self._fd(rel)
            dtype, shape, off, n = _checked_extent(path, e, where, os.fstat(fd).st_size)
            out = np.empty(shape, dtype=dtype)
            buf = out.data.cast("B") if n else memoryview(b"")
            got = 0
            while got < n:
                k = os.preadv(fd, [buf[got:]], off + got)
                if k == 0:
                    raise DataFormatError(path, where, f"expected {n} bytes at offset {off}, got {got}: truncated")
                got += k
        except OSError as exc:
            raise DataFormatError(path, where, f"expected a readable pack file ({exc})") from None
        return out

    def _fd(self, rel: str) -> int:
        """A descriptor of pack ``rel``, opened once while it is among the :data:`OPEN_PACKS` last read."""
        fd = self._files.get(rel)
        if fd is not None:
            self._files.move_to_end(rel)
            return fd
        fd = os.open(self.root / rel, os.O_RDONLY)
        self._files[rel] = fd
        if len(self._files) > OPEN_PACKS:
            os.close(self._files.popitem(last=False)[1])
        return fd

    def close(self) -> None:
        """Close the packs :meth:`read` opened (a later read opens them again)."""
        while self._files:
            os.close(self._files.popitem()[1])

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()


def committed_extents(entries: Iterable[Mapping[str, Any]]) -> dict[str, int]:
    """The committed length of each pack: the end of its last array that a manifest names."""
    out: dict[str, int] = {}
    for e in entries:
        if e.get("offset") is None:
            continue  # a format 1 array: not in a pack
        rel = str(e["path"])
        out[rel] = max(out.get(rel, 0), int(e["offset"]) + int(e["nbytes"]))
    return out


class PackAppender:
    """Appends arrays to the packs of one writer: one open pack per (kind, behaviour, modality).

    Each writer starts packs of its own (a pack is never reopened by a later writer), so a
    pack's bytes are written by one process, in order.

    Parameters
    ----------
    root : Path
        The dataset directory.
    """

    def __init__(self, root: Path) -> None:
        self.root = root
        self._open: dict[tuple[str, str, str], tuple[str, IO[bytes]]] = {}
        # Packs appended to since the last sync, and full ones closed but not yet synced.
        self._dirty: set[tuple[str, str, str]] = set()
        self._closed_unsynced: list[IO[bytes]] = []

    def append(self, kind: str, behavior: str, modality: str, array: np.ndarray) -> tuple[str, int, int]:
        """Append one array's bytes (C order, its own dtype); return its pack, offset and length."""
        key = (kind, behavior, modality)
        arr = np.ascontiguousarray(array)
        current = self._open.get(key)
        if current is not None and current[1].tell() >= PACK_BYTES:
            self._closed_unsynced.append(current[1])  # closed once its bytes are synced
            self._dirty.discard(key)
            current = None
        if current is None:
            rel = PACK_TEMPLATE.format(kind=kind, behavior=behavior, modality=modality, token=secrets.token_hex(8))
            path = self.root / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            current = (rel, path.open("xb"))
            self._open[key] = current
        rel, f = current
        offset = f.tell()
        if arr.size:
            f.write(arr.data.cast("B"))  # arr.data is memoryview(arr)
            self._dirty.add(key)
        return rel, offset, int(arr.nbytes)

    def sync(self) -> None:
        """Write the bytes appended since the last sync through to the disk (before the commit that names them)."""
        for f in self._closed_unsynced:
            f.flush()
            os.fsync(f.fileno())
            f.close()
        self._closed_unsynced.clear()
        for key in self._dirty:
            f = self._open[key][1]
            f.flush()
            os.fsync(f.fileno())
        self._dirty.clear()

    def close(self) -> None:
        for f in self._closed_unsynced:
            f.close()
        self._closed_unsynced.clear()
        for _, f in self._open.values():
            f.close()
        self._open.clear()
        self._dirty.clear()
