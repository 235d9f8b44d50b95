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
    also : tuple of (str, str)
        Further (distribution, module) pairs it installs.
    """

    name: str
    package: str
    module: str
    used_by: str
    also: tuple[tuple[str, str], ...] = ()

    def package_of(self, module: str | None) -> str | None:
        """The distribution of the extra whose top-level module is ``module`` (a failed import's name), if any."""
        return next((pkg for pkg, mod in ((self.package, self.module), *self.also) if mod == module), None)


#: Every extra but ``all``, ``bench`` and ``test`` (which only collect others).
EXTRAS = MappingProxyType(
    {
        e.name: e
        for e in (
            Extra("torch", "torch", "torch", "the encoder-decoder networks of tatiya2019"),
            Extra(
                "peers",
                "tslearn",
                "tslearn",
                "today's peers: DTW k-NN (tslearn) and MiniRocket (sktime) in sinapov2011 and koonce",
                also=(("sktime", "sktime"),),
            ),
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
    missing = extra.package if exc is None else extra.package_of(exc.name)
    if missing is not None:
        message = f"{missing} is not installed ({part}): pip install 'sensorimotor[{extra.name}]'"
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
