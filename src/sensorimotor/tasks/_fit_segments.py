"""Fit detection's data: trials, their segments and labels, folds of trials, synthetic trials.

Part of :mod:`sensorimotor.tasks.fit_detection` (which re-exports every public name).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sensorimotor.data.dataset import Dataset
from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.features.correlation import stream_correlations, upper_triangle

#: Label of a segment wholly after the entry, wholly before it (or of a trial without one),
#: and of a segment that contains the entry.
FIT, NO_FIT, MIXED = 1, 0, -1
#: How a segment that contains the entry is labelled: left out, or by the larger part.
LABEL_RULES = ("exclude", "majority")
#: Samples each segment's torques are resampled to for the peers: a 10 s segment at 500 Hz
#: (the shape-sorter preset) is 5000 samples, too long for a CNN to train in minutes on 2 cores;
#: 256 bins of ~39 ms keep the contact transients' envelope (25.6 Hz).
RAW_LENGTH = 256


@dataclass(frozen=True)
class Trial:
    """One trial's stream and its facts.

    Attributes
    ----------
    id : str
        Interaction id.
    object : str
        The (block, hole) pair's name.
    block, hole : str
        Shapes.
    stream : ndarray of shape (n_timepoints, n_channels)
        Joint torques.
    rate : float
        Hz.
    entry_time : float or None
        When the block entered its hole, s from the stream's start (None: never).
    """

    id: str
    object: str
    block: str
    hole: str
    stream: np.ndarray
    rate: float
    entry_time: float | None

    @property
    def duration(self) -> float:
        return self.stream.shape[0] / self.rate


def load_trials(dataset: Dataset, *, behavior: str = "explore", modality: str = "torque") -> list[Trial]:
    """The trials of a shape-sorter dataset (or any with ``entry_time`` metadata).

    The block and hole come from the object's ``block``/``hole`` properties (else its
    category and name); the entry time from the interaction's ``entry_time`` metadata.

    Raises
    ------
    SensorimotorError
        If an interaction has no ``entry_time`` metadata (None is allowed: no entry).
    """
    data = dataset.context(behavior, modality, kind="streams")
    rate = float(dataset.modality_specs[modality].rate or 0.0)
    if rate <= 0:
        raise SensorimotorError(f"modality {modality!r} has no sample rate in dataset {dataset.info.name!r}")
    by_id = {r.id: r for r in dataset.records}
    out = []
    assert data.streams is not None
    for iid, obj, stream in zip(data.ids.tolist(), data.objects.tolist(), data.streams, strict=True):
        meta = by_id[iid].metadata
        if "entry_time" not in meta:
            raise SensorimotorError(
                f"interaction {iid!r}: expected metadata 'entry_time' (seconds, or null when the block never entered)"
            )
        entry = meta["entry_time"]
        props = dataset.objects[obj].properties
        block = str(props.get("block", dataset.objects[obj].category))
        hole = str(props.get("hole", obj))
        entry_time = None if entry is None else float(entry)
        out.append(Trial(iid, obj, block, hole, np.asarray(stream, dtype=np.float64), rate, entry_time))
    return out


def label_segments(bounds: np.ndarray, *, rate: float, entry_time: float | None, rule: str = "exclude") -> np.ndarray:
    """Fit / no-fit labels of a trial's segments.

    Parameters
    ----------
    bounds : ndarray of int, shape (n_segments, 2)
        ``[start, stop)`` samples (:func:`~sensorimotor.features.correlation.segment_bounds`).
    rate : float
        Hz.
    entry_time : float or None
        Seconds; None labels everything :data:`NO_FIT`.
    rule : {"exclude", "majority"}
        A segment containing the entry is :data:`MIXED` (``exclude``) or takes the label
        of its larger part (``majority``; a tie is fit).

    Returns
    -------
    ndarray of int, shape (n_segments,)
    """
    if rule not in LABEL_RULES:
        raise InvalidOptionError("label_rule", rule, LABEL_RULES)
    b = np.asarray(bounds, dtype=np.float64) / float(rate)
    labels = np.full(b.shape[0], NO_FIT, dtype=np.int64)
    if entry_time is None:
        return labels
    e = float(entry_time)
    start, stop = b[:, 0], b[:, 1]
    labels[start >= e] = FIT
    mixed = (start < e) & (stop > e)
    if rule == "exclude":
        labels[mixed] = MIXED
    else:
        labels[mixed & (stop - e >= e - start)] = FIT
    return labels


@dataclass(frozen=True)
class SegmentSet:
    """Every labelled segment of a set of trials.

    Attributes
    ----------
    matrices : ndarray of shape (n, c, c)
        Correlation matrices.
    labels : ndarray of int, shape (n,)
        :data:`FIT` or :data:`NO_FIT`.
    trial : ndarray of int, shape (n,)
        Index of each segment's trial (the CV groups).
    trial_ids, blocks, holes : ndarray of str, shape (n,)
    starts : ndarray of shape (n,)
        Segment start, s from the trial's start.
    n_mixed : int
        Segments containing an entry that were left out (``rule="exclude"``).
    windows : ndarray of shape (n, c, raw_length), or None
        Each segment's torques resampled to a fixed length (:func:`build_segments`'s
        ``raw_length``; None when not asked for): what the peers see.
    """

    matrices: np.ndarray
    labels: np.ndarray
    trial: np.ndarray
    trial_ids: np.ndarray
    blocks: np.ndarray
    holes: np.ndarray
    starts: np.ndarray
    n_mixed: int = 0
    windows: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.labels.shape[0])

    @property
    def features(self) -> np.ndarray:
        """Upper-triangle correlations, shape (n, c (c - 1) / 2)."""
        return upper_triangle(self.matrices)

    def subset(self, mask: np.ndarray) -> SegmentSet:
        m = np.asarray(mask)
        return SegmentSet(
            self.matrices[m],
            self.labels[m],
            self.trial[m],
            self.trial_ids[m],
            self.blocks[m],
            self.holes[m],
            self.starts[m],
            0,
            None if self.windows is None else self.windows[m],
        )


def resample_segments(stream: np.ndarray, bounds: np.ndarray, length: int = RAW_LENGTH) -> np.ndarray:
    """Each segment of a stream resampled to ``length`` samples.

    A segment at least ``length`` samples long is cut into ``length`` bins of (nearly) equal
    width and each bin's mean kept: point-sampling 5000 samples down to 256 would alias the
    sensor noise and keep or drop an isolated spike by chance. A shorter segment is
    interpolated linearly (:func:`~sensorimotor.models.timeseries.to_fixed_length`).

    Parameters
    ----------
    stream : ndarray of shape (n_timepoints, n_channels)
    bounds : ndarray of int, shape (n_segments, 2)
        ``[start, stop)`` samples, all segments of one length
        (:func:`~sensorimotor.features.correlation.segment_bounds`).
    length : int
        Samples per resampled segment, at least 2.

    Returns
    -------
    ndarray of shape (n_segments, n_channels, length)
    """
    x = np.asarray(stream, dtype=np.float64)
    b = np.asarray(bounds, dtype=np.int64).reshape(-1, 2)
    if int(length) < 2:
        raise SensorimotorError(f"length must be at least 2 samples, got {length}")
    if b.shape[0] == 0:
        return np.empty((0, x.shape[1], int(length)))
    n = int(b[0, 1] - b[0, 0])
    if n < int(length):
        from sensorimotor.models.timeseries import to_fixed_length

        return to_fixed_length([x[s:e] for s, e in b.tolist()], int(length))
    # Bin sums as differences of one running sum: every segment of the trial from one pass.
    csum = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)])
    edges = np.round(np.linspace(0, n, int(length) + 1)).astype(np.int64)
    idx = b[:, :1] + edges[None, :]
    means = (csum[idx[:, 1:]] - csum[idx[:, :-1]]) / np.diff(edges)[None, :, None]
    return np.ascontiguousarray(np.swapaxes(means, 1, 2))


def build_segments(
    trials: Sequence[Trial],
    *,
    length: float = 10.0,
    overlap: float = 0.5,
    rule: str = "exclude",
    raw_length: int | None = None,
) -> SegmentSet:
    """Cut every trial into segments, compute their correlation matrices and label them.

    Parameters
    ----------
    trials : sequence of Trial
    length, overlap : float
        Segment length (s) and overlap fraction.
    rule : {"exclude", "majority"}
        See :func:`label_segments`.
    raw_length : int, optional
        Also keep each segment's torques resampled to this many samples
        (:func:`resample_segments`; ``SegmentSet.windows``), for the peers.

    Returns
    -------
    SegmentSet
    """
    mats, labels, tidx, starts, windows = [], [], [], [], []
    n_mixed = 0
    for i, t in enumerate(trials):
        bounds, m = stream_correlations(t.stream, rate=t.rate, length=length, overlap=overlap)
        lab = label_segments(bounds, rate=t.rate, entry_time=t.entry_time, rule=rule)
        keep = lab != MIXED
        n_mixed += int((~keep).sum())
        mats.append(m[keep])
        labels.append(lab[keep])
        tidx.append(np.full(int(keep.sum()), i, dtype=np.int64))
        starts.append(bounds[keep, 0] / t.rate)
        if raw_length is not None:
            windows.append(resample_segments(t.stream, bounds[keep], raw_length))
    if not trials or not sum(len(x) for x in labels):
        raise SensorimotorError(f"no segment of {length} s in {len(trials)} trial(s)")
    trial = np.concatenate(tidx)
    c = trials[0].stream.shape[1]
    return SegmentSet(
        matrices=np.concatenate(mats).reshape(-1, c, c),
        labels=np.concatenate(labels),
        trial=trial,
        trial_ids=np.array([trials[i].id for i in trial], dtype=object),
        blocks=np.array([trials[i].block for i in trial], dtype=object),
        holes=np.array([trials[i].hole for i in trial], dtype=object),
        starts=np.concatenate(starts),
        n_mixed=n_mixed,
        windows=np.concatenate(windows) if windows else None,
    )



def trial_fold_indices(trials: Sequence[Trial], n_folds: int, *, seed: int) -> list[np.ndarray]:
    """Trial indices of each fold, stratified by whether the trial has an entry.

    Returns
    -------
    list of ndarray of int
        ``n_folds`` disjoint sets covering every trial.
    """
    from sklearn.model_selection import StratifiedKFold

    has = np.array([t.entry_time is not None for t in trials], dtype=np.int64)
    if n_folds < 2 or np.bincount(has, minlength=2).min() < n_folds:
        raise SensorimotorError(
            f"n_folds={n_folds}: needs at least that many trials with and without an entry "
            f"({int(has.sum())} with, {int((1 - has).sum())} without)"
        )
    cv = StratifiedKFold(n_splits=n_folds, shuffle=True, random_state=seed)
    return [test for _, test in cv.split(np.zeros(len(trials)), has)]


def make_synthetic_trials(
    n_per_pair: int = 2,
    *,
    shapes: Sequence[str] = ("circle", "cross", "hexagon"),
    rate: float = 50.0,
    duration: float = 40.0,
    n_channels: int = 7,
    coupling: float = 1.5,
    seed: int = 0,
) -> list[Trial]:
    """Tiny seeded stand-ins for shape-sorter trials, for tests and examples.

    Every (block, hole) pair of ``shapes`` gets ``n_per_pair`` trials of white-noise torques;
    in a matched pair the block enters at a random time in the first half, after which a
    shared random signal (times ``coupling``, one sign per channel for all trials) is added to every channel,
    so the fit segments' channels are correlated as the paper's are.

    Returns
    -------
    list of Trial
    """
    rng = np.random.default_rng(seed)
    n = round(duration * rate)
    # One sign pattern for every trial: the fit's correlation pattern is the same in all of them.
    signs = rng.choice([-1.0, 1.0], size=n_channels)
    out = []
    for b in shapes:
        for h in shapes:
            for k in range(n_per_pair):
                x = rng.standard_normal((n, n_channels))
                entry = None
                if b == h:
                    entry = float(rng.uniform(0.1, 0.5) * duration)
                    i0 = round(entry * rate)
                    x[i0:] += coupling * rng.standard_normal((n - i0, 1)) * signs[None, :]
                out.append(Trial(f"{b}-in-{h}/explore/{k + 1}", f"{b}-in-{h}", b, h, x, float(rate), entry))
    return out

