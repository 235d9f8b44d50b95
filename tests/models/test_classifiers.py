"""Per-context classifiers."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.errors import InvalidOptionError
from sensorimotor.models import CLASSIFIERS, make_classifier


@pytest.mark.parametrize("name", sorted(CLASSIFIERS))
def test_probabilities(name: str) -> None:
    rng = np.random.default_rng(0)
    X = np.vstack([rng.normal(loc=i, size=(12, 3)) for i in range(3)])
    y = np.repeat(["a", "b", "c"], 12)
    model = make_classifier(name).fit(X, y)
    p = model.predict_proba(X)
    assert p.shape == (36, 3)
    np.testing.assert_allclose(p.sum(axis=1), 1)
    assert np.mean(model.predict(X) == y) > 0.8


def test_unknown_name_lists_the_allowed() -> None:
    with pytest.raises(InvalidOptionError, match="logreg"):
        make_classifier("forest")


def test_candidates_of_auto_hyperparameters() -> None:
    import pytest

    from sensorimotor.errors import InvalidOptionError
    from sensorimotor.models.classifiers import SELECTION_GRIDS, candidate_params, tuned_params

    assert tuned_params("logreg", {"C": "auto"}) == ["C"] and tuned_params("logreg", {"C": 2.0}) == []
    grid = list(SELECTION_GRIDS["logreg"]["C"])
    assert [c["C"] for c in candidate_params("logreg", {"C": "auto"}, n_rows=10)] == grid
    assert [c["k"] for c in candidate_params("knn", {"k": "auto"}, n_rows=4)] == [1, 3]
    assert candidate_params("svm", {"C": 3.0}, n_rows=10) == [{"C": 3.0}]
    with pytest.raises(InvalidOptionError, match="classifier"):
        tuned_params("forest", {})
