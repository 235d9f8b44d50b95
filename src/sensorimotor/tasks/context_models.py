"""Object and category recognition from per-context models and their fusion.

One model per context (behaviour, modality) gives class probabilities for each test
interaction; the contexts applied to the same test item, an (object, trial) pair, are
fused. Reliability weights come from cross-validation inside the training rows only.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from sensorimotor.data.dataset import ContextData, Dataset
from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.evaluation.splits import ObjectFoldSplitter, TrialFoldSplitter
from sensorimotor.features.spectral import binned_log_spectrogram
from sensorimotor.features.temporal import temporal_bin_means
from sensorimotor.fusion.calibration import fit_stacked_weights
from sensorimotor.fusion.weighted import split_rule
from sensorimotor.models.classifiers import FALLBACK_PARAMS, candidate_params, make_classifier, tuned_params
from sensorimotor.models.stream_featurizer import MiniRocketFeaturizer, stream_panel
from sensorimotor.seeding import derive_seed


@dataclass(frozen=True)
class LiveSplitter:
    """Recorded rows train, rows performed live test (closed loop: ``active --scene``).

    A row is live when its trial is ``first_live_trial`` or later. With live rows, ``outer``
    None gives one fold (every recorded row trains, every live row tests), and object folds
    give a fold per set of held-out objects (the recorded rows of the others train, the live
    rows of those objects test). Without live rows (the training part itself, for the
    reliabilities and out-of-fold outputs) it splits as ``inner``.
    """

    first_live_trial: int
    inner: ObjectFoldSplitter | TrialFoldSplitter
    outer: ObjectFoldSplitter | None = None

    def split_context(self, data: ContextData) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        live = np.asarray(data.trials) >= self.first_live_trial
        if not live.any():
            yield from self.inner.split_context(data)
            return
        recorded = np.flatnonzero(~live)
        if self.outer is None:
            yield recorded, np.flatnonzero(live)
            return
        for train, test in self.outer.split_context(select_rows(data, recorded)):
            held = set(data.objects[recorded[test]].tolist())
            yield recorded[train], np.flatnonzero(live & np.isin(data.objects, list(held)))



#: Streams sampled at least this fast (Hz) are treated as audio.
AUDIO_RATE_THRESHOLD = 4000.0


def protocol_splitter(target: str) -> Splitter:
    """The papers' protocol: trial folds for objects, object folds within categories for categories."""
    if target == "object":
        return TrialFoldSplitter()
    if target == "category":
        return ObjectFoldSplitter()
    raise InvalidOptionError("target", target, ("object", "category"))


@dataclass(frozen=True)
class ProtocolSplitter:
    """The recognition protocol (:func:`protocol_splitter`), with at most ``max_folds`` folds.

    ``max_folds`` None is the protocol itself: one fold per trial (object recognition) or per
    object of a category (category recognition). With a number, trials (objects) are dealt
    into that many folds as the splitters do (``i % max_folds``), on the outer rows and again
    on every training part, where fewer trials (objects) than ``max_folds`` give one fold each.
    """

    target: str
    max_folds: int | None = None

    def _splitter(self, data: ContextData) -> TrialFoldSplitter | ObjectFoldSplitter:
        base = protocol_splitter(self.target)
        if self.max_folds is None:
            return base  # type: ignore[return-value]
        if self.target == "object":
            n = len(set(data.trials.tolist()))
            return TrialFoldSplitter(self.max_folds if n > self.max_folds else None)
        per_category: dict[object, set[object]] = {}
        for o, c in zip(data.objects.tolist(), data.categories.tolist(), strict=True):
            per_category.setdefault(c, set()).add(o)
        n = max((len(v) for v in per_category.values()), default=0)
        return ObjectFoldSplitter(self.max_folds if n > self.max_folds else None)

    def split_context(self, data: ContextData) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        yield from self._splitter(data).split_context(data)

    def fold_labels(self, data: ContextData) -> tuple[np.ndarray, int]:
        """Each row's fold, shape (n_rows,), and the number of folds: fold ``k`` tests on the rows labelled ``k``.

        Raises
        ------
        SensorimotorError
            As :meth:`split_context`: the protocol cannot split ``data``.
        """
        splitter = self._splitter(data)
        if isinstance(splitter, TrialFoldSplitter):
            return splitter.fold_labels(data.trials)
        return splitter.fold_labels(data.objects, data.categories)

    def group_key(self, data: ContextData) -> np.ndarray:
        """What the folds deal out, one per row: its trial (object recognition) or its object (category)."""
        return data.trials if self.target == "object" else data.objects

    def n_folds(self, data: ContextData) -> int:
        """Folds of ``data`` (0 when the protocol cannot split it)."""
        try:
            return self.fold_labels(data)[1]
        except SensorimotorError:
            return 0


Splitter = ObjectFoldSplitter | TrialFoldSplitter | LiveSplitter | ProtocolSplitter

#: How a context of streams becomes features (the ``features`` option); a context of feature
#: vectors keeps its own either way.
STREAM_FEATURES = {
    "binned": "binned log spectrogram (audio) or per-channel binned means (slower streams), fixed",
    "minirocket": "MiniRocket PPV features and channel means of the stream's series, fitted per outer fold "
    "on its training rows (models.stream_featurizer; the peers extra)",
}

#: The series MiniRocket convolves (models.stream_featurizer.stream_panel) and its featurizer's
#: settings: the featurizer's defaults, named once so the panel and the featurizer agree.
MINIROCKET_SERIES: Mapping[str, int] = {"length": 128, "n_bands": 16}
MINIROCKET_PARAMS: Mapping[str, int] = {"num_kernels": 2_016, "level_bins": 1}


def context_features(
    dataset: Dataset, behavior: str, modality: str, *, n_bins: int = 10, features: str = "binned"
) -> ContextData:
    """A context with a feature matrix: its own features, or fixed-length features of its streams.

    ``features="binned"``: streams at audio rates (>= 4 kHz) become a binned log spectrogram
    (``n_bins`` time x 10 frequency bins, like CY101's audio features); slower streams become
    the mean of each channel in ``n_bins`` time bins (like CY101's haptic features).
    ``features="minirocket"``: a context of streams gets, in place of features, its unfitted
    MiniRocket panel ``X`` of shape ``(n, n_channels', length)``
    (:func:`~sensorimotor.models.stream_featurizer.stream_panel`), which :func:`fold_features`
    turns into features in each fold; a context of feature vectors keeps its 2-D ``X``.
    """
    if features not in STREAM_FEATURES:
        raise InvalidOptionError("features", features, tuple(STREAM_FEATURES))
    spec = dataset.modality_specs[modality]
    if spec.has_features:
        return dataset.context(behavior, modality, kind="features")
    # One stream at a time, each read when it is featurised: the memory is one stream's, not the context's.
    data = dataset.context(behavior, modality, kind="labels")
    streams = dataset.streams(behavior, modality)
    if features == "minirocket":
        X = stream_panel(streams, spec.rate, **MINIROCKET_SERIES)
    else:
        X = np.stack([stream_features(s, spec.rate, n_bins=n_bins) for s in streams])
    return ContextData(data.behavior, data.modality, data.ids, data.objects, data.categories, data.trials, X=X)


def stream_row(samples: np.ndarray, rate: float | None, *, n_bins: int = 10, features: str = "binned") -> np.ndarray:
    """One stream as one row of :func:`context_features`'s ``X`` (a stream performed live, say).

    Returns
    -------
    ndarray of shape (n_features,) (``"binned"``) or (n_channels', length) (``"minirocket"``: its series)
    """
    if features == "minirocket":
        return stream_panel([np.asarray(samples)], rate, **MINIROCKET_SERIES)[0]
    if features != "binned":
        raise InvalidOptionError("features", features, tuple(STREAM_FEATURES))
    return stream_features(samples, rate, n_bins=n_bins)


def make_featurizer(rate: float | None, seed: int) -> MiniRocketFeaturizer:
    """The MiniRocket featurizer of a modality of this ``rate``, seeded from ``seed`` (a unit's or a model's)."""
    return MiniRocketFeaturizer(
        rate=rate, random_state=derive_seed(seed, "minirocket"), **MINIROCKET_SERIES, **MINIROCKET_PARAMS
    )


def fold_features(
    data: ContextData, *, rate: float | None, train_rows: np.ndarray, seed: int
) -> tuple[ContextData, MiniRocketFeaturizer | None]:
    """The context with one fold's features: a panel's featurizer fitted on ``train_rows`` only.

    A context of :func:`context_features` with ``features="minirocket"`` holds a panel (3-D
    ``X``): a :func:`make_featurizer` is fitted on the panel's ``train_rows`` (no labels, no
    other row), and transforms every row. Any other context (2-D ``X``) is returned as it is,
    with no featurizer. The models fitted inside the fold (its inner folds included) share
    these features: the transform is unsupervised, fitted on the outer training part.

    Parameters
    ----------
    data : ContextData
    rate : float or None
        The modality's sampling rate (audio at 4 kHz or more).
    train_rows : ndarray of int
        The fold's training rows (indices into ``data``'s rows).
    seed : int
        The unit's seed; the featurizer's is derived from it.

    Returns
    -------
    data : ContextData
        With ``X`` of shape (n, n_features).
    featurizer : MiniRocketFeaturizer or None
        The fitted featurizer (None: the context needed none).
    """
    if data.X is None or data.X.ndim != 3:
        return data, None
    rows = np.asarray(train_rows, dtype=np.int64)
    if rows.size == 0:
        raise SensorimotorError(f"context {data.behavior}/{data.modality}: no training row to fit MiniRocket on")
    featurizer = make_featurizer(rate, seed).fit_panel(data.X[rows])
    return replace(data, X=featurizer.transform_panel(data.X)), featurizer


def fold_rows(data: ContextData, splitter: Splitter, fold: int) -> tuple[np.ndarray, np.ndarray]:
    """The training and test rows of ``splitter``'s fold ``fold`` of the context."""
    folds = list(splitter.split_context(data))
    if not 0 <= fold < len(folds):
        raise SensorimotorError(f"fold {fold} does not exist: the protocol gives {len(folds)} folds")
    return folds[fold]


def stream_features(samples: np.ndarray, rate: float | None, *, n_bins: int = 10) -> np.ndarray:
    """One stream's fixed-length features, as :func:`context_features` computes them.

    Parameters
    ----------
    samples : ndarray of shape (n_samples, n_channels)
    rate : float or None
        Its sampling rate (Hz); at least :data:`AUDIO_RATE_THRESHOLD`: audio.
    n_bins : int
        Time bins.

    Returns
    -------
    ndarray of shape (n_features,)
        A binned log spectrogram (``n_bins`` x 10 frequency bins) for audio, else the mean
        of each channel in ``n_bins`` time bins.
    """
    if (rate or 0) >= AUDIO_RATE_THRESHOLD:
        return binned_log_spectrogram(samples, rate=float(rate or 0), n_time_bins=n_bins)
    return temporal_bin_means(samples, n_bins=n_bins)


def class_codes(data: ContextData, target: str) -> np.ndarray:
    """The context's ``target`` labels as integer codes, shape (n_rows,): a part's classes are then
    counted by :func:`fold_counts` in O(rows), not sorted as text."""
    labels = data.labels(target)  # type: ignore[arg-type]
    _, codes = np.unique(labels.astype(str), return_inverse=True)
    return codes


@dataclass(frozen=True)
class FoldCounts:
    """Rows of each class in the training part of every outer fold, and of every inner fold inside it.

    Attributes
    ----------
    outer : ndarray of shape (n_folds, n_classes)
        The training rows of each outer fold, per class code (:func:`class_codes`).
    inner : list of ndarray of shape (n_inner_folds, n_classes)
        Per outer fold: the training rows of each inner fold of its training part (as the
        splitter splits that part), per class; no rows where the part cannot be split.
    inner_tested : list of ndarray of shape (n_inner_folds,)
        Whether each inner fold tests on any row.
    """

    outer: np.ndarray
    inner: list[np.ndarray]
    inner_tested: list[np.ndarray]


def fold_counts(splitter: ProtocolSplitter, data: ContextData, codes: np.ndarray) -> FoldCounts:
    """The class counts of every outer and inner training part of ``data``, in O(outer folds x groups).

    What a walk over ``splitter``'s folds and, in each training part, its inner folds would
    count (:class:`TrainingStats`, ``benchmark``'s training counts), without making each inner
    fold's index arrays: with a fold per trial that walk grows as trials^2 x rows. The folds
    deal out groups (trials or objects, :meth:`ProtocolSplitter.group_key`), so each training
    part is split as one row per group, in the order the groups first appear, with each
    group's class counts.

    Raises
    ------
    SensorimotorError
        The protocol cannot split ``data`` (its outer folds).
    """
    n_classes = int(codes.max()) + 1 if codes.size else 0
    labels, n_folds = splitter.fold_labels(data)  # on every row: it checks what one row per group cannot
    _, first, inverse = np.unique(splitter.group_key(data), return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    groups = select_rows(data, first[order])  # one row per group, in first-appearance order
    group_of_row = rank[inverse.reshape(-1)]
    per_group = _counts_by_fold(group_of_row, codes, order.size, n_classes)
    key = (splitter, groups.trials.tobytes(), tuple(groups.objects.tolist()), tuple(groups.categories.tolist()),
           per_group.shape, per_group.tobytes())  # fmt: skip
    if key in _FOLD_COUNTS:
        _FOLD_COUNTS.move_to_end(key)
        return _FOLD_COUNTS[key]
    group_fold = labels[first[order]]
    per_fold = _sum_by_label(group_fold, per_group, n_folds)
    outer = per_fold.sum(axis=0) - per_fold
    inner: list[np.ndarray] = []
    tested: list[np.ndarray] = []
    for k in range(n_folds):
        train = np.flatnonzero(group_fold != k)
        try:
            inner_labels, n_inner = splitter.fold_labels(select_rows(groups, train))
        except SensorimotorError:
            inner.append(np.zeros((0, n_classes), dtype=np.int64))
            tested.append(np.zeros(0, dtype=bool))
            continue
        held = _sum_by_label(inner_labels, per_group[train], n_inner)
        inner.append(outer[k] - held)
        tested.append(held.sum(axis=1) > 0)
    _FOLD_COUNTS[key] = FoldCounts(outer, inner, tested)
    while len(_FOLD_COUNTS) > _FOLD_COUNTS_SIZE:
        _FOLD_COUNTS.popitem(last=False)
    return _FOLD_COUNTS[key]


#: :func:`fold_counts` of the group layouts seen last: a dataset's contexts usually share one
#: (every object's trials in every context), so they cost one count, not one each.
_FOLD_COUNTS: OrderedDict[tuple[Any, ...], FoldCounts] = OrderedDict()
_FOLD_COUNTS_SIZE = 8


def _counts_by_fold(labels: np.ndarray, codes: np.ndarray, n_folds: int, n_classes: int) -> np.ndarray:
    """Rows of each (fold, class), shape (n_folds, n_classes)."""
    flat = np.bincount(labels * n_classes + codes, minlength=n_folds * n_classes)
    return flat.reshape(n_folds, n_classes)


def _sum_by_label(labels: np.ndarray, counts: np.ndarray, n_labels: int) -> np.ndarray:
    """The rows of ``counts`` (n_rows, n_classes) summed by their ``labels``, shape (n_labels, n_classes)."""
    n_classes = counts.shape[1]
    index = (labels[:, None] * n_classes + np.arange(n_classes)).ravel()
    sums = np.bincount(index, weights=counts.ravel(), minlength=n_labels * n_classes)
    return np.rint(sums).astype(np.int64).reshape(n_labels, n_classes)


@dataclass(frozen=True)
class PartCounts:
    """Training parts summarised from their class counts (rows of :class:`FoldCounts`'s arrays).

    Attributes
    ----------
    rows, classes, per_class : ndarray of int64, shape (n_parts,)
        Each part's rows, classes present, and rows of its rarest present class (0: none present).
    """

    rows: np.ndarray
    classes: np.ndarray
    per_class: np.ndarray

    @classmethod
    def of(cls, counts: np.ndarray) -> PartCounts:
        """Of ``counts``, shape (n_parts, n_classes)."""
        present = counts > 0
        rarest = np.where(present, counts, np.iinfo(np.int64).max).min(axis=1, initial=np.iinfo(np.int64).max)
        return cls(counts.sum(axis=1), present.sum(axis=1), np.where(present.any(axis=1), rarest, 0))


def select_rows(data: ContextData, rows: np.ndarray) -> ContextData:
    """The context restricted to ``rows`` (indices into its rows), features included."""
    return ContextData(
        data.behavior,
        data.modality,
        data.ids[rows],
        data.objects[rows],
        data.categories[rows],
        data.trials[rows],
        X=None if data.X is None else data.X[rows],
    )


def _aligned_proba(model: object, X: np.ndarray, classes: np.ndarray) -> np.ndarray:
    """``predict_proba`` with columns in ``classes`` order (zeros for classes the model never saw)."""
    p = model.predict_proba(X)  # type: ignore[attr-defined]
    out = np.zeros((X.shape[0], classes.shape[0]))
    index = {c: i for i, c in enumerate(classes.tolist())}
    for j, c in enumerate(model.classes_.tolist()):  # type: ignore[attr-defined]
        out[:, index[c]] = p[:, j]
    return out


@dataclass(frozen=True)
class ContextFold:
    """One context's predictions in one outer fold."""

    test_rows: np.ndarray  # indices into the context's rows
    proba: np.ndarray  # (n_test, n_classes)
    train_rows: np.ndarray  # the training rows whose out-of-fold outputs oof_proba holds (all unless kept)
    oof_proba: np.ndarray  # (n_train_rows, n_classes), NaN when no inner CV was possible
    reliability: float  # inner-CV accuracy (NaN when no inner CV was possible)
    selected: Mapping[str, Any] = field(default_factory=dict)  # the "auto" hyperparameters' chosen values


def run_context_fold(
    data: ContextData,
    *,
    target: str,
    fold: int,
    classes: np.ndarray,
    classifier: str,
    classifier_params: Mapping[str, Any],
    seed: int,
    splitter: Splitter | None = None,
    keep: np.ndarray | None = None,
) -> ContextFold:
    """Train on every fold but ``fold`` of the protocol, predict it, and estimate reliability.

    The reliability is the accuracy of out-of-fold predictions of the same protocol run
    inside the training rows (for category recognition: object folds of the training
    objects), so no test row influences it. ``splitter`` replaces the protocol's own
    (:func:`protocol_splitter`), outside and inside, for example with a fixed number of folds.
    ``keep`` (boolean, one per row of ``data``) bounds which training rows' out-of-fold
    probabilities are returned (``train_rows`` are then those rows); the reliability and any
    selection still use every training row. None: every training row's.
    """
    if data.X is None:
        raise SensorimotorError(f"context {data.behavior}/{data.modality} has no feature matrix")
    if data.X.ndim != 2:
        raise SensorimotorError(
            f"context {data.behavior}/{data.modality} holds a MiniRocket panel: make its features first (fold_features)"
        )
    splitter = splitter or protocol_splitter(target)
    train, test = fold_rows(data, splitter, fold)
    kept = None if keep is None else np.asarray(keep, dtype=bool)[train]
    fitted = fit_context(
        select_rows(data, train),
        target=target,
        classes=classes,
        classifier=classifier,
        classifier_params=classifier_params,
        seed=seed,
        splitter=splitter,
        keep=kept,
    )
    proba = _aligned_proba(fitted.model, data.X[test], classes)
    train_rows = train if kept is None else train[kept]
    return ContextFold(test, proba, train_rows, fitted.oof_proba, fitted.reliability, fitted.selected)


@dataclass(frozen=True)
class FittedContext:
    """One context's classifier fitted on its training rows, with their out-of-fold outputs."""

    model: Any  # the fitted pipeline (models.classifiers.make_classifier)
    oof_proba: np.ndarray  # (n_kept_rows, n_classes), NaN when no inner CV was possible
    reliability: float  # accuracy of those outputs (NaN when no inner CV was possible)
    selected: Mapping[str, Any] = field(default_factory=dict)  # the "auto" hyperparameters' chosen values


def fit_context(
    data: ContextData,
    *,
    target: str,
    classes: np.ndarray,
    classifier: str,
    classifier_params: Mapping[str, Any],
    seed: int,
    splitter: Splitter,
    keep: np.ndarray | None = None,
) -> FittedContext:
    """Fit ``classifier`` on every row of ``data``, and estimate its reliability by ``splitter``'s folds in them.

    The out-of-fold outputs are each row's probabilities from a model that did not see it
    (nor, for object folds, its object); their accuracy is the context's reliability. A
    hyperparameter given as ``"auto"`` (``{"C": "auto"}``) is chosen by the same folds: each
    value of its grid (:data:`~sensorimotor.models.classifiers.SELECTION_GRIDS`) gives
    out-of-fold outputs, the most accurate wins (ties: the lower log-loss, then the first),
    and its outputs are the reliability's, so selection costs no split of its own. Without
    two inner folds an ``"auto"`` takes its fallback value
    (:data:`~sensorimotor.models.classifiers.FALLBACK_PARAMS`).

    ``keep`` (boolean, one per row) names the rows whose out-of-fold probabilities are
    returned (None: all): each candidate's are kept for those rows only, so the memory is
    candidates x kept rows x classes, not x every row; accuracy, log-loss and reliability
    are every row's.
    """
    assert data.X is not None
    y = data.labels(target)  # type: ignore[arg-type]
    tuned = tuned_params(classifier, classifier_params)
    try:
        # A fixed number of folds may leave some empty inside the smaller training part.
        inner_folds = [(a, b) for a, b in splitter.split_context(data) if a.size and b.size]
    except SensorimotorError:
        inner_folds = []
    kept = np.ones(data.X.shape[0], dtype=bool) if keep is None else np.asarray(keep, dtype=bool)
    oof = np.full((int(kept.sum()), classes.shape[0]), np.nan)
    reliability = float("nan")
    chosen: dict[str, Any] = dict(classifier_params) | {k: FALLBACK_PARAMS[classifier][k] for k in tuned}
    if len(inner_folds) >= 2:
        fewest = min(int(a.size) for a, _ in inner_folds)
        candidates = candidate_params(classifier, classifier_params, n_rows=fewest)
        code = {c: i for i, c in enumerate(classes.tolist())}
        truth = np.array([code[v] for v in y.tolist()], dtype=np.int64)
        outputs = _inner_outputs(data.X, y, truth, inner_folds, classes, classifier, candidates, seed, kept)
        best = _most_accurate(outputs, truth)
        chosen, oof = candidates[best], outputs[best].kept
        reliability = float(np.mean(outputs[best].predicted == truth))
    model = make_classifier(classifier, random_state=seed, **chosen)
    model.fit(data.X, y)
    return FittedContext(model, oof, reliability, {k: chosen[k] for k in tuned})


@dataclass(frozen=True)
class _InnerOutputs:
    """One candidate setting's out-of-fold outputs: what selection and reliability read, and the rows kept."""

    predicted: np.ndarray  # (n_rows,) the arg-max class code (0 where no inner fold predicted the row)
    truth_proba: np.ndarray  # (n_rows,) the true class's probability (NaN where none predicted it)
    kept: np.ndarray  # (n_kept, n_classes) the kept rows' probabilities (NaN where none predicted them)


def _inner_outputs(
    X: np.ndarray,
    y: np.ndarray,
    truth: np.ndarray,
    folds: Sequence[tuple[np.ndarray, np.ndarray]],
    classes: np.ndarray,
    classifier: str,
    candidates: Sequence[Mapping[str, Any]],
    seed: int,
    kept: np.ndarray,
) -> list[_InnerOutputs]:
    """Each candidate setting's out-of-fold outputs over ``folds``: each row's answer, the ``kept`` rows' probabilities.

    ``truth`` holds each row's class code (its index in ``classes``). The logistic
    regression's settings differ only in C and come in increasing C: each inner fold walks
    that regularisation path warm-started from the previous solution (lbfgs), which costs
    about one cold fit instead of one per C. One setting is fitted cold, as always.
    """
    n_rows = X.shape[0]
    position = np.cumsum(kept) - 1  # each kept row's place among the kept rows
    out = [
        _InnerOutputs(
            np.zeros(n_rows, dtype=np.int64),
            np.full(n_rows, np.nan),
            np.full((int(kept.sum()), classes.shape[0]), np.nan),
        )
        for _ in candidates
    ]
    path = classifier == "logreg" and len(candidates) > 1
    for itrain, itest in folds:
        model = None
        local = kept[itest]
        for j, params in enumerate(candidates):
            if model is None or not path:
                model = make_classifier(classifier, random_state=seed, **params)
                if path:
                    model[-1].set_params(warm_start=True)
            else:
                model[-1].set_params(C=params["C"])
            model.fit(X[itrain], y[itrain])
            proba = _aligned_proba(model, X[itest], classes)
            out[j].predicted[itest] = proba.argmax(axis=1)
            out[j].truth_proba[itest] = proba[np.arange(itest.shape[0]), truth[itest]]
            out[j].kept[position[itest[local]]] = proba[local]
    return out


def _most_accurate(outputs: Sequence[_InnerOutputs], truth: np.ndarray) -> int:
    """The index of the most accurate out-of-fold outputs (ties: the lowest log-loss, then the first)."""
    if len(outputs) == 1:
        return 0
    scores = []
    for o in outputs:
        acc = float(np.mean(o.predicted == truth))
        nll = float(-np.mean(np.log(np.clip(o.truth_proba, 1e-12, 1.0))))
        scores.append((-acc, nll))
    return min(range(len(outputs)), key=lambda j: (scores[j], j))


def fuse_items(
    per_context: Sequence[tuple[Sequence[tuple[str, int]], np.ndarray, float]],
    *,
    rule: str,
    classes: np.ndarray,
) -> tuple[list[tuple[str, int]], np.ndarray]:
    """Fuse the predictions of several contexts for the test items they share or not.

    Parameters
    ----------
    per_context : sequence of (item keys, probabilities, reliability)
        For each context: the (object, trial) key of each test row, its
        ``(n_rows, n_classes)`` probabilities, and its reliability weight (NaN: unknown,
        taken as 1).
    rule : str
        A :data:`~sensorimotor.fusion.weighted.FUSION_RULES` name.
    classes : ndarray of shape (n_classes,)

    Returns
    -------
    items : list of (object, trial)
        Every item any context predicted, in first-appearance order.
    fused : ndarray of shape (n_items, n_classes)
        Fused probabilities; an item uses the contexts that saw it.
    """
    index: dict[tuple[str, int], int] = {}
    for keys, _, _ in per_context:
        for key in keys:
            index.setdefault(key, len(index))
    weighted, base = split_rule(rule)
    score = np.zeros((len(index), classes.shape[0]))
    for keys, proba, weight in per_context:
        w = float(weight) if weighted and np.isfinite(weight) else 1.0
        rows = np.array([index[k] for k in keys], dtype=np.int64)
        contribution = proba if base == "sum" else np.log(np.clip(proba, 1e-6, 1.0))
        if len(set(keys)) == len(keys):  # an item once (as always): the same sums as add.at, many times faster
            score[rows] += w * contribution
        else:
            np.add.at(score, rows, w * contribution)
    if base == "sum":
        norm = score.sum(axis=1, keepdims=True)
        fused = score / np.where(norm > 0, norm, 1.0)
    else:
        score -= score.max(axis=1, keepdims=True)
        fused = np.exp(score)
        fused /= fused.sum(axis=1, keepdims=True)
    return list(index), fused


def stacked_weights(
    parts: Sequence[tuple[Sequence[tuple[str, int]], np.ndarray, float]],
    truth: Mapping[tuple[str, int], int],
    *,
    n_classes: int,
    temperature: float = 1.0,
) -> np.ndarray:
    """The ``stacked`` fusion's weight of each context, learnt on its out-of-fold training outputs.

    The weighted product ``softmax(sum_c w_c log p_c)`` whose non-negative weights best
    predict the training items (:func:`~sensorimotor.fusion.calibration.fit_stacked_weights`),
    shrunk towards the reliability weights (NaN: 1) divided by ``temperature`` (the
    calibrated weighted product). Fuse test items with these weights by :func:`fuse_items`'s
    ``weighted-product`` rule.

    Parameters
    ----------
    parts : sequence of (item keys, probabilities, reliability)
        Each context's out-of-fold outputs of the training items (as :func:`fuse_items`).
    truth : mapping of (object, trial) to int
        The class code of every item of ``parts``.
    n_classes : int
    temperature : float
        The weighted product's calibration temperature on the same items.

    Returns
    -------
    ndarray of shape (n_contexts,)
    """
    if not parts:
        return np.zeros(0)
    index: dict[tuple[str, int], int] = {}
    for keys, _, _ in parts:
        for key in keys:
            index.setdefault(key, len(index))
    L = np.zeros((len(parts), len(index), n_classes))
    for c, (keys, proba, _) in enumerate(parts):
        L[c, [index[key] for key in keys]] = np.log(np.clip(proba, 1e-6, 1.0))
    codes = np.array([truth[item] for item in index], dtype=np.int64)
    start = np.array([w if np.isfinite(w) else 1.0 for _, _, w in parts]) / temperature
    return fit_stacked_weights(L, codes, start=start)


def accuracy(truth: Iterable[object], predicted: Iterable[object]) -> float:
    t = np.asarray(list(truth), dtype=object)
    p = np.asarray(list(predicted), dtype=object)
    return float(np.mean(t == p)) if t.size else float("nan")
