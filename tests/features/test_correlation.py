"""Segmenting, torque correlation matrices and their Frobenius distances."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.errors import SensorimotorError
from sensorimotor.features.correlation import (
    correlation_matrices,
    frobenius_distances,
    segment_bounds,
    stream_correlations,
    upper_triangle,
)


def test_segment_bounds_ten_seconds_half_overlap() -> None:
    b = segment_bounds(25 * 500 + 3, rate=500.0)
    assert b.tolist() == [[0, 5000], [2500, 7500], [5000, 10000], [7500, 12500]]
    assert segment_bounds(4999, rate=500.0).shape == (0, 2)
    assert segment_bounds(30, rate=10.0, length=1.0, overlap=0.0)[:, 0].tolist() == list(range(0, 30, 10))
    for bad in ({"overlap": 1.0}, {"overlap": -0.1}, {"length": 0.0}, {"rate": float("nan")}):
        with pytest.raises(SensorimotorError):
            segment_bounds(100, **{"rate": 10.0, **bad})


def test_correlation_matrices_match_numpy_and_handle_constant_channels() -> None:
    rng = np.random.default_rng(0)
    segs = rng.standard_normal((4, 200, 5))
    segs[:, :, 1] += 2.0 * segs[:, :, 0]
    got = correlation_matrices(segs)
    for s, m in zip(segs, got, strict=True):
        np.testing.assert_allclose(m, np.corrcoef(s.T), atol=1e-12)
    assert got[0, 0, 1] > 0.8
    one = segs[0].copy()
    one[:, 3] = 7.25  # constant: no defined correlation
    m = correlation_matrices(one)
    assert m.shape == (5, 5) and np.isfinite(m).all()
    assert m[3, 3] == 1.0 and np.all(m[3, [0, 1, 2, 4]] == 0.0) and np.all(m[[0, 1, 2, 4], 3] == 0.0)
    with pytest.raises(SensorimotorError):
        correlation_matrices(np.full((2, 10, 3), np.nan))
    with pytest.raises(SensorimotorError):
        correlation_matrices(np.zeros((2, 1, 3)))


def test_stream_correlations_equal_segment_by_segment() -> None:
    rng = np.random.default_rng(1)
    x = rng.standard_normal((1234, 7))
    bounds, mats = stream_correlations(x, rate=50.0, length=4.0, overlap=0.5)
    assert bounds.shape == (11, 2) and mats.shape == (11, 7, 7)
    for (a, b), m in zip(bounds, mats, strict=True):
        np.testing.assert_allclose(m, np.corrcoef(x[a:b].T), atol=1e-12)
    empty_b, empty_m = stream_correlations(x[:100], rate=50.0, length=4.0)
    assert empty_b.shape == (0, 2) and empty_m.shape == (0, 7, 7)


def test_upper_triangle_and_frobenius_distance() -> None:
    rng = np.random.default_rng(2)
    mats = correlation_matrices(rng.standard_normal((6, 50, 7)))
    u = upper_triangle(mats)
    assert u.shape == (6, 21) and upper_triangle(mats[0]).shape == (21,)
    assert u[0, 0] == mats[0, 0, 1] and u[0, 6] == mats[0, 1, 2]
    d = frobenius_distances(mats)
    explicit = np.sqrt(((mats[:, None] - mats[None, :]) ** 2).sum(axis=(2, 3)))
    np.testing.assert_allclose(d, explicit, atol=1e-9)
    assert np.all(np.diag(d) == 0.0) and np.array_equal(d, d.T)
    # Symmetric matrices with equal diagonals: the distance is sqrt(2) times that of the upper triangles.
    np.testing.assert_allclose(d[0, 1], np.sqrt(2) * np.linalg.norm(u[0] - u[1]), rtol=1e-9)
    np.testing.assert_allclose(frobenius_distances(mats[:2], mats), explicit[:2], atol=1e-9)
    with pytest.raises(SensorimotorError):
        frobenius_distances(mats[:, :3, :3], mats)
