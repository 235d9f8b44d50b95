"""Metrics contracts: the typed shape of what an experiment writes to ``results.json``.

Each experiment declares its metrics as a :class:`~typing.TypedDict` (the second type argument
of :class:`~sensorimotor.experiments.base.Experiment`), in the JSON form that ``results.json``
holds and its report reads: a :class:`~sensorimotor.evaluation.results.Spread` is its
``{mean, std, values}`` (:class:`~sensorimotor.evaluation.results.SpreadJSON`), a mapping's
keys are strings, and a float may be ``null`` (a NaN or an infinity is written as ``null``).

The contract binds both sides. The type checker holds the experiment's ``summarize`` and the
report's sections to it (a section typed ``ReportInput[KoonceMetrics]`` that reads a key the
contract does not declare is a type error), and :func:`check_metrics` holds the values to it at
run time: the runner checks every run's metrics before it writes ``results.json``, so a metric
renamed on one side only fails the experiment's tests, and the report tests check the metrics
they are built from.
"""

from __future__ import annotations

import numbers
import types
import typing
from collections.abc import Mapping, Sequence
from typing import Any, Literal, NotRequired, Required, Union, get_args, get_origin, get_type_hints, is_typeddict

from sensorimotor.errors import SensorimotorError

#: How many mismatches one error lists before it says how many more there are.
MAX_LISTED = 5


class MetricsContractError(SensorimotorError):
    """Metrics that do not follow their experiment's contract (a programming error of the experiment)."""


def check_metrics(contract: Any, metrics: Mapping[str, Any], *, where: str = "metrics") -> None:
    """Raise if ``metrics`` (JSON form) does not follow the TypedDict ``contract``.

    Checked recursively: every required key is there, no key is there that the contract does
    not declare, and each value has the declared type (a TypedDict, a mapping or list of one,
    a string, a number, a boolean, ``None`` where the type allows it; ``Any`` admits anything).
    An ``int`` field takes no float, a ``float`` field takes an int and ``None``
    (the JSON form of NaN).

    Parameters
    ----------
    contract : TypedDict class
        The declared shape.
    metrics : mapping
        The values, as ``results.json`` holds them.
    where : str
        What the error names first (``"koonce's metrics"``).

    Raises
    ------
    MetricsContractError
        Naming the first :data:`MAX_LISTED` mismatches by their path (``detector.auc``).
    """
    problems = mismatches(contract, metrics)
    if problems:
        more = f" (and {len(problems) - MAX_LISTED} more)" if len(problems) > MAX_LISTED else ""
        raise MetricsContractError(
            f"{where} do not follow {getattr(contract, '__name__', contract)}: "
            + "; ".join(problems[:MAX_LISTED])
            + more
        )


def mismatches(declared: Any, value: Any, path: str = "") -> list[str]:
    """Every way ``value`` departs from the type ``declared``, each as ``path: what``."""
    here = path or "the metrics"
    origin = get_origin(declared)
    if declared is Any or declared is object:
        return []
    if origin in (Required, NotRequired, typing.Annotated):
        return mismatches(get_args(declared)[0], value, path)
    if is_typeddict(declared):
        return _typeddict_mismatches(declared, value, path)
    if origin in (Union, types.UnionType):
        return _union_mismatches(get_args(declared), value, path)
    if origin is Literal:
        return [] if value in get_args(declared) else [f"{here}: {value!r} is not one of {get_args(declared)!r}"]
    if origin in (dict, Mapping) or declared in (dict, Mapping):
        return _mapping_mismatches(declared, value, path)
    if origin in (list, tuple, Sequence) or declared in (list, tuple):
        return _sequence_mismatches(declared, value, here)
    if isinstance(declared, type):
        if _is_scalar(declared, value):
            return []
        return [f"{here}: expected {declared.__name__}, found {type(value).__name__} {_short(value)}"]
    raise TypeError(f"metrics contracts cannot check the type {declared!r} (at {here})")


def _union_mismatches(options: tuple[Any, ...], value: Any, path: str) -> list[str]:
    """None of an option's mismatches when one option fits; else those of the closest option."""
    if value is None and type(None) in options:
        return []
    found = [mismatches(o, value, path) for o in options if o is not type(None)]
    return [] if any(not f for f in found) else min(found, key=len)


def _mapping_mismatches(declared: Any, value: Any, path: str) -> list[str]:
    here = path or "the metrics"
    if not isinstance(value, Mapping):
        return [f"{here}: expected a mapping, found {type(value).__name__}"]
    key_type, item_type = get_args(declared) or (Any, Any)
    out = [f"{here}: key {k!r} is not a {key_type.__name__}" for k in value if not _is_scalar(key_type, k)]
    for k, v in value.items():
        out += mismatches(item_type, v, f"{path}.{k}" if path else str(k))
    return out


def _sequence_mismatches(declared: Any, value: Any, here: str) -> list[str]:
    if not isinstance(value, list | tuple):
        return [f"{here}: expected a list, found {type(value).__name__}"]
    args = get_args(declared)
    if get_origin(declared) is tuple and args and args[-1] is not Ellipsis:
        if len(args) != len(value):
            return [f"{here}: expected {len(args)} items, found {len(value)}"]
        pairs = enumerate(zip(args, value, strict=True))
        return [m for i, (a, v) in pairs for m in mismatches(a, v, f"{here}[{i}]")]
    item_type = args[0] if args else Any
    return [m for i, v in enumerate(value) for m in mismatches(item_type, v, f"{here}[{i}]")]


def _typeddict_mismatches(declared: Any, value: Any, path: str) -> list[str]:
    here = path or "the metrics"
    if not isinstance(value, Mapping):
        return [f"{here}: expected a mapping ({declared.__name__}), found {type(value).__name__}"]
    hints = get_type_hints(declared, include_extras=True)
    required = {k for k, h in hints.items() if _required(declared, k, h)}
    prefix = f"{path}." if path else ""
    out = [f"{prefix}{k}: missing" for k in hints if k in required and k not in value]
    out += [f"{prefix}{k}: not declared in {declared.__name__}" for k in value if k not in hints]
    for k, v in value.items():
        if k in hints:
            out += mismatches(hints[k], v, f"{prefix}{k}")
    return out


def _required(declared: Any, key: str, hint: Any) -> bool:
    """Whether ``key`` of the TypedDict ``declared`` is required.

    Read from the hint itself, since under ``from __future__ import annotations`` Python 3.11
    counts a ``NotRequired[...]`` key among ``__required_keys__``.
    """
    origin = get_origin(hint)
    if origin is NotRequired:
        return False
    if origin is Required:
        return True
    return key in declared.__required_keys__


def _is_scalar(declared: type, value: Any) -> bool:
    """Whether ``value`` is a ``declared`` as JSON holds it (an int is no bool, a float may be an int or None)."""
    if declared is bool:
        return isinstance(value, bool)
    if declared is int:
        return isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if declared is float:
        return value is None or (isinstance(value, numbers.Real) and not isinstance(value, bool))
    if declared is type(None):
        return value is None
    return isinstance(value, declared)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


__all__ = ["MAX_LISTED", "MetricsContractError", "check_metrics", "mismatches"]
