"""Checks shared by the models saved as named arrays plus JSON metadata (no pickles).

``to_arrays`` / ``from_arrays`` of :class:`~sensorimotor.models.rls.RLSClassifier` and
:class:`~sensorimotor.models.encoder_decoder.EncoderDecoderRegressor` validate what they are
handed with these, so a damaged or foreign file fails with a ``ValueError`` that names the
key and what was expected.
"""

from __future__ import annotations

import io
import json
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from sensorimotor.errors import DataFormatError


def finish_meta(meta: dict[str, Any], estimator: Any) -> dict[str, Any]:
    """Add the estimator's ``feature_names_in_`` (if any) and check ``meta`` is JSON; returns ``meta``."""
    if hasattr(estimator, "feature_names_in_"):
        meta["feature_names_in"] = [str(f) for f in estimator.feature_names_in_]
    json.dumps(meta)  # fail here, not at save time, if something is not JSON
    return meta


def check_meta(meta: Mapping[str, Any], fmt: str, keys: Iterable[str]) -> None:
    """``meta`` has format tag ``fmt`` and every key in ``keys``."""
    if meta.get("format") != fmt:
        raise ValueError(f"meta['format'] must be {fmt!r}, got {meta.get('format')!r}")
    for key in keys:
        if key not in meta:
            raise ValueError(f"meta lacks key {key!r}")


def check_keys(arrays: Mapping[str, Any], expected: Iterable[str]) -> None:
    """``arrays`` has exactly the ``expected`` keys."""
    expected = list(expected)
    for key in arrays:
        if key not in expected:
            raise ValueError(f"arrays has unexpected key {key!r}")
    for key in expected:
        if key not in arrays:
            raise ValueError(f"arrays lacks key {key!r}")


def check_float_arrays(arrays: Mapping[str, Any], shapes: Mapping[str, tuple[int, ...]]) -> None:
    """Each ``arrays[key]`` has ``shapes[key]`` and holds finite floats."""
    for key, shape in shapes.items():
        arr = np.asarray(arrays[key])
        if arr.shape != shape:
            raise ValueError(f"arrays[{key!r}] has shape {arr.shape}, expected {shape}")
        if not np.issubdtype(arr.dtype, np.floating) or not np.isfinite(arr).all():
            raise ValueError(f"arrays[{key!r}] must be finite floats")


# -- a model directory: model.json (everything that is not an array) + arrays.npz -----------
#: The two files of a saved model directory.
MODEL_FILE = "model.json"
ARRAYS_FILE = "arrays.npz"


def write_model_dir(out: Path, meta: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> Path:
    """Write ``arrays.npz`` (compressed, plain arrays) and ``model.json`` into ``out``, each atomically."""
    from sensorimotor.data.store import atomic_write_bytes

    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    atomic_write_bytes(out / ARRAYS_FILE, buf.getvalue())
    atomic_write_bytes(out / MODEL_FILE, (json.dumps(meta, indent=2) + "\n").encode())
    return out


def read_model_json(root: Path, what: str) -> tuple[Path, Path, Any]:
    """``(model.json, arrays.npz, the parsed model.json)`` of the saved model directory ``root``.

    ``what`` names the model for the error when a file is missing ("a saved interactive recogniser").
    """
    mfile, afile = root / MODEL_FILE, root / ARRAYS_FILE
    if not root.is_dir():
        raise DataFormatError(root, None, f"model not found (expected {what}: {MODEL_FILE} and {ARRAYS_FILE})")
    for f in (mfile, afile):
        if not f.is_file():
            raise DataFormatError(f, None, f"not found; expected {what} ({MODEL_FILE} and {ARRAYS_FILE})")
    try:
        return mfile, afile, json.loads(mfile.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise DataFormatError(mfile, None, f"JSON ({e})") from None


def expect_field(file: Path, obj: Any, key: str, typ: Any, *, equals: Any = None, where: str = "") -> Any:
    """``obj[key]``, which must exist, be of type ``typ`` (a bool is not an int) and equal ``equals`` if given."""
    name = f"{where}.{key}" if where else key
    if not isinstance(obj, Mapping) or key not in obj:
        raise DataFormatError(file, name, "this field")
    v = obj[key]
    if not isinstance(v, typ) or (isinstance(v, bool) and typ is int):
        raise DataFormatError(file, name, f"a value of type {getattr(typ, '__name__', typ)}, found {v!r}")
    if equals is not None and v != equals:
        raise DataFormatError(file, name, f"{equals!r}, found {v!r}")
    return v


class SavedArrays:
    """The arrays of ``arrays.npz``, looked up by the keys that ``model.json`` implies."""

    def __init__(self, file: Path, arrays: dict[str, np.ndarray]) -> None:
        self.file = file
        self.arrays = arrays

    @classmethod
    def read(cls, file: Path) -> SavedArrays:
        """Read every array of ``file``; pickled objects are refused."""
        try:
            with np.load(file, allow_pickle=False) as z:
                arrays = {key: z[key] for key in z.files}
        except (ValueError, OSError, EOFError) as e:
            raise DataFormatError(file, None, f"a NumPy .npz archive of plain arrays ({e})") from None
        return cls(file, arrays)

    def get(
        self, key: str, ndim: int | None = None, *, shape: tuple[int, ...] | None = None, finite: bool = False
    ) -> np.ndarray:
        """The numeric array ``key``, which must exist and have ``ndim`` dimensions (or ``shape``).

        ``finite``: every value must be a finite number (a model's coefficients: a NaN or inf
        there would answer, wrongly, instead of failing).
        """
        if key not in self.arrays:
            raise DataFormatError(self.file, key, "this array (listed by model.json)")
        a = self.arrays[key]
        if a.dtype.kind not in "fiu":
            raise DataFormatError(self.file, key, f"a numeric array, found dtype {a.dtype}")
        if ndim is not None and a.ndim != ndim:
            raise DataFormatError(self.file, key, f"a {ndim}-D array, found shape {a.shape}")
        if shape is not None and a.shape != shape:
            raise DataFormatError(self.file, key, f"shape {shape}, found {a.shape}")
        if finite and a.dtype.kind == "f" and not np.isfinite(a).all():
            bad = int(np.size(a) - np.isfinite(a).sum())
            raise DataFormatError(self.file, key, f"finite numbers, found {bad} NaN or infinite of {a.size}")
        return a
