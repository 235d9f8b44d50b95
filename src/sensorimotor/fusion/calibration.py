"""Calibrating fused posteriors: a temperature fitted on out-of-fold scores, and how well it holds.

A fused posterior (a product of several contexts' probabilities, or their sum) is rarely
calibrated: the product of many reliability-weighted log-probabilities is too sure of itself
when the contexts agree for the same reason, and too unsure when each context's model spreads
its probability over hundreds of classes. Temperature scaling (Guo et al., ICML 2017) divides
the log-scores by one number ``T`` fitted to minimise the negative log-likelihood of held-out
rows; the arg-max (so the accuracy) is unchanged. Here ``T`` is fitted on the *out-of-fold*
fused scores of the training rows (rows each context predicted without having seen them), so
no test row influences it.

:func:`expected_calibration_error` and :func:`reliability_bins` measure the result: the
weighted mean gap between the confidence of the top class and how often it is right, over
equal-width confidence bins.
"""

from __future__ import annotations

import math
from typing import TypedDict

import numpy as np
from scipy.optimize import minimize, minimize_scalar
from scipy.special import log_softmax

from sensorimotor.errors import SensorimotorError

__all__ = [
    "ECE_BINS",
    "TEMPERATURE_RANGE",
    "ReliabilityRecord",
    "apply_temperature",
    "expected_calibration_error",
    "fit_stacked_weights",
    "fit_temperature",
    "reliability_bins",
    "reliability_record",
]

#: Confidence bins of the expected calibration error (equal width on [0, 1]).
ECE_BINS = 15
#: The temperatures :func:`fit_temperature` searches (log-uniformly), as (lowest, highest).
TEMPERATURE_RANGE = (1e-2, 1e3)


def _checked_scores(log_scores: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    z = np.asarray(log_scores, dtype=np.float64)
    y = np.asarray(truth)
    if z.ndim != 2 or y.ndim != 1 or z.shape[0] != y.shape[0]:
        raise SensorimotorError(
            f"calibration: expected scores of shape (n, n_classes) and n true classes, got {z.shape} and {y.shape}"
        )
    if y.size and (y.min() < 0 or y.max() >= z.shape[1]):
        raise SensorimotorError(f"calibration: a true class is outside 0..{z.shape[1] - 1}")
    return z, y.astype(np.int64)


def fit_temperature(log_scores: np.ndarray, truth: np.ndarray) -> float:
    """The temperature ``T`` that minimises the negative log-likelihood of ``softmax(log_scores / T)``.

    A standard normal prior on ``log T`` keeps ``T`` near 1 where the rows say little about
    it (every row right and sure); the rows' mean negative log-likelihood is minimised plus
    ``(log T)^2 / (2 n)``.

    Parameters
    ----------
    log_scores : ndarray of shape (n_rows, n_classes)
        Log-probabilities (or any log-scores; a constant per row does not matter) of held-out
        rows. Non-finite entries (a floored zero) are taken as the row's finite minimum.
    truth : ndarray of int, shape (n_rows,)
        The true class of each row.

    Returns
    -------
    float
        ``T`` in :data:`TEMPERATURE_RANGE`; 1.0 when there are no rows (nothing to fit).
    """
    z, y = _checked_scores(log_scores, truth)
    if z.shape[0] == 0:
        return 1.0
    z = _finite(z)
    rows = np.arange(z.shape[0])
    # A standard normal prior on log T (a MAP fit): where every row is already right and
    # sure, sharpening further gains next to nothing, and T stays near 1 instead of running
    # to the range's end; with hundreds of rows the prior is negligible otherwise.
    prior = 0.5 / z.shape[0]

    def nll(log_t: float) -> float:
        return float(-log_softmax(z / math.exp(log_t), axis=1)[rows, y].mean()) + prior * log_t * log_t

    low, high = (math.log(t) for t in TEMPERATURE_RANGE)
    # The NLL of a temperature is unimodal in log T for a fixed set of scores; a coarse grid
    # first keeps the bounded search off a flat end (every row certain, or every row right).
    grid = np.linspace(low, high, 41)
    values = [nll(g) for g in grid]
    best = int(np.argmin(values))
    lo, hi = grid[max(best - 1, 0)], grid[min(best + 1, grid.size - 1)]
    if hi <= lo:
        return float(math.exp(grid[best]))
    res = minimize_scalar(nll, bounds=(lo, hi), method="bounded", options={"xatol": 1e-4})
    log_t = float(res.x) if res.fun <= values[best] else float(grid[best])
    return float(math.exp(log_t))


def fit_stacked_weights(log_probas: np.ndarray, truth: np.ndarray, *, start: np.ndarray | None = None) -> np.ndarray:
    """Non-negative weights of the contexts whose weighted product best predicts held-out rows.

    The fused posterior is ``softmax(sum_c w_c log p_c)``: the weighted-product rule with
    weights learnt (a stacked, logistic fusion) instead of set to the contexts' accuracies.
    The weights minimise the rows' mean negative log-likelihood plus a ridge penalty
    ``|w - start|^2 / (2 n)`` that shrinks them towards ``start`` (a MAP fit with the
    starting weights as the prior's centre); their scale is the temperature, so the result
    is calibrated too.

    Parameters
    ----------
    log_probas : ndarray of shape (n_contexts, n_rows, n_classes)
        Each context's log-probabilities of held-out (out-of-fold) rows; 0 where a context
        did not see a row (it then adds nothing).
    truth : ndarray of int, shape (n_rows,)
    start : ndarray of shape (n_contexts,), optional
        Where the search starts (default: all ones).

    Returns
    -------
    ndarray of shape (n_contexts,)
        ``start`` (or ones) when there are no rows.
    """
    L = np.array(log_probas, dtype=np.float64)  # a copy of our own, changed in place below
    if L.ndim != 3:
        raise SensorimotorError(f"calibration: expected log-probabilities (n_contexts, n, n_classes), got {L.shape}")
    z0 = np.ones(L.shape[0]) if start is None else np.asarray(start, dtype=np.float64)
    _, y = _checked_scores(L[0] if L.shape[0] else np.zeros((len(truth), 1)), truth)
    n = y.shape[0]
    if n == 0 or L.shape[0] == 0:
        return z0.copy()
    # In place (one array of contexts x rows x classes, not four): non-finite entries to NaN,
    # each row's finite maximum subtracted, then NaN to 0 and -inf to log(1e-12).
    L[~np.isfinite(L)] = np.nan
    L -= np.nanmax(L, axis=2, keepdims=True)
    np.nan_to_num(L, copy=False, nan=0.0, neginf=np.log(1e-12))
    rows = np.arange(n)
    at_truth = L[:, rows, y]  # (C, n)
    ridge = 1.0 / n

    def loss(w: np.ndarray) -> tuple[float, np.ndarray]:
        score = np.tensordot(w, L, axes=1)  # (n, K)
        logp = log_softmax(score, axis=1)
        p = np.exp(logp)
        nll = -float(logp[rows, y].mean())
        expected = np.einsum("cnk,nk->cn", L, p)  # E_p[L_c] per row
        grad = (expected - at_truth).mean(axis=1)
        d = w - z0
        return nll + 0.5 * ridge * float(d @ d), grad + ridge * d

    res = minimize(loss, np.clip(z0, 0.0, None), jac=True, method="L-BFGS-B", bounds=[(0.0, None)] * L.shape[0])
    return np.asarray(res.x, dtype=np.float64)


def _finite(z: np.ndarray) -> np.ndarray:
    if np.isfinite(z).all():
        return z
    finite = np.where(np.isfinite(z), z, np.nan)
    with np.errstate(all="ignore"):
        floor = np.nanmin(finite, axis=1, keepdims=True)
    floor = np.where(np.isfinite(floor), floor, 0.0)
    return np.where(np.isfinite(z), z, floor)


def apply_temperature(log_scores: np.ndarray, temperature: float) -> np.ndarray:
    """Calibrated probabilities ``softmax(log_scores / temperature)``, shape as ``log_scores``.

    Parameters
    ----------
    log_scores : ndarray of shape (n_rows, n_classes)
    temperature : float
        A positive temperature (:func:`fit_temperature`).
    """
    if not (math.isfinite(temperature) and temperature > 0):
        raise SensorimotorError(f"calibration: a temperature must be a positive number, got {temperature!r}")
    z = _finite(np.atleast_2d(np.asarray(log_scores, dtype=np.float64)))
    return np.exp(log_softmax(z / temperature, axis=1))


def reliability_bins(
    confidence: np.ndarray, correct: np.ndarray, *, n_bins: int = ECE_BINS
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per equal-width confidence bin: the mean confidence, the accuracy and the rows in it.

    Parameters
    ----------
    confidence : ndarray of shape (n_rows,)
        The probability each row's answer was given, in [0, 1].
    correct : ndarray of bool, shape (n_rows,)
        Whether the answer was right.
    n_bins : int
        Bins on [0, 1]; the last is closed on the right.

    Returns
    -------
    mean_confidence, accuracy : ndarray of shape (n_bins,)
        NaN in an empty bin.
    counts : ndarray of int, shape (n_bins,)
    """
    conf = np.asarray(confidence, dtype=np.float64)
    hit = np.asarray(correct, dtype=bool)
    if conf.shape != hit.shape or conf.ndim != 1:
        raise SensorimotorError(f"calibration: expected confidences and outcomes of one shape, got {conf.shape} "
                                f"and {hit.shape}")  # fmt: skip
    which = np.clip((conf * n_bins).astype(np.int64), 0, n_bins - 1)
    counts = np.bincount(which, minlength=n_bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_conf = np.bincount(which, weights=conf, minlength=n_bins) / counts
        acc = np.bincount(which, weights=hit.astype(np.float64), minlength=n_bins) / counts
    return mean_conf, acc, counts


class ReliabilityRecord(TypedDict):
    """:func:`reliability_bins` as JSON (:func:`reliability_record`): one entry per bin in each list."""

    #: The mean confidence of each bin's rows (None in an empty bin).
    confidence: list[float | None]
    #: The fraction of each bin's rows that is right (None in an empty bin).
    accuracy: list[float | None]
    count: list[int]


def reliability_record(confidence: np.ndarray, correct: np.ndarray, *, n_bins: int = ECE_BINS) -> ReliabilityRecord:
    """:func:`reliability_bins` as JSON-able lists (``confidence``, ``accuracy``: None in an empty bin; ``count``)."""
    mean_conf, acc, counts = reliability_bins(confidence, correct, n_bins=n_bins)

    def listed(a: np.ndarray) -> list[float | None]:
        return [float(v) if np.isfinite(v) else None for v in a]

    return {"confidence": listed(mean_conf), "accuracy": listed(acc), "count": [int(c) for c in counts]}


def expected_calibration_error(confidence: np.ndarray, correct: np.ndarray, *, n_bins: int = ECE_BINS) -> float:
    """The expected calibration error: the rows-weighted mean |accuracy - confidence| over the bins.

    Parameters
    ----------
    confidence : ndarray of shape (n_rows,)
        The probability of each row's answer (the top class's).
    correct : ndarray of bool, shape (n_rows,)
    n_bins : int
        Equal-width bins on [0, 1] (:data:`ECE_BINS`).

    Returns
    -------
    float
        In [0, 1]; NaN without rows.
    """
    mean_conf, acc, counts = reliability_bins(confidence, correct, n_bins=n_bins)
    total = counts.sum()
    if total == 0:
        return float("nan")
    used = counts > 0
    return float(np.sum(counts[used] * np.abs(acc[used] - mean_conf[used])) / total)
