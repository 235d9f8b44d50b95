"""Checks of configuration values: types and ranges, before any work.

Every field of an experiment's configuration carries one of these checks
(:func:`sensorimotor.experiments.config.option`); building the configuration runs them
first, so that ``--set C=-1`` or ``--set behaviors=5`` is a one-line error naming the
option, not a scikit-learn or Python traceback after minutes of work. Each factory below
returns a :data:`Check`; the range checks use :func:`sklearn.utils.check_scalar`.

Examples
--------
>>> checks = {"k": integer(1), "C": number(0, closed="neither")}
>>> check_options({"k": 3, "C": 0.5}, checks)
>>> check_options({"k": 0, "C": 0.5}, checks)
Traceback (most recent call last):
...
sensorimotor.errors.SensorimotorError: k=0: expected an integer >= 1
"""

from __future__ import annotations

import json
import math
import numbers
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from sklearn.utils import check_scalar

from sensorimotor.errors import InvalidOptionError, SensorimotorError

#: A check of one value: called with the option's name and value, raises a
#: :class:`~sensorimotor.errors.SensorimotorError` that names both and what was expected.
Check = Callable[[str, Any], None]

_BOUNDS = {"both": ("[", "]"), "left": ("[", ")"), "right": ("(", "]"), "neither": ("(", ")")}


def _shown(value: Any) -> str:
    """``value`` as it would be written after ``--set KEY=``."""
    try:
        return json.dumps(value)
    except (TypeError, ValueError):
        return repr(value)


def bad_value(name: str, value: Any, expected: str) -> SensorimotorError:
    """The error for option ``name`` holding ``value`` where ``expected`` was expected."""
    return SensorimotorError(f"{name}={_shown(value)}: expected {expected}")


def _range(kind: str, low: float | None, high: float | None, closed: str) -> str:
    left, right = _BOUNDS[closed]
    if low is not None and high is not None:
        return f"{kind} in {left}{low:g}, {high:g}{right}"
    if low is not None:
        return f"{kind} {'>=' if left == '[' else '>'} {low:g}"
    if high is not None:
        return f"{kind} {'<=' if right == ']' else '<'} {high:g}"
    return kind


def _or_null(what: str, none: bool) -> str:
    return f"null or {what}" if none else what


def _is_number(value: Any, integral: bool) -> bool:
    if isinstance(value, bool):  # JSON true is not 1 here
        return False
    if integral:
        return isinstance(value, numbers.Integral)
    return isinstance(value, numbers.Real) and math.isfinite(float(value))


def in_range(value: Any, integral: bool, low: Any = None, high: Any = None, closed: str = "both") -> bool:
    """Whether ``value`` is a number (``integral``: an integer; never a bool or NaN) within the bounds."""
    if not _is_number(value, integral):
        return False
    try:
        check_scalar(
            value,
            "value",
            numbers.Integral if integral else numbers.Real,
            min_val=low,
            max_val=high,
            include_boundaries=closed,
        )
    except (TypeError, ValueError):
        return False
    return True


def integer(low: int | None = None, high: int | None = None, *, none: bool = False) -> Check:
    """An integer in ``[low, high]`` (``none``: or null)."""
    what = _or_null(_range("an integer", low, high, "both"), none)

    def check(name: str, value: Any) -> None:
        if not ((value is None and none) or in_range(value, True, low, high, "both")):
            raise bad_value(name, value, what)

    return check


def number(low: float | None = None, high: float | None = None, *, closed: str = "both", none: bool = False) -> Check:
    """A finite number between ``low`` and ``high``; ``closed``: which bounds are allowed, as in check_scalar."""
    what = _or_null(_range("a number", low, high, closed), none)

    def check(name: str, value: Any) -> None:
        if not ((value is None and none) or in_range(value, False, low, high, closed)):
            raise bad_value(name, value, what)

    return check


def auto_or(inner: Check, what: str) -> Check:
    """``"auto"`` (chosen inside the training folds), or a value ``inner`` accepts (``what`` it is)."""

    def check(name: str, value: Any) -> None:
        if value == "auto":
            return
        try:
            inner(name, value)
        except SensorimotorError:
            raise bad_value(name, value, f'"auto" or {what}') from None

    return check


def flag() -> Check:
    """``true`` or ``false``."""

    def check(name: str, value: Any) -> None:
        if not isinstance(value, bool):
            raise bad_value(name, value, "true or false")

    return check


def text(*, none: bool = False) -> Check:
    """Any string (``none``: or null)."""
    what = _or_null("a string", none)

    def check(name: str, value: Any) -> None:
        if not (isinstance(value, str) or (value is None and none)):
            raise bad_value(name, value, what)

    return check


def one_of(allowed: Iterable[str], *, none: bool = False) -> Check:
    """One of ``allowed`` (``none``: or null); the error lists them."""
    choices = tuple(allowed)

    def check(name: str, value: Any) -> None:
        if value is None and none:
            return
        if not isinstance(value, str) or value not in choices:
            raise InvalidOptionError(name, value, (*choices, None) if none else choices)  # None: null

    return check


def names(allowed: Iterable[str] | None = None, *, none: bool = False, empty: bool = True) -> Check:
    """A list of strings, each in ``allowed`` if given (``none``: or null; ``empty``: may be [])."""
    choices = None if allowed is None else tuple(allowed)
    what = _or_null("a list of names" if empty else "a non-empty list of names", none) + ' like ["a", "b"]'

    def check(name: str, value: Any) -> None:
        if value is None and none:
            return
        if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
            raise bad_value(name, value, what)
        if not value and not empty:
            raise bad_value(name, value, what)
        for v in value:
            if choices is not None and v not in choices:
                raise InvalidOptionError(name, v, choices)

    return check


def number_list(
    low: float | None = None,
    high: float | None = None,
    *,
    closed: str = "both",
    integral: bool = False,
    empty: bool = True,
    none: bool = False,
) -> Check:
    """A list of numbers (``integral``: integers) between ``low`` and ``high``."""
    item = _range("integers" if integral else "numbers", low, high, closed)
    what = _or_null(f"a {'' if empty else 'non-empty '}list of {item}", none)

    def check(name: str, value: Any) -> None:
        if value is None and none:
            return
        if not isinstance(value, list | tuple) or (not value and not empty):
            raise bad_value(name, value, what)
        if not all(in_range(v, integral, low, high, closed) for v in value):
            raise bad_value(name, value, what)

    return check


def mapping(values: Check, *, none: bool = False) -> Check:
    """An object whose keys are names and whose values pass ``values``."""
    what = _or_null('an object like {"name": value}', none)

    def check(name: str, value: Any) -> None:
        if value is None and none:
            return
        if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
            raise bad_value(name, value, what)
        for k, v in value.items():
            values(f"{name}[{k!r}]", v)

    return check


def check_options(config: Mapping[str, Any], checks: Mapping[str, Check]) -> None:
    """Run ``checks[key]`` on each value of ``config`` that has one."""
    for key, check in checks.items():
        if key in config:
            check(key, config[key])


def check_known(name: str, value: Iterable[str] | None, known: Iterable[str]) -> None:
    """Every name in ``value`` (a list, or None) is one of ``known``: a typo is not silently ignored."""
    have = list(known)
    for v in value or []:
        if v not in have:
            raise InvalidOptionError(name, v, have)


__all__ = [
    "Check",
    "bad_value",
    "check_known",
    "check_options",
    "flag",
    "in_range",
    "integer",
    "mapping",
    "names",
    "number",
    "number_list",
    "one_of",
    "text",
]
