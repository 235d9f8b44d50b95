"""Every exception class of ours survives pickling (worker processes and Dask send them back)."""

from __future__ import annotations

import importlib
import inspect
import pickle
import pkgutil

import pytest

import sensorimotor
from sensorimotor.errors import DataFormatError, InvalidOptionError, SensorimotorError, SimulationError


def _import_everything() -> None:
    """Import every module of the package, so that classes defined anywhere are subclasses by now."""
    for info in pkgutil.walk_packages(sensorimotor.__path__, "sensorimotor."):
        if not info.name.endswith("__main__"):  # __main__ runs the command line
            importlib.import_module(info.name)


def _subclasses(cls: type) -> list[type]:
    out = []
    for sub in cls.__subclasses__():
        out += [sub, *_subclasses(sub)]
    return out


_import_everything()
CLASSES = sorted({SensorimotorError, *_subclasses(SensorimotorError)}, key=lambda c: f"{c.__module__}.{c.__qualname__}")


def _instance(cls: type[SensorimotorError]) -> SensorimotorError:
    """An instance made with a value for every parameter of the class's ``__init__``."""
    params = [
        p
        for p in inspect.signature(cls.__init__).parameters.values()
        if p.name != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    ]
    positional = [p for p in params if p.kind is not p.KEYWORD_ONLY and p.default is p.empty]
    if not params:
        return cls("a message")
    return cls(*[f"{p.name}-value" for p in positional])


def test_the_walk_finds_classes_of_other_modules() -> None:
    names = {c.__qualname__ for c in CLASSES}
    assert {"MissingExtraError", "SimulationError", "DataFormatError", "InvalidOptionError"} <= names


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__qualname__)
def test_every_error_class_survives_pickling(cls: type[SensorimotorError]) -> None:
    exc = _instance(cls)
    exc.add_note("while reading part 3")
    for protocol in range(2, pickle.HIGHEST_PROTOCOL + 1):
        back = pickle.loads(pickle.dumps(exc, protocol=protocol))
        assert type(back) is cls
        assert str(back) == str(exc) and back.args == exc.args
        assert back.__notes__ == ["while reading part 3"]
        assert vars(back) == vars(exc)


def test_the_fields_of_the_structured_errors_come_back() -> None:
    exc = pickle.loads(pickle.dumps(DataFormatError("/data/part-1.parquet", "row 3", "a readable Parquet file")))
    assert (exc.path, exc.where, exc.expected) == ("/data/part-1.parquet", "row 3", "a readable Parquet file")
    assert str(exc) == "/data/part-1.parquet: row 3: a readable Parquet file"
    opt = pickle.loads(pickle.dumps(InvalidOptionError("classifier", "svn", ["svm", "knn"])))
    assert (opt.name, opt.value) == ("classifier", "svn") and str(opt) == "classifier='svn' is not one of: 'svm', 'knn'"
    sim = pickle.loads(pickle.dumps(SimulationError("simulating cup/lift/1 failed")))
    assert isinstance(sim, SimulationError) and str(sim) == "simulating cup/lift/1 failed"
