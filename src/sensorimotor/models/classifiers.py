"""Per-context classifiers with probability outputs, by name.

Every classifier standardises its input (fitted on the training rows only) and gives
``predict_proba``. The SVM's probabilities come from ``CalibratedClassifierCV(SVC(),
ensemble=False)``: scikit-learn 1.9 deprecated ``SVC(probability=True)`` in its favour.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from sklearn.base import ClassifierMixin
from sklearn.calibration import CalibratedClassifierCV
from sklearn.linear_model import LogisticRegression
from sklearn.neighbors import KNeighborsClassifier
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from sensorimotor.errors import InvalidOptionError

#: Classifier names and what they are.
CLASSIFIERS: Mapping[str, str] = {
    "svm": "SVM, RBF kernel (C, gamma='scale'), sigmoid-calibrated probabilities (5-fold, ensemble=False)",
    "knn": "k-nearest neighbours (k=3, Euclidean on standardised features), neighbour-share probabilities",
    "logreg": "multinomial logistic regression (L2, C)",
}


#: Marks a hyperparameter chosen inside the training folds (``C="auto"``, ``k="auto"``).
AUTO = "auto"

#: The values an inner cross-validation chooses among, per classifier and hyperparameter
#: (``"auto"``). C spans four decades around scikit-learn's default of 1 (the published
#: feature sets of the issue preferred 1 on one and 10 on the other); k the usual odd counts.
SELECTION_GRIDS: Mapping[str, Mapping[str, tuple[float, ...] | tuple[int, ...]]] = {
    "logreg": {"C": (0.01, 0.1, 1.0, 10.0, 100.0)},
    "svm": {"C": (0.1, 1.0, 10.0, 100.0)},
    "knn": {"k": (1, 3, 5, 9, 15)},
}
#: What ``"auto"`` falls back to where no inner folds can be made (one trial, one object).
FALLBACK_PARAMS: Mapping[str, Mapping[str, float | int]] = {"logreg": {"C": 1.0}, "svm": {"C": 1.0}, "knn": {"k": 3}}


def tuned_params(name: str, params: Mapping[str, Any]) -> list[str]:
    """The hyperparameters of ``params`` that ``name`` uses and that are ``"auto"``.

    Parameters
    ----------
    name : {"svm", "knn", "logreg"}
    params : mapping
        The hyperparameters as given (``{"C": "auto"}``).
    """
    if name not in SELECTION_GRIDS:
        raise InvalidOptionError("classifier", name, sorted(CLASSIFIERS))
    return [k for k in SELECTION_GRIDS[name] if params.get(k) == AUTO]


def candidate_params(name: str, params: Mapping[str, Any], *, n_rows: int) -> list[dict[str, Any]]:
    """Every setting an inner cross-validation tries: ``params`` with each ``"auto"`` on its grid.

    Parameters
    ----------
    name : {"svm", "knn", "logreg"}
    params : mapping
        Fixed values and ``"auto"`` s.
    n_rows : int
        The fewest training rows of an inner fold: k-NN's k above it is left out.

    Returns
    -------
    list of dict
        The settings in grid order (increasing C or k); one setting when nothing is ``"auto"``.
    """
    tuned = tuned_params(name, params)
    settings: list[dict[str, Any]] = [dict(params)]
    for key in tuned:
        grid = [v for v in SELECTION_GRIDS[name][key] if key != "k" or int(v) <= n_rows] or [1]
        settings = [s | {key: v} for s in settings for v in grid]
    return settings


def make_classifier(
    name: str,
    *,
    C: float = 1.0,
    k: int = 3,
    calibration_folds: int | None = 5,
    random_state: int | None = 0,
) -> Pipeline:
    """A fresh, unfitted classifier ``name`` (see :data:`CLASSIFIERS`) behind a StandardScaler.

    Parameters
    ----------
    name : {"svm", "knn", "logreg"}
    C : float
        Inverse regularisation strength of the SVM and logistic regression.
    k : int
        Neighbours of the k-NN.
    calibration_folds : int or None
        Internal folds of the SVM's probability calibration; None: the bare SVM (votes, no
        probabilities), for training sets with a single row of some class.
    random_state : int or None
        Seed where the estimator has randomness.
    """
    est: ClassifierMixin
    if name == "svm":
        est = SVC(C=C, gamma="scale")
        if calibration_folds is not None:
            est = CalibratedClassifierCV(est, method="sigmoid", cv=calibration_folds, ensemble=False)
    elif name == "knn":
        est = KNeighborsClassifier(n_neighbors=k)
    elif name == "logreg":
        est = LogisticRegression(C=C, max_iter=5000, random_state=random_state)
    else:
        raise InvalidOptionError("classifier", name, sorted(CLASSIFIERS))
    return make_pipeline(StandardScaler(), est)


def classifier_params(name: str, **params: Any) -> dict[str, Any]:
    """The hyperparameters that matter for ``name`` (for results records)."""
    keys = {"svm": ("C", "calibration_folds"), "knn": ("k",), "logreg": ("C",)}[name]
    return {k: params[k] for k in keys if k in params}
