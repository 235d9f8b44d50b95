"""Object and category recognition from per-context models and their fusion.

One model per context (behaviour, modality) gives class probabilities for each test
interaction; the contexts applied to the same test item, an (object, trial) pair, are
fused. Reliability weights come from cross-validation inside the training rows only.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sensorimotor.data.dataset import ContextData, Dataset
from sensorimotor.data.splits import ObjectFoldSplitter, TrialFoldSplitter
from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.features.spectral import binned_log_spectrogram
from sensorimotor.features.temporal import temporal_bin_means
from sensorimotor.fusion.weighted import split_rule
from sensorimotor.models.classifiers import make_classifier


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


Splitter = ObjectFoldSplitter | TrialFoldSplitter | LiveSplitter

#: Streams sampled at least this fast (Hz) are treated as audio.
AUDIO_RATE_THRESHOLD = 4000.0


def protocol_splitter(target: str) -> Splitter:
    """The papers' protocol: trial folds for objects, object folds within categories for categories."""
    if target == "object":
        return TrialFoldSplitter()
    if target == "category":
        return ObjectFoldSplitter()
    raise InvalidOptionError("target", target, ("object", "category"))


def context_features(dataset: Dataset, behavior: str, modality: str, *, n_bins: int = 10) -> ContextData:
    """A context with a feature matrix: its own features, or fixed-length features of its streams.

    Streams at audio rates (>= 4 kHz) become a binned log spectrogram (``n_bins`` time x
    10 frequency bins, like CY101's audio features); slower streams become the mean of
    each channel in ``n_bins`` time bins (like CY101's haptic features).
    """
    spec = dataset.modality_specs[modality]
    if spec.has_features:
        return dataset.context(behavior, modality, kind="features")
    data = dataset.context(behavior, modality, kind="streams")
    X = np.stack([stream_features(s, spec.rate, n_bins=n_bins) for s in data.streams or []])
    return ContextData(data.behavior, data.modality, data.ids, data.objects, data.categories, data.trials, X=X)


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
    train_rows: np.ndarray
    oof_proba: np.ndarray  # (n_train, n_classes), NaN when no inner CV was possible
    reliability: float  # inner-CV accuracy (NaN when no inner CV was possible)


def run_context_fold(
    data: ContextData,
    *,
    target: str,
    fold: int,
    classes: np.ndarray,
    classifier: str,
    classifier_params: Mapping[str, float | int],
    seed: int,
    splitter: Splitter | None = None,
) -> ContextFold:
    """Train on every fold but ``fold`` of the protocol, predict it, and estimate reliability.

    The reliability is the accuracy of out-of-fold predictions of the same protocol run
    inside the training rows (for category recognition: object folds of the training
    objects), so no test row influences it. ``splitter`` replaces the protocol's own
    (:func:`protocol_splitter`), outside and inside, for example with a fixed number of folds.
    """
    if data.X is None:
        raise SensorimotorError(f"context {data.behavior}/{data.modality} has no feature matrix")
    splitter = splitter or protocol_splitter(target)
    folds = list(splitter.split_context(data))
    if not 0 <= fold < len(folds):
        raise SensorimotorError(f"fold {fold} does not exist: the protocol gives {len(folds)} folds")
    train, test = folds[fold]
    fitted = fit_context(
        select_rows(data, train),
        target=target,
        classes=classes,
        classifier=classifier,
        classifier_params=classifier_params,
        seed=seed,
        splitter=splitter,
    )
    proba = _aligned_proba(fitted.model, data.X[test], classes)
    return ContextFold(test, proba, train, fitted.oof_proba, fitted.reliability)


@dataclass(frozen=True)
class FittedContext:
    """One context's classifier fitted on its training rows, with their out-of-fold outputs."""

    model: Any  # the fitted pipeline (models.classifiers.make_classifier)
    oof_proba: np.ndarray  # (n_rows, n_classes), NaN when no inner CV was possible
    reliability: float  # accuracy of those outputs (NaN when no inner CV was possible)


def fit_context(
    data: ContextData,
    *,
    target: str,
    classes: np.ndarray,
    classifier: str,
    classifier_params: Mapping[str, float | int],
    seed: int,
    splitter: Splitter,
) -> FittedContext:
    """Fit ``classifier`` on every row of ``data``, and estimate its reliability by ``splitter``'s folds in them.

    The out-of-fold outputs are each row's probabilities from a model that did not see it
    (nor, for object folds, its object); their accuracy is the context's reliability.
    """
    assert data.X is not None
    y = data.labels(target)  # type: ignore[arg-type]
    model = make_classifier(classifier, random_state=seed, **classifier_params)  # type: ignore[arg-type]
    model.fit(data.X, y)
    oof = np.full((data.X.shape[0], classes.shape[0]), np.nan)
    reliability = float("nan")
    try:
        # A fixed number of folds may leave some empty inside the smaller training part.
        inner_folds = [(a, b) for a, b in splitter.split_context(data) if a.size and b.size]
    except SensorimotorError:
        inner_folds = []
    if len(inner_folds) >= 2:
        for itrain, itest in inner_folds:
            m = make_classifier(classifier, random_state=seed, **classifier_params)  # type: ignore[arg-type]
            m.fit(data.X[itrain], y[itrain])
            oof[itest] = _aligned_proba(m, data.X[itest], classes)
        reliability = float(np.mean(classes[oof.argmax(axis=1)] == y))
    return FittedContext(model, oof, reliability)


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
        np.add.at(score, rows, w * contribution)
    if base == "sum":
        norm = score.sum(axis=1, keepdims=True)
        fused = score / np.where(norm > 0, norm, 1.0)
    else:
        score -= score.max(axis=1, keepdims=True)
        fused = np.exp(score)
        fused /= fused.sum(axis=1, keepdims=True)
    return list(index), fused


def accuracy(truth: Iterable[object], predicted: Iterable[object]) -> float:
    t = np.asarray(list(truth), dtype=object)
    p = np.asarray(list(predicted), dtype=object)
    return float(np.mean(t == p)) if t.size else float("nan")
