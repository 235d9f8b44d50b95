"""Pairwise squared distances: the expansion where it is accurate, direct sums where it cancels."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.errors import SensorimotorError
from sensorimotor.features.distances import RELATIVE_ACCURACY, squared_distances


def _exact(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return ((a[..., :, None, :] - b[..., None, :, :]) ** 2).sum(-1)


def test_copies_of_a_row_are_at_distance_exactly_zero() -> None:
    rng = np.random.default_rng(0)
    # A large common offset: the expansion's terms are ~1e6 and cancel to ~1e-3.
    x = 1e3 + rng.standard_normal((12, 9))
    naive = (x * x).sum(1)[:, None] + (x * x).sum(1)[None, :] - 2.0 * x @ x.T
    assert np.any(np.diag(naive) != 0.0)  # what the expansion alone gives
    d = squared_distances(x[:4], x)
    assert np.all(d[np.arange(4), np.arange(4)] == 0.0)
    same = squared_distances(x)
    assert np.all(np.diag(same) == 0.0) and np.array_equal(same, same.T)


def test_every_entry_keeps_the_stated_relative_accuracy() -> None:
    rng = np.random.default_rng(1)
    x = 50.0 + rng.standard_normal((40, 7))
    y = np.concatenate([x[:5] + 1e-7 * rng.standard_normal((5, 7)), 50.0 + rng.standard_normal((30, 7))])
    got, want = squared_distances(x, y), _exact(x, y)
    assert np.all(np.abs(got - want) <= RELATIVE_ACCURACY * want + 1e-300)


def test_batched_equals_one_problem_at_a_time() -> None:
    rng = np.random.default_rng(2)
    x = rng.standard_normal((3, 6, 4))
    x[1, 3] = x[1, 0]
    batch = squared_distances(x)
    for p in range(3):
        np.testing.assert_allclose(batch[p], squared_distances(x[p]), rtol=1e-12, atol=0)
    assert batch[1, 0, 3] == 0.0 and batch[1, 3, 0] == 0.0


def test_shapes_must_agree() -> None:
    with pytest.raises(SensorimotorError, match="rows of one length"):
        squared_distances(np.zeros((3, 2)), np.zeros((3, 4)))
