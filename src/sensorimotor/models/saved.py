"""Checks shared by the models saved as named arrays plus JSON metadata (no pickles).

``to_arrays`` / ``from_arrays`` of :class:`~sensorimotor.models.rls.RLSClassifier` and
:class:`~sensorimotor.models.encoder_decoder.EncoderDecoderRegressor` validate what they are
handed with these, so a damaged or foreign file fails with a ``ValueError`` that names the
key and what was expected.

A saved model directory is read with bounds that hold before anything large is parsed or
decompressed, so that a damaged or hostile one fails in one line (a
:class:`~sensorimotor.errors.DataFormatError` naming the file and the key) instead of
exhausting memory or the stack: :data:`MAX_JSON_BYTES` of ``model.json``, and
:data:`MAX_ARRAY_BYTES` of arrays in ``arrays.npz`` (read from the zip directory and each
``.npy`` header, which must declare exactly the bytes its member holds).
"""

from __future__ import annotations

import json
import math
import sys
import zipfile
import zlib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.lib import format as npy_format

from sensorimotor.data.fs import atomic_open, atomic_write_text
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
#: Most bytes ``model.json`` may hold (64 MiB): a model's metadata is names and a few numbers
#: per context (kilobytes); the bound is checked before the file is read.
MAX_JSON_BYTES = 64 * 2**20
#: Most bytes of array data ``arrays.npz`` may hold, uncompressed, all members together (2 GiB):
#: far above any model trained here (megabytes), and below what would exhaust a workstation.
#: It is checked against the zip directory before anything is decompressed (and bounds the
#: archive's own size, hence its directory).
MAX_ARRAY_BYTES = 2 * 2**30
#: Most arrays ``arrays.npz`` may hold (a model has a handful per context).
MAX_ARRAYS = 100_000
#: Highest sampling rate (Hz) a saved model may give a modality: audio is at most 192 kHz, and a
#: spectrogram's window is a fixed time, so its samples (and memory) grow with the rate.
MAX_RATE = 1e6


def write_model_dir(out: Path, meta: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> Path:
    """Write ``arrays.npz`` (compressed, plain arrays) and ``model.json`` into ``out`` (made if missing), atomically."""
    out.mkdir(parents=True, exist_ok=True)
    # Streamed into the temporary file: a large model is never held twice in memory.
    with atomic_open(out / ARRAYS_FILE) as f:
        # mypy matches **arrays against the allow_pickle flag too; no model names an array so.
        np.savez_compressed(f, **arrays)  # type: ignore[arg-type]
    atomic_write_text(out / MODEL_FILE, json.dumps(meta, indent=2) + "\n")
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
        with mfile.open("rb") as fp:
            raw = fp.read(MAX_JSON_BYTES + 1)  # never more than the bound, whatever the file claims
    except OSError as e:
        raise DataFormatError(mfile, None, f"a readable file ({e.strerror or e})") from None
    if len(raw) > MAX_JSON_BYTES:
        size = mfile.stat().st_size
        raise DataFormatError(mfile, None, f"at most {MAX_JSON_BYTES} bytes of JSON (a model's metadata), found {size}")
    try:
        return mfile, afile, json.loads(raw.decode("utf-8"))
    except RecursionError:
        raise DataFormatError(mfile, None, "JSON nested less deeply (it exceeds Python's recursion limit)") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise DataFormatError(mfile, None, f"JSON ({e})") from None
    except ValueError:  # an integer of more digits than Python converts
        expected = f"JSON with integers of at most {sys.get_int_max_str_digits()} digits"
        raise DataFormatError(mfile, None, f"{expected}, found a longer one") from None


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


def expect_items(file: Path, obj: Any, key: str, container: type, item: Any, *, where: str = "") -> Any:
    """``obj[key]``: a ``container`` (``list`` or ``dict``) whose items (a dict's values) are of type ``item``.

    A bool is not an int (nor a number); a dict's keys are strings (JSON's).
    """
    value = expect_field(file, obj, key, container, where=where)
    name = f"{where}.{key}" if where else key
    items = value.values() if isinstance(value, dict) else value
    bad = [v for v in items if not isinstance(v, item) or (isinstance(v, bool) and bool is not item)]
    if bad:
        kind = "an object" if container is dict else "a list"
        raise DataFormatError(file, name, f"{kind} of {getattr(item, '__name__', item)} values, found {bad[0]!r}")
    return value


def expect_count(file: Path, obj: Any, key: str, high: int | None = None, *, low: int = 1, where: str = "") -> int:
    """``obj[key]``: an integer (not a bool) >= ``low`` and, unless ``high`` is None, <= ``high``."""
    value = expect_field(file, obj, key, int, where=where)
    name = f"{where}.{key}" if where else key
    if value < low:
        raise DataFormatError(file, name, f"an integer >= {low}, found {value}")
    if high is not None and value > high:
        raise DataFormatError(file, name, f"an integer in [{low}, {high}], found {value}")
    return int(value)


def finite_float(value: Any) -> float | None:
    """``value`` as a float when it is a finite number, else None (a bool, a string, NaN, an int beyond the floats)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    try:
        number = float(value)
    except OverflowError:
        return None
    return number if math.isfinite(number) else None


def check_number(
    file: Path, name: str, value: Any, low: float = -math.inf, high: float = math.inf, *, above: bool = False
) -> float:
    """``value`` as a float: a finite number (not a bool) in ``[low, high]`` (``(low, high]`` when ``above``).

    ``name`` says where it is in ``file`` (``"costs.lift"``); the error names the range and the value.
    """
    number = finite_float(value)
    if number is not None and (number > low if above else number >= low) and number <= high:
        return number
    if math.isinf(high):
        bound = f"> {low:g}" if above else f">= {low:g}"
    else:
        bound = f"in {'(' if above else '['}{low:g}, {high:g}]"
    raise DataFormatError(file, name, f"a finite number {bound}, found {value!r}")


def check_limit(file: Path, name: str, value: Any, limit: tuple[float, float, str]) -> None:
    """``value`` (each item, for a list) lies in ``[lowest, highest]`` of ``limit = (lowest, highest, why)``.

    Integer bounds want an integer (not a bool). The one-line error names the range, why it is
    bounded and the value found.
    """
    low, high, why = limit
    integer = isinstance(low, int) and isinstance(high, int)
    for item in value if isinstance(value, list) else [value]:
        number = finite_float(item)
        if number is not None and low <= number <= high and (isinstance(item, int) or not integer):
            continue
        kind = "an integer" if integer else "a number"
        each = " (each)" if isinstance(value, list) else ""
        raise DataFormatError(file, name, f"{kind}{each} in [{low:g}, {high:g}] ({why}), found {value!r}")


class SavedArrays:
    """The arrays of ``arrays.npz``, looked up by the keys that ``model.json`` implies."""

    def __init__(self, file: Path, arrays: dict[str, np.ndarray]) -> None:
        self.file = file
        self.arrays = arrays

    @classmethod
    def read(cls, file: Path) -> SavedArrays:
        """Read every array of ``file``, its sizes bounded before anything is decompressed.

        The members' uncompressed sizes in the zip directory must total at most
        :data:`MAX_ARRAY_BYTES` (and the members be at most :data:`MAX_ARRAYS`); each member
        must be a ``.npy`` array whose header (read alone) declares exactly the bytes the member
        holds, of a dtype without objects (no pickles: ``allow_pickle=False``).
        """
        try:
            size = file.stat().st_size
            if size > MAX_ARRAY_BYTES:
                raise DataFormatError(file, None, f"an archive of at most {MAX_ARRAY_BYTES} bytes, found {size}")
            with zipfile.ZipFile(file) as zf:
                members = _npz_members(file, zf.infolist())
                arrays = {key: _read_member(file, zf, key, info) for key, info in members.items()}
        except DataFormatError:
            raise
        except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error, NotImplementedError, RuntimeError) as e:
            # RuntimeError: an encrypted member; NotImplementedError: an unknown compression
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


def _npz_members(file: Path, infos: list[zipfile.ZipInfo]) -> dict[str, zipfile.ZipInfo]:
    """The archive's ``.npy`` members by array name, once their count and total size are within bounds."""
    if len(infos) > MAX_ARRAYS:
        raise DataFormatError(file, None, f"at most {MAX_ARRAYS} arrays, found {len(infos)}")
    total = sum(info.file_size for info in infos)
    if total > MAX_ARRAY_BYTES:
        raise DataFormatError(
            file, None, f"at most {MAX_ARRAY_BYTES} bytes of arrays (uncompressed, all together), found {total}"
        )
    members = {}
    for info in infos:
        if not info.filename.endswith(".npy"):
            raise DataFormatError(file, info.filename, "a .npy member (an array), found another file")
        members[info.filename.removesuffix(".npy")] = info
    return members


def _read_member(file: Path, zf: zipfile.ZipFile, key: str, info: zipfile.ZipInfo) -> np.ndarray:
    """Array ``key`` of the archive, once its header (read alone) matches the member's size."""
    with zf.open(info) as fp:
        version = npy_format.read_magic(fp)
        if version not in ((1, 0), (2, 0)):
            raise DataFormatError(file, key, f"a .npy array of format 1.0 or 2.0, found {version}")
        read_header = npy_format.read_array_header_1_0 if version == (1, 0) else npy_format.read_array_header_2_0
        shape, _, dtype = read_header(fp)
        data_bytes = info.file_size - fp.tell()
    if dtype.hasobject or dtype.itemsize == 0:
        raise DataFormatError(
            file, key, f"an array of plain values of a byte or more (no objects), found dtype {dtype}"
        )
    declared = math.prod(shape) * dtype.itemsize
    if declared != data_bytes:
        declares = f"{declared} bytes of data as its header declares (shape {shape}, dtype {dtype})"
        raise DataFormatError(file, key, f"{declares}, found {data_bytes}")
    with zf.open(info) as fp:
        return npy_format.read_array(fp, allow_pickle=False)
