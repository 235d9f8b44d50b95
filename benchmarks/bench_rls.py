"""Benchmark RLSClassifier's leave-one-out parameter selection against per-lambda solves and scikit-learn.

Same seeded data for every method: 11 balanced classes (Gaussian clusters with overlap) in
d = 50, n training rows and 330 test rows. Each method selects lambda over the same 20-value
grid (the GURLS grid RLSClassifier derives from each kernel's spectrum; computing it is not
timed for the peers) and, for the RBF kernel, sigma over the same 8 widths, by leave-one-out
mean per-class recall, ties going to the larger lambda and then the larger sigma:

(a) RLSClassifier: one eigendecomposition per kernel (the thin SVD of X for the linear
    kernel with n > d), all lambdas from it; the whole ``fit`` is timed.
(b) per-lambda inverse: for every (sigma, lambda) ``A^-1 = inv(K + n lambda I)``,
    ``c = A^-1 Y`` and the LOO residuals ``c_i / (A^-1)_ii`` (the hat-matrix identity
    without a spectrum): O(n^3) per lambda.
(c) scikit-learn: linear: ``RidgeClassifierCV(alphas=n * lambdas, fit_intercept=False,
    scoring="balanced_accuracy")`` (its efficient LOO; alphas given largest first, since it
    keeps the first best). RBF: ``GridSearchCV(KernelRidge(kernel="rbf", gamma=1/sigma^2))``
    on the +-1 one-vs-all targets, scored by accuracy of the argmax; with balanced classes
    LOO accuracy equals LOO macro recall. With ``LeaveOneOut`` up to ``--loo-max`` rows
    (one fit per row and candidate is slow), 5-fold stratified above: then its choice is
    not comparable and is marked so.

"same choice" is "yes" when a LOO method picks our (lambda, sigma), "tie" when it picks
another candidate with our best LOO score (scikit-learn compares raw scores, and equal
macro recalls from different per-class hits can differ in the last bit; RLSClassifier
rounds them to 12 decimals first), "NO" otherwise (exit status 1).

A second table times higy2016's one-vs-one first layer: one binary RBF RLS per pair of
classes, fitted (d) as stacked arrays by ``fit_rbf_batch`` or (e) one ``RLSClassifier.fit``
per pair, on ``--pair-classes`` classes with ``--pair-rows`` training rows each (CY101:
100 objects x 3 sessions; handheld11: 11 objects x 21). "same choice" counts the pairs
whose (lambda, sigma) agree to 1e-9.

    python benchmarks/bench_rls.py            # n = 110, 330, 660, 1001
    python benchmarks/bench_rls.py --only pairs --n-sigmas 26   # the one-vs-one table at GURLS' grid
    python benchmarks/bench_rls.py --smoke    # tiny, for CI

Not collected by pytest (its testpaths are ``tests``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from sensorimotor.models.rls import RLSClassifier, fit_rbf_batch, macro_recall, one_vs_all, rbf_kernel

N_CLASSES = 11


def make_clusters(n_per_class: int, d: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(n, d) rows of 11 overlapping Gaussian clusters and their labels, class-balanced."""
    rng = np.random.default_rng(seed)
    # Centre spacing shrinks with d so that the difficulty does not depend on it.
    centres = np.random.default_rng(12345).normal(scale=0.45 * np.sqrt(50 / d), size=(N_CLASSES, d))
    y = np.repeat(np.arange(N_CLASSES), n_per_class)
    X = centres[y] + rng.normal(size=(y.size, d))
    perm = rng.permutation(y.size)
    return X[perm], y[perm]


@dataclass(frozen=True)
class Choice:
    """A method's selected candidate, its LOO score and its test accuracy."""

    lam: float
    sigma: float | None
    loo: float
    test_acc: float
    comparable: bool = True


def timed(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    """Median wall seconds of ``repeats`` calls and the last result."""
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def _pick(scores: np.ndarray, lambdas: np.ndarray, sigmas: np.ndarray | None) -> tuple[int, int]:
    """Best (sigma index, lambda index): largest score, then lambda, then sigma."""
    s = np.round(scores, 12)
    cand = np.argwhere(s == s.max())
    sig = np.zeros(1) if sigmas is None else sigmas
    j, k = max(cand, key=lambda jk: (lambdas[jk[0], jk[1]], sig[jk[0]]))
    return int(j), int(k)


def per_lambda_inverse(
    X: np.ndarray, y: np.ndarray, Xt: np.ndarray, yt: np.ndarray, lambdas: np.ndarray, sigmas: np.ndarray | None
) -> Choice:
    """Method (b): an explicit inverse per candidate."""
    n = X.shape[0]
    Y = one_vs_all(y, N_CLASSES)
    kernels = [X @ X.T] if sigmas is None else [rbf_kernel(X, sigma=s) for s in sigmas]
    scores = np.empty(lambdas.shape)
    coefs: dict[tuple[int, int], np.ndarray] = {}
    eye = np.eye(n)
    for j, K in enumerate(kernels):
        for k, lam in enumerate(lambdas[j]):
            Ainv = np.linalg.inv(K + n * lam * eye)
            c = Ainv @ Y
            scores[j, k] = macro_recall(y, Y - c / np.diag(Ainv)[:, None], N_CLASSES)
            coefs[j, k] = c
    j, k = _pick(scores, lambdas, sigmas)
    Kt = Xt @ X.T if sigmas is None else rbf_kernel(Xt, X, sigma=sigmas[j])
    acc = float(np.mean(np.argmax(Kt @ coefs[j, k], axis=1) == yt))
    return Choice(float(lambdas[j, k]), None if sigmas is None else float(sigmas[j]), float(scores[j, k]), acc)


def sklearn_linear(X: np.ndarray, y: np.ndarray, Xt: np.ndarray, yt: np.ndarray, lambdas: np.ndarray) -> Choice:
    """Method (c), linear: RidgeClassifierCV's LOO with macro recall."""
    from sklearn.linear_model import RidgeClassifierCV

    n = X.shape[0]
    alphas = n * lambdas[0][::-1]  # largest first: it keeps the first of equal scores
    m = RidgeClassifierCV(alphas=alphas, fit_intercept=False, scoring="balanced_accuracy").fit(X, y)
    return Choice(float(m.alpha_) / n, None, float(m.best_score_), float(m.score(Xt, yt)))


def sklearn_rbf(
    X: np.ndarray,
    y: np.ndarray,
    Xt: np.ndarray,
    yt: np.ndarray,
    lambdas: np.ndarray,
    sigmas: np.ndarray,
    loo: bool,
) -> Choice:
    """Method (c), RBF: GridSearchCV over KernelRidge, LOO or 5-fold."""
    from sklearn.kernel_ridge import KernelRidge
    from sklearn.model_selection import GridSearchCV, LeaveOneOut, StratifiedKFold

    n = X.shape[0]
    # One candidate per grid entry, ordered largest lambda (then sigma) first: GridSearchCV
    # keeps the first of equal mean scores.
    cands = sorted(
        ((float(lambdas[j, k]), float(s)) for j, s in enumerate(sigmas) for k in range(lambdas.shape[1])),
        reverse=True,
    )
    grid = [{"alpha": [n * lam], "gamma": [1.0 / s**2]} for lam, s in cands]

    def argmax_accuracy(est: Any, Xv: np.ndarray, Yv: np.ndarray) -> float:
        return float(np.mean(np.argmax(est.predict(Xv), axis=1) == np.argmax(Yv, axis=1)))

    Y = one_vs_all(y, N_CLASSES)
    cv = LeaveOneOut() if loo else list(StratifiedKFold(5, shuffle=True, random_state=0).split(X, y))
    gs = GridSearchCV(KernelRidge(kernel="rbf"), grid, scoring=argmax_accuracy, cv=cv, n_jobs=1).fit(X, Y)
    lam = gs.best_params_["alpha"] / n
    sigma = 1.0 / np.sqrt(gs.best_params_["gamma"])
    acc = float(np.mean(np.argmax(gs.predict(Xt), axis=1) == yt))
    return Choice(float(lam), float(sigma), float(gs.best_score_), acc, comparable=loo)


def _agreement(ours: RLSClassifier, c: Choice) -> str:
    if not c.comparable:
        return "n/a (5-fold)"
    if np.isclose(c.lam, ours.lambda_, rtol=1e-9) and (c.sigma is None or np.isclose(c.sigma, ours.sigma_, rtol=1e-9)):
        return "yes"
    j = 0 if c.sigma is None else int(np.argmin(np.abs(ours.sigmas_ - c.sigma)))
    k = int(np.argmin(np.abs(ours.lambdas_[j] - c.lam)))
    return "tie" if abs(ours.loo_scores_[j, k] - ours.loo_scores_.max()) < 1e-9 else "NO"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add = parser.add_argument
    add("--sizes", type=int, nargs="+", default=[110, 330, 660, 1001], help="training rows (multiples of 11)")
    add("--dims", type=int, default=50)
    add("--n-lambdas", type=int, default=20)
    add("--n-sigmas", type=int, default=8)
    add("--loo-max", type=int, default=110, help="largest n for LeaveOneOut GridSearchCV (5-fold above)")
    add("--repeats", type=int, default=3, help="timed calls per method (median)")
    add("--seed", type=int, default=0)
    add("--pair-classes", type=int, nargs="+", default=[11, 100], help="classes of the one-vs-one table")
    add("--pair-rows", type=int, nargs="+", default=[21, 3], help="training rows per class, one per --pair-classes")
    add("--only", choices=["selection", "pairs"], default=None, help="run one of the two tables")
    add("--smoke", action="store_true", help="a tiny run (n = 44, d = 10, small grids) to check it works")
    args = parser.parse_args(argv)
    if args.smoke:
        args.sizes, args.dims, args.n_lambdas, args.n_sigmas, args.repeats, args.loo_max = [44], 10, 6, 3, 1, 44
        args.pair_classes, args.pair_rows = [6], [4]
    if len(args.pair_classes) != len(args.pair_rows):
        parser.error("--pair-classes and --pair-rows need as many values")

    threads = os.environ.get("OMP_NUM_THREADS", "unset")
    print(
        f"data: 11 balanced classes, d = {args.dims}, 330 test rows; {args.n_lambdas} lambdas, "
        f"{args.n_sigmas} sigmas (RBF); {os.cpu_count()} CPUs, OMP_NUM_THREADS={threads}",
        file=sys.stderr,
    )
    Xt, yt = make_clusters(30, args.dims, args.seed + 1)
    status = 0
    header = (
        "| n | method | wall s (median) | vs RLSClassifier | lambda | sigma | LOO macro recall | test accuracy "
        "| same choice |\n|---|---|---|---|---|---|---|---|---|"
    )
    for kernel in ("linear", "rbf") if args.only != "pairs" else ():
        print(f"\n### {kernel} kernel\n\n{header}")
        for n in args.sizes:
            X, y = make_clusters(max(1, n // N_CLASSES), args.dims, args.seed)
            n = X.shape[0]
            rls_kw: dict[str, Any] = {"n_lambdas": args.n_lambdas}
            if kernel == "rbf":
                rls_kw["n_sigmas"] = args.n_sigmas
            t_ours, ours = timed(
                lambda X=X, y=y, kw=rls_kw, ker=kernel: RLSClassifier(ker, **kw).fit(X, y), args.repeats
            )
            lambdas, sigmas = ours.lambdas_, ours.sigmas_
            mine = Choice(ours.lambda_, ours.sigma_, float(ours.loo_scores_.max()), float(ours.score(Xt, yt)))
            rows: list[tuple[str, float, Choice, str]] = [("(a) RLSClassifier, eigendecomposition", t_ours, mine, "")]
            t_b, cb = timed(
                lambda X=X, y=y, lam=lambdas, sig=sigmas: per_lambda_inverse(X, y, Xt, yt, lam, sig), args.repeats
            )
            rows.append(("(b) inverse per lambda", t_b, cb, _agreement(ours, cb)))
            if kernel == "linear":
                t_c, cc = timed(lambda X=X, y=y, lam=lambdas: sklearn_linear(X, y, Xt, yt, lam), args.repeats)
                rows.append(("(c) sklearn RidgeClassifierCV (LOO)", t_c, cc, _agreement(ours, cc)))
            else:
                loo = n <= args.loo_max
                reps = args.repeats if n <= 2 * args.loo_max else 1
                t_c, cc = timed(
                    lambda X=X, y=y, lam=lambdas, sig=sigmas, loo=loo: sklearn_rbf(X, y, Xt, yt, lam, sig, loo), reps
                )
                name = "LOO" if loo else "5-fold"
                rows.append((f"(c) sklearn GridSearchCV(KernelRidge), {name}", t_c, cc, _agreement(ours, cc)))
            for name, t, c, same in rows:
                if same == "NO":
                    status = 1
                sig = "" if c.sigma is None else f"{c.sigma:.4g}"
                print(
                    f"| {n} | {name} | {t:.3f} | {t / t_ours:.1f}x | {c.lam:.4g} | {sig} | {c.loo:.4f} "
                    f"| {c.test_acc:.4f} | {same} |"
                )
    if args.only == "selection":
        return status
    if args.only is None:
        print("\n'vs RLSClassifier' is the method's time over RLSClassifier's (higher: RLSClassifier is faster).")
    status |= bench_pairs(args.pair_classes, args.pair_rows, args.dims, args.n_lambdas, args.n_sigmas, args.seed)
    return status


def bench_pairs(classes: list[int], rows: list[int], d: int, n_lambdas: int, n_sigmas: int, seed: int) -> int:
    """The one-vs-one layer, batched against one fit per pair (same data, same run); 1 if they disagree."""
    print(
        "\n### one-vs-one RBF layer (higy2016's hierarchical binary)\n\n| classes | rows per class | pairs "
        "| method | wall s | vs batched | same choice |\n|---|---|---|---|---|---|---|"
    )
    status = 0
    for T, r in zip(classes, rows, strict=True):
        rng = np.random.default_rng(seed)
        centres = rng.normal(0.0, 1.0, size=(T, d))
        X = np.repeat(centres, r, axis=0) + rng.normal(0.0, 1.0, size=(T * r, d))
        codes = np.repeat(np.arange(T), r)
        pairs = np.array([(i, j) for i in range(T) for j in range(i + 1, T)])
        idx = np.stack([np.flatnonzero((codes == i) | (codes == j)) for i, j in pairs])
        t0 = time.perf_counter()
        batch = fit_rbf_batch(
            X[idx], (codes[idx] == pairs[:, 1:2]).astype(np.int64), pairs, n_lambdas=n_lambdas, n_sigmas=n_sigmas
        )
        t_batch = time.perf_counter() - t0
        t0 = time.perf_counter()
        single = [
            RLSClassifier("rbf", n_lambdas=n_lambdas, n_sigmas=n_sigmas).fit(X[rows_p], codes[rows_p]) for rows_p in idx
        ]
        t_single = time.perf_counter() - t0
        same = sum(
            bool(np.isclose(m.lambda_, batch.lambda_[p], rtol=1e-9) and np.isclose(m.sigma_, batch.sigma[p], rtol=1e-9))
            for p, m in enumerate(single)
        )
        if same != len(pairs):
            status = 1
        agree = f"{same}/{len(pairs)}"
        print(f"| {T} | {r} | {len(pairs)} | (d) fit_rbf_batch | {t_batch:.3f} | 1.0x | {agree} |")
        slower = t_single / t_batch
        print(f"| {T} | {r} | {len(pairs)} | (e) RLSClassifier per pair | {t_single:.3f} | {slower:.1f}x | |")
    return status


if __name__ == "__main__":
    sys.exit(main())
