"""Statistics of the benchmark against hand-computed and textbook values (Demšar 2006)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from sensorimotor.errors import SensorimotorError
from sensorimotor.evaluation.compare import (
    FriedmanTest,
    MeanCI,
    cliques,
    friedman_chi2_from_ranks,
    friedman_nemenyi,
    iman_davenport,
    mean_ci,
    nemenyi_critical_difference,
    ranks,
)

#: Demšar (2006), Table 6: AUC of C4.5, C4.5+m, C4.5+cf and C4.5+m+cf on 14 data sets.
DEMSAR_AUC = np.array(
    [
        [0.763, 0.768, 0.771, 0.798],  # adult (sample)
        [0.599, 0.591, 0.590, 0.569],  # breast cancer
        [0.954, 0.971, 0.968, 0.967],  # breast cancer wisconsin
        [0.628, 0.661, 0.654, 0.657],  # cmc
        [0.882, 0.888, 0.886, 0.898],  # ionosphere
        [0.936, 0.931, 0.916, 0.931],  # iris
        [0.661, 0.668, 0.609, 0.685],  # liver disorders
        [0.583, 0.583, 0.563, 0.625],  # lung cancer
        [0.775, 0.838, 0.866, 0.875],  # lymphography
        [1.000, 1.000, 1.000, 1.000],  # mushroom
        [0.940, 0.962, 0.965, 0.962],  # primary tumor
        [0.619, 0.666, 0.614, 0.669],  # rheum
        [0.972, 0.981, 0.975, 0.975],  # voting
        [0.957, 0.978, 0.946, 0.970],  # wine
    ]
)
DEMSAR_METHODS = ("C4.5", "C4.5+m", "C4.5+cf", "C4.5+m+cf")
#: The paper's average ranks (section 3.2.2; from its unrounded AUCs, so two differ from the
#: ranks of the rounded table by half a rank on one data set).
DEMSAR_MEAN_RANKS = (3.143, 2.000, 2.893, 1.964)


def test_mean_ci_by_hand() -> None:
    ci = mean_ci([0.8, 0.9, 1.0])
    # mean 0.9, sample sd 0.1, t_{0.975, 2} = 4.302653
    assert ci.mean == pytest.approx(0.9)
    assert ci.half_width == pytest.approx(4.302653 * 0.1 / math.sqrt(3), rel=1e-6)
    assert (ci.low, ci.high, ci.n) == (pytest.approx(0.9 - ci.half_width), pytest.approx(0.9 + ci.half_width), 3)
    wide = mean_ci([0.8, 0.9, 1.0], confidence=0.99)
    assert wide.half_width > ci.half_width


def test_mean_ci_edge_cases() -> None:
    assert mean_ci([0.5, 0.5, 0.5]).half_width == 0.0
    one = mean_ci([0.7])
    assert one.mean == 0.7 and math.isnan(one.half_width) and one.n == 1
    none = mean_ci([])
    assert math.isnan(none.mean) and none.n == 0
    assert mean_ci([0.8, float("nan"), 1.0]).n == 2
    with pytest.raises(SensorimotorError, match="confidence"):
        mean_ci([1.0], confidence=1.0)
    ci = mean_ci([0.1, 0.4])
    assert MeanCI.from_json(ci.to_json()) == ci
    assert MeanCI.from_json(one.to_json()).n == 1


def test_ranks_share_ties_and_skip_missing() -> None:
    r = ranks(np.array([[0.9, 0.8, 0.9], [0.5, np.nan, 0.7]]))
    assert r[0].tolist() == [1.5, 3.0, 1.5]
    assert r[1, 0] == 2.0 and math.isnan(r[1, 1]) and r[1, 2] == 1.0
    assert ranks(np.array([[3.0, 1.0, 2.0]]), higher_is_better=False).tolist() == [[3.0, 1.0, 2.0]]
    with pytest.raises(SensorimotorError):
        ranks(np.array([1.0, 2.0]))


def test_demsar_example() -> None:
    # Section 3.2.2 of the paper: the statistic from its average ranks, and the F form.
    chi2 = friedman_chi2_from_ranks(DEMSAR_MEAN_RANKS, 14)
    assert chi2 == pytest.approx(9.28, abs=0.02)
    assert iman_davenport(chi2, 14, 4) == pytest.approx(3.69, abs=0.01)
    # Section 3.2.4: q_0.05 = 2.569 for four classifiers, CD = 1.25.
    q = stats.studentized_range.ppf(0.95, 4, np.inf) / math.sqrt(2)
    assert q == pytest.approx(2.569, abs=5e-4)
    assert nemenyi_critical_difference(4, 14) == pytest.approx(1.25, abs=0.005)
    # The test on the table itself: its ranks (computed by hand from the rounded AUCs) and scipy's
    # tie-corrected statistic.
    t = friedman_nemenyi(DEMSAR_AUC, DEMSAR_METHODS, [f"d{i}" for i in range(14)])
    assert t.ran and t.mean_ranks == pytest.approx((44 / 14, 2.0, 41 / 14, 27 / 14))
    assert t.statistic == pytest.approx(stats.friedmanchisquare(*DEMSAR_AUC.T).statistic)
    assert t.p_value < 0.05 and t.significant
    assert t.critical_difference == pytest.approx(1.25, abs=0.005)
    # C4.5 (3.14) against C4.5+m+cf (1.93): 1.21 < CD, so Nemenyi tells no pair apart at 0.05,
    # as the paper concludes for this data.
    assert t.different_pairs() == []


def test_friedman_equals_the_rank_formula_without_ties() -> None:
    rng = np.random.default_rng(0)
    scores = rng.random((8, 5))
    t = friedman_nemenyi(scores, list("abcde"), [str(i) for i in range(8)])
    assert t.statistic == pytest.approx(friedman_chi2_from_ranks(t.mean_ranks, 8))
    assert t.f_statistic == pytest.approx(iman_davenport(t.statistic, 8, 5))
    assert t.f_p_value == pytest.approx(stats.f.sf(t.f_statistic, 4, 28))


def test_friedman_not_run_says_why() -> None:
    two = friedman_nemenyi(np.array([[0.9, 0.8], [0.7, 0.6]]), ["a", "b"], ["x", "y"])
    assert not two.ran and "2 method(s)" in two.reason and "needs 3" in two.reason
    assert two.line().startswith("Friedman test not run: ")
    one = friedman_nemenyi(np.array([[0.9, 0.8, 0.7]]), ["a", "b", "c"], ["x"])
    assert not one.ran and "1 dataset(s)" in one.reason and one.mean_ranks == (1.0, 2.0, 3.0)
    same = friedman_nemenyi(np.full((3, 3), 0.5), ["a", "b", "c"], ["x", "y", "z"])
    assert same.ran and same.statistic == 0.0 and same.p_value == 1.0
    with pytest.raises(SensorimotorError, match="NaN"):
        friedman_nemenyi(np.array([[0.9, np.nan, 0.7], [0.1, 0.2, 0.3]]), ["a", "b", "c"], ["x", "y"])
    with pytest.raises(SensorimotorError, match="shape"):
        friedman_nemenyi(np.ones((2, 3)), ["a", "b"], ["x", "y"])


def test_clear_winner_is_significant_and_round_trips() -> None:
    scores = np.array([[0.9, 0.5, 0.4, 0.3]] * 12) + np.linspace(0, 0.01, 12)[:, None]
    t = friedman_nemenyi(scores, ["best", "b", "c", "d"], [str(i) for i in range(12)])
    assert t.significant and t.mean_ranks == (1.0, 2.0, 3.0, 4.0)
    assert ("best", "d") in t.different_pairs() and ("best", "b") not in t.different_pairs()
    assert FriedmanTest.from_json(t.to_json()) == t
    assert "chi2 = " in t.line() and "Nemenyi CD = " in t.line()


def test_cliques() -> None:
    assert cliques([1.0, 2.0, 3.5, 4.0], 1.25) == [(0, 1), (2, 3)]
    assert cliques([1.0, 1.5, 2.0], 1.0) == [(0, 1, 2)]
    assert cliques([3.0, 1.0, 2.0], 0.5) == []
    # rank order, not list order; a group inside an earlier one is left out
    assert cliques([2.0, 1.0, 2.4, 3.0], 1.0) == [(1, 0), (0, 2, 3)]
