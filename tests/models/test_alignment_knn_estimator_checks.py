"""scikit-learn's estimator checks for the alignment k-NN on precomputed distances.

With ``metric="precomputed"`` the classifier takes distance matrices, which the checks
generate for estimators tagged ``pairwise``; on token sequences the checks' random float
matrices are not valid input, so that configuration is tested in test_alignment_knn.py.
The checks require ``predict`` to equal ``argmax(predict_proba)``, which holds for
``tie_break="first"``; the default breaks ties by the nearest neighbour instead (tested in
test_alignment_knn.py).
"""

from sklearn.utils.estimator_checks import parametrize_with_checks

from sensorimotor.models.alignment_knn import AlignmentKNNClassifier


@parametrize_with_checks([AlignmentKNNClassifier(metric="precomputed", tie_break="first")])
def test_sklearn_estimator_checks(estimator, check) -> None:  # type: ignore[no-untyped-def]
    check(estimator)
