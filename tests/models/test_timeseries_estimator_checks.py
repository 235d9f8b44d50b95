"""scikit-learn's estimator checks for the time-series peers at tiny settings.

A 2-D ``X`` is one channel of ``n_timepoints`` samples, which makes the checks' tabular data
applicable. MiniRocket needs the ``peers`` extra (sktime), the CNN the ``torch`` extra; each
is skipped without its extra. The CNN is tagged ``poor_score``: two epochs of a tiny network
do not fit the checks' data (learning is tested in test_timeseries.py). No check is expected
to fail.
"""

import importlib.util

import pytest
from sklearn.utils.estimator_checks import parametrize_with_checks

from sensorimotor.models.timeseries import (
    CNN1DClassifier,
    MiniRocketClassifier,
    MiniRocketTransformer,
    RidgeSoftmaxClassifier,
)

_HAVE_SKTIME = importlib.util.find_spec("sktime") is not None
_HAVE_TORCH = importlib.util.find_spec("torch") is not None

_ESTIMATORS = [RidgeSoftmaxClassifier()]
if _HAVE_SKTIME:
    _ESTIMATORS += [MiniRocketClassifier(num_kernels=84), MiniRocketTransformer(num_kernels=84)]
if _HAVE_TORCH:
    _ESTIMATORS.append(CNN1DClassifier(channels=4, kernel_size=3, epochs=2, batch_size=16))


@parametrize_with_checks(_ESTIMATORS)
def test_sklearn_estimator_checks(estimator, check) -> None:  # type: ignore[no-untyped-def]
    check(estimator)


def test_every_estimator_is_checked_where_its_extra_is_installed() -> None:
    if not (_HAVE_SKTIME and _HAVE_TORCH):
        pytest.skip("an extra (peers or torch) is not installed")
    assert len(_ESTIMATORS) == 4
