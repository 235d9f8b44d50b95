"""Reading pickled numpy arrays without running code from the file.

``pickle.load`` calls whatever importable callable a file names, so a pickle from
elsewhere is a program, not data. :func:`load_pickles` uses an unpickler that resolves
only the few globals numpy arrays, dtypes and scalars are rebuilt from, plus a handful
of inert builtins, and refuses every other name *before* importing or calling it.

What the real CY101 ``.bin`` files (protocol 3) reference is exactly
``numpy.core.multiarray._reconstruct``, ``numpy.ndarray`` and ``numpy.dtype``. The
allow-list adds the names the same objects use under numpy 2 (``numpy._core``), in
protocol 5 (``_frombuffer``), for numpy scalars (``scalar``), for protocol 2
(``_codecs.encode``, restricted to latin-1) and the builtin containers that have no
opcode of their own in protocols below 4 (``set``, ``frozenset``) or at all
(``complex``, ``slice``, ``bytearray``).
"""

from __future__ import annotations

import importlib
import io
import pickle
from collections.abc import Callable
from functools import cache
from os import PathLike
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from sensorimotor.errors import DataFormatError

__all__ = ["SafeUnpickler", "load_pickles"]


def _numpy_core(submodule: str) -> ModuleType:
    # numpy 2 moved numpy.core to numpy._core; importing the old name there warns.
    for package in ("numpy._core", "numpy.core"):
        try:
            return importlib.import_module(f"{package}.{submodule}")
        except ImportError:
            continue
    raise ImportError(f"numpy has no core.{submodule} module")  # pragma: no cover


def _latin1_encode(text: str, encoding: str = "utf-8") -> bytes:
    """``_codecs.encode`` as protocol-2 numpy pickles use it (array bytes as latin-1 text)."""
    if encoding != "latin1" or not isinstance(text, str):
        raise pickle.UnpicklingError(
            f"refused to call _codecs.encode with encoding {encoding!r}: only 'latin1' is allowed"
        )
    return text.encode("latin1")


@cache
def _allowed() -> dict[tuple[str, str], Callable[..., Any] | type]:
    multiarray = _numpy_core("multiarray")
    numeric = _numpy_core("numeric")
    out: dict[tuple[str, str], Callable[..., Any] | type] = {
        ("numpy", "ndarray"): np.ndarray,
        ("numpy", "dtype"): np.dtype,
        ("_codecs", "encode"): _latin1_encode,
    }
    for package in ("numpy.core", "numpy._core"):
        out[(f"{package}.multiarray", "_reconstruct")] = multiarray._reconstruct
        out[(f"{package}.multiarray", "scalar")] = multiarray.scalar
        out[(f"{package}.numeric", "_frombuffer")] = numeric._frombuffer
    for builtin in (set, frozenset, complex, slice, bytearray):
        out[("builtins", builtin.__name__)] = builtin
    return out


class SafeUnpickler(pickle.Unpickler):
    """An unpickler that resolves only numpy array, dtype and scalar globals.

    Parameters
    ----------
    file : binary file
        Where the pickle is read from.
    path : str or path-like
        The file's name, for error messages.
    index : int
        Which pickle of the file this is (1-based), for error messages.
    """

    def __init__(self, file: io.BufferedIOBase | io.BytesIO, path: str | PathLike[str], index: int) -> None:
        # latin1 is how numpy arrays pickled by Python 2 decode their raw bytes.
        super().__init__(file, encoding="latin1")
        self._path = path
        self._index = index

    def find_class(self, module: str, name: str) -> Any:
        # Protocols 0-2 spell builtins the Python 2 way.
        resolved_module = "builtins" if module == "__builtin__" else module
        obj = _allowed().get((resolved_module, name))
        if obj is None:
            raise DataFormatError(
                self._path,
                f"pickle {self._index}",
                f"refused to import {module}.{name}: only numpy arrays, dtypes, scalars and "
                "plain containers may be unpickled",
            )
        return obj

    def persistent_load(self, pid: Any) -> Any:
        raise DataFormatError(
            self._path, f"pickle {self._index}", "refused a persistent id: the file references outside objects"
        )


def load_pickles(path: str | PathLike[str], count: int | None = None) -> list[object]:
    """Read the consecutive pickles of a file, refusing anything but numpy data.

    Parameters
    ----------
    path : str or path-like
        The file.
    count : int, optional
        How many pickles the file must hold. Fewer, or anything after the last one, is an
        error. By default every pickle up to the end of the file is read.

    Returns
    -------
    list of object
        The unpickled objects, in file order: numpy arrays, dtypes and scalars, numbers,
        strings, bytes and containers of them.

    Raises
    ------
    DataFormatError
        When the file is missing, empty, truncated or malformed, holds a different number
        of pickles than ``count``, or names any global outside the allow-list (which is
        then neither imported nor called).
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise DataFormatError(p, None, "expected this file to exist") from None
    except IsADirectoryError:
        raise DataFormatError(p, None, "expected a file of pickles, found a directory") from None
    if not data:
        raise DataFormatError(p, None, "expected at least one pickle, the file is empty")
    if count is not None and count < 1:
        raise ValueError(f"count must be positive, got {count}")
    stream = io.BytesIO(data)
    out: list[object] = []
    while stream.tell() < len(data) and (count is None or len(out) < count):
        index = len(out) + 1
        start = stream.tell()
        try:
            out.append(SafeUnpickler(stream, p, index).load())
        except DataFormatError:
            raise
        except Exception as exc:  # any failure on untrusted bytes is a format error
            raise DataFormatError(
                p,
                f"pickle {index}",
                f"expected a complete pickle starting at byte {start} "
                f"({type(exc).__name__}: {exc})",
            ) from None
    if count is not None:
        if len(out) < count:
            raise DataFormatError(
                p, f"pickle {len(out) + 1}", f"expected {count} pickles, the file ends after {len(out)}"
            )
        if stream.tell() < len(data):
            raise DataFormatError(
                p,
                f"byte {stream.tell()}",
                f"expected the end of the file after {count} pickles, found "
                f"{len(data) - stream.tell()} more bytes",
            )
    return out
