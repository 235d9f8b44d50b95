"""The restricted unpickler: numpy data loads, anything that would run code is refused."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sensorimotor.data.safe_pickle import load_pickles
from sensorimotor.errors import DataFormatError


class _Reduce:
    """Pickles as ``fn(*args)``: how a malicious pickle runs code on load."""

    def __init__(self, fn: Any, args: tuple[Any, ...]) -> None:
        self.fn = fn
        self.args = args

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return (self.fn, self.args)


class _Plain:
    """An ordinary class instance: not data the loader accepts."""

    def __init__(self) -> None:
        self.x = 1


def _write(path: Path, *objects: object, protocol: int = 3) -> Path:
    with path.open("wb") as f:
        for obj in objects:
            pickle.dump(obj, f, protocol=protocol)
    return path


@pytest.mark.parametrize("protocol", [0, 1, 2, 3, 4, 5])
def test_numpy_data_and_containers_load_in_every_protocol(tmp_path: Path, protocol: int) -> None:
    objects: list[object] = [
        np.arange(12, dtype=np.float64).reshape(3, 4),
        np.array([1, 2, 3], dtype=np.int32),
        np.float64(2.5),
        np.int32(7),
        np.dtype("<f4"),
        np.zeros(2, dtype=[("a", "<f8"), ("b", "<i4")]),
        np.array(["ab", "c"]),
        {"key": [1, 2.0, (3, "x")], "b": b"bytes", "n": None, "t": True},
        {1, 2},
        frozenset({3}),
        1 + 2j,
        slice(1, 5, 2),
        bytearray(b"xy"),
    ]
    path = _write(tmp_path / "ok.pkl", *objects, protocol=protocol)
    loaded = load_pickles(path)
    assert len(loaded) == len(objects)
    for got, want in zip(loaded, objects, strict=True):
        if isinstance(want, np.ndarray):
            assert isinstance(got, np.ndarray)
            assert got.dtype == want.dtype
            np.testing.assert_array_equal(got, want)
        else:
            assert got == want
            assert type(got) is type(want)


def test_count_reads_exactly_that_many(tmp_path: Path) -> None:
    path = _write(tmp_path / "three.pkl", np.zeros((5, 2)), np.ones(5, dtype=np.int32), np.arange(5))
    data, cats, _ = load_pickles(path, count=3)
    assert data.shape == (5, 2) and cats.dtype == np.int32  # type: ignore[union-attr]
    with pytest.raises(DataFormatError, match="expected 4 pickles, the file ends after 3") as exc:
        load_pickles(path, count=4)
    assert exc.value.path == str(path) and exc.value.where == "pickle 4"
    with pytest.raises(DataFormatError, match="expected the end of the file after 2 pickles"):
        load_pickles(path, count=2)


@pytest.mark.parametrize(
    "make",
    [
        lambda marker: _Reduce(os.system, (f"touch {marker}",)),
        lambda marker: _Reduce(eval, (f"open({str(marker)!r}, 'w').close()",)),
        lambda marker: _Reduce(exec, (f"open({str(marker)!r}, 'w').close()",)),
        lambda marker: _Reduce(subprocess.call, (["touch", str(marker)],)),
        lambda marker: _Reduce(open, (str(marker), "w")),
        lambda marker: _Reduce(np.save, (str(marker), np.zeros(1))),
    ],
    ids=["os.system", "eval", "exec", "subprocess.call", "open", "numpy.save"],
)
@pytest.mark.parametrize("protocol", [2, 3, 4])
def test_code_running_pickles_are_refused_without_side_effects(
    tmp_path: Path, make: Any, protocol: int
) -> None:
    marker = tmp_path / "pwned"
    payload = make(marker)
    path = _write(tmp_path / "evil.pkl", payload, protocol=protocol)
    with pytest.raises(DataFormatError, match="refused to import") as exc:
        load_pickles(path)
    assert exc.value.where == "pickle 1"
    assert exc.value.path == str(path)
    assert not marker.exists()
    assert not (tmp_path / "pwned.npy").exists()
    # The message names what was refused (os.system pickles as posix.system on Linux;
    # protocol 2 writes Python 2 module names).
    expected = f"{payload.fn.__module__}.{payload.fn.__qualname__}:"
    assert expected in str(exc.value) if protocol > 2 else f".{payload.fn.__qualname__}:" in str(exc.value)


def test_refused_global_after_good_pickles_names_its_pickle(tmp_path: Path) -> None:
    marker = tmp_path / "pwned"
    path = _write(tmp_path / "mixed.pkl", np.zeros(3), np.ones(2), _Reduce(os.system, (f"touch {marker}",)))
    with pytest.raises(DataFormatError) as exc:
        load_pickles(path, count=3)
    assert exc.value.where == "pickle 3"
    assert not marker.exists()


def test_refused_module_is_never_imported(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    marker = tmp_path / "imported"
    module = "sensorimotor_test_evil_module"
    (tmp_path / f"{module}.py").write_text(f"open({str(marker)!r}, 'w').close()\ndef run():\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, module, raising=False)
    # Protocol 0 by hand: GLOBAL module.run, EMPTY_TUPLE, REDUCE, STOP.
    path = tmp_path / "evil.pkl"
    path.write_bytes(f"c{module}\nrun\n)R.".encode())
    with pytest.raises(DataFormatError, match=f"refused to import {module}.run"):
        load_pickles(path)
    assert module not in sys.modules
    assert not marker.exists()


def test_plain_class_instances_and_persistent_ids_are_refused(tmp_path: Path) -> None:
    for protocol in (0, 2, 4):
        path = _write(tmp_path / f"plain{protocol}.pkl", _Plain(), protocol=protocol)
        with pytest.raises(DataFormatError, match="refused to import"):
            load_pickles(path)
    # PERSID opcode: a reference to an object outside the file.
    path = tmp_path / "persid.pkl"
    path.write_bytes(b"Pabc\n.")
    with pytest.raises(DataFormatError, match="persistent id"):
        load_pickles(path)


def test_codecs_encode_is_limited_to_latin1(tmp_path: Path) -> None:
    path = tmp_path / "codec.pkl"
    # _codecs.encode("x", "rot13"): allowed name, refused encoding.
    path.write_bytes(b"\x80\x02c_codecs\nencode\nX\x01\x00\x00\x00xX\x05\x00\x00\x00rot13\x86R.")
    with pytest.raises(DataFormatError, match="only 'latin1'"):
        load_pickles(path)


def test_truncated_and_malformed_files(tmp_path: Path) -> None:
    good = pickle.dumps(np.arange(100.0), protocol=3)
    truncated = tmp_path / "truncated.pkl"
    truncated.write_bytes(good[: len(good) // 2])
    with pytest.raises(DataFormatError, match="expected a complete pickle starting at byte 0") as exc:
        load_pickles(truncated)
    assert exc.value.where == "pickle 1" and exc.value.path == str(truncated)

    second_cut = tmp_path / "second_cut.pkl"
    second_cut.write_bytes(good + good[:-1])
    with pytest.raises(DataFormatError, match=f"starting at byte {len(good)}") as exc:
        load_pickles(second_cut)
    assert exc.value.where == "pickle 2"

    garbage = tmp_path / "garbage.pkl"
    garbage.write_bytes(b"this is not a pickle at all")
    with pytest.raises(DataFormatError, match="expected a complete pickle"):
        load_pickles(garbage)

    empty = tmp_path / "empty.pkl"
    empty.write_bytes(b"")
    with pytest.raises(DataFormatError, match="empty"):
        load_pickles(empty)

    with pytest.raises(DataFormatError, match="expected this file to exist"):
        load_pickles(tmp_path / "missing.pkl")


@pytest.mark.realdata
def test_real_cy101_bins_load(shared_data: Path) -> None:
    root = shared_data / "cy101-tatiya-bins" / "Datasets"
    paths = sorted(root.glob("*/*.bin"))
    assert len(paths) == 36
    for path in paths:
        data, cats, objs = load_pickles(path, count=3)
        assert isinstance(data, np.ndarray) and data.dtype == np.float64 and data.shape[0] == 500
        assert isinstance(cats, np.ndarray) and cats.shape == (500,)
        assert isinstance(objs, np.ndarray) and sorted(set(objs.tolist())) == list(range(1, 101))
