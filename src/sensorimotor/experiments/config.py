"""Typed experiment configurations: one frozen dataclass per experiment.

Each field is declared with :func:`option`: its default (and, where ``--quick`` shrinks
it, its quick default), a one-line help text, and a check of its type and range from
:mod:`sensorimotor.experiments.options`. :meth:`ExperimentConfig.from_mapping` is the one
way in: it refuses an unknown key (listing the valid ones) and checks every value before
any work, so ``--set`` mistakes are one line. ``seed`` and ``quick`` are set by the runner
(``--seed``, ``--quick``), never by ``--set``.

Examples
--------
>>> from dataclasses import dataclass
>>> from sensorimotor.experiments.options import integer
>>> @dataclass(frozen=True)
... class Demo(ExperimentConfig):
...     k: int = option(3, "neighbours per query", integer(1), quick=1)
>>> Demo.defaults(quick=True)["k"]
1
>>> Demo.from_mapping({"k": 5}).k
5
>>> Demo.from_mapping({"kk": 5})
Traceback (most recent call last):
...
sensorimotor.errors.InvalidOptionError: option='kk' is not one of: 'k'
"""

from __future__ import annotations

import copy
import dataclasses
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

from sensorimotor.errors import InvalidOptionError
from sensorimotor.experiments.options import Check, flag, integer

C = TypeVar("C", bound="ExperimentConfig")

#: Fields every configuration has, set by the runner rather than by ``--set``.
RUNNER_FIELDS = ("seed", "quick")

_NO_QUICK = object()


def option(default: Any, help: str, check: Check | None = None, *, quick: Any = _NO_QUICK) -> Any:
    """A configuration field: ``default`` (``quick``: the ``--quick`` default), one line of help, a check.

    Mutable defaults (lists, dicts) are copied for each configuration.
    """
    metadata = {"help": help, "check": check, "quick": quick}
    if isinstance(default, list | dict | set):
        return dataclasses.field(default_factory=lambda: copy.deepcopy(default), metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def _type_name(tp: Any) -> str:
    """A type annotation as a short string (``list[str] | None``)."""
    if isinstance(tp, str):
        return tp
    if isinstance(tp, type) and not typing.get_args(tp):
        return tp.__name__
    return str(tp).replace("typing.", "").replace("NoneType", "None")


@dataclass(frozen=True)
class ExperimentConfig:
    """Base of every experiment's configuration; subclasses add fields made by :func:`option`."""

    seed: int = option(0, "seed of every random choice (set with --seed)", integer())
    quick: bool = option(False, "the reduced configuration for smoke tests (set with --quick)", flag())

    #: Names a subclass may list to hide them from ``--set`` (none by default).
    internal: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def options(cls) -> list[dataclasses.Field[Any]]:
        """The fields ``--set`` may change, in declaration order."""
        return [f for f in dataclasses.fields(cls) if f.name not in RUNNER_FIELDS and f.name not in cls.internal]

    @classmethod
    def defaults(cls, *, quick: bool = False) -> dict[str, Any]:
        """The default value of every option (the ``--quick`` one where it differs)."""
        out: dict[str, Any] = {}
        for f in cls.options():
            q = f.metadata.get("quick", _NO_QUICK)
            if quick and q is not _NO_QUICK:
                out[f.name] = copy.deepcopy(q)
            elif f.default_factory is not dataclasses.MISSING:
                out[f.name] = f.default_factory()
            else:
                out[f.name] = f.default
        return out

    @classmethod
    def from_mapping(cls: type[C], values: Mapping[str, Any], *, quick: bool = False, seed: int = 0) -> C:
        """The configuration: defaults (``quick``) updated by ``values``, every value checked.

        ``values`` may carry ``seed`` and ``quick`` (as a stored ``run.json`` does); they then win
        over the keyword arguments.
        """
        valid = [f.name for f in cls.options()]
        for key in values:
            if key not in valid and key not in RUNNER_FIELDS:
                raise InvalidOptionError("option", key, valid)
        quick = bool(values.get("quick", quick))
        merged: dict[str, Any] = cls.defaults(quick=quick) | {"seed": int(values.get("seed", seed)), "quick": quick}
        merged |= {k: v for k, v in values.items() if k not in RUNNER_FIELDS}
        for f in dataclasses.fields(cls):
            check = f.metadata.get("check")
            if check is not None:
                check(f.name, merged[f.name])
        return cls(**merged)

    def to_dict(self) -> dict[str, Any]:
        """Every field, JSON-able, in declaration order (what ``results.json`` records)."""
        return {f.name: copy.deepcopy(getattr(self, f.name)) for f in dataclasses.fields(self)}

    @classmethod
    def describe(cls) -> list[dict[str, Any]]:
        """Each option's name, type, default, ``--quick`` default (if different) and help."""
        hints = typing.get_type_hints(cls)
        quick = cls.defaults(quick=True)
        out = []
        for name, default in cls.defaults().items():
            f = next(f for f in dataclasses.fields(cls) if f.name == name)
            row = {"name": name, "type": _type_name(hints.get(name, Any)), "default": default}
            row["help"] = f.metadata["help"]
            if quick[name] != default:
                row["quick"] = quick[name]
            out.append(row)
        return out


__all__ = ["RUNNER_FIELDS", "ExperimentConfig", "option"]
