"""Cross-behaviour knowledge transfer (tatiya2019): project source features, learn categories from them.

For one repetition: a draw of shared and source-only categories. A projection (source
context -> target context) is learnt from paired features of the shared categories' objects
(every source trial with every target trial of the same object). The source-only categories'
source features are projected into the target space and train a classifier that is tested on
the target's real features (object-fold CV inside the source-only categories); the same
classifier trained on the real target features is the ideal baseline. Accuracy delta =
accuracy(truth) - accuracy(projected).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from sklearn.kernel_ridge import KernelRidge
from sklearn.neighbors import KNeighborsClassifier
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from sensorimotor.data.dataset import Dataset
from sensorimotor.errors import InvalidOptionError, SensorimotorError

#: Classifiers of the protocol: the authors' SVC(gamma="auto") and a 3-NN.
TRANSFER_CLASSIFIERS = ("svm", "knn")
#: How the projection's training rows are built: every source trial with every target trial
#: of the object (the authors'), or every source trial with the mean of the object's target
#: trials (the same least-squares optimum with as many rows as source trials).
PAIRINGS = ("all-pairs", "mean-target")


def mean_target_rows(Xt: np.ndarray, src_rows: np.ndarray, tgt_rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Collapse all-pairs rows to (unique source rows, mean paired target feature of each).

    ``Xt`` holds the target features that ``tgt_rows`` index.

    Returns
    -------
    rows : ndarray of int, shape (n_unique,)
    mean : ndarray of shape (n_unique, d_target)
    """
    rows, inv = np.unique(src_rows, return_inverse=True)
    mean = np.zeros((rows.size, Xt.shape[1]))
    np.add.at(mean, inv, Xt[tgt_rows])
    return rows, mean / np.bincount(inv).astype(np.float64)[:, None]


class Projector(Protocol):
    def predict(self, X: np.ndarray) -> np.ndarray: ...


#: Trains one projector per target on the same source rows: (X, [Y_t], [seed_t]) -> [projector_t].
Trainer = Callable[[np.ndarray, Sequence[np.ndarray], Sequence[int]], Sequence[Projector]]


@dataclass(frozen=True)
class ContextTable:
    """One context's feature vectors keyed by (object, trial)."""

    X: np.ndarray  # (n, d)
    objects: np.ndarray  # (n,)
    categories: np.ndarray  # (n,)
    trials: np.ndarray  # (n,)

    @classmethod
    def of(cls, dataset: Dataset, behavior: str, modality: str) -> ContextTable:
        data = dataset.context(behavior, modality, kind="features")
        if data.X is None:
            raise SensorimotorError(f"context {behavior}/{modality} has no feature vectors")
        return cls(np.asarray(data.X, dtype=np.float64), data.objects, data.categories, data.trials)

    def rows_of(self, objects: Sequence[str]) -> np.ndarray:
        return np.flatnonzero(np.isin(self.objects, np.asarray(objects, dtype=object)))

    @classmethod
    def concatenate(cls, tables: Sequence[ContextTable]) -> ContextTable:
        """Several source contexts as one: each (object, trial) row's features side by side.

        A trial of CY101 performs every behaviour on the object once, so trial ``k`` of one
        context and trial ``k`` of another are the same visit; rows present in only some
        tables are dropped.

        Returns
        -------
        ContextTable
            ``X`` of shape (n_common, sum of the tables' widths), rows sorted by (object, trial).
        """
        if not tables:
            raise SensorimotorError("no source contexts to concatenate")
        keyed = []
        for t in tables:
            keys = {
                (str(o), int(k)): i for i, (o, k) in enumerate(zip(t.objects.tolist(), t.trials.tolist(), strict=True))
            }
            if len(keys) != len(t.objects):
                raise SensorimotorError("a context has two rows for the same (object, trial)")
            keyed.append(keys)
        common = sorted(set.intersection(*(set(k) for k in keyed)))
        if not common:
            raise SensorimotorError("the source contexts share no (object, trial) rows")
        rows = [np.array([k[c] for c in common]) for k in keyed]
        first = tables[0]
        return cls(
            np.hstack([t.X[r] for t, r in zip(tables, rows, strict=True)]),
            first.objects[rows[0]],
            first.categories[rows[0]],
            first.trials[rows[0]],
        )


def paired_rows(source: ContextTable, target: ContextTable, objects: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Every source trial with every target trial of the same object (the authors' pairing).

    Returns
    -------
    src, tgt : ndarray of int, shape (n_pairs,)
        Row indices into ``source`` and ``target``.
    """
    src_rows, tgt_rows = [], []
    for o in objects:
        s = np.flatnonzero(source.objects == o)
        t = np.flatnonzero(target.objects == o)
        src_rows.append(np.repeat(s, t.size))
        tgt_rows.append(np.tile(t, s.size))
    if not src_rows:
        raise SensorimotorError("no shared objects to train a projection on")
    return np.concatenate(src_rows), np.concatenate(tgt_rows)


def make_transfer_classifier(name: str, *, seed: int = 0) -> Any:
    """The protocol's classifier ``name`` (unfitted): SVC(gamma="auto") as the authors', or a 3-NN."""
    if name == "svm":
        return SVC(gamma="auto", random_state=seed)
    if name == "knn":
        return KNeighborsClassifier(n_neighbors=3)
    raise InvalidOptionError("classifier", name, TRANSFER_CLASSIFIERS)


def object_folds(objects: np.ndarray, categories: np.ndarray) -> list[np.ndarray]:
    """Fold k holds the k-th object (sorted by name) of every category; one array of object names per fold."""
    by_cat: dict[str, list[str]] = {}
    for o, c in zip(objects.tolist(), categories.tolist(), strict=True):
        names = by_cat.setdefault(str(c), [])
        if str(o) not in names:
            names.append(str(o))
    n = min(len(v) for v in by_cat.values())
    return [np.array([sorted(v)[k] for v in by_cat.values()], dtype=object) for k in range(n)]


def _heldout_folds(
    target: ContextTable, source: ContextTable, held_out_objects: Sequence[str]
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Object folds inside the source-only categories: (target test rows, target train rows, source train rows)."""
    rows_t = target.rows_of(held_out_objects)
    out = []
    for test_objects in object_folds(target.objects[rows_t], target.categories[rows_t]):
        in_test = np.isin(target.objects[rows_t], test_objects)
        train_t = rows_t[~in_test]
        out.append((rows_t[in_test], train_t, source.rows_of(np.unique(target.objects[train_t]).tolist())))
    return out


def _fold_accuracy(
    classifier: str, seed: int, X_train: np.ndarray, y_train: np.ndarray, target: ContextTable, test: np.ndarray
) -> float:
    clf = make_transfer_classifier(classifier, seed=seed).fit(X_train, y_train.astype(str))
    return float(np.mean(clf.predict(target.X[test]) == target.categories[test].astype(str)))


def heldout_truth_accuracy(
    target: ContextTable, source: ContextTable, held_out_objects: Sequence[str], *, classifier: str, seed: int
) -> float:
    """Object-fold CV inside the source-only categories with the real target features (the ideal baseline)."""
    folds = _heldout_folds(target, source, held_out_objects)
    return float(
        np.mean(
            [_fold_accuracy(classifier, seed, target.X[tr], target.categories[tr], target, te) for te, tr, _ in folds]
        )
    )


def heldout_projected_accuracy(
    train_X: Callable[[np.ndarray], np.ndarray],
    target: ContextTable,
    source: ContextTable,
    held_out_objects: Sequence[str],
    *,
    classifier: str,
    seed: int,
) -> float:
    """The same CV trained on transferred features: ``train_X(source_rows)`` gives those rows' projections."""
    folds = _heldout_folds(target, source, held_out_objects)
    return float(
        np.mean([_fold_accuracy(classifier, seed, train_X(s), source.categories[s], target, te) for te, _, s in folds])
    )


class KernelRidgeProjector:
    """Closed-form baseline: RBF kernel ridge regression from standardised source to target features.

    With every source trial paired with every target trial of the object, the least-squares
    solution equals regression onto each object's mean target with ``alpha`` divided by the
    number of target trials, which is how it is fitted (n x n instead of n*T x n*T).
    """

    def __init__(self, *, alpha: float = 0.1, gamma: float | None = None) -> None:
        self.alpha = alpha
        self.gamma = gamma

    def fit_pairs(
        self, Xs: np.ndarray, Xt: np.ndarray, src_rows: np.ndarray, tgt_rows: np.ndarray
    ) -> KernelRidgeProjector:
        uniq, mean_t = mean_target_rows(Xt, src_rows, tgt_rows)
        pairs_per_row = src_rows.size / uniq.size
        self.scaler_ = StandardScaler().fit(Xs[uniq])
        Z = self.scaler_.transform(Xs[uniq])
        gamma = self.gamma if self.gamma is not None else 1.0 / Z.shape[1]
        # Each source row stood for pairs_per_row pairs: dividing alpha keeps the paired objective.
        self.model_ = KernelRidge(alpha=self.alpha / pairs_per_row, kernel="rbf", gamma=gamma)
        self.model_.fit(Z, mean_t)
        return self

    def predict(self, X: np.ndarray) -> np.ndarray:
        return np.asarray(self.model_.predict(self.scaler_.transform(X)))


@dataclass(frozen=True)
class TransferOutcome:
    """One projection in one repetition."""

    accuracy_truth: Mapping[str, float]  # classifier -> accuracy with real target features
    accuracy_projected: Mapping[str, float]  # classifier -> with transferred features
    rmse: float  # training RMSE of the projection on its paired features
    method: str
    # With keep_features: the source-only categories' projected and real target features (Fig. 5).
    projected: np.ndarray | None = None
    real: np.ndarray | None = None
    projected_labels: np.ndarray | None = None
    real_labels: np.ndarray | None = None


def run_transfer(
    source: ContextTable,
    targets: Sequence[ContextTable],
    shared_objects: Sequence[str],
    held_out_objects: Sequence[str],
    *,
    trainer: Trainer,
    seeds: Sequence[int],
    classifiers: Sequence[str] = TRANSFER_CLASSIFIERS,
    baselines: Sequence[str] = (),
    seed: int = 0,
    keep_features: bool = False,
    pairing: str = "all-pairs",
    checkpoints: Sequence[int] = (),
) -> list[dict[str, TransferOutcome]]:
    """Train and evaluate one projection per target from the same source; per target {method: outcome}.

    With ``checkpoints`` the trainer's projectors must offer ``at_epoch(e)`` (as
    :class:`~sensorimotor.models.encoder_decoder.EncoderDecoderRegressor` fitted with those
    checkpoints does); each is evaluated too, as method ``"encoder-decoder@<e>"``.

    All targets' projections are trained together (``trainer`` may batch them). They share the
    source rows only when every target has the same trials per object; otherwise each target
    gets its own pairs and the trainer is called once per target.
    """
    if pairing not in PAIRINGS:
        raise InvalidOptionError("pairing", pairing, PAIRINGS)
    pairs = [paired_rows(source, t, shared_objects) for t in targets]
    # Training inputs and outputs per target (the RMSE below is always over all pairs).
    train = []
    for t, (sr, tr) in zip(targets, pairs, strict=True):
        if pairing == "all-pairs":
            train.append((sr, t.X[tr]))
        else:
            rows, mean = mean_target_rows(t.X, sr, tr)
            train.append((rows, mean))
    same_src = all(np.array_equal(r, train[0][0]) for r, _ in train)
    if same_src:
        projectors = list(trainer(source.X[train[0][0]], [y for _, y in train], seeds))
    else:
        projectors = [trainer(source.X[r], [y], [s])[0] for (r, y), s in zip(train, seeds, strict=True)]
    out = []
    for t, (sr, tr), proj in zip(targets, pairs, projectors, strict=True):
        methods: dict[str, Projector] = {"encoder-decoder": proj}
        for e in checkpoints:
            methods[f"encoder-decoder@{int(e)}"] = proj.at_epoch(int(e))  # type: ignore[attr-defined]
        if "kernel-ridge" in baselines:
            methods["kernel-ridge"] = KernelRidgeProjector().fit_pairs(source.X, t.X, sr, tr)
        # Each source row is projected once (a row's projection does not depend on the
        # others): the pairs' RMSE and the folds' training sets index into these.
        uniq, inv = np.unique(sr, return_inverse=True)
        rows_s = source.rows_of(held_out_objects)
        position = np.full(len(source.X), -1)
        position[rows_s] = np.arange(rows_s.size)
        # The real-feature baseline does not depend on the method: fitted once per classifier.
        truth = {
            clf: heldout_truth_accuracy(t, source, held_out_objects, classifier=clf, seed=seed) for clf in classifiers
        }
        res = {}
        for name, p in methods.items():
            rmse = float(np.sqrt(np.mean((p.predict(source.X[uniq])[inv] - t.X[tr]) ** 2)))
            held = p.predict(source.X[rows_s])

            def train_x(rows: np.ndarray, held: np.ndarray = held, position: np.ndarray = position) -> np.ndarray:
                return held[position[rows]]

            projected = {
                clf: heldout_projected_accuracy(
                    train_x,
                    t,
                    source,
                    held_out_objects,
                    classifier=clf,
                    seed=seed,
                )
                for clf in classifiers
            }
            extra = {}
            if keep_features:
                rows_t = t.rows_of(held_out_objects)
                extra = {
                    "projected": held,
                    "real": t.X[rows_t],
                    "projected_labels": source.categories[rows_s].astype(str),
                    "real_labels": t.categories[rows_t].astype(str),
                }
            res[name] = TransferOutcome(dict(truth), projected, rmse, name, **extra)
        out.append(res)
    return out
