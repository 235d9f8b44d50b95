"""The package's optional parts (its extras), imported only where they are used.

``pip install sensorimotor`` installs what the simulated robot, the importers and the
sinapov2011, sinapov2016, higy2016 and koonce experiments need. Heavier parts that only one
experiment or one backend needs are extras; using one that is not installed raises
:class:`MissingExtraError`, which names the extra to install.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from types import MappingProxyType, ModuleType

from sensorimotor.errors import SensorimotorError


@dataclass(frozen=True)
class Extra:
    """One optional part: its name in ``pip install 'sensorimotor[NAME]'`` and what it brings.

    Attributes
    ----------
    name : str
        The extra's name.
    package : str
        The distribution it installs (as pip names it).
    module : str
        The module imported to use it.
    used_by : str
        What needs it, for the error message and the README.
    """

    name: str
    package: str
    module: str
    used_by: str


#: Every extra but ``all``, ``bench`` and ``test`` (which only collect others).
EXTRAS = MappingProxyType(
    {
        e.name: e
        for e in (
            Extra("torch", "torch", "torch", "the encoder-decoder networks of tatiya2019"),
            Extra("peers", "tslearn", "tslearn", "the DTW k-NN peer of sinapov2011 (peers=[\"dtw-knn\"])"),
            Extra("ros", "rosbags", "rosbags", "the rosbag2 importer"),
            Extra("dask", "distributed", "distributed", "the Dask scheduler (--scheduler local:N or tcp://HOST:PORT)"),
        )
    }
)


class MissingExtraError(SensorimotorError, ImportError):
    """An optional part of the package is used but not installed."""


def missing_extra(name: str, exc: ImportError | None = None) -> MissingExtraError:
    """The error that says extra ``name`` is needed (``exc``: the failed import, if any).

    Examples
    --------
    >>> "pip install 'sensorimotor[ros]'" in str(missing_extra("ros"))
    True
    """
    extra = EXTRAS[name]
    part = f"an optional part of sensorimotor, for {extra.used_by}"
    if exc is None or exc.name == extra.module:
        message = f"{extra.package} is not installed ({part}): pip install 'sensorimotor[{extra.name}]'"
    else:
        # The package is there, but one of its own imports failed: say which.
        message = (
            f"{extra.package} is installed but cannot be imported ({part}): {exc}; "
            f"reinstall it with pip install --force-reinstall 'sensorimotor[{extra.name}]'"
        )
    return MissingExtraError(message)


def require(name: str) -> ModuleType:
    """Import extra ``name``'s module, or raise :class:`MissingExtraError` naming the extra."""
    extra = EXTRAS[name]
    try:
        return importlib.import_module(extra.module)
    except ImportError as exc:
        raise missing_extra(name, exc) from exc


__all__ = ["EXTRAS", "Extra", "MissingExtraError", "missing_extra", "require"]
