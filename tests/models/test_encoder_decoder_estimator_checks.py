"""scikit-learn's estimator checks for EncoderDecoderRegressor on a tiny network.

The estimator is tagged multi-output and ``poor_score``: five epochs at the paper's
learning rate of 1e-4 do not fit the checks' data (learning is tested in
test_encoder_decoder.py). No check is expected to fail.
"""

import pytest
from sklearn.utils.estimator_checks import parametrize_with_checks

pytest.importorskip("torch", reason="the torch extra is not installed")

from sensorimotor.models.encoder_decoder import EncoderDecoderRegressor


@parametrize_with_checks([EncoderDecoderRegressor(hidden=(8,), code_size=4, n_epochs=5, device="cpu")])
def test_sklearn_estimator_checks(estimator, check) -> None:  # type: ignore[no-untyped-def]
    check(estimator)
