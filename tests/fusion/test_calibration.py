"""Temperature scaling and the expected calibration error."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import softmax

from sensorimotor.errors import SensorimotorError
from sensorimotor.fusion.calibration import (
    apply_temperature,
    expected_calibration_error,
    fit_temperature,
    reliability_bins,
)


def _sampled(temperature: float, n: int = 4000, k: int = 5, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Scores whose classes are drawn from softmax(scores / temperature): that temperature calibrates them."""
    rng = np.random.default_rng(seed)
    z = rng.normal(scale=3.0, size=(n, k))
    p = softmax(z / temperature, axis=1)
    y = np.array([rng.choice(k, p=row) for row in p])
    return z, y


@pytest.mark.parametrize("temperature", [0.5, 1.0, 4.0])
def test_fit_temperature_recovers_the_temperature_that_made_the_labels(temperature: float) -> None:
    z, y = _sampled(temperature)
    assert fit_temperature(z, y) == pytest.approx(temperature, rel=0.15)


def test_calibration_lowers_the_ece_and_keeps_the_answers() -> None:
    z, y = _sampled(4.0)  # the raw scores are far too sure
    raw = softmax(z, axis=1)
    cal = apply_temperature(z, fit_temperature(z, y))
    assert np.array_equal(raw.argmax(axis=1), cal.argmax(axis=1))
    ece_raw = expected_calibration_error(raw.max(axis=1), raw.argmax(axis=1) == y)
    ece_cal = expected_calibration_error(cal.max(axis=1), cal.argmax(axis=1) == y)
    assert ece_raw > 0.2 and ece_cal < 0.03
    np.testing.assert_allclose(cal.sum(axis=1), 1.0)


def test_floored_zeros_and_no_rows() -> None:
    with np.errstate(divide="ignore"):
        z = np.log(np.array([[1.0, 0.0], [0.0, 1.0], [0.5, 0.5]]))  # -inf entries
    assert np.isfinite(fit_temperature(z, np.array([0, 1, 0])))
    assert np.isfinite(apply_temperature(z, 2.0)).all()
    assert fit_temperature(np.zeros((0, 3)), np.zeros(0, dtype=int)) == 1.0


def test_reliability_bins_and_ece_by_hand() -> None:
    conf = np.array([0.95, 0.95, 0.55, 0.55, 1.0])
    correct = np.array([True, False, True, True, True])
    _, acc, counts = reliability_bins(conf, correct, n_bins=10)
    assert counts.tolist() == [0, 0, 0, 0, 0, 2, 0, 0, 0, 3]
    assert acc[5] == 1.0 and acc[9] == pytest.approx(2 / 3) and np.isnan(acc[0])
    # |1 - 0.55| * 2/5 + |2/3 - 0.9667| * 3/5
    expected = 0.45 * 2 / 5 + abs(2 / 3 - (0.95 + 0.95 + 1.0) / 3) * 3 / 5
    assert expected_calibration_error(conf, correct, n_bins=10) == pytest.approx(expected)
    assert np.isnan(expected_calibration_error(np.zeros(0), np.zeros(0, dtype=bool)))


def test_bad_input_is_refused() -> None:
    with pytest.raises(SensorimotorError, match="shape"):
        fit_temperature(np.zeros((3, 2)), np.zeros(2, dtype=int))
    with pytest.raises(SensorimotorError, match="outside"):
        fit_temperature(np.zeros((2, 2)), np.array([0, 2]))
    with pytest.raises(SensorimotorError, match="positive"):
        apply_temperature(np.zeros((2, 2)), 0.0)
    with pytest.raises(SensorimotorError, match="one shape"):
        reliability_bins(np.zeros(3), np.zeros(2, dtype=bool))


def test_stacked_weights_favour_the_informative_context_and_leave_the_input_alone() -> None:
    from sensorimotor.fusion.calibration import fit_stacked_weights

    rng = np.random.default_rng(1)
    n, k = 600, 4
    y = rng.integers(0, k, size=n)
    informative = np.full((n, k), 0.1 / (k - 1))
    informative[np.arange(n), y] = 0.9
    noise = softmax(rng.normal(size=(n, k)), axis=1)
    with np.errstate(divide="ignore"):
        L = np.log(np.stack([informative, noise]))
    L[1, 0, 0] = -np.inf  # a floored zero
    L[1, 1, :] = 0.0  # a context that did not see a row adds nothing
    before = L.copy()
    w = fit_stacked_weights(L, y)
    assert w.shape == (2,) and w[0] > 1.0 > w[1] >= 0.0
    np.testing.assert_array_equal(L, before)  # the caller's array is not changed
    assert np.array_equal(fit_stacked_weights(L, y), w)  # and again, the same
