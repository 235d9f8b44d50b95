"""scikit-learn's estimator checks over SOMQuantizer.

Every check passes, so none is listed as an expected failure. Two facts make that honest
rather than lucky: the transformer checks only look at ``transform``'s first axis
(n_samples), which a 1-D token array has; and the tag ``preserves_dtype = []`` says that
the integer tokens do not keep the input's float dtype, so the dtype-preservation check
has nothing to assert.
"""

from __future__ import annotations

from collections.abc import Callable

from sklearn.base import BaseEstimator
from sklearn.utils.estimator_checks import parametrize_with_checks

from sensorimotor.features.som import SOMQuantizer


def _expected_failures(estimator: BaseEstimator) -> dict[str, str]:
    """Checks that cannot pass, with the reason: none."""
    return {}


@parametrize_with_checks(
    [SOMQuantizer(n_rows=3, n_cols=3, n_epochs=2)],
    expected_failed_checks=_expected_failures,
    xfail_strict=True,
)
def test_sklearn_estimator_checks(
    estimator: BaseEstimator, check: Callable[[BaseEstimator], None]
) -> None:
    check(estimator)
