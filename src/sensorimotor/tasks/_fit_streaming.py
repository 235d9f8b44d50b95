"""Fit detection's streaming detector: sliding-window scores, alarms, and their evaluation.

Part of :mod:`sensorimotor.tasks.fit_detection` (which re-exports every public name).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypedDict

import numpy as np

from sensorimotor.errors import SensorimotorError
from sensorimotor.features.correlation import stream_correlations, upper_triangle
from sensorimotor.tasks._fit_detector import detector_scores, make_detector
from sensorimotor.tasks._fit_segments import Trial, build_segments


# -- streaming -----------------------------------------------------------------------------------
def stream_scores(
    stream: np.ndarray, model: Any, *, rate: float, window: float = 10.0, hop: float = 0.5
) -> tuple[np.ndarray, np.ndarray]:
    """Fit scores of a sliding window along a stream, as a live detector computes them.

    Parameters
    ----------
    stream : ndarray of shape (n_timepoints, n_channels)
    model : fitted detector on the correlation features of ``window``-second segments
    rate : float
        Hz.
    window, hop : float
        Window length and step, s.

    Returns
    -------
    times : ndarray of shape (n_windows,)
        When each score is available: its window's end, s from the stream's start.
    scores : ndarray of shape (n_windows,)
    """
    overlap = 1.0 - hop / window
    if not 0.0 <= overlap < 1.0:
        raise SensorimotorError(f"hop={hop} must be in (0, window={window}]")
    bounds, mats = stream_correlations(stream, rate=rate, length=window, overlap=overlap)
    if bounds.shape[0] == 0:
        return np.empty(0), np.empty(0)
    return bounds[:, 1] / rate, detector_scores(model, upper_triangle(mats))


def detect_alarms(times: np.ndarray, scores: np.ndarray, *, threshold: float, consecutive: int = 3) -> np.ndarray:
    """Times the detector raises an alarm: ``consecutive`` scores in a row above ``threshold``.

    An alarm is raised at the last of those scores; the next alarm needs the score to fall
    to the threshold or below first (one alarm per excursion).

    Returns
    -------
    ndarray of shape (n_alarms,)
    """
    if consecutive < 1:
        raise SensorimotorError(f"consecutive must be >= 1, got {consecutive}")
    above = np.asarray(scores) > threshold
    out = []
    run = 0
    for t, a in zip(np.asarray(times).tolist(), above.tolist(), strict=True):
        run = run + 1 if a else 0
        if run == consecutive:
            out.append(t)
    return np.asarray(out, dtype=np.float64)


class StreamingResultJSON(TypedDict):
    """:class:`StreamingResult` as JSON (``to_json``): its fields and its three rates."""

    window: float
    hop: float
    threshold: float
    consecutive: int
    delays: list[float]
    n_entries: int
    n_detected: int
    false_alarms: int
    non_fit_minutes: float
    median_delay: float
    false_alarms_per_min: float
    detection_rate: float


@dataclass(frozen=True)
class StreamingResult:
    """The streaming detector over held-out trials.

    Attributes
    ----------
    window, hop : float
        s.
    threshold : float
    consecutive : int
    delays : tuple of float
        Per trial with an entry that was detected: first alarm at or after the entry minus
        the entry, s.
    n_entries : int
        Trials with an entry (and at least one scored window after it).
    n_detected : int
    false_alarms : int
        Alarms before the entry, or in trials without one.
    non_fit_minutes : float
        Minutes of scored non-fit exploration (from the first scored window to the entry,
        or the trial's end).
    """

    window: float
    hop: float
    threshold: float
    consecutive: int
    delays: tuple[float, ...]
    n_entries: int
    n_detected: int
    false_alarms: int
    non_fit_minutes: float

    @property
    def median_delay(self) -> float:
        return float(np.median(self.delays)) if self.delays else math.nan

    @property
    def false_alarms_per_min(self) -> float:
        return self.false_alarms / self.non_fit_minutes if self.non_fit_minutes > 0 else math.nan

    @property
    def detection_rate(self) -> float:
        return self.n_detected / self.n_entries if self.n_entries else math.nan

    def to_json(self) -> StreamingResultJSON:
        return {
            "window": self.window,
            "hop": self.hop,
            "threshold": self.threshold,
            "consecutive": self.consecutive,
            "delays": list(self.delays),
            "n_entries": self.n_entries,
            "n_detected": self.n_detected,
            "false_alarms": self.false_alarms,
            "non_fit_minutes": self.non_fit_minutes,
            "median_delay": self.median_delay,
            "false_alarms_per_min": self.false_alarms_per_min,
            "detection_rate": self.detection_rate,
        }

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> StreamingResult:
        d = {k: v for k, v in obj.items() if k not in ("median_delay", "false_alarms_per_min", "detection_rate")}
        d["delays"] = tuple(float(v) for v in d["delays"])
        return cls(**d)


def score_alarms(
    times: np.ndarray, alarms: np.ndarray, entry_time: float | None
) -> tuple[float | None, int, float, bool]:
    """(delay, false alarms, non-fit seconds, has a scored post-entry window) of one trial's alarms."""
    if times.size == 0:
        return None, 0, 0.0, False
    t0, t_end = float(times[0]), float(times[-1])
    if entry_time is None:
        return None, int(alarms.size), max(t_end - t0, 0.0), False
    e = float(entry_time)
    false = int((alarms < e).sum())
    after = alarms[alarms >= e]
    delay = float(after[0] - e) if after.size else None
    return delay, false, max(min(e, t_end) - t0, 0.0), bool(t_end >= e)


def evaluate_streaming(
    trials: Sequence[Trial],
    train_trials: Sequence[Sequence[int] | np.ndarray],
    test_trials: Sequence[Sequence[int] | np.ndarray],
    *,
    model: str = "logistic",
    window: float = 10.0,
    hop: float = 0.5,
    overlap: float = 0.5,
    rule: str = "exclude",
    thresholds: Sequence[float] = (0.5,),
    consecutive: int = 3,
    seed: int = 0,
) -> tuple[list[StreamingResult], dict[str, list[Any]]]:
    """Train a detector per fold on the training trials' segments and stream the test trials.

    Parameters
    ----------
    trials : sequence of Trial
    train_trials, test_trials : sequences of index sequences
        Per fold, the trials to train on and to stream.
    model : str
        Detector model (:func:`make_detector`).
    window, hop : float
        The sliding window, s; the detector is trained on ``window``-second segments
        (``overlap``, ``rule``) of the training trials.
    thresholds : sequence of float
        Alarm thresholds to evaluate (one result each; the same scores).
    consecutive : int
        Scores in a row above the threshold that raise an alarm.
    seed : int

    Returns
    -------
    results : list of StreamingResult
        One per threshold.
    traces : dict
        Per streamed trial: ``trial`` (id), ``entry_time``, ``times`` and ``scores`` lists.
    """
    per_threshold: dict[float, dict[str, Any]] = {
        float(th): {"delays": [], "n_entries": 0, "n_detected": 0, "false": 0, "seconds": 0.0} for th in thresholds
    }
    traces: dict[str, list[Any]] = {"trial": [], "entry_time": [], "times": [], "scores": []}
    for train, test in zip(train_trials, test_trials, strict=True):
        segs = build_segments([trials[i] for i in train], length=window, overlap=overlap, rule=rule)
        if len(np.unique(segs.labels)) < 2:
            raise SensorimotorError("a streaming fold's training trials have no fit (or no non-fit) segment")
        clf = make_detector(model, seed=seed).fit(segs.features, segs.labels)
        for i in test:
            t = trials[i]
            times, scores = stream_scores(t.stream, clf, rate=t.rate, window=window, hop=hop)
            traces["trial"].append(t.id)
            traces["entry_time"].append(t.entry_time)
            traces["times"].append(times.tolist())
            traces["scores"].append(scores.tolist())
            for th, acc in per_threshold.items():
                alarms = detect_alarms(times, scores, threshold=th, consecutive=consecutive)
                delay, false, seconds, scored_after = score_alarms(times, alarms, t.entry_time)
                acc["false"] += false
                acc["seconds"] += seconds
                if scored_after:
                    acc["n_entries"] += 1
                    if delay is not None:
                        acc["n_detected"] += 1
                        acc["delays"].append(delay)
    results = [
        StreamingResult(
            window=float(window),
            hop=float(hop),
            threshold=th,
            consecutive=int(consecutive),
            delays=tuple(acc["delays"]),
            n_entries=int(acc["n_entries"]),
            n_detected=int(acc["n_detected"]),
            false_alarms=int(acc["false"]),
            non_fit_minutes=float(acc["seconds"] / 60.0),
        )
        for th, acc in per_threshold.items()
    ]
    return results, traces

