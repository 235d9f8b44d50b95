"""RLSClassifier and its spectral path: LOO identities, GURLS' grids, selection, saving."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

from sensorimotor.features.distances import squared_distances
from sensorimotor.models.rls import (
    LAMBDA_FLOOR,
    RLSClassifier,
    fit_rbf_batch,
    kernel_spectrum,
    lambda_grid,
    linear_spectrum,
    loo_residuals,
    loo_tie_tolerance,
    macro_recall,
    one_vs_all,
    prediction_credit,
    rbf_kernel,
    sigma_grid,
)

LAMBDAS = np.array([1e-4, 1e-2, 0.3])


def _blobs(n_per: int = 8, n_classes: int = 3, d: int = 4, spread: float = 0.6, seed: int = 0):
    rng = np.random.default_rng(seed)
    centres = rng.normal(scale=2.0, size=(n_classes, d))
    y = np.repeat(np.arange(n_classes), n_per)
    return centres[y] + rng.normal(scale=spread, size=(y.size, d)), y


def _brute_loo(K: np.ndarray, Y: np.ndarray, lam: float) -> np.ndarray:
    """Drop row i, solve with the full-n regulariser, predict row i: residuals (n, T)."""
    n = K.shape[0]
    out = np.empty_like(Y)
    for i in range(n):
        keep = np.arange(n) != i
        c = np.linalg.solve(K[np.ix_(keep, keep)] + n * lam * np.eye(n - 1), Y[keep])
        out[i] = Y[i] - K[i, keep] @ c
    return out


@pytest.mark.parametrize("kernel", ["linear", "rbf"])
def test_loo_residuals_equal_brute_force_refits(kernel: str) -> None:
    X, y = _blobs(n_per=6, n_classes=3, d=5)
    K = X @ X.T if kernel == "linear" else rbf_kernel(X, sigma=2.0)
    Y = one_vs_all(y, 3)
    R = loo_residuals(K, Y, LAMBDAS)
    assert R.shape == (3, 18, 3)
    for j, lam in enumerate(LAMBDAS):
        np.testing.assert_allclose(R[j], _brute_loo(K, Y, lam), rtol=0, atol=1e-8)


def test_path_equals_solve() -> None:
    from sensorimotor.models.rls import _spectral_path

    X, y = _blobs(d=5)
    Y = one_vs_all(y, 3)
    for K in (X @ X.T, rbf_kernel(X, sigma=1.5)):
        C, _ = _spectral_path(kernel_spectrum(K), Y, LAMBDAS, loo=False)
        n = K.shape[0]
        for j, lam in enumerate(LAMBDAS):
            np.testing.assert_allclose(C[j], np.linalg.solve(K + n * lam * np.eye(n), Y), rtol=1e-8, atol=1e-8)


def test_thin_linear_spectrum_equals_kernel_form() -> None:
    # n > d: the SVD path (with the zero-eigenvalue complement) gives the kernel results.
    from sensorimotor.models.rls import _spectral_path

    X, y = _blobs(n_per=7, d=3)
    Y = one_vs_all(y, 3)
    thin = linear_spectrum(X)
    assert thin.thin and thin.vectors.shape == (21, 3) and thin.rank == 3
    C, R = _spectral_path(thin, Y, LAMBDAS, loo=True)
    kernel_C, _ = _spectral_path(kernel_spectrum(X @ X.T), Y, LAMBDAS, loo=False)
    np.testing.assert_allclose(C, kernel_C, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(R, loo_residuals(X @ X.T, Y, LAMBDAS), rtol=1e-8, atol=1e-8)
    full = kernel_spectrum(X @ X.T)
    assert full.rank == 3
    np.testing.assert_allclose(full.values[:3], thin.values, rtol=1e-10)
    assert np.all(full.values >= 0)


def test_lambda_grid_as_gurls() -> None:
    L = np.array([50.0, 4.0, 1e-3, 0.0])
    g = lambda_grid(L, 10, n_lambdas=20)
    assert g.shape == (20,) and np.all(np.diff(g) > 0)
    lmin = max(min(50.0 * 1e-8, 1e-3), LAMBDA_FLOOR)
    assert lmin == LAMBDA_FLOOR
    np.testing.assert_allclose(g[[0, -1]], [lmin / 10, 50.0 / 10])
    np.testing.assert_allclose(np.diff(np.log(g)), np.log(50.0 / lmin) / 19)
    # L_r below the relative floor: L_r wins over 1e-8 * L_1, as long as above 200 sqrt(eps).
    big = lambda_grid(np.array([1e6, 5e-3]), 4, n_lambdas=3, rank=2)
    np.testing.assert_allclose(big, np.geomspace(5e-3, 1e6, 3) / 4)
    rel = lambda_grid(np.array([1e6, 5.0]), 4, n_lambdas=2)
    np.testing.assert_allclose(rel, [1e-2 / 4, 1e6 / 4])
    assert np.all(lambda_grid(np.zeros(3), 3, n_lambdas=4) == LAMBDA_FLOOR / 3)


def test_sigma_grid_as_gurls() -> None:
    X, _ = _blobs(n_per=10, d=3)
    D = squared_distances(X)
    assert np.all(np.diag(D) == 0) and np.allclose(D, D.T)
    np.testing.assert_allclose(D, ((X[:, None] - X[None]) ** 2).sum(-1), atol=1e-10)
    s = sigma_grid(D, n_sigmas=26)
    pairs = np.sort(D[np.triu_indices(30, 1)])
    assert s.shape == (26,) and np.all(np.diff(s) > 0)
    np.testing.assert_allclose(s[[0, -1]], np.sqrt([pairs[int(0.01 * pairs.size)], pairs[-1]]))
    np.testing.assert_allclose(s, np.geomspace(s[0], s[-1], 26))
    assert np.all(sigma_grid(np.zeros((3, 3)), n_sigmas=2) == 1.0)


def test_fitted_grids_are_the_spectrum_grids() -> None:
    X, y = _blobs()
    n = X.shape[0]
    lin = RLSClassifier().fit(X, y)
    np.testing.assert_allclose(lin.lambdas_[0], lambda_grid(np.linalg.eigvalsh(X @ X.T), n))
    rbf = RLSClassifier("rbf", n_sigmas=3, n_lambdas=4).fit(X, y)
    np.testing.assert_allclose(rbf.sigmas_, sigma_grid(squared_distances(X), n_sigmas=3))
    for j, s in enumerate(rbf.sigmas_):
        ev = np.linalg.eigvalsh(rbf_kernel(X, sigma=s))
        np.testing.assert_allclose(rbf.lambdas_[j], lambda_grid(ev, n, n_lambdas=4), rtol=1e-8)
    assert rbf.loo_scores_.shape == (3, 4) and lin.loo_scores_.shape == (1, 20) and lin.sigma_ is None


def test_learns_separable_problem() -> None:
    X, y = _blobs(n_per=10, n_classes=4, spread=0.3)
    Xt, yt = _blobs(n_per=5, n_classes=4, spread=0.3, seed=0)
    for kernel in ("linear", "rbf"):
        m = RLSClassifier(kernel, n_sigmas=5, n_lambdas=8).fit(X, y)
        assert m.score(X, y) == 1.0 and m.score(Xt, yt) == 1.0
        assert m.decision_function(X).shape == (40, 4)
        assert m.loo_scores_.max() == 1.0


def test_rbf_beats_linear_on_xor() -> None:
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, size=(80, 2))
    y = np.where(X[:, 0] * X[:, 1] > 0, "same", "diff")
    Xt = rng.uniform(-1, 1, size=(200, 2))
    yt = np.where(Xt[:, 0] * Xt[:, 1] > 0, "same", "diff")
    lin = RLSClassifier().fit(X, y)
    rbf = RLSClassifier("rbf", n_sigmas=8, n_lambdas=10).fit(X, y)
    assert lin.score(Xt, yt) < 0.7 < 0.9 < rbf.score(Xt, yt)
    d = rbf.decision_function(Xt)
    assert d.shape == (200,) and np.array_equal(rbf.classes_[(d > 0).astype(int)], rbf.predict(Xt))


def test_selection_maximises_loo_macro_recall() -> None:
    # Imbalanced classes: the choice follows the mean per-class recall, not accuracy.
    rng = np.random.default_rng(3)
    X = np.vstack([rng.normal(0, 1, (24, 3)), rng.normal(1.2, 1, (6, 3))])
    y = np.repeat([0, 1], [24, 6])
    m = RLSClassifier("rbf", n_sigmas=4, n_lambdas=6).fit(X, y)
    Y = one_vs_all(y, 2)
    accuracy = np.empty_like(m.loo_scores_)
    for j, s in enumerate(m.sigmas_):
        R = loo_residuals(rbf_kernel(X, sigma=s), Y, m.lambdas_[j])
        np.testing.assert_allclose(m.loo_scores_[j], macro_recall(y, Y[None] - R), atol=1e-12)
        accuracy[j] = (np.argmax(Y[None] - R, axis=-1) == y).mean(axis=1)
    chosen = np.unravel_index(np.argmax(m.loo_scores_), m.loo_scores_.shape)
    assert accuracy[chosen] < accuracy.max()  # on this data, LOO accuracy would choose otherwise
    best = m.loo_scores_.max()
    ties = np.argwhere(np.isclose(m.loo_scores_, best, rtol=0, atol=1e-12))
    lam_top = max(m.lambdas_[j, k] for j, k in ties)
    assert m.lambda_ == lam_top
    assert m.sigma_ == max(m.sigmas_[j] for j, k in ties if m.lambdas_[j, k] == lam_top)
    # macro recall on its own: recalls 1/2 and 1 -> 0.75 (accuracy would be 2/3)
    scores = one_vs_all(np.array([0, 1, 1]), 2)
    assert macro_recall(np.array([0, 0, 1]), scores) == pytest.approx(0.75)


def test_rounding_level_differences_are_ties_credited_evenly() -> None:
    scores = np.array([[1.0, 1.0 + 2e-15, -1.0], [0.2, 0.9, 0.9], [0.5, 0.1, 0.4]])
    credit = prediction_credit(scores, np.array([0, 1, 0]), tolerance=1e-14)
    np.testing.assert_array_equal(credit, [0.5, 0.5, 1.0])
    assert prediction_credit(scores, np.array([2, 0, 1]), tolerance=1e-14).tolist() == [0.0, 0.0, 0.0]
    # Without a tolerance only exact ties are ties.
    np.testing.assert_array_equal(prediction_credit(scores, np.array([0, 1, 0])), [0.0, 0.5, 1.0])
    # The tolerance grows as lambda shrinks (the amplification 1 + L_1 / (n lambda)) and with |R|.
    R = np.ones((2, 4, 3))
    tol = loo_tie_tolerance(R, 10.0, np.array([1e-6, 10.0]))
    assert tol.shape == (2, 4, 1) and tol[0, 0, 0] / tol[1, 0, 0] == pytest.approx((1 + 1e7) / 2)


def test_selection_does_not_depend_on_the_order_of_identical_rows() -> None:
    # Every row equal: each leave-one-out prediction is an exact tie or a miss in exact
    # arithmetic, and its computed sign is rounding noise that the row order changes.
    rng = np.random.default_rng(13)
    X = np.repeat(rng.normal(size=(1, 5)), 13, axis=0)
    y = np.array(["lid"] * 7 + ["mug"] * 6)
    fits = [RLSClassifier("rbf", n_lambdas=9, n_sigmas=7).fit(X[p], y[p]) for p in (np.arange(13), rng.permutation(13))]
    assert fits[0].lambda_ == fits[1].lambda_ and fits[0].sigma_ == fits[1].sigma_
    np.testing.assert_array_equal(fits[0].loo_scores_, fits[1].loo_scores_)
    # lid rows: 6 lid and 6 mug left, a tie (credit 1/2); mug rows: lid is the majority, a miss.
    assert np.all(fits[0].loo_scores_ == 0.25)


def test_ties_go_to_the_larger_lambda() -> None:
    X, y = _blobs(n_per=6, spread=0.1)
    m = RLSClassifier(lambdas=[1e-5, 1e-3, 1e-1]).fit(X, y)
    assert np.all(m.loo_scores_ == 1.0) and m.lambda_ == 1e-1
    n = X.shape[0]
    np.testing.assert_allclose(m.dual_coef_, np.linalg.solve(X @ X.T + n * 0.1 * np.eye(n), one_vs_all(y, 3)))


def test_bad_inputs() -> None:
    X, y = _blobs()
    for bad, match in [
        ({"kernel": "poly"}, "linear, rbf"),
        ({"n_lambdas": 0}, "n_lambdas"),
        ({"n_sigmas": 1.5, "kernel": "rbf"}, "n_sigmas"),
        ({"lambdas": [1e-3, -1.0]}, "lambdas"),
        ({"lambdas": []}, "lambdas"),
        ({"kernel": "rbf", "sigmas": [0.0]}, "sigmas"),
        ({"kernel": "rbf", "sigmas": [np.nan]}, "sigmas"),
    ]:
        with pytest.raises((TypeError, ValueError), match=match):  # check_scalar: TypeError for 1.5
            RLSClassifier(**bad).fit(X, y)
    with pytest.raises(ValueError, match="at least 2 classes"):
        RLSClassifier().fit(X, np.zeros(len(y)))
    with pytest.raises(ValueError, match="NaN"):
        RLSClassifier().fit(np.where(X > 1, np.nan, X), y)
    with pytest.raises(NotFittedError):
        RLSClassifier().predict(X)
    m = RLSClassifier().fit(X, y)
    with pytest.raises(ValueError, match="features"):
        m.predict(X[:, :2])
    with pytest.raises(ValueError, match="square"):
        loo_residuals(X, one_vs_all(y, 3), LAMBDAS)


@pytest.mark.parametrize("kernel", ["linear", "rbf"])
def test_arrays_round_trip(kernel: str) -> None:
    X, y = _blobs()
    labels = np.array(["cup", "ball", "can"], dtype=object)[y]
    m = RLSClassifier(kernel, n_sigmas=3, n_lambdas=5, lambdas=None).fit(X, labels)
    arrays, meta = m.to_arrays()
    back = RLSClassifier.from_arrays({k: v.copy() for k, v in arrays.items()}, json.loads(json.dumps(meta)))
    Xq = _blobs(seed=5)[0]
    assert np.array_equal(back.predict(Xq), m.predict(Xq))
    assert np.array_equal(back.decision_function(Xq), m.decision_function(Xq))
    assert back.lambda_ == m.lambda_ and back.sigma_ == m.sigma_ and back.get_params() == m.get_params()
    assert all(v.dtype != object for v in arrays.values())
    num = RLSClassifier(kernel, n_sigmas=2, n_lambdas=3, lambdas=(0.1, 0.2)).fit(X, y)
    a2, m2 = num.to_arrays()
    assert np.array_equal(RLSClassifier.from_arrays(a2, json.loads(json.dumps(m2))).predict(Xq), num.predict(Xq))
    with pytest.raises(ValueError, match="dual_coef"):
        RLSClassifier.from_arrays({**arrays, "dual_coef": arrays["dual_coef"][:3]}, meta)
    with pytest.raises(ValueError, match="lacks key 'X_fit'"):
        RLSClassifier.from_arrays({k: v for k, v in arrays.items() if k != "X_fit"}, meta)
    with pytest.raises(ValueError, match="unexpected key"):
        RLSClassifier.from_arrays({**arrays, "extra": np.zeros(1)}, meta)
    with pytest.raises(ValueError, match="format"):
        RLSClassifier.from_arrays(arrays, {**meta, "format": "other"})


@pytest.mark.parametrize("n_rows", [6, 13])
def test_batch_fit_chooses_and_scores_as_single_fits(n_rows: int) -> None:
    rng = np.random.default_rng(n_rows)
    P, d = 30, 5
    X = rng.normal(size=(P, n_rows, d))
    codes = np.zeros((P, n_rows), dtype=np.int64)
    codes[:, n_rows // 2 :] = 1
    X[codes == 1] += rng.uniform(0.0, 1.5, size=(P, 1, 1)).repeat(n_rows, axis=1)[codes == 1]
    X[3] = X[3, :1]  # all rows equal: no positive distance, a zero-rank corner
    classes = np.tile(np.array(["lid", "mug"]), (P, 1))
    batch = fit_rbf_batch(X, codes, classes, n_lambdas=9, n_sigmas=7)
    query = rng.normal(size=(4, d))
    scores = batch.scores(query)
    models = batch.models({"n_lambdas": 9, "n_sigmas": 7})
    for p in range(P):
        single = RLSClassifier("rbf", n_lambdas=9, n_sigmas=7).fit(X[p], classes[p][codes[p]])
        assert batch.lambda_[p] == pytest.approx(single.lambda_, rel=1e-10)
        assert batch.sigma[p] == pytest.approx(single.sigma_, rel=1e-10)
        assert np.allclose(batch.loo_scores[p], single.loo_scores_, atol=1e-12)
        assert np.allclose(batch.dual_coef[p], single.dual_coef_, atol=1e-9)
        assert np.allclose(scores[p], single._scores(query), atol=1e-9)
        K = rbf_kernel(X[p], sigma=single.sigma_)
        assert np.allclose(batch.loo_residuals[p], loo_residuals(K, one_vs_all(codes[p], 2), [single.lambda_])[0])
        assert list(models[p].classes_) == ["lid", "mug"]
        assert np.array_equal(models[p].predict(query), single.predict(query))


@pytest.mark.parametrize("kernel, other", [("linear", "rbf"), ("rbf", "linear")])
def test_scores_follow_the_fitted_kernel_after_set_params(kernel: str, other: str) -> None:
    X, y = _blobs()
    clf = RLSClassifier(kernel, n_lambdas=5, n_sigmas=3).fit(X, y)
    before = clf.decision_function(X)
    clf.set_params(kernel=other)
    assert clf.kernel_ == kernel and np.array_equal(clf.decision_function(X), before)
