"""What the estimators of ``models/`` share: seeds, torch settings, checks beyond scikit-learn's constraints.

Hyperparameters are declared on each estimator as scikit-learn's ``_parameter_constraints``
and checked by ``_validate_params()`` at the start of ``fit`` (``sklearn.base._fit_context``),
so a bad value raises scikit-learn's ``InvalidParameterError`` (a ``ValueError``) with its
one-line wording. What a constraint cannot say (each entry of a sequence, two parameters
that must agree) is checked here and raised the same way, in the same words.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterable, Iterator
from numbers import Integral
from typing import Any

from sklearn.utils import check_random_state
from sklearn.utils._param_validation import InvalidParameterError

__all__ = ["InvalidParameterError", "invalid_parameter", "positive_ints", "resolve_seed", "torch_settings"]


def invalid_parameter(estimator: object, name: str, expected: str, value: Any) -> InvalidParameterError:
    """The error for a bad hyperparameter, worded as scikit-learn's constraints word theirs."""
    owner = type(estimator).__name__
    return InvalidParameterError(f"The {name!r} parameter of {owner} must be {expected}. Got {value!r} instead.")


def positive_ints(estimator: object, name: str, values: Iterable[Any]) -> tuple[int, ...]:
    """Each entry of an array-like hyperparameter as an int >= 1, or the error naming the parameter."""
    entries = list(values)
    for v in entries:
        if not isinstance(v, Integral) or v < 1:
            raise invalid_parameter(estimator, name, "an array-like of ints >= 1", values)
    return tuple(int(v) for v in entries)


def resolve_seed(random_state: Any) -> int:
    """An integer seed: an int as is, otherwise one drawn from the RandomState (``None``: the global one).

    The range of an int seed ([0, 2**32), scikit-learn's) is the ``"random_state"`` constraint's
    to check, in ``fit``.
    """
    if isinstance(random_state, Integral) and not isinstance(random_state, bool):
        return int(random_state)
    return int(check_random_state(random_state).randint(0, 2**31 - 1))


@contextlib.contextmanager
def torch_settings(n_threads: int | None) -> Iterator[None]:
    """Intra-op threads (None: torch's own) and deterministic algorithms for a call, then the caller's back.

    torch is imported here, not at the top, so that importing a module of estimators that
    only some of its classes train with torch does not need the ``torch`` extra.
    """
    import torch

    old_threads = torch.get_num_threads()
    old_det = torch.are_deterministic_algorithms_enabled()
    old_warn = torch.is_deterministic_algorithms_warn_only_enabled()
    try:
        if n_threads is not None:
            torch.set_num_threads(n_threads)
        # warn_only: an op without a deterministic kernel should not abort a fit on a GPU.
        torch.use_deterministic_algorithms(True, warn_only=True)
        yield
    finally:
        torch.use_deterministic_algorithms(old_det, warn_only=old_warn)
        torch.set_num_threads(old_threads)
