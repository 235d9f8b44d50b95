"""The benchmark's methods: each a small spec that knows what it needs and how to run one fold.

A method is run on one outer fold of the recognition protocol at a time, over every context
(behaviour, modality) it can read, and fuses the contexts' probabilities over the test items
(an (object, trial) pair) like ``recognition``: reliability weights from cross-validation
inside the training rows only. What a method reads is either every context as fixed-length
features (:func:`~sensorimotor.tasks.context_models.context_features`) or the contexts that
hold raw streams, as the vector sequences sinapov2011 makes of them
(:func:`~sensorimotor.tasks.sequence_knn.modality_vectors`: filtered torques, spectrogram
columns of sound).

Methods (:data:`METHODS`):

- ``logreg``, ``svm``, ``knn``: ``recognition``'s per-context pipelines
  (:func:`~sensorimotor.tasks.context_models.run_context_fold`), fused by ``weighted-product``,
  with their hyperparameter chosen inside the training folds where ``run_context_fold``
  offers it (:data:`HYPERPARAMETER_SELECTION`).
- ``default``: ``recognition``'s default, ``logreg`` fused by ``stacked`` (the weighted
  product with its weights learnt on the out-of-fold training outputs, which calibrates it).
- ``minirocket-logreg``: ``logreg`` on the features of a MiniRocket featurizer fitted on the
  fold's training streams (:mod:`sensorimotor.models.stream_featurizer`).
- ``minirocket``, ``cnn1d``, ``dtw-knn``: today's peers of ``tasks.peers`` per context.
- ``sinapov2011``: SOM tokens, Needleman-Wunsch 3-NN and the paper's reliability-weighted sum.

Methods that share work between folds (a SOM, a distance matrix) declare a ``prepare`` step,
run once per modality; its arrays are handed to every fold.
"""

from __future__ import annotations

import dataclasses
import importlib
import weakref
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sensorimotor.align import alignment_distances, default_gap
from sensorimotor.data.dataset import ContextData, Dataset
from sensorimotor.errors import SensorimotorError
from sensorimotor.features.som import SOMQuantizer
from sensorimotor.fusion.calibration import fit_temperature
from sensorimotor.models.alignment_knn import nearest_codes, neighbour_shares, vote
from sensorimotor.optional import MissingExtraError, require
from sensorimotor.registry import Registry
from sensorimotor.seeding import derive_seed
from sensorimotor.tasks.context_models import (
    ContextFold,
    FoldCounts,
    PartCounts,
    ProtocolSplitter,
    class_codes,
    context_features,
    fold_counts,
    fold_features,
    fuse_items,
    run_context_fold,
    select_rows,
    stacked_weights,
)
from sensorimotor.tasks.peers import dtw_distances
from sensorimotor.tasks.sequence_knn import ContextScores, SequenceOptions, fuse_scores, modality_vectors, tokenize

Context = tuple[str, str]
Item = tuple[str, int]

#: Whether ``run_context_fold`` chooses a hyperparameter inside the training folds
#: (``classifier_params={"C": "auto"}`` / ``{"k": "auto"}``, the choice in
#: ``ContextFold.selected``). The one switch between selected and fixed hyperparameters.
HYPERPARAMETER_SELECTION = "selected" in {f.name for f in dataclasses.fields(ContextFold)}
#: The module and class of the stream featurizer ``minirocket-logreg`` uses (through
#: ``recognition``'s ``features="minirocket"``).
STREAM_FEATURIZER = ("sensorimotor.models.stream_featurizer", "MiniRocketFeaturizer")
#: The SVM's probability calibration folds at most (``make_classifier``'s default).
SVM_CALIBRATION_FOLDS = 5


# -- folds ----------------------------------------------------------------------------------
def inner_folds(splitter: Any, data: ContextData) -> list[tuple[np.ndarray, np.ndarray]]:
    """``splitter``'s folds of ``data`` (a training part) that train and test on something; [] if none."""
    try:
        return [(a, b) for a, b in splitter.split_context(data) if a.size and b.size]
    except SensorimotorError:
        return []


@dataclass(frozen=True)
class TrainingCounts:
    """The smallest training part of any outer or inner fold: rows, rows of one class, classes."""

    rows: int
    per_class: int
    classes: int


def training_counts(
    dataset: Dataset, contexts: Sequence[Context], target: str, splitter: ProtocolSplitter
) -> TrainingCounts:
    """The fewest rows, rows of a class and classes of any training part (outer and inner folds), cached per process."""

    def make() -> TrainingCounts:
        rows = per_class = classes = np.iinfo(np.int64).max
        seen: list[FoldCounts] = []  # contexts of one layout share their counts (fold_counts)
        for b, m in contexts:
            data = dataset.context(b, m, kind="labels")
            try:
                counts = fold_counts(splitter, data, class_codes(data, target))
            except SensorimotorError:
                continue
            if any(counts is c for c in seen):
                continue
            seen.append(counts)
            # Every outer training part, and the inner folds that train and test on something (as inner_folds).
            kept = [inner[tested & (inner.sum(axis=1) > 0)] for inner, tested in zip(counts.inner, counts.inner_tested,
                                                                                     strict=True)]  # fmt: skip
            parts = PartCounts.of(np.vstack([counts.outer, *kept]))
            rows = min(rows, int(parts.rows.min()))
            classes = min(classes, int(parts.classes.min()))
            per_class = min(per_class, int(parts.per_class.min()))
        return TrainingCounts(int(rows), int(per_class), int(classes))

    return _cached(dataset, ("training counts", tuple(contexts), target, splitter), make)


# -- what a method reads, cached per process ------------------------------------------------------
#: Per dataset object: its contexts' features and vector sequences, computed once per process
#: (every fold of every method reads them; a spectrogram of every sound once per fold would
#: dominate the run). Weak keys: a dataset that is gone takes its entries with it.
_READ_CACHE: weakref.WeakKeyDictionary[Dataset, dict[tuple[Any, ...], Any]] = weakref.WeakKeyDictionary()


def _cached(dataset: Dataset, key: tuple[Any, ...], make: Callable[[], Any]) -> Any:
    entries = _READ_CACHE.setdefault(dataset, {})
    if key not in entries:
        entries[key] = make()
    return entries[key]


def context_matrix(dataset: Dataset, behavior: str, modality: str, *, n_bins: int) -> ContextData:
    """A context's fixed-length features (:func:`context_features`), cached per process."""
    return _cached(
        dataset,
        ("features", behavior, modality, n_bins),
        lambda: context_features(dataset, behavior, modality, n_bins=n_bins),
    )


def context_sequences(
    dataset: Dataset, behavior: str, modality: str, *, options: SequenceOptions
) -> tuple[ContextData, list[np.ndarray]]:
    """A stream context's rows (labels only) and vector sequences, cached per process."""

    def make() -> tuple[ContextData, list[np.ndarray]]:
        return modality_vectors(dataset, modality, [behavior], options=options)[behavior]

    return _cached(dataset, ("sequences", behavior, modality, options), make)


def stream_contexts(dataset: Dataset, contexts: Sequence[Context]) -> list[Context]:
    """The contexts of ``contexts`` whose modality holds raw streams."""
    return [(b, m) for b, m in contexts if not dataset.modality_specs[m].has_features]


class MethodSkipped(SensorimotorError):
    """Raised by a method's shared work when it finds it cannot run on the data (the message says why)."""


# -- what a fold gets and gives ---------------------------------------------------------------
@dataclass(frozen=True)
class MethodOptions:
    """Settings of the methods (the benchmark experiment's options), one object for all of them.

    ``som`` holds the SOM and alignment settings of sinapov2011 (its configuration's names:
    ``som_rows``, ``som_cols``, ``som_learning_rate``, ``som_epochs``, ``som_sample_fraction``,
    ``precision``).
    """

    stream_bins: int = 10  # temporal bins of the features of a stream context
    C: float = 1.0  # svm and logreg where no choice is made inside the training folds
    k: int = 3  # neighbours of knn (where not chosen), dtw-knn and sinapov2011
    peer_length: int | None = 128  # samples each sequence is resampled to for minirocket and cnn1d
    minirocket_kernels: int = 10_000  # features of the MiniRocket transform
    cnn_epochs: int = 60  # training epochs of each 1-D CNN
    cnn_inner_folds: int | None = 2  # inner folds of the CNN's reliabilities (None: the protocol's)
    dtw_max_cells: float = 5e9  # most DTW cells (pairs x length x length) of one modality's contexts
    sequences: SequenceOptions = field(default_factory=SequenceOptions)  # how streams become vector sequences
    som: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class MethodSetup:
    """What a method is asked to run on: the dataset, its contexts, the protocol and the options."""

    dataset: Dataset
    contexts: tuple[Context, ...]  # every context selected; a method reads those it can
    target: str
    splitter: ProtocolSplitter
    classes: np.ndarray  # the class of code i is classes[i]
    options: MethodOptions


@dataclass(frozen=True)
class FoldInput:
    """One outer fold of one method: the setup, the fold, its seed and the prepared arrays."""

    setup: MethodSetup
    contexts: tuple[Context, ...]  # the contexts this method reads
    fold: int
    seed: int
    prepared: Mapping[str, Mapping[str, np.ndarray]] = field(default_factory=dict)  # modality -> arrays


@dataclass(frozen=True)
class FoldOutcome:
    """A fold's fused predictions of the test items.

    Attributes
    ----------
    items : list of (object, trial)
    truth : ndarray of shape (n_items,)
        The true class (label) of each item.
    proba : ndarray of shape (n_items, n_classes)
        Fused probabilities.
    predicted : ndarray of int64, shape (n_items,)
        The predicted class code (the arg-max of ``proba`` unless the method breaks ties).
    calibrated : ndarray of shape (n_items, n_classes) or None
        Calibrated probabilities, for a method that calibrates.
    details : dict
        JSON-able notes: the contexts used, hyperparameters chosen, a temperature.
    """

    items: list[Item]
    truth: np.ndarray
    proba: np.ndarray
    predicted: np.ndarray
    calibrated: np.ndarray | None = None
    details: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ContextPrediction:
    """One context's outputs in one outer fold (as :class:`~sensorimotor.tasks.context_models.ContextFold`)."""

    rows: ContextData  # the context's rows (labels)
    test_rows: np.ndarray
    proba: np.ndarray  # (n_test, n_classes)
    train_rows: np.ndarray
    oof_proba: np.ndarray  # (n_train, n_classes), NaN where no inner fold predicted a row
    reliability: float  # accuracy of the out-of-fold outputs (NaN: no inner folds)
    selected: Mapping[str, Any] = field(default_factory=dict)

    def part(self) -> tuple[list[Item], np.ndarray, float]:
        """The test rows as :func:`fuse_items` takes them."""
        return _items(self.rows, self.test_rows), self.proba, self.reliability


def _items(rows: ContextData, which: np.ndarray) -> list[Item]:
    return [(str(o), int(t)) for o, t in zip(rows.objects[which], rows.trials[which], strict=True)]


def _codes(rows: ContextData, target: str, classes: np.ndarray) -> np.ndarray:
    index = {c: i for i, c in enumerate(classes.tolist())}
    return np.array([index[y] for y in rows.labels(target).tolist()], dtype=np.int64)  # type: ignore[arg-type]


def _has_fold(setup: MethodSetup, rows: ContextData, fold: int) -> bool:
    return fold < setup.splitter.n_folds(rows)


def fused_outcome(
    predictions: Sequence[ContextPrediction], setup: MethodSetup, *, rule: str, details: Mapping[str, Any]
) -> FoldOutcome:
    """The contexts' test predictions fused by ``rule`` over the items they share."""
    if not predictions:
        raise SensorimotorError("no context has this fold")
    items, proba = fuse_items([p.part() for p in predictions], rule=rule, classes=setup.classes)
    truth_of: dict[Item, object] = {}
    for p in predictions:
        labels = p.rows.labels(setup.target)  # type: ignore[arg-type]
        truth_of |= dict(zip(_items(p.rows, p.test_rows), labels[p.test_rows].tolist(), strict=True))
    truth = np.array([truth_of[i] for i in items], dtype=object)
    return FoldOutcome(items, truth, proba, proba.argmax(axis=1).astype(np.int64), details=dict(details))


# -- the per-context classifiers of recognition ------------------------------------------------
def classifier_params(classifier: str, options: MethodOptions) -> dict[str, Any]:
    """``run_context_fold``'s ``classifier_params``: chosen inside the training folds where it can."""
    if classifier in ("logreg", "svm"):
        return {"C": "auto" if HYPERPARAMETER_SELECTION else float(options.C)}
    return {"k": "auto" if HYPERPARAMETER_SELECTION else int(options.k)}


def _svm_calibration_folds(rows: ContextData, train: np.ndarray, setup: MethodSetup) -> int:
    """Calibration folds the SVM can use in every training part of this fold: at most 5, as few rows of a class."""
    y = rows.labels(setup.target)  # type: ignore[arg-type]
    parts = [train] + [train[a] for a, _ in inner_folds(setup.splitter, select_rows(rows, train))]
    fewest = min(int(np.unique(y[p].astype(str), return_counts=True)[1].min()) for p in parts)
    return max(2, min(SVM_CALIBRATION_FOLDS, fewest))


def classifier_context_fold(
    setup: MethodSetup, context: Context, fold: int, classifier: str, seed: int
) -> ContextPrediction | None:
    """``recognition``'s pipeline on one context and fold (None: the context lacks the fold or has NaN)."""
    data = context_matrix(setup.dataset, *context, n_bins=setup.options.stream_bins)
    if data.X is None or not np.isfinite(data.X).all() or not _has_fold(setup, data, fold):
        return None
    params = classifier_params(classifier, setup.options)
    if classifier == "svm":
        train = list(setup.splitter.split_context(data))[fold][0]
        params["calibration_folds"] = _svm_calibration_folds(data, train, setup)
    res = run_context_fold(
        data,
        target=setup.target,
        fold=fold,
        classes=setup.classes,
        classifier=classifier,
        classifier_params=params,
        seed=seed,
        splitter=setup.splitter,
    )
    selected = dict(getattr(res, "selected", None) or {k: v for k, v in params.items() if k in ("C", "k")})
    return ContextPrediction(data, res.test_rows, res.proba, res.train_rows, res.oof_proba, res.reliability, selected)


def _classifier_predictions(fold: FoldInput, classifier: str) -> tuple[list[ContextPrediction], dict[str, Any]]:
    predictions, selected, skipped = [], {}, []
    for b, m in fold.contexts:
        p = classifier_context_fold(fold.setup, (b, m), fold.fold, classifier, derive_seed(fold.seed, b, m))
        if p is None:
            skipped.append(f"{b}/{m}")
            continue
        predictions.append(p)
        selected[f"{b}/{m}"] = dict(p.selected)
    return predictions, {"selected": selected, "skipped": skipped}


def classifier_method(classifier: str) -> Callable[[FoldInput], FoldOutcome]:
    """The fold of ``recognition``'s ``classifier`` pipeline, fused by ``weighted-product``."""

    def run(fold: FoldInput) -> FoldOutcome:
        predictions, details = _classifier_predictions(fold, classifier)
        return fused_outcome(predictions, fold.setup, rule="weighted-product", details=details)

    return run


def default_fold(fold: FoldInput) -> FoldOutcome:
    """``recognition``'s default: ``logreg`` (C chosen inside the training folds) fused by ``stacked``.

    The out-of-fold probabilities of each context's training rows (from inner folds that did
    not see them) give the weighted product's calibration temperature, and then the stacked
    weights (:func:`~sensorimotor.tasks.context_models.stacked_weights`, shrunk towards the
    calibrated reliability weights) that fuse the test rows: the fused posterior is
    calibrated by the weights' scale.
    """
    predictions, details = _classifier_predictions(fold, "logreg")
    usable = [p for p in predictions if p.train_rows.size and np.isfinite(p.oof_proba).all()]
    if not usable:
        outcome = fused_outcome(predictions, fold.setup, rule="weighted-product", details=details)
        return dataclasses.replace(outcome, calibrated=outcome.proba, details={**details, "fusion": "weighted-product"})
    oof = [(_items(p.rows, p.train_rows), p.oof_proba, p.reliability) for p in usable]
    truth_of: dict[Item, int] = {}
    for p in usable:
        codes = _codes(p.rows, fold.setup.target, fold.setup.classes)
        truth_of |= dict(zip(_items(p.rows, p.train_rows), codes[p.train_rows].tolist(), strict=True))
    items, fused = fuse_items(oof, rule="weighted-product", classes=fold.setup.classes)
    with np.errstate(divide="ignore"):
        temperature = fit_temperature(np.log(fused), np.array([truth_of[i] for i in items], dtype=np.int64))
    weights = stacked_weights(oof, truth_of, n_classes=fold.setup.classes.size, temperature=temperature)
    by_context = dict(zip((id(p) for p in usable), weights.tolist(), strict=True))
    stacked = [dataclasses.replace(p, reliability=by_context.get(id(p), 0.0)) for p in predictions]
    outcome = fused_outcome(stacked, fold.setup, rule="weighted-product", details=details)
    details = {**details, "fusion": "stacked", "weights": {f"{p.rows.behavior}/{p.rows.modality}": w
                                                          for p, w in zip(usable, weights.tolist(), strict=True)}}
    return dataclasses.replace(outcome, calibrated=outcome.proba, details=details)


# -- estimators on vector sequences (today's peers, the stream featurizer) ---------------------------
def _fit_proba(
    make_estimator: Callable[[], Any],
    Z: np.ndarray,
    y: np.ndarray,
    train: np.ndarray,
    test: np.ndarray,
    classes: np.ndarray,
) -> np.ndarray:
    """Probabilities of ``test`` rows (columns in ``classes`` order) from an estimator fitted on ``train``."""
    out = np.zeros((test.size, classes.size))
    index = {c: i for i, c in enumerate(classes.tolist())}
    seen = np.unique(y[train])
    if seen.size == 1:  # nothing to learn: the one class seen
        out[:, index[seen[0]]] = 1.0
        return out
    model = make_estimator().fit(Z[train], y[train])
    p = model.predict_proba(Z[test])
    for j, c in enumerate(model.classes_.tolist()):
        out[:, index[c]] = p[:, j]
    return out


def estimator_context_fold(
    rows: ContextData,
    X: np.ndarray,
    setup: MethodSetup,
    fold: int,
    *,
    make_estimator: Callable[[], Any],
    make_transformer: Callable[[], Any] | None = None,
    inner_splitter: Any = None,
) -> ContextPrediction:
    """Any estimator on one context and outer fold, with its out-of-fold outputs inside the training rows.

    A transformer that uses no labels is fitted once on the outer training rows and feeds
    the outer and the inner estimators (as sinapov2011's minirocket peer). ``inner_splitter``
    replaces the protocol inside the training rows (fewer inner fits for a costly estimator).
    """
    train, test = list(setup.splitter.split_context(rows))[fold]
    Z = X if make_transformer is None else make_transformer().fit(X[train]).transform(X)
    y = rows.labels(setup.target)  # type: ignore[arg-type]
    proba = _fit_proba(make_estimator, Z, y, train, test, setup.classes)
    oof = np.full((train.size, setup.classes.size), np.nan)
    inner = inner_folds(inner_splitter or setup.splitter, select_rows(rows, train))
    for itrain, itest in inner:
        oof[itest] = _fit_proba(make_estimator, Z, y, train[itrain], train[itest], setup.classes)
    ok = np.isfinite(oof).all(axis=1)
    reliability = float(np.mean(setup.classes[oof[ok].argmax(axis=1)] == y[train][ok])) if ok.any() else np.nan
    return ContextPrediction(rows, test, proba, train, oof, reliability)


def _sequence_method(make: Callable[[FoldInput, Context], dict[str, Any]]) -> Callable[[FoldInput], FoldOutcome]:
    """A fold of an estimator on each stream context's sequences resampled to one length, ``weighted-product``.

    ``make(fold, context)`` gives :func:`estimator_context_fold`'s estimator arguments.
    """

    def run(fold: FoldInput) -> FoldOutcome:
        from sensorimotor.models.timeseries import to_fixed_length  # here: sktime and torch load only for these

        predictions, skipped = [], []
        for b, m in fold.contexts:
            rows, vecs = context_sequences(fold.setup.dataset, b, m, options=fold.setup.options.sequences)
            if not _has_fold(fold.setup, rows, fold.fold):
                skipped.append(f"{b}/{m}")
                continue
            X = to_fixed_length(vecs, fold.setup.options.peer_length)
            predictions.append(estimator_context_fold(rows, X, fold.setup, fold.fold, **make(fold, (b, m))))
        return fused_outcome(predictions, fold.setup, rule="weighted-product", details={"skipped": skipped})

    return run


def _minirocket_ridge(fold: FoldInput, context: Context) -> dict[str, Any]:
    from sensorimotor.models.timeseries import MiniRocketTransformer, RidgeSoftmaxClassifier

    kernels, seed = fold.setup.options.minirocket_kernels, derive_seed(fold.seed, *context)
    return {
        "make_estimator": RidgeSoftmaxClassifier,
        "make_transformer": lambda: MiniRocketTransformer(num_kernels=kernels, random_state=seed),
    }


def _cnn1d(fold: FoldInput, context: Context) -> dict[str, Any]:
    from sensorimotor.models.timeseries import CNN1DClassifier

    epochs, seed = fold.setup.options.cnn_epochs, derive_seed(fold.seed, *context)
    n_inner = fold.setup.options.cnn_inner_folds
    return {
        "make_estimator": lambda: CNN1DClassifier(epochs=epochs, random_state=seed),
        "inner_splitter": None if n_inner is None else ProtocolSplitter(fold.setup.target, n_inner),
    }


def context_panel(dataset: Dataset, behavior: str, modality: str) -> ContextData:
    """A stream context with its MiniRocket series as ``X`` (``context_features(features="minirocket")``), cached.

    The series use nothing fitted, so they are made once per context and shared by every fold;
    :func:`~sensorimotor.tasks.context_models.fold_features` fits the featurizer in each.
    """
    return _cached(
        dataset,
        ("panel", behavior, modality),
        lambda: context_features(dataset, behavior, modality, features="minirocket"),
    )


def minirocket_logreg_fold(fold: FoldInput) -> FoldOutcome:
    """``logreg`` (recognition's) on the stream featurizer's MiniRocket features, fused by ``weighted-product``.

    As ``recognition`` with ``features="minirocket"``: the featurizer
    (``models.stream_featurizer.MiniRocketFeaturizer``, which uses no labels) is fitted on each
    context's outer training rows (:func:`~sensorimotor.tasks.context_models.fold_features`) and
    transforms every row; ``run_context_fold`` then trains, chooses C and estimates the
    reliability on those features.
    """
    setup = fold.setup
    predictions, selected, skipped = [], {}, []
    for b, m in fold.contexts:
        panel = context_panel(setup.dataset, b, m)
        if not _has_fold(setup, panel, fold.fold):
            skipped.append(f"{b}/{m}")
            continue
        train = list(setup.splitter.split_context(panel))[fold.fold][0]
        seed = derive_seed(fold.seed, b, m)
        data, _ = fold_features(panel, rate=setup.dataset.modality_specs[m].rate, train_rows=train, seed=seed)
        params = classifier_params("logreg", setup.options)
        res = run_context_fold(
            data,
            target=setup.target,
            fold=fold.fold,
            classes=setup.classes,
            classifier="logreg",
            classifier_params=params,
            seed=seed,
            splitter=setup.splitter,
        )
        chosen = dict(getattr(res, "selected", None) or params)
        predictions.append(
            ContextPrediction(data, res.test_rows, res.proba, res.train_rows, res.oof_proba, res.reliability, chosen)
        )
        selected[f"{b}/{m}"] = chosen
    return fused_outcome(
        predictions, setup, rule="weighted-product", details={"selected": selected, "skipped": skipped}
    )


# -- k-NN over distance matrices (dtw-knn, sinapov2011) -------------------------------------------
def knn_context_fold(
    rows: ContextData, D: np.ndarray, setup: MethodSetup, fold: int
) -> tuple[ContextPrediction, np.ndarray]:
    """k-NN on one context's distance matrix in one outer fold; also each test row's nearest code.

    The reliability is the inner folds' k-NN accuracy inside the training rows (the
    protocol's folds of them: leave-one-trial-out for trial folds, as sinapov2011).
    """
    k = setup.options.k
    codes = _codes(rows, setup.target, setup.classes)
    train, test = list(setup.splitter.split_context(rows))[fold]
    test_nn = nearest_codes(D[np.ix_(test, train)], codes[train], k)
    oof = np.full((train.size, setup.classes.size), np.nan)
    inner_pred = np.full(train.size, -1, dtype=np.int64)
    for itrain, itest in inner_folds(setup.splitter, select_rows(rows, train)):
        nb = nearest_codes(D[np.ix_(train[itest], train[itrain])], codes[train[itrain]], k)
        oof[itest] = neighbour_shares(nb, setup.classes.size)
        inner_pred[itest] = vote(nb, setup.classes.size)
    ok = inner_pred >= 0
    reliability = float(np.mean(inner_pred[ok] == codes[train][ok])) if ok.any() else np.nan
    proba = neighbour_shares(test_nn, setup.classes.size)
    return ContextPrediction(rows, test, proba, train, oof, reliability), test_nn[:, 0]


def _distance_contexts(fold: FoldInput) -> Iterator[tuple[Context, ContextData, np.ndarray]]:
    """Each stream context with the fold, its rows (labels only: the streams' order) and its distance matrix."""
    for b, m in fold.contexts:

        def read(b: str = b, m: str = m) -> ContextData:
            return fold.setup.dataset.context(b, m, kind="labels")

        rows = _cached(fold.setup.dataset, ("labels", b, m), read)
        if _has_fold(fold.setup, rows, fold.fold):
            yield (b, m), rows, fold.prepared[m][f"{b}.distances"]


def dtw_knn_fold(fold: FoldInput) -> FoldOutcome:
    """k-NN over DTW distances per context (``tasks.peers``), fused by ``weighted-product``."""
    predictions = [knn_context_fold(rows, D, fold.setup, fold.fold)[0] for _, rows, D in _distance_contexts(fold)]
    return fused_outcome(predictions, fold.setup, rule="weighted-product", details={})


def dtw_cells(lengths: Sequence[int]) -> int:
    """Cells of all-pairs DTW over sequences of these lengths: the sum of ``L_i * L_j`` over pairs ``i < j``."""
    v = np.asarray(lengths, dtype=np.float64)
    return int((v.sum() ** 2 - np.sum(v**2)) // 2)


def prepare_dtw(setup: MethodSetup, modality: str, behaviors: Sequence[str], seed: int) -> dict[str, np.ndarray]:
    """DTW distances of every context of ``modality`` (tslearn, channel-standardised sequences).

    Raises
    ------
    MethodSkipped
        The contexts' all-pairs DTW exceeds ``dtw_max_cells`` (tslearn fills about 5e7 cells
        a second here: long streams, such as minutes of torques at 500 Hz, would take hours).
    """
    sequences = {
        b: context_sequences(setup.dataset, b, modality, options=setup.options.sequences)[1] for b in behaviors
    }
    cells = sum(dtw_cells([v.shape[0] for v in vecs]) for vecs in sequences.values())
    if cells > setup.options.dtw_max_cells:
        longest = max(v.shape[0] for vecs in sequences.values() for v in vecs)
        raise MethodSkipped(
            f"all-pairs DTW of the {modality} sequences (up to {longest:,} vectors long) is {cells:.2g} cells, "
            f"above dtw_max_cells={setup.options.dtw_max_cells:.2g} (hours at tslearn's speed)"
        )
    return {f"{b}.distances": dtw_distances(vecs) for b, vecs in sequences.items()}


def prepare_sinapov(setup: MethodSetup, modality: str, behaviors: Sequence[str], seed: int) -> dict[str, np.ndarray]:
    """sinapov2011's SOM of ``modality`` (trained on its vectors, labels unused) and every context's alignments."""
    som_options = dict(setup.options.som)
    by_b = {b: context_sequences(setup.dataset, b, modality, options=setup.options.sequences) for b in behaviors}
    som = SOMQuantizer(
        n_rows=int(som_options.get("som_rows", 6)),
        n_cols=int(som_options.get("som_cols", 6)),
        learning_rate=float(som_options.get("som_learning_rate", 0.7)),
        n_epochs=int(som_options.get("som_epochs", 5)),
        sample_fraction=float(som_options.get("som_sample_fraction", 0.2)),
        random_state=seed,
    )
    som.fit([v for _, vecs in by_b.values() for v in vecs])
    costs = som.node_distances()
    gap = default_gap(costs)
    tokens = tokenize(by_b, som, _object_classes(setup.dataset))  # its codes are not used here
    precision = str(som_options.get("precision", "auto"))
    return {
        f"{b}.distances": alignment_distances(ctx.tokens, costs=costs, gap=gap, precision=precision)
        for b, ctx in tokens.items()
    }


def _object_classes(dataset: Dataset) -> np.ndarray:
    return np.array(sorted(dataset.object_names), dtype=object)


def sinapov_fold(fold: FoldInput) -> FoldOutcome:
    """The paper's fusion: reliability-weighted sum of the 3-NN shares, ties to the weighted nearest neighbours."""
    setup = fold.setup
    parts = [knn_context_fold(rows, D, setup, fold.fold) for _, rows, D in _distance_contexts(fold)]
    predictions = [p for p, _ in parts]
    outcome = fused_outcome(predictions, setup, rule="weighted", details={})
    index = {item: i for i, item in enumerate(outcome.items)}
    n = len(index)
    scores = []
    for p, nearest in parts:
        at = np.array([index[i] for i in _items(p.rows, p.test_rows)], dtype=np.int64)
        proba = np.zeros((n, setup.classes.size))
        near = np.full(n, -1, dtype=np.int64)
        weight = np.zeros(n)
        present = np.zeros(n, dtype=bool)
        proba[at], near[at], present[at] = p.proba, nearest, True
        weight[at] = p.reliability if np.isfinite(p.reliability) else 1.0
        scores.append(ContextScores(proba, near, weight, present))
    predicted, _ = fuse_scores(scores)  # sinapov2011's own tie-break: the weighted nearest neighbours
    return dataclasses.replace(outcome, predicted=predicted.astype(np.int64))


# -- the registry ---------------------------------------------------------------------------------
#: A method's own check of a setup: why it cannot run there (one line), or None.
SetupCheck = Callable[[MethodSetup], str | None]
#: Shared work of a method on one modality: (setup, modality, its behaviours, seed) -> arrays.
Prepare = Callable[[MethodSetup, str, Sequence[str], int], dict[str, np.ndarray]]


@dataclass(frozen=True)
class BenchmarkMethod:
    """One method of the benchmark.

    Attributes
    ----------
    name : str
    summary : str
        One line for listings and the report.
    reads : {"features", "streams"}
        Every context as fixed-length features, or the contexts holding raw streams.
    run_fold : callable
        ``FoldInput -> FoldOutcome``: one outer fold over the contexts it reads.
    prepare : callable or None
        Work shared by the folds, once per modality (``prepared[modality]`` of the folds).
    extras : tuple of str
        Extras of :mod:`sensorimotor.optional` it needs.
    needs_module : tuple of (str, str) or None
        A module and the class in it that the method needs (a part of the package that may
        not be there yet).
    check : callable or None
        The method's own condition on a setup (enough rows per class, k within them).
    fusion : str
        How its contexts are fused (for the report).
    """

    name: str
    summary: str
    reads: str
    run_fold: Callable[[FoldInput], FoldOutcome]
    prepare: Prepare | None = None
    extras: tuple[str, ...] = ()
    needs_module: tuple[str, str] | None = None
    check: SetupCheck | None = None
    fusion: str = "weighted-product"

    def contexts(self, setup: MethodSetup) -> tuple[Context, ...]:
        """The contexts of ``setup`` this method reads."""
        if self.reads == "streams":
            return tuple(stream_contexts(setup.dataset, setup.contexts))
        return setup.contexts

    def unavailable(self) -> str | None:
        """Why this method cannot run in this installation (a missing extra or module), or None."""
        for extra in self.extras:
            try:
                require(extra)
            except MissingExtraError as exc:
                return str(exc)
        if self.needs_module is not None:
            module, name = self.needs_module
            try:
                found = importlib.import_module(module)
            except ImportError as exc:
                return f"not available: {module} cannot be imported ({exc})"
            if not hasattr(found, name):
                return f"not available: {module} has no {name}"
        return None

    def problem(self, setup: MethodSetup) -> str | None:
        """Why this method cannot run on ``setup`` (one line), or None."""
        missing = self.unavailable()
        if missing is not None:
            return missing
        if not self.contexts(setup):
            return (
                "reads raw streams, and no selected context holds streams (a dataset of feature vectors)"
                if self.reads == "streams"
                else "no context selected"
            )
        return self.check(setup) if self.check is not None else None


METHODS: Registry[BenchmarkMethod] = Registry("benchmark method", "method")


def register_method(method: BenchmarkMethod) -> BenchmarkMethod:
    """Add ``method`` to :data:`METHODS` (a name taken by another method is an error)."""
    return METHODS.add(method.name, method)


def _counts(setup: MethodSetup) -> TrainingCounts:
    return training_counts(setup.dataset, setup.contexts, setup.target, setup.splitter)


def _two_classes(setup: MethodSetup) -> str | None:
    counts = _counts(setup)
    if counts.classes < 2:
        return f"a training fold holds a single {setup.target}; a logistic regression or an SVM needs two"
    return None


def _svm_check(setup: MethodSetup) -> str | None:
    counts = _counts(setup)
    if counts.classes < 2:
        return _two_classes(setup)
    if counts.per_class < 2:
        return (
            f"its probability calibration needs 2 training rows of every {setup.target} in every training part "
            f"(inner folds included), and one has {counts.per_class}"
        )
    return None


def _knn_check(setup: MethodSetup) -> str | None:
    if HYPERPARAMETER_SELECTION:
        return None
    counts = _counts(setup)
    if setup.options.k > counts.rows:
        return f"k={setup.options.k} exceeds the {counts.rows} rows of the smallest training part"
    return None


for _method in (
    BenchmarkMethod(
        "logreg",
        "recognition's logistic regression per context (C chosen inside the training folds), weighted-product",
        "features",
        classifier_method("logreg"),
        check=_two_classes,
    ),
    BenchmarkMethod(
        "svm",
        "recognition's calibrated RBF SVM per context (C chosen inside the training folds), weighted-product",
        "features",
        classifier_method("svm"),
        check=_svm_check,
    ),
    BenchmarkMethod(
        "knn",
        "recognition's k-NN per context (k chosen inside the training folds), weighted-product",
        "features",
        classifier_method("knn"),
        check=_knn_check,
    ),
    BenchmarkMethod(
        "default",
        "logreg, C chosen inside the training folds, weighted-product, temperature fitted on out-of-fold scores",
        "features",
        default_fold,
        check=_two_classes,
    ),
    BenchmarkMethod(
        "minirocket-logreg",
        "logreg per context on the stream featurizer's MiniRocket features (fitted on the training rows)",
        "streams",
        minirocket_logreg_fold,
        extras=("peers",),
        needs_module=STREAM_FEATURIZER,
        check=_two_classes,
    ),
    BenchmarkMethod(
        "minirocket",
        "MiniRocket + ridge (models.timeseries) per context on the resampled sequences, weighted-product",
        "streams",
        _sequence_method(_minirocket_ridge),
        extras=("peers",),
    ),
    BenchmarkMethod(
        "cnn1d",
        "a 1-D CNN (models.timeseries, FCN-style) per context on the resampled sequences, weighted-product",
        "streams",
        _sequence_method(_cnn1d),
        extras=("torch",),
    ),
    BenchmarkMethod(
        "dtw-knn",
        "k-NN over DTW distances (tslearn) per context, weighted-product (up to dtw_max_cells)",
        "streams",
        dtw_knn_fold,
        prepare=prepare_dtw,
        extras=("peers",),
    ),
    BenchmarkMethod(
        "sinapov2011",
        "the paper: SOM tokens, Needleman-Wunsch 3-NN per context, reliability-weighted sum",
        "streams",
        sinapov_fold,
        prepare=prepare_sinapov,
        fusion="weighted",
    ),
):
    register_method(_method)


__all__ = [
    "HYPERPARAMETER_SELECTION",
    "METHODS",
    "BenchmarkMethod",
    "ContextPrediction",
    "FoldInput",
    "FoldOutcome",
    "MethodOptions",
    "MethodSetup",
    "MethodSkipped",
    "ProtocolSplitter",
    "TrainingCounts",
    "estimator_context_fold",
    "knn_context_fold",
    "register_method",
    "training_counts",
]
