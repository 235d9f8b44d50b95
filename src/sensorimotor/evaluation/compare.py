"""Comparing methods: confidence intervals over folds, ranks over datasets, Friedman and Nemenyi.

Pure functions of arrays (no data, no models), after Demšar (2006), "Statistical comparisons
of classifiers over multiple data sets", JMLR 7:

- :func:`mean_ci`: a mean over folds with its Student-t confidence interval. Folds share
  training rows, so their accuracies are not independent and the interval is optimistic
  (Nadeau & Bengio 2003); it says how much the folds spread, not a guarantee.
- :func:`ranks`: each dataset's ranks of the methods (1 = best, ties share the mean rank).
- :func:`friedman_nemenyi`: the Friedman test that all methods rank alike over the datasets
  (``scipy.stats.friedmanchisquare``, with its tie correction; needs >= 3 methods and >= 2
  datasets), the Iman-Davenport F form of it, and the Nemenyi post-hoc critical difference
  ``q_alpha * sqrt(k (k + 1) / (6 N))`` with ``q_alpha`` the studentized range quantile over
  ``sqrt(2)``; two methods whose mean ranks differ by more than it differ significantly.
- :func:`cliques`: the groups of methods a critical-difference diagram joins by a bar.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from sensorimotor.errors import SensorimotorError

__all__ = [
    "FriedmanTest",
    "MeanCI",
    "cliques",
    "float_or_nan",
    "friedman_chi2_from_ranks",
    "friedman_nemenyi",
    "iman_davenport",
    "mean_ci",
    "nemenyi_critical_difference",
    "ranks",
]


@dataclass(frozen=True)
class MeanCI:
    """A mean with its two-sided Student-t confidence interval.

    Attributes
    ----------
    mean : float
        NaN without values.
    half_width : float
        ``t_{(1 + confidence) / 2, n - 1} * s / sqrt(n)`` with ``s`` the sample standard
        deviation; NaN with fewer than two values, 0 when they are all equal.
    n : int
        Values averaged (NaN values are left out).
    confidence : float
    """

    mean: float
    half_width: float
    n: int
    confidence: float = 0.95

    @property
    def low(self) -> float:
        return self.mean - self.half_width

    @property
    def high(self) -> float:
        return self.mean + self.half_width

    def to_json(self) -> dict[str, Any]:
        return {
            "mean": _finite_or_none(self.mean),
            "half_width": _finite_or_none(self.half_width),
            "n": self.n,
            "confidence": self.confidence,
        }

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> MeanCI:
        return cls(float_or_nan(obj["mean"]), float_or_nan(obj["half_width"]), int(obj["n"]), float(obj["confidence"]))


def _finite_or_none(x: float) -> float | str | None:
    """A number as JSON holds it: NaN as null, an infinity as the string "inf" or "-inf"."""
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return float(x) if math.isfinite(x) else None


def float_or_nan(x: Any) -> float:
    """A number read back from JSON: null (a NaN written as JSON holds it) as NaN."""
    return math.nan if x is None else float(x)


def mean_ci(values: Sequence[float] | np.ndarray, *, confidence: float = 0.95) -> MeanCI:
    """The mean of ``values`` and the half-width of its t interval (NaN values are left out).

    Examples
    --------
    >>> ci = mean_ci([0.8, 0.9, 1.0])
    >>> round(ci.mean, 3), round(ci.half_width, 3)
    (0.9, 0.248)
    """
    if not 0 < confidence < 1:
        raise SensorimotorError(f"confidence={confidence!r}: expected a number in (0, 1)")
    v = np.asarray(values, dtype=np.float64).ravel()
    v = v[np.isfinite(v)]
    n = int(v.size)
    if n == 0:
        return MeanCI(math.nan, math.nan, 0, confidence)
    mean = float(v.mean())
    if n < 2:
        return MeanCI(mean, math.nan, n, confidence)
    sd = float(v.std(ddof=1))
    t = float(stats.t.ppf((1 + confidence) / 2, n - 1))
    return MeanCI(mean, t * sd / math.sqrt(n), n, confidence)


def ranks(scores: np.ndarray, *, higher_is_better: bool = True) -> np.ndarray:
    """Each row's ranks of its columns: 1 for the best, ties share the mean of their ranks.

    Parameters
    ----------
    scores : ndarray of shape (n_datasets, n_methods)
        NaN where a method has no score on a dataset: it gets no rank (NaN) and the others
        are ranked among themselves.
    higher_is_better : bool

    Returns
    -------
    ndarray of float, shape (n_datasets, n_methods)

    Examples
    --------
    >>> ranks(np.array([[0.9, 0.8, 0.9]])).tolist()
    [[1.5, 3.0, 1.5]]
    """
    s = np.asarray(scores, dtype=np.float64)
    if s.ndim != 2:
        raise SensorimotorError(f"ranks: expected scores of shape (n_datasets, n_methods), got {s.shape}")
    out = np.full(s.shape, np.nan)
    for i, row in enumerate(s):
        ok = np.isfinite(row)
        if ok.any():
            out[i, ok] = stats.rankdata(-row[ok] if higher_is_better else row[ok], method="average")
    return out


def nemenyi_critical_difference(n_methods: int, n_datasets: int, *, alpha: float = 0.05) -> float:
    """Nemenyi's critical difference of mean ranks: ``q_alpha * sqrt(k (k + 1) / (6 N))``.

    ``q_alpha`` is the studentized range quantile ``ppf(1 - alpha, k, inf)`` over ``sqrt(2)``
    (Demšar 2006, Table 5: 2.569 for k = 4 at alpha = 0.05).

    Examples
    --------
    >>> round(nemenyi_critical_difference(4, 14), 2)  # Demšar 2006, section 3.2.4
    1.25
    """
    k, n = int(n_methods), int(n_datasets)
    if k < 2 or n < 1:
        raise SensorimotorError(f"critical difference: expected >= 2 methods and >= 1 dataset, got {k} and {n}")
    q = float(stats.studentized_range.ppf(1 - alpha, k, np.inf)) / math.sqrt(2)
    return q * math.sqrt(k * (k + 1) / (6 * n))


def friedman_chi2_from_ranks(mean_ranks: Sequence[float], n_datasets: int) -> float:
    """Friedman's statistic from the methods' mean ranks (no tie correction; Demšar 2006, eq. 1).

    ``12 N / (k (k + 1)) * (sum_j R_j^2 - k (k + 1)^2 / 4)``.
    """
    r = np.asarray(mean_ranks, dtype=np.float64)
    k, n = r.size, int(n_datasets)
    return float(12 * n / (k * (k + 1)) * (np.sum(r**2) - k * (k + 1) ** 2 / 4))


def iman_davenport(chi2: float, n_datasets: int, n_methods: int) -> float:
    """Iman and Davenport's F form of Friedman's statistic, ``(N - 1) chi2 / (N (k - 1) - chi2)``.

    It follows F with ``k - 1`` and ``(k - 1)(N - 1)`` degrees of freedom; infinite when every
    dataset ranks the methods the same way.
    """
    n, k = int(n_datasets), int(n_methods)
    denominator = n * (k - 1) - chi2
    return math.inf if denominator <= 0 else (n - 1) * chi2 / denominator


@dataclass(frozen=True)
class FriedmanTest:
    """The Friedman test over datasets and the Nemenyi post-hoc test, or why it was not run.

    Attributes
    ----------
    methods : tuple of str
        The methods compared, in the order of ``mean_ranks``.
    datasets : tuple of str
        The datasets (blocks), each with a score of every method.
    mean_ranks : tuple of float
        Each method's mean rank over the datasets (1 = best).
    statistic, p_value : float
        Friedman's chi-square (tie-corrected, as ``scipy.stats.friedmanchisquare`` gives it)
        and its p-value; NaN when not run.
    f_statistic, f_p_value : float
        The Iman-Davenport F form and its p-value.
    critical_difference : float
        Nemenyi's critical difference of mean ranks at ``alpha``.
    alpha : float
    reason : str
        Empty when the test ran; else why not (too few methods or datasets).
    """

    methods: tuple[str, ...]
    datasets: tuple[str, ...]
    mean_ranks: tuple[float, ...]
    statistic: float
    p_value: float
    f_statistic: float
    f_p_value: float
    critical_difference: float
    alpha: float = 0.05
    reason: str = ""

    @property
    def ran(self) -> bool:
        return not self.reason

    @property
    def significant(self) -> bool:
        """Whether the methods' ranks differ at ``alpha``."""
        return self.ran and self.p_value < self.alpha

    def different_pairs(self) -> list[tuple[str, str]]:
        """Pairs (better first) whose mean ranks differ by more than the critical difference."""
        if not self.ran:
            return []
        order = np.argsort(self.mean_ranks, kind="stable")
        out = []
        for a_pos, a in enumerate(order):
            for b in order[a_pos + 1 :]:
                if self.mean_ranks[b] - self.mean_ranks[a] > self.critical_difference:
                    out.append((self.methods[a], self.methods[b]))
        return out

    def line(self) -> str:
        """One line for a terminal: the test's result, or why it was not run."""
        if not self.ran:
            return f"Friedman test not run: {self.reason}"
        verdict = "the methods differ" if self.significant else "no significant difference"
        return (
            f"Friedman test over {len(self.datasets)} datasets, {len(self.methods)} methods: "
            f"chi2 = {self.statistic:.2f}, p = {self.p_value:.3g} ({verdict} at alpha = {self.alpha:g}); "
            f"Iman-Davenport F = {self.f_statistic:.2f}, p = {self.f_p_value:.3g}; "
            f"Nemenyi CD = {self.critical_difference:.2f} ranks"
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "methods": list(self.methods),
            "datasets": list(self.datasets),
            "mean_ranks": [_finite_or_none(r) for r in self.mean_ranks],
            "statistic": _finite_or_none(self.statistic),
            "p_value": _finite_or_none(self.p_value),
            "f_statistic": _finite_or_none(self.f_statistic),
            "f_p_value": _finite_or_none(self.f_p_value),
            "critical_difference": _finite_or_none(self.critical_difference),
            "alpha": self.alpha,
            "reason": self.reason,
        }

    @classmethod
    def from_json(cls, obj: Mapping[str, Any]) -> FriedmanTest:
        return cls(
            methods=tuple(str(m) for m in obj["methods"]),
            datasets=tuple(str(d) for d in obj["datasets"]),
            mean_ranks=tuple(float_or_nan(r) for r in obj["mean_ranks"]),
            statistic=float_or_nan(obj["statistic"]),
            p_value=float_or_nan(obj["p_value"]),
            f_statistic=float_or_nan(obj["f_statistic"]),
            f_p_value=float_or_nan(obj["f_p_value"]),
            critical_difference=float_or_nan(obj["critical_difference"]),
            alpha=float(obj["alpha"]),
            reason=str(obj["reason"]),
        )


def _not_run(
    methods: Sequence[str], datasets: Sequence[str], mean_ranks: Sequence[float] | np.ndarray, alpha: float, reason: str
) -> FriedmanTest:
    nan = math.nan
    mean = tuple(float(r) for r in mean_ranks)
    return FriedmanTest(tuple(methods), tuple(datasets), mean, nan, nan, nan, nan, nan, alpha, reason)


def friedman_nemenyi(
    scores: np.ndarray,
    methods: Sequence[str],
    datasets: Sequence[str],
    *,
    alpha: float = 0.05,
    higher_is_better: bool = True,
) -> FriedmanTest:
    """The Friedman test of ``scores`` and Nemenyi's critical difference.

    Parameters
    ----------
    scores : ndarray of shape (n_datasets, n_methods)
        Every method's score on every dataset (no NaN: the test needs complete blocks).
    methods, datasets : sequence of str
        Names of the columns and rows.
    alpha : float
        Level of both tests.
    higher_is_better : bool

    Returns
    -------
    FriedmanTest
        Not run (``reason`` set) with fewer than 3 methods or 2 datasets; with 2 datasets
        it runs, but its chi-square approximation is rough (Demšar suggests N > 10, k > 5).
    """
    s = np.asarray(scores, dtype=np.float64)
    names, blocks = list(methods), list(datasets)
    if s.shape != (len(blocks), len(names)):
        raise SensorimotorError(
            f"friedman: scores of shape {s.shape} for {len(blocks)} datasets x {len(names)} methods"
        )
    if not np.isfinite(s).all():
        raise SensorimotorError("friedman: every method needs a score on every dataset (found NaN)")
    k, n = len(names), len(blocks)
    mean_ranks = ranks(s, higher_is_better=higher_is_better).mean(axis=0) if n else np.full(k, np.nan)
    if k < 3:
        return _not_run(names, blocks, mean_ranks, alpha, f"{k} method(s) with a score on every dataset; it needs 3")
    if n < 2:
        return _not_run(names, blocks, mean_ranks, alpha, f"{n} dataset(s) with a score of every method; it needs 2")
    if np.all(s == s[:, :1]):
        # Every method scores the same on every dataset: no variance to test (scipy divides by 0).
        chi2, p = 0.0, 1.0
    else:
        res = stats.friedmanchisquare(*s.T)
        chi2, p = float(res.statistic), float(res.pvalue)
    f = iman_davenport(chi2, n, k)
    f_p = 0.0 if math.isinf(f) else float(stats.f.sf(f, k - 1, (k - 1) * (n - 1)))
    cd = nemenyi_critical_difference(k, n, alpha=alpha)
    return FriedmanTest(tuple(names), tuple(blocks), tuple(float(r) for r in mean_ranks), chi2, p, f, f_p, cd, alpha)


def cliques(mean_ranks: Sequence[float], critical_difference: float) -> list[tuple[int, ...]]:
    """Groups of methods not significantly different, as a critical-difference diagram joins them.

    Methods are taken in order of mean rank; each group is a maximal run of consecutive
    methods whose mean ranks span at most ``critical_difference``, and groups of one are
    left out (Demšar 2006, Fig. 1).

    Returns
    -------
    list of tuple of int
        Indices into ``mean_ranks``, each group in rank order.

    Examples
    --------
    >>> cliques([1.0, 2.0, 3.5, 4.0], 1.25)
    [(0, 1), (2, 3)]
    """
    r = np.asarray(mean_ranks, dtype=np.float64)
    order = np.argsort(r, kind="stable")
    groups: list[tuple[int, ...]] = []
    for start in range(order.size):
        end = start
        while end + 1 < order.size and r[order[end + 1]] - r[order[start]] <= critical_difference:
            end += 1
        group = tuple(int(i) for i in order[start : end + 1])
        if len(group) > 1 and not any(set(group) <= set(g) for g in groups):
            groups.append(group)
    return groups
