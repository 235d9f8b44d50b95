"""Checks shared by the models saved as named arrays plus JSON metadata (no pickles).

``to_arrays`` / ``from_arrays`` of :class:`~sensorimotor.models.rls.RLSClassifier` and
:class:`~sensorimotor.models.encoder_decoder.EncoderDecoderRegressor` validate what they are
handed with these, so a damaged or foreign file fails with a ``ValueError`` that names the
key and what was expected.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np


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
