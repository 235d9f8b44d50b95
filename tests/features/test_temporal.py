"""Temporal bin means."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.errors import SensorimotorError
from sensorimotor.features import temporal_bin_means


def test_bins_are_means_time_major() -> None:
    x = np.arange(20.0).reshape(10, 2)
    out = temporal_bin_means(x, n_bins=5)
    assert out.shape == (10,)
    np.testing.assert_allclose(out.reshape(5, 2)[:, 0], [1, 5, 9, 13, 17])
    np.testing.assert_allclose(out.reshape(5, 2)[:, 1], [2, 6, 10, 14, 18])


def test_short_streams_and_errors() -> None:
    assert temporal_bin_means(np.ones((3, 4)), n_bins=10).shape == (40,)
    assert temporal_bin_means(np.arange(5.0), n_bins=2).shape == (2,)
    with pytest.raises(SensorimotorError):
        temporal_bin_means(np.empty((0, 3)))
    with pytest.raises(SensorimotorError):
        temporal_bin_means(np.ones((4, 2)), n_bins=0)
