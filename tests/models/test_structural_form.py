"""Chain-form order discovery (Kemp-Tenenbaum) and spectral seriation on synthetic similarities."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import spearmanr
from sklearn.utils.estimator_checks import parametrize_with_checks

from sensorimotor.errors import SensorimotorError
from sensorimotor.models.structural_form import (
    ChainFormOrder,
    SpectralSeriation,
    _block_sums,
    _objective,
    similarity_to_covariance,
)


def banded(n: int, width: float, noise: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A similarity that decays with the distance between hidden coordinates, rows shuffled."""
    rng = np.random.default_rng(seed)
    coord = rng.permutation(n)
    R = np.exp(-np.abs(coord[:, None] - coord[None, :]) / width) + noise * rng.random((n, n))
    return R, coord


def brute_force_F(S: np.ndarray, labels: np.ndarray, a: np.ndarray, w: float, s: float) -> float:
    """log|P| - tr(S P) from the full graph precision (objects + cluster nodes)."""
    n, K = S.shape[0], int(labels.max()) + 1
    J = np.zeros((n + K, n + K))
    for e, weight in enumerate(a):
        i, j = n + e, n + e + 1
        J[[i, j], [i, j]] += weight
        J[i, j] -= weight
        J[j, i] -= weight
    for i, c in enumerate(labels):
        J[i, i] += w + s
        J[n + c, n + c] += w
        J[i, n + c] -= w
        J[n + c, i] -= w
    P = np.linalg.inv(np.linalg.inv(J)[:n, :n])
    return float(np.linalg.slogdet(P)[1] - np.trace(S @ P))


def test_likelihood_and_gradient_match_the_full_graph() -> None:
    rng = np.random.default_rng(0)
    labels = np.array([0, 0, 1, 2, 2, 2, 3, 1, 3, 0])
    A = rng.normal(size=(10, 20))
    S = A @ A.T / 20
    K = 4
    sizes = np.bincount(labels).astype(float)
    M = _block_sums(S, labels, K)
    a, w, s = rng.uniform(0.5, 3.0, K - 1), 1.7, 0.8
    f_value, ga, gw, gs = _objective(sizes, M, float(np.trace(S)), a, w, s, 1000.0, True)
    assert f_value == pytest.approx(brute_force_F(S, labels, a, w, s), rel=1e-10)
    h = 1e-6
    for e in range(K - 1):
        d = np.eye(K - 1)[e] * h
        num = (brute_force_F(S, labels, a + d, w, s) - brute_force_F(S, labels, a - d, w, s)) / (2 * h)
        assert ga[e] == pytest.approx(num, rel=1e-5, abs=1e-7)
    num_w = (brute_force_F(S, labels, a, w + h, s) - brute_force_F(S, labels, a, w - h, s)) / (2 * h)
    num_s = (brute_force_F(S, labels, a, w, s + h) - brute_force_F(S, labels, a, w, s - h)) / (2 * h)
    assert gw == pytest.approx(num_w, rel=1e-5) and gs == pytest.approx(num_s, rel=1e-5)


@pytest.mark.parametrize("n", [12, 30])
def test_chain_search_recovers_a_banded_order_and_never_loses_score(n: int) -> None:
    R, coord = banded(n, width=3.0, noise=0.05, seed=n)
    est = ChainFormOrder(random_state=1).fit(R)
    # the order up to reversal: |rho| = 1 between path position and the hidden coordinate
    assert abs(spearmanr(est.labels_, coord)[0]) > 0.99
    hist = est.score_history_
    # one entry per accepted split (and one for the final reversal pass when it gained)
    assert est.n_clusters_ >= 2 and hist.size in (est.n_clusters_, est.n_clusters_ + 1)
    assert np.all(np.diff(hist) > est.tol), "every accepted step must raise the posterior"
    assert est.score_ == hist[-1]
    assert sorted(np.concatenate(est.clusters_).tolist()) == list(range(n))
    assert est.edge_lengths_.shape == (est.n_clusters_ - 1,) and np.all(est.edge_lengths_ > 0)


def test_chain_search_groups_identical_objects_and_is_seeded() -> None:
    # three groups of identical objects on a line: a, a, a, b, b, b, c, c, c (shuffled)
    rng = np.random.default_rng(4)
    group = rng.permutation(np.repeat([0, 1, 2], 3))
    base = np.array([[1.0, 0.5, 0.1], [0.5, 1.0, 0.5], [0.1, 0.5, 1.0]])
    R = base[np.ix_(group, group)] * 10
    est = ChainFormOrder(random_state=0).fit(R)
    assert est.n_clusters_ == 3
    assert {tuple(sorted(group[c].tolist())) for c in est.clusters_} == {(0, 0, 0), (1, 1, 1), (2, 2, 2)}
    # the middle group sits in the middle of the path
    assert set(group[est.clusters_[1]].tolist()) == {1}
    again = ChainFormOrder(random_state=0).fit(R)
    assert np.array_equal(again.labels_, est.labels_) and again.score_ == est.score_


def test_a_high_cluster_cost_keeps_one_cluster() -> None:
    R, _ = banded(8, width=2.0, noise=0.05, seed=2)
    est = ChainFormOrder(cluster_cost=1e9).fit(R)
    assert est.n_clusters_ == 1 and est.score_history_.size == 1


def test_spectral_seriation_recovers_the_band() -> None:
    R, coord = banded(40, width=4.0, noise=0.05, seed=5)
    est = SpectralSeriation().fit(R)
    assert abs(spearmanr(est.labels_, coord)[0]) > 0.99
    assert est.n_clusters_ == 40 and est.fiedler_.shape == (40,)


def test_similarity_to_covariance_and_bad_input() -> None:
    # symmetrised, diagonal = the largest similarity, shifted and scaled to [0, 1]
    R = np.array([[0.0, 3.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    S = similarity_to_covariance(R, psd=False)
    assert np.allclose(S, [[1.0, 1.0, 0.5], [1.0, 1.0, 0.0], [0.5, 0.0, 1.0]])
    # not positive semidefinite before the projection, positive semidefinite after it
    R = np.array([[0.0, 4.0, 1.0], [2.0, 0.0, 3.0], [1.0, 3.0, 0.0]])
    raw = similarity_to_covariance(R, psd=False)
    assert np.allclose(raw, raw.T) and np.allclose(np.diag(raw), 1.0) and np.linalg.eigvalsh(raw).min() < 0
    S = similarity_to_covariance(R)
    assert np.allclose(S, S.T) and np.linalg.eigvalsh(S).min() >= -1e-10
    with pytest.raises(SensorimotorError, match="square"):
        ChainFormOrder().fit(np.ones((2, 3)))
    with pytest.raises(ValueError, match="NaN"):
        SpectralSeriation().fit(np.full((3, 3), np.nan))
    with pytest.raises(SensorimotorError, match="n_features"):
        ChainFormOrder(n_features=0).fit(np.eye(3))


# The clustering checks feed feature vectors (n, 2) to these pairwise estimators, which take a
# square similarity matrix: they are expected to fail.
_PAIRWISE_ONLY = {"check_clustering": "fits a square similarity matrix, not feature vectors"}


@parametrize_with_checks(
    [ChainFormOrder(max_clusters=3, n_seed_pairs=0, max_move_sweeps=1, max_reversal_passes=1), SpectralSeriation()],
    expected_failed_checks=lambda est: _PAIRWISE_ONLY,
)
def test_scikit_learn_estimator_checks(estimator: object, check: object) -> None:
    check(estimator)  # type: ignore[operator]
