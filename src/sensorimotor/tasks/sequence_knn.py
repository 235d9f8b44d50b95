"""Interactive object recognition (sinapov2011): streams -> SOM tokens -> alignment k-NN -> fusion.

Each interaction's stream becomes a sequence of vectors (torques: spike filter and moving
average; sound: log-normalised DFT columns), one self-organising map per modality turns
the vectors into tokens, and a k-NN over Needleman-Wunsch distances gives object
probabilities per (behaviour, modality) context. Everything the cross-validation
protocols need follows from one distance matrix per context: the k nearest training
neighbours of each test row, and of each training row inside the training folds (the
reliability weights), optionally restricted to a subset of the objects (Figs. 9-10).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from sensorimotor.data.dataset import ContextData, Dataset
from sensorimotor.errors import SensorimotorError
from sensorimotor.evaluation.splits import TrialFoldSplitter
from sensorimotor.features.filters import moving_average, remove_spikes
from sensorimotor.features.som import SOMQuantizer
from sensorimotor.features.spectrogram import compute_spectrogram
from sensorimotor.models.alignment_knn import nearest_codes, neighbour_shares, vote
from sensorimotor.tasks.context_models import AUDIO_RATE_THRESHOLD


@dataclass(frozen=True)
class SequenceOptions:
    """How a stream becomes a sequence of vectors (../shared/specs/methods.md §1 defaults)."""

    # Spike filter window (samples) and threshold (standard deviations from the window median).
    spike_width: int = 10
    spike_std: float = 3.0
    # Moving-average width (samples) after the spike filter; 1 disables it.
    smooth_width: int = 10
    # Spectrogram of sound: frequency bins, window and hop in seconds.
    n_bins: int = 33
    window_s: float = 0.0266
    hop_s: float = 0.010


def stream_vectors(
    stream: np.ndarray, *, rate: float | None, options: SequenceOptions = SequenceOptions()
) -> np.ndarray:
    """The vector sequence of one stream: spectrogram columns of sound, filtered samples otherwise.

    Parameters
    ----------
    stream : ndarray of shape (n_samples, n_channels) or (n_samples,)
    rate : float or None
        Sample rate in Hz; at or above :data:`AUDIO_RATE_THRESHOLD` the stream is sound.
    options : SequenceOptions

    Returns
    -------
    ndarray of shape (n_vectors, n_features), float64
    """
    x = np.asarray(stream)
    if rate is not None and rate >= AUDIO_RATE_THRESHOLD:
        return compute_spectrogram(
            x, rate=float(rate), n_bins=options.n_bins, window_s=options.window_s, hop_s=options.hop_s
        )
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if options.spike_width > 1 and x.shape[0] > 1:
        x = remove_spikes(x, width=options.spike_width, n_std=options.spike_std)
    if options.smooth_width > 1 and x.shape[0] > 1:
        x = moving_average(x, width=options.smooth_width)
    return x


@dataclass(frozen=True)
class TokenContext:
    """One context's interactions as token sequences.

    Attributes
    ----------
    behavior, modality : str
    objects : ndarray of shape (n,)
        Object name of each row.
    codes : ndarray of int64, shape (n,)
        Object index of each row in the class list it was built with.
    trials : ndarray of shape (n,)
    tokens : list of ndarray of int
        One token sequence per row.
    """

    behavior: str
    modality: str
    objects: np.ndarray
    codes: np.ndarray
    trials: np.ndarray
    tokens: list[np.ndarray]


def modality_vectors(
    dataset: Dataset, modality: str, behaviors: Sequence[str], *, options: SequenceOptions = SequenceOptions()
) -> dict[str, tuple[ContextData, list[np.ndarray]]]:
    """Vector sequences of every interaction of ``modality`` under each behaviour that has it."""
    spec = dataset.modality_specs[modality]
    out: dict[str, tuple[ContextData, list[np.ndarray]]] = {}
    contexts = set(dataset.contexts())
    for b in behaviors:
        if (b, modality) not in contexts:
            continue
        data = dataset.context(b, modality, kind="streams")
        if data.streams is None:
            raise SensorimotorError(f"context {b}/{modality} has no streams: sinapov2011 needs raw streams")
        vecs = [stream_vectors(s, rate=spec.rate, options=options) for s in data.streams]
        out[b] = (ContextData(data.behavior, data.modality, data.ids, data.objects, data.categories, data.trials), vecs)
    return out


def tokenize(
    by_behavior: Mapping[str, tuple[ContextData, list[np.ndarray]]],
    som: SOMQuantizer,
    classes: np.ndarray,
) -> dict[str, TokenContext]:
    """Map every vector sequence to its SOM tokens; object codes index ``classes``."""
    index = {c: i for i, c in enumerate(classes.tolist())}
    out = {}
    for b, (data, vecs) in by_behavior.items():
        codes = np.array([index[o] for o in data.objects.tolist()], dtype=np.int64)
        tokens = [np.asarray(t, dtype=np.int64) for t in som.transform(vecs)]
        out[b] = TokenContext(b, data.modality, data.objects, codes, data.trials, tokens)
    return out


@dataclass(frozen=True)
class FoldNeighbours:
    """Neighbour labels for a trial-fold protocol, from one distance matrix.

    Attributes
    ----------
    folds : ndarray of int64, shape (n,)
        Outer fold of each row (the fold in which it is a test row).
    test : ndarray of int64, shape (n, k)
        Object codes of each row's k nearest training rows of its outer fold.
    inner : ndarray of int64, shape (n_folds, n, k)
        For outer fold f, each training row's k nearest rows among the training rows of
        *other trials* (leave-one-trial-out inside the training folds); -1 for test rows.
    """

    folds: np.ndarray
    test: np.ndarray
    inner: np.ndarray

    @property
    def n_folds(self) -> int:
        return int(self.inner.shape[0])


def fold_neighbours(
    distances: np.ndarray,
    codes: np.ndarray,
    trials: np.ndarray,
    *,
    n_folds: int | None,
    k: int,
    rows: np.ndarray | None = None,
) -> FoldNeighbours:
    """k-NN labels for a trial-fold cross-validation and its inner leave-one-trial-out.

    Parameters
    ----------
    distances : ndarray of shape (n, n)
        Symmetric alignment distances between all rows of a context.
    codes : ndarray of int, shape (n,)
        Object code of each row.
    trials : ndarray of shape (n,)
    n_folds : int or None
        Folds of :class:`~sensorimotor.evaluation.splits.TrialFoldSplitter` (None: one per trial).
    k : int
    rows : ndarray of bool, shape (n,), optional
        Only these rows take part (as test rows and as neighbours), e.g. the rows of a
        subset of the objects; others get -1.
    """
    n = distances.shape[0]
    use = np.ones(n, dtype=bool) if rows is None else np.asarray(rows, dtype=bool)
    splitter = TrialFoldSplitter(n_folds)
    folds = np.full(n, -1, dtype=np.int64)
    split = list(splitter.split(np.arange(n), trials=trials))
    for f, (_, test) in enumerate(split):
        folds[test] = f
    test_nn = np.full((n, k), -1, dtype=np.int64)
    inner = np.full((len(split), n, k), -1, dtype=np.int64)
    same_trial = trials[:, None] == trials[None, :]
    for f in range(len(split)):
        train = np.flatnonzero(use & (folds != f))
        test = np.flatnonzero(use & (folds == f))
        if train.size == 0:
            continue
        if test.size:
            test_nn[test] = nearest_codes(distances[np.ix_(test, train)], codes[train], k)
        inner[f, train] = nearest_codes(
            distances[np.ix_(train, train)], codes[train], k, mask=~same_trial[np.ix_(train, train)]
        )
    return FoldNeighbours(folds, test_nn, inner)


def reliabilities(neighbours: FoldNeighbours, codes: np.ndarray, n_classes: int) -> np.ndarray:
    """Inner-CV accuracy of each outer fold's training rows: the fusion weights, shape (n_folds,)."""
    out = np.full(neighbours.n_folds, np.nan)
    for f in range(neighbours.n_folds):
        nb = neighbours.inner[f]
        rows = np.flatnonzero(nb[:, 0] >= 0)
        if rows.size:
            out[f] = float(np.mean(vote(nb[rows], n_classes) == codes[rows]))
    return out


@dataclass(frozen=True)
class ContextScores:
    """One context's per-item probabilities and weights for a protocol.

    Attributes
    ----------
    proba : ndarray of shape (n_items, n_classes)
        Neighbour shares of the item's test row (zeros where the context lacks the item).
    nearest : ndarray of int64, shape (n_items,)
        Code of the nearest neighbour (-1 where absent): the tie-breaker.
    weight : ndarray of shape (n_items,)
        Reliability of the item's outer fold (0 where absent).
    present : ndarray of bool, shape (n_items,)
    """

    proba: np.ndarray
    nearest: np.ndarray
    weight: np.ndarray
    present: np.ndarray


def context_scores(
    item_index: Mapping[tuple[int, object], int],
    codes: np.ndarray,
    trials: np.ndarray,
    test_nn: np.ndarray,
    fold_of_row: np.ndarray,
    fold_weights: np.ndarray,
    n_classes: int,
) -> ContextScores:
    """Scatter a context's test-row predictions onto the shared (object code, trial) items."""
    n_items = len(item_index)
    proba = np.zeros((n_items, n_classes))
    nearest = np.full(n_items, -1, dtype=np.int64)
    weight = np.zeros(n_items)
    present = np.zeros(n_items, dtype=bool)
    ok = test_nn[:, 0] >= 0
    rows = np.flatnonzero(ok)
    items = np.array([item_index[(int(codes[r]), trials[r].item())] for r in rows], dtype=np.int64)
    if rows.size:
        proba[items] = neighbour_shares(test_nn[rows], n_classes)
        nearest[items] = test_nn[rows, 0]
        w = fold_weights[fold_of_row[rows]]
        weight[items] = np.where(np.isfinite(w), w, 1.0)
        present[items] = True
    return ContextScores(proba, nearest, weight, present)


def tie_broken_score(part: ContextScores) -> np.ndarray:
    """One context's weighted probabilities plus a negligible weighted nearest-neighbour vote.

    Summing these over contexts and taking the argmax decides like :func:`fuse_scores`
    wherever the fused scores are not exactly tied.

    Returns
    -------
    ndarray of shape (n_items, n_classes)
    """
    tie = np.zeros_like(part.proba)
    ok = part.nearest >= 0
    tie[np.flatnonzero(ok), part.nearest[ok]] = 1e-9
    return part.weight[:, None] * part.proba + tie * part.weight[:, None]


def fuse_scores(parts: Sequence[ContextScores], *, weighted: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The paper's rule: sum of reliability-weighted probabilities over the contexts of an item.

    Returns
    -------
    predicted : ndarray of int64, shape (n_items,)
        Class with the largest fused score; ties go to the class with the largest
        weighted nearest-neighbour vote (so one context alone predicts like its k-NN).
    present : ndarray of bool, shape (n_items,)
        Items some context saw.
    """
    if not parts:
        raise SensorimotorError("nothing to fuse")
    score = np.zeros_like(parts[0].proba)
    tie = np.zeros_like(parts[0].proba)
    present = np.zeros(parts[0].present.shape, dtype=bool)
    idx = np.arange(score.shape[0])
    for p in parts:
        w = p.weight if weighted else p.present.astype(np.float64)
        score += w[:, None] * p.proba
        ok = p.nearest >= 0
        np.add.at(tie, (idx[ok], p.nearest[ok]), np.maximum(w[ok], 1e-12))
        present |= p.present
    # Scores are sums of multiples of w/k; a tie-break far below their resolution.
    scale = 1e-9 / max(float(tie.max()), 1e-12)
    return np.argmax(score + scale * tie, axis=1), present


def object_subsets(n_objects: int, sizes: Sequence[int], n_subsets: int, *, seed: int) -> list[tuple[int, np.ndarray]]:
    """Random object subsets for the scalability experiment (Figs. 9-10): (size, codes) pairs.

    A size equal to ``n_objects`` gives the one full set (repeating it would add nothing).
    """
    rng = np.random.default_rng(seed)
    out = []
    for n in sizes:
        if not 2 <= n <= n_objects:
            raise SensorimotorError(f"object subset size {n}: expected 2..{n_objects}")
        reps = 1 if n == n_objects else n_subsets
        for _ in range(reps):
            out.append((int(n), np.sort(rng.choice(n_objects, size=n, replace=False))))
    return out
