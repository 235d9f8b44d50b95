"""Fusion of per-context probabilities."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.fusion import ReliabilityWeightedFusion, fuse_probabilities, split_rule


def test_sum_and_product_rules() -> None:
    a = np.array([[0.6, 0.4], [0.1, 0.9]])
    b = np.array([[0.2, 0.8], [0.3, 0.7]])
    s = fuse_probabilities([a, b], rule="sum")
    np.testing.assert_allclose(s, (a + b) / 2)
    p = fuse_probabilities([a, b], rule="product")
    expected = a * b / (a * b).sum(axis=1, keepdims=True)
    np.testing.assert_allclose(p, expected)
    np.testing.assert_allclose(p.sum(axis=1), 1)


def test_weights_shift_the_decision() -> None:
    a = np.array([[0.9, 0.1]])
    b = np.array([[0.2, 0.8]])
    assert fuse_probabilities([a, b], weights=[1.0, 0.1]).argmax() == 0
    assert fuse_probabilities([a, b], weights=[0.1, 1.0]).argmax() == 1
    # All-zero weights fall back to equal weights rather than dividing by zero.
    np.testing.assert_allclose(fuse_probabilities([a, b], weights=[0, 0]), fuse_probabilities([a, b]))


def test_errors() -> None:
    with pytest.raises(SensorimotorError, match="nothing to fuse"):
        fuse_probabilities([])
    with pytest.raises(SensorimotorError, match="weights"):
        fuse_probabilities([np.ones((1, 2))], weights=[-1])
    with pytest.raises(InvalidOptionError, match="sum"):
        fuse_probabilities([np.ones((1, 2))], rule="max")
    with pytest.raises(InvalidOptionError):
        split_rule("vote")


def test_reliability_is_out_of_fold_accuracy() -> None:
    classes = np.array(["x", "y"])
    y = np.array(["x", "x", "y", "y"])
    good = np.array([[0.9, 0.1], [0.8, 0.2], [0.3, 0.7], [0.1, 0.9]])  # 4/4 right
    poor = np.array([[0.4, 0.6], [0.8, 0.2], [0.3, 0.7], [0.6, 0.4]])  # 2/4 right
    f = ReliabilityWeightedFusion("weighted").fit([good, poor], y, classes)
    np.testing.assert_allclose(f.weights_, [1.0, 0.5])
    test_good = np.array([[0.7, 0.3]])
    test_poor = np.array([[0.2, 0.8]])
    assert f.predict([test_good, test_poor])[0] == "x"
    assert ReliabilityWeightedFusion("sum").fit([good, poor], y, classes).predict([test_good, test_poor])[0] == "y"
