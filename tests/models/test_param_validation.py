"""Every estimator of models/ that declares ``_parameter_constraints`` rejects bad hyperparameters as scikit-learn's do.

scikit-learn's own ``check_param_validation`` (not among the checks ``parametrize_with_checks``
runs): a constraint for every parameter, and ``fit`` raising ``InvalidParameterError`` with
scikit-learn's wording for a value of the wrong type or out of range, before any work.
"""

from __future__ import annotations

import importlib.util
from typing import Any

import pytest
from sklearn.utils.estimator_checks import check_param_validation

from sensorimotor.models.alignment_knn import AlignmentKNNClassifier
from sensorimotor.models.timeseries import (
    CNN1DClassifier,
    MiniRocketClassifier,
    MiniRocketTransformer,
    RidgeSoftmaxClassifier,
)


def _estimators() -> list[Any]:
    estimators: list[Any] = [
        AlignmentKNNClassifier(),
        CNN1DClassifier(),
        MiniRocketClassifier(),
        MiniRocketTransformer(),
        RidgeSoftmaxClassifier(),
    ]
    if importlib.util.find_spec("torch") is not None:
        from sensorimotor.models.encoder_decoder import EncoderDecoderRegressor

        estimators.append(EncoderDecoderRegressor())
    return estimators


@pytest.mark.parametrize("estimator", _estimators(), ids=lambda e: type(e).__name__)
def test_bad_hyperparameters_raise_sklearns_error(estimator: Any) -> None:
    check_param_validation(type(estimator).__name__, estimator)
