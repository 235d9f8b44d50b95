"""Combining the modalities of one trial: higy2016's strategies over RLS classifiers.

Each modality is a feature matrix over the same trials (row ``i`` of every matrix is the same
trial). The base learner is :class:`~sensorimotor.models.rls.RLSClassifier` (GURLS' RLS with
leave-one-out selection of lambda and sigma). The strategies (higy2016 Sec. IV-B, Fig. 6):

``"concatenation"``
    Every modality's features standardised (training mean and standard deviation), side by
    side, one RLS.
``"averaging"``
    One multiclass RLS per modality; the mean of their score vectors, argmax.
``"hierarchical-multiclass"``
    The per-modality score vectors stacked (``M * T`` values) are the input of a second RLS.
``"hierarchical-binary"``
    First layer: one binary RLS per modality and object pair (``M * T (T - 1) / 2`` scores),
    stacked as the input of a second RLS.
``"binary-sign"``
    The same, with only the signs of the binary scores.
``"pairwise-coupling"``
    Sinapov et al. 2014 as higy2016 replicates it: per modality, the binary classifiers' scores
    become pairwise probabilities (Platt's sigmoid), which are coupled into class probabilities
    (:func:`~sensorimotor.fusion.coupling.couple`); the modalities' probabilities are averaged.

Second-layer training inputs. A first-layer model's scores on its own training rows are far
more confident than on new rows, so a second layer trained on them learns to trust the most
overfitted modality. Here the training inputs of the second layer (and of Platt's sigmoid) are
out-of-sample: by default (``train_scores="loo"``) the exact leave-one-out scores of each
first-layer RLS at its selected (lambda, sigma), which RLS gives for the price of one
eigendecomposition (:func:`~sensorimotor.models.rls.loo_residuals`). A binary pair classifier
never sees the other classes' rows, so its scores on them are out-of-sample already; only its
own two classes' rows take their leave-one-out score. ``"cv"`` uses inner stratified k-fold
cross-validation instead (the first layer refitted, parameters reselected, per fold; k times the
cost); ``"fitted"``, the in-sample scores, is there to show the overfitting. The (lambda, sigma)
selection itself saw every training row, so the LOO scores are very slightly optimistic.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.special import expit
from sklearn.base import BaseEstimator, clone
from sklearn.model_selection import StratifiedKFold
from sklearn.utils.validation import check_is_fitted

from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.fusion.coupling import COUPLING_METHODS, couple, one_vs_one_pairs, pairwise_from_binary_scores
from sensorimotor.models.rls import (
    KERNELS,
    RLSBatch,
    RLSClassifier,
    fit_rbf_batch,
    loo_residuals,
    one_vs_all,
    rbf_kernel,
)

#: Names of the combination strategies of :class:`ModalityFusionClassifier`.
STRATEGIES: tuple[str, ...] = (
    "concatenation",
    "averaging",
    "hierarchical-multiclass",
    "hierarchical-binary",
    "binary-sign",
    "pairwise-coupling",
)
#: The strategies that work from first-layer scores alone (all but concatenation).
SCORE_STRATEGIES: tuple[str, ...] = STRATEGIES[1:]
#: Kinds of first layer of :class:`ModalityScorer`.
SCORER_KINDS: tuple[str, ...] = ("multiclass", "pairwise")
#: How the first layer's scores on the training rows are produced (see the module docstring).
TRAIN_SCORES: tuple[str, ...] = ("loo", "cv", "fitted")

_FIRST_LAYER = {
    "concatenation": None,
    "averaging": "multiclass",
    "hierarchical-multiclass": "multiclass",
    "hierarchical-binary": "pairwise",
    "binary-sign": "pairwise",
    "pairwise-coupling": "pairwise",
}


def scorer_kind(strategy: str) -> str | None:
    """The first layer a strategy needs: ``"multiclass"``, ``"pairwise"`` or None (concatenation)."""
    if strategy not in _FIRST_LAYER:
        raise InvalidOptionError("strategy", strategy, STRATEGIES)
    return _FIRST_LAYER[strategy]


def class_scores(model: RLSClassifier, X: np.ndarray) -> np.ndarray:
    """One score per class, also for two classes.

    Parameters
    ----------
    model : RLSClassifier
        Fitted.
    X : ndarray of shape (n, d)

    Returns
    -------
    ndarray of shape (n, n_classes)
        ``decision_function``; with two classes (where it gives one value ``s``) the columns
        ``(-s, s)``.
    """
    s = model.decision_function(X)
    return np.column_stack([-s, s]) if s.ndim == 1 else s


def loo_class_scores(model: RLSClassifier, X: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """Exact leave-one-out scores of a fitted RLS on its training rows, at its selected parameters.

    Row ``i`` gets the scores of the model trained on the other rows with the same kernel
    (sigma) and regulariser ``n * lambda`` (GURLS' LOO, :func:`~sensorimotor.models.rls.loo_residuals`).

    Parameters
    ----------
    model : RLSClassifier
        Fitted on ``X`` and labels whose class indices are ``codes``.
    X : ndarray of shape (n, d)
        Its training rows.
    codes : ndarray of int, shape (n,)
        Index of each row's class in ``model.classes_``.

    Returns
    -------
    ndarray of shape (n, n_classes)
        In the layout of :func:`class_scores`.
    """
    X = np.asarray(X, dtype=np.float64)
    # sigma_ is None only for a linear fit: set_params(kernel="rbf") after one raises TypeError here.
    K = X @ X.T if model.kernel == "linear" else rbf_kernel(X, sigma=float(model.sigma_))  # type: ignore[arg-type]
    T = len(model.classes_)
    Y = one_vs_all(codes, T)
    S = Y - loo_residuals(K, Y, [model.lambda_])[0]
    if T == 2:
        d = 0.5 * (S[:, 1] - S[:, 0])
        return np.column_stack([-d, d])
    return S


def fit_platt(scores: np.ndarray, positive: np.ndarray, *, max_iter: int = 100) -> tuple[float, float]:
    """Platt's sigmoid ``P(positive | s) = 1 / (1 + exp(a s + b))``, fitted as LIBSVM does.

    Lin, Lin & Weng's (2007) Newton method with backtracking on the regularised targets
    ``(N+ + 1) / (N+ + 2)`` and ``1 / (N- + 2)`` (LIBSVM's ``sigmoid_train``).

    Parameters
    ----------
    scores : ndarray of shape (n,)
        Decision values, out-of-sample ones for a calibrated map.
    positive : ndarray of bool, shape (n,)
        Whether each row is of the class the sigmoid gives the probability of.
    max_iter : int

    Returns
    -------
    (a, b) : tuple of float
        ``a < 0`` when larger scores mean the positive class.
    """
    f = np.asarray(scores, dtype=np.float64).ravel()
    pos = np.asarray(positive, dtype=bool).ravel()
    if f.shape != pos.shape:
        raise SensorimotorError(f"scores and positive differ in length: {f.shape[0]} and {pos.shape[0]}")
    n_pos, n_neg = int(pos.sum()), int((~pos).sum())
    t = np.where(pos, (n_pos + 1.0) / (n_pos + 2.0), 1.0 / (n_neg + 2.0))

    def objective(a: float, b: float) -> float:
        # -sum t log p + (1 - t) log(1 - p) with p = expit(-z), in a form that cannot overflow.
        z = f * a + b
        return float(np.sum(np.where(z >= 0, t * z, (t - 1) * z) + np.log1p(np.exp(-np.abs(z)))))

    a, b = 0.0, float(np.log((n_neg + 1.0) / (n_pos + 1.0)))
    fval = objective(a, b)
    for _ in range(max_iter):
        z = f * a + b
        p = expit(-z)
        d2 = p * (1 - p)
        h11, h22, h21 = 1e-12 + float(f @ (f * d2)), 1e-12 + float(d2.sum()), float(f @ d2)
        d1 = t - p
        g1, g2 = float(f @ d1), float(d1.sum())
        if abs(g1) < 1e-5 and abs(g2) < 1e-5:
            break
        det = h11 * h22 - h21 * h21
        da, db = -(h22 * g1 - h21 * g2) / det, -(-h21 * g1 + h11 * g2) / det
        gd = g1 * da + g2 * db
        step = 1.0
        while step >= 1e-10:
            new = objective(a + step * da, b + step * db)
            if new < fval + 1e-4 * step * gd:
                a, b, fval = a + step * da, b + step * db, new
                break
            step /= 2
        if step < 1e-10:
            break
    return a, b


def _check_option(name: str, value: Any, allowed: Sequence[str]) -> None:
    if value not in allowed:
        raise InvalidOptionError(name, value, allowed)


def _as_matrix(X: Any, name: str) -> np.ndarray:
    arr = np.asarray(X, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise SensorimotorError(f"{name}: expected a non-empty (n, d) matrix, got shape {np.shape(X)}")
    if not np.isfinite(arr).all():
        raise SensorimotorError(f"{name}: values must be finite")
    return arr


def _as_modalities(Xs: Any, n_modalities: int | None = None) -> list[np.ndarray]:
    if isinstance(Xs, np.ndarray) and Xs.ndim == 2:
        raise SensorimotorError("Xs: expected a list of (n, d_m) matrices, one per modality, got one matrix")
    mats = [_as_matrix(X, f"Xs[{m}]") for m, X in enumerate(Xs)]
    if not mats:
        raise SensorimotorError("Xs: expected at least one modality")
    if len({X.shape[0] for X in mats}) != 1:
        raise SensorimotorError(f"Xs: every modality must have the same rows, got {[X.shape[0] for X in mats]}")
    if n_modalities is not None and len(mats) != n_modalities:
        raise SensorimotorError(f"Xs: expected {n_modalities} modalities (as in fit), got {len(mats)}")
    return mats


class ModalityScorer(BaseEstimator):
    """First layer for one modality: a multiclass RLS, or one binary RLS per pair of classes.

    Parameters
    ----------
    kind : {"multiclass", "pairwise"}, default "multiclass"
        One RLS over all classes (``T`` scores, one-vs-all), or ``T (T - 1) / 2`` binary RLS,
        one per pair ``(i, j)``, ``i < j``, in :func:`~sensorimotor.fusion.coupling.one_vs_one_pairs`
        order, each trained on the rows of its two classes only, scoring positive for ``i``.
    kernel : {"linear", "rbf"}, default "rbf"
    n_lambdas, n_sigmas : int
        Sizes of RLS' automatic grids.
    train_scores : {"loo", "cv", "fitted"}, default "loo"
        How :attr:`train_scores_` are produced (module docstring).
    n_inner_folds : int, default 5
        Folds of ``train_scores="cv"`` (fewer when a class has fewer rows).
    random_state : int or None
        Shuffle of the inner folds.

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
    n_features_in_ : int
    pairs_ : list of (int, int) or None
        Class-index pairs of the binary models (``kind="pairwise"``).
    models_ : list of RLSClassifier
        One (multiclass) or one per pair.
    batches_ : list of (ndarray of int, RLSBatch) or None
        RBF pair models as fitted, in batches of pairs with as many rows (pair indices,
        batch); ``decision_function`` scores through them. None otherwise.
    train_scores_ : ndarray of shape (n_train, n_outputs)
        Out-of-sample scores of the training rows (unless ``train_scores="fitted"``).
    pair_counts_ : ndarray of shape (n_classes, n_classes)
        Training rows of classes ``i`` and ``j`` together (the coupling's pair weights).
    """

    def __init__(
        self,
        kind: str = "multiclass",
        *,
        kernel: str = "rbf",
        n_lambdas: int = 20,
        n_sigmas: int = 26,
        train_scores: str = "loo",
        n_inner_folds: int = 5,
        random_state: int | None = None,
    ) -> None:
        self.kind = kind
        self.kernel = kernel
        self.n_lambdas = n_lambdas
        self.n_sigmas = n_sigmas
        self.train_scores = train_scores
        self.n_inner_folds = n_inner_folds
        self.random_state = random_state

    def _rls(self) -> RLSClassifier:
        return RLSClassifier(self.kernel, n_lambdas=self.n_lambdas, n_sigmas=self.n_sigmas)

    @property
    def n_outputs_(self) -> int:
        """Scores per row: ``n_classes`` or the number of pairs."""
        check_is_fitted(self, "models_")
        return len(self.classes_) if self.pairs_ is None else len(self.pairs_)

    def fit(self, X: Any, y: Any) -> ModalityScorer:
        """Fit the first-layer model(s) and the out-of-sample scores of the training rows.

        Parameters
        ----------
        X : array-like of shape (n, d)
        y : array-like of shape (n,)
            At least two classes, each with at least two rows.

        Returns
        -------
        self
        """
        _check_option("kind", self.kind, SCORER_KINDS)
        _check_option("kernel", self.kernel, KERNELS)
        _check_option("train_scores", self.train_scores, TRAIN_SCORES)
        X = _as_matrix(X, "X")
        y = np.asarray(y)
        if y.shape != (X.shape[0],):
            raise SensorimotorError(f"y: expected shape ({X.shape[0]},), got {y.shape}")
        classes, codes = np.unique(y, return_inverse=True)
        counts = np.bincount(codes, minlength=classes.size)
        if classes.size < 2 or counts.min() < 2:
            raise SensorimotorError(
                f"ModalityScorer needs at least 2 classes with at least 2 rows each, got counts {counts.tolist()}"
            )
        self.classes_ = classes
        self.n_features_in_ = X.shape[1]
        self.pair_counts_ = (counts[:, None] + counts[None, :]).astype(np.float64) * (1 - np.eye(classes.size))
        if self.kind == "multiclass":
            self.pairs_ = None
            self.batches_: list[tuple[np.ndarray, RLSBatch]] | None = None
            model = self._rls().fit(X, codes)
            self.models_ = [model]
            own = loo_class_scores(model, X, codes) if self.train_scores == "loo" else None
        elif self.kernel == "rbf":
            self.pairs_ = one_vs_one_pairs(classes.size)
            own = self._fit_rbf_pairs(X, codes, counts)
        else:
            self.pairs_ = one_vs_one_pairs(classes.size)
            self.models_ = []
            self.batches_ = None
            own = np.empty((X.shape[0], len(self.pairs_))) if self.train_scores == "loo" else None
            for p, (i, j) in enumerate(self.pairs_):
                rows = (codes == i) | (codes == j)
                model = self._rls().fit(X[rows], codes[rows])  # classes_ = [i, j]
                self.models_.append(model)
                if own is not None:
                    # Out-of-sample already for the other classes' rows; LOO for its own.
                    if not rows.all():
                        own[~rows, p] = self._pair_score(model, X[~rows])
                    loo = loo_class_scores(model, X[rows], (codes[rows] == j).astype(np.int64))
                    own[rows, p] = 0.5 * (loo[:, 0] - loo[:, 1])
        if self.train_scores == "loo":
            assert own is not None  # every branch above computes it with train_scores="loo"
            self.train_scores_ = own
        elif self.train_scores == "fitted":
            self.train_scores_ = self.decision_function(X)
        else:
            self.train_scores_ = self._inner_cv_scores(X, codes, counts)
        return self

    def _fit_rbf_pairs(self, X: np.ndarray, codes: np.ndarray, counts: np.ndarray) -> np.ndarray | None:
        """The RBF pair models, fitted in batches of pairs with as many rows (:func:`fit_rbf_batch`).

        Returns the pairs' out-of-sample training scores with ``train_scores="loo"``.
        """
        assert self.pairs_ is not None
        pairs = np.asarray(self.pairs_, dtype=np.int64).reshape(-1, 2)
        sizes = counts[pairs[:, 0]] + counts[pairs[:, 1]]
        own = np.empty((X.shape[0], len(pairs))) if self.train_scores == "loo" else None
        models: list[RLSClassifier | None] = [None] * len(pairs)
        self.batches_ = []
        params = self._rls().get_params()
        for size in np.unique(sizes):
            same = np.flatnonzero(sizes == size)
            # Bound the (pairs, rows, training rows) score arrays to about 4 M values.
            step = max(1, int(4_000_000 // (int(size) * max(int(size), X.shape[0]))))
            for start in range(0, same.size, step):
                ps = same[start : start + step]
                idx = np.stack([np.flatnonzero((codes == i) | (codes == j)) for i, j in pairs[ps]])
                batch = fit_rbf_batch(
                    X[idx],
                    (codes[idx] == pairs[ps, 1][:, None]).astype(np.int64),
                    pairs[ps],
                    n_lambdas=self.n_lambdas,
                    n_sigmas=self.n_sigmas,
                )
                self.batches_.append((ps, batch))
                for p, model in zip(ps, batch.models(params), strict=True):
                    models[p] = model
                if own is not None:
                    S = batch.scores(X)  # (P, n, 2): the other classes' rows are out of sample
                    own[:, ps] = 0.5 * (S[:, :, 0] - S[:, :, 1]).T
                    Y = np.where(codes[idx][:, :, None] == pairs[ps][:, None, :], 1.0, -1.0)
                    loo = Y - batch.loo_residuals  # its own rows: leave-one-out
                    own[idx, ps[:, None]] = 0.5 * (loo[:, :, 0] - loo[:, :, 1])
        self.models_ = [m for m in models if m is not None]
        return own

    @staticmethod
    def _pair_score(model: RLSClassifier, X: np.ndarray) -> np.ndarray:
        # decision_function is positive for classes_[1] = j; the pair's score favours i.
        return -model.decision_function(X)

    def _inner_cv_scores(self, X: np.ndarray, codes: np.ndarray, counts: np.ndarray) -> np.ndarray:
        n_folds = int(min(self.n_inner_folds, counts.min()))
        if n_folds < 2:
            raise SensorimotorError("train_scores='cv' needs at least 2 rows of every class")
        out = np.empty((X.shape[0], self.n_outputs_))
        inner = clone(self).set_params(train_scores="fitted")
        folds = StratifiedKFold(n_folds, shuffle=True, random_state=self.random_state)
        for tr, te in folds.split(X, codes):
            if np.bincount(codes[tr], minlength=counts.size).min() < 2:
                raise SensorimotorError("train_scores='cv': an inner fold leaves a class with fewer than 2 rows")
            fitted = clone(inner).fit(X[tr], codes[tr])
            out[te] = fitted.decision_function(X[te])
        return out

    def decision_function(self, X: Any) -> np.ndarray:
        """First-layer scores of new rows.

        Parameters
        ----------
        X : array-like of shape (n, n_features_in_)

        Returns
        -------
        ndarray of shape (n, n_outputs_)
            Class scores (multiclass, :func:`class_scores` layout) or pair scores (positive:
            the pair's first class).
        """
        check_is_fitted(self, "models_")
        X = _as_matrix(X, "X")
        if X.shape[1] != self.n_features_in_:
            raise SensorimotorError(f"X: expected {self.n_features_in_} features, got {X.shape[1]}")
        if self.pairs_ is None:
            return class_scores(self.models_[0], X)
        if self.batches_ is not None:
            out = np.empty((X.shape[0], len(self.pairs_)))
            for ps, batch in self.batches_:
                S = batch.scores(X)
                out[:, ps] = 0.5 * (S[:, :, 0] - S[:, :, 1]).T
            return out
        return np.column_stack([self._pair_score(m, X) for m in self.models_])


def second_layer_features(scores: Sequence[np.ndarray], strategy: str) -> np.ndarray:
    """The input of a hierarchical strategy's second RLS: first-layer scores side by side.

    Parameters
    ----------
    scores : sequence of ndarray of shape (n, k_m)
        Each modality's first-layer scores (multiclass or pair scores).
    strategy : {"hierarchical-multiclass", "hierarchical-binary", "binary-sign"}

    Returns
    -------
    ndarray of shape (n, sum k_m)
        The scores, or their signs for ``"binary-sign"``.
    """
    if strategy not in ("hierarchical-multiclass", "hierarchical-binary", "binary-sign"):
        raise InvalidOptionError(
            "strategy", strategy, ("hierarchical-multiclass", "hierarchical-binary", "binary-sign")
        )
    Z = np.hstack([np.asarray(s, dtype=np.float64) for s in scores])
    return np.sign(Z) if strategy == "binary-sign" else Z


class ModalityFusionClassifier(BaseEstimator):
    """higy2016's combination of modalities by one of :data:`STRATEGIES` (module docstring).

    Parameters
    ----------
    strategy : str, default "hierarchical-binary"
        One of :data:`STRATEGIES`.
    kernel : {"linear", "rbf"}, default "rbf"
        Kernel of the first-layer RLS (and of the concatenation's single RLS).
    second_kernel : {"linear", "rbf"}, default "linear"
        Kernel of the hierarchical strategies' second RLS.
    n_lambdas, n_sigmas : int
        Sizes of every RLS' automatic grids.
    train_scores : {"loo", "cv", "fitted"}, default "loo"
        How the first layer's training-row scores (the second layer's and Platt's training
        inputs) are produced.
    n_inner_folds : int, default 5
        Folds of ``train_scores="cv"``.
    coupling : {"hastie-tibshirani", "wu-lin-weng"}, default "hastie-tibshirani"
        Coupling method of ``"pairwise-coupling"``.
    random_state : int or None
        Shuffle of the inner folds.

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
    strategy_ : str
        The strategy as fitted (what the scores follow, whatever ``strategy`` is set to later).
    n_modalities_ : int
    scorers_ : list of ModalityScorer or None
        The first layer (None for concatenation, and after :meth:`fit_from_scores`).
    second_ : RLSClassifier or None
        The hierarchical strategies' second layer, or the concatenation's RLS.
    scaler_ : tuple of ndarray or None
        Concatenation: training mean and standard deviation of every column.
    platt_ : ndarray of shape (n_modalities, n_pairs, 2) or None
        Pairwise coupling: Platt's ``(a, b)`` of every modality's pair classifiers.
    pair_weights_ : ndarray of shape (n_classes, n_classes) or None
        Pairwise coupling: training rows per class pair (Hastie-Tibshirani's ``n_ij``).
    """

    def __init__(
        self,
        strategy: str = "hierarchical-binary",
        *,
        kernel: str = "rbf",
        second_kernel: str = "linear",
        n_lambdas: int = 20,
        n_sigmas: int = 26,
        train_scores: str = "loo",
        n_inner_folds: int = 5,
        coupling: str = "hastie-tibshirani",
        random_state: int | None = None,
    ) -> None:
        self.strategy = strategy
        self.kernel = kernel
        self.second_kernel = second_kernel
        self.n_lambdas = n_lambdas
        self.n_sigmas = n_sigmas
        self.train_scores = train_scores
        self.n_inner_folds = n_inner_folds
        self.coupling = coupling
        self.random_state = random_state

    def _check_params(self) -> None:
        _check_option("strategy", self.strategy, STRATEGIES)
        _check_option("kernel", self.kernel, KERNELS)
        _check_option("second_kernel", self.second_kernel, KERNELS)
        _check_option("train_scores", self.train_scores, TRAIN_SCORES)
        _check_option("coupling", self.coupling, COUPLING_METHODS)

    def make_scorer(self) -> ModalityScorer | None:
        """An unfitted first-layer model of this strategy's kind (None for concatenation).

        Several strategies with the same first layer can share fitted scorers (``fit(...,
        scorers=...)``), so that the first layer is trained once.
        """
        self._check_params()
        kind = scorer_kind(self.strategy)
        if kind is None:
            return None
        return ModalityScorer(
            kind,
            kernel=self.kernel,
            n_lambdas=self.n_lambdas,
            n_sigmas=self.n_sigmas,
            train_scores=self.train_scores,
            n_inner_folds=self.n_inner_folds,
            random_state=self.random_state,
        )

    def fit(
        self, Xs: Sequence[Any], y: Any, *, scorers: Sequence[ModalityScorer] | None = None
    ) -> ModalityFusionClassifier:
        """Fit the first layer (unless given) and the combination.

        Parameters
        ----------
        Xs : sequence of array-like of shape (n, d_m)
            One feature matrix per modality, rows the same trials.
        y : array-like of shape (n,)
        scorers : sequence of ModalityScorer, optional
            First-layer models already fitted on ``Xs`` and ``y``, one per modality, of this
            strategy's kind (:meth:`make_scorer`); ignored by concatenation.

        Returns
        -------
        self
        """
        self._check_params()
        mats = _as_modalities(Xs)
        y = np.asarray(y)
        if y.shape != (mats[0].shape[0],):
            raise SensorimotorError(f"y: expected shape ({mats[0].shape[0]},), got {y.shape}")
        kind = scorer_kind(self.strategy)
        self.n_modalities_ = len(mats)
        if kind is None:
            self.strategy_ = self.strategy
            X = np.hstack(mats)
            mean, std = X.mean(axis=0), X.std(axis=0)
            std = np.where(std > 0, std, 1.0)  # constant columns stay 0 after centring
            self.scaler_: tuple[np.ndarray, np.ndarray] | None = (mean, std)
            self.second_: RLSClassifier | None = RLSClassifier(
                self.kernel, n_lambdas=self.n_lambdas, n_sigmas=self.n_sigmas
            ).fit((X - mean) / std, y)
            self.classes_ = self.second_.classes_
            self.scorers_: list[ModalityScorer] | None = None
            self.platt_: np.ndarray | None = None
            self.pair_weights_: np.ndarray | None = None
            return self
        if scorers is None:
            template = self.make_scorer()
            assert template is not None
            scorers = [clone(template).fit(X, y) for X in mats]
        else:
            scorers = list(scorers)
            if len(scorers) != len(mats):
                raise SensorimotorError(f"scorers: expected {len(mats)} (one per modality), got {len(scorers)}")
            for m, s in enumerate(scorers):
                check_is_fitted(s, "models_")
                if (
                    s.kind != kind
                    or s.train_scores_.shape[0] != y.shape[0]
                    or not np.array_equal(s.classes_, np.unique(y))
                ):
                    raise SensorimotorError(
                        f"scorers[{m}]: expected a {kind} scorer fitted on the same {y.shape[0]} rows, "
                        f"got a {s.kind} scorer of {s.train_scores_.shape[0]} rows"
                    )
        self._fit_combination([s.train_scores_ for s in scorers], y, counts=scorers[0].pair_counts_)
        self.scorers_ = scorers
        return self

    def fit_from_scores(self, train_scores: Sequence[np.ndarray], y: Any) -> ModalityFusionClassifier:
        """Fit the combination from first-layer training scores computed elsewhere.

        Parameters
        ----------
        train_scores : sequence of ndarray of shape (n, k_m)
            Per modality, out-of-sample first-layer scores of the training rows
            (:attr:`ModalityScorer.train_scores_`): ``k_m = n_classes`` for multiclass
            strategies, ``n_classes (n_classes - 1) / 2`` pair scores in
            :func:`~sensorimotor.fusion.coupling.one_vs_one_pairs` order for the binary ones.
        y : array-like of shape (n,)

        Returns
        -------
        self
            Predicts with :meth:`decision_function_from_scores`.
        """
        self._check_params()
        if scorer_kind(self.strategy) is None:
            raise SensorimotorError("strategy='concatenation' needs the features: use fit")
        mats = _as_modalities(train_scores)
        y = np.asarray(y)
        if y.shape != (mats[0].shape[0],):
            raise SensorimotorError(f"y: expected shape ({mats[0].shape[0]},), got {y.shape}")
        counts = np.bincount(np.unique(y, return_inverse=True)[1])
        self.n_modalities_ = len(mats)
        self._fit_combination(mats, y, counts=(counts[:, None] + counts[None, :]) * (1.0 - np.eye(counts.size)))
        self.scorers_ = None
        return self

    def _fit_combination(self, scores: list[np.ndarray], y: np.ndarray, *, counts: np.ndarray) -> None:
        classes, codes = np.unique(y, return_inverse=True)
        T = classes.size
        n_out = T if scorer_kind(self.strategy) == "multiclass" else T * (T - 1) // 2
        for m, s in enumerate(scores):
            if s.shape[1] != n_out:
                raise SensorimotorError(
                    f"first-layer scores of modality {m}: expected {n_out} columns, got {s.shape[1]}"
                )
        self.classes_ = classes
        # The strategy as fitted: _combine follows it even if set_params changes strategy afterwards.
        self.strategy_ = self.strategy
        self.second_ = None
        self.scaler_ = self.platt_ = self.pair_weights_ = None
        if self.strategy in ("hierarchical-multiclass", "hierarchical-binary", "binary-sign"):
            Z = second_layer_features(scores, self.strategy)
            self.second_ = RLSClassifier(self.second_kernel, n_lambdas=self.n_lambdas, n_sigmas=self.n_sigmas).fit(
                Z, codes
            )
        elif self.strategy == "pairwise-coupling":
            pairs = one_vs_one_pairs(T)
            platt = np.empty((len(scores), len(pairs), 2))
            for m, s in enumerate(scores):
                for p, (i, j) in enumerate(pairs):
                    rows = (codes == i) | (codes == j)
                    platt[m, p] = fit_platt(s[rows, p], codes[rows] == i)
            self.platt_ = platt
            self.pair_weights_ = np.asarray(counts, dtype=np.float64)

    def _combine(self, scores: list[np.ndarray]) -> np.ndarray:
        if self.strategy_ == "averaging":
            return np.mean(scores, axis=0)
        if self.second_ is not None:
            return class_scores(self.second_, second_layer_features(scores, self.strategy_))
        T = len(self.classes_)
        pairs = one_vs_one_pairs(T)
        probs = []
        assert self.platt_ is not None  # the remaining fitted strategy_ is "pairwise-coupling"
        for m, s in enumerate(scores):
            r = pairwise_from_binary_scores(
                s, pairs, T, a=self.platt_[m, :, 0], b=self.platt_[m, :, 1]
            )
            n = self.pair_weights_ if self.coupling == "hastie-tibshirani" else None
            probs.append(couple(r, method=self.coupling, n=n))
        return np.mean(probs, axis=0)

    def decision_function(self, Xs: Sequence[Any]) -> np.ndarray:
        """Combined class scores.

        Parameters
        ----------
        Xs : sequence of array-like of shape (n, d_m)
            The modalities of the rows to classify, as in :meth:`fit`.

        Returns
        -------
        ndarray of shape (n, n_classes)
            Mean per-modality scores (averaging), second-layer scores (hierarchical, and the
            concatenation's RLS), or mean coupled class probabilities (pairwise coupling).
        """
        check_is_fitted(self, "classes_")
        mats = _as_modalities(Xs, self.n_modalities_)
        if self.scaler_ is not None:
            mean, std = self.scaler_
            assert self.second_ is not None  # fit sets scaler_ and second_ together (concatenation)
            return class_scores(self.second_, (np.hstack(mats) - mean) / std)
        if self.scorers_ is None:
            raise SensorimotorError("fitted by fit_from_scores: use decision_function_from_scores")
        return self._combine([s.decision_function(X) for s, X in zip(self.scorers_, mats, strict=True)])

    def decision_function_from_scores(self, scores: Sequence[np.ndarray]) -> np.ndarray:
        """Combined class scores from first-layer scores of new rows, shape (n, n_classes)."""
        check_is_fitted(self, "classes_")
        if self.scaler_ is not None:
            raise SensorimotorError("strategy='concatenation' needs the features: use decision_function")
        return self._combine(_as_modalities(scores, self.n_modalities_))

    def predict(self, Xs: Sequence[Any]) -> np.ndarray:
        """The class of the largest combined score, shape (n,)."""
        return self.classes_[np.argmax(self.decision_function(Xs), axis=1)]

    def predict_from_scores(self, scores: Sequence[np.ndarray]) -> np.ndarray:
        """:meth:`predict` from first-layer scores, shape (n,)."""
        return self.classes_[np.argmax(self.decision_function_from_scores(scores), axis=1)]

    def score(self, Xs: Sequence[Any], y: Any) -> float:
        """Accuracy of :meth:`predict`."""
        return float(np.mean(self.predict(Xs) == np.asarray(y)))


__all__ = [
    "SCORER_KINDS",
    "SCORE_STRATEGIES",
    "STRATEGIES",
    "TRAIN_SCORES",
    "ModalityFusionClassifier",
    "ModalityScorer",
    "class_scores",
    "fit_platt",
    "loo_class_scores",
    "scorer_kind",
    "second_layer_features",
]
