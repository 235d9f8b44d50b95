"""SHA-256 sums of arrays and files."""

from __future__ import annotations

import hashlib
from os import PathLike
from pathlib import Path

import numpy as np

_CHUNK = 1 << 20


def array_sha256(array: np.ndarray) -> str:
    """SHA-256 of an array's dtype, shape and little-endian C-order bytes.

    Two arrays have the same sum exactly when they have the same dtype, shape and values
    (bit for bit), whatever their memory layout.

    Parameters
    ----------
    array : ndarray of any shape

    Returns
    -------
    str
        64 hexadecimal digits.
    """
    arr = np.asarray(array)
    if arr.dtype.byteorder == ">" or (arr.dtype.byteorder == "=" and np.little_endian is False):
        arr = arr.astype(arr.dtype.newbyteorder("<"))
    arr = np.ascontiguousarray(arr)
    h = hashlib.sha256()
    h.update(f"{arr.dtype.newbyteorder('<').str}|{arr.shape}|".encode())
    h.update(arr.data.cast("B") if arr.size else b"")  # arr.data is memoryview(arr)
    return h.hexdigest()


def file_sha256(path: str | PathLike[str]) -> str:
    """SHA-256 of a file's bytes, read in 1 MiB chunks."""
    h = hashlib.sha256()
    with Path(path).open("rb") as f:
        while chunk := f.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()
