"""Benchmark SOMQuantizer against MiniSom: training time, quantisation error, BMU mapping.

Same seeded data for both (log-spectrogram-like columns: a mixture of smooth spectral
envelopes with per-frame loudness, noise and silent frames), a 6x6 map, 5 epochs over the
same random fifth of the vectors (the sinapov2011 setting). MiniSom runs ``train_random``
with ``num_iteration = n_epochs * n_sample``, learning rate 0.7 decaying linearly to 0
and sigma 3 decaying linearly to 1 (``linear_decay_to_zero`` / ``linear_decay_to_one``:
MiniSom has no schedule that ends below 1), a Gaussian neighbourhood and its own PCA
initialisation. SOMQuantizer is timed as a whole ``fit`` (sampling, PCA initialisation,
training and the training-sample error), first with its default schedule (sigma 3 -> 0.5,
exponential) and then with ``sigma_final=1`` as the like-for-like row. Quantisation
errors are on the full data. The first SOMQuantizer call includes numba compilation (a
fresh numba cache directory is used unless ``--warm-cache``).

Target (shared/specs/performance.md): training >= 30x faster than MiniSom at equal or
lower quantisation error; BMU mapping of 1M vectors at memory bandwidth.

    python benchmarks/bench_som.py                  # 200k x 33, as in the target
    python benchmarks/bench_som.py --dims 7         # torque-like vectors
    python benchmarks/bench_som.py --smoke          # tiny, for CI

Not collected by pytest (its testpaths are ``tests``).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from typing import Any

import numpy as np


def make_spectrogram_like(n: int, dims: int, seed: int) -> np.ndarray:
    """(n, dims) float64 log-power-like columns: 12 sources, loudness, noise, 20% silence."""
    rng = np.random.default_rng(seed)
    n_sources = 12
    envelopes = np.cumsum(rng.normal(0.0, 0.6, size=(n_sources, dims)), axis=1)
    envelopes -= envelopes.mean(axis=1, keepdims=True)
    envelopes += rng.uniform(-6.0, 0.0, size=(n_sources, 1))
    share = rng.dirichlet(np.full(n_sources, 2.0))
    source = rng.choice(n_sources, size=n, p=share)
    loudness = rng.normal(0.0, 1.0, size=n)
    X = envelopes[source] + loudness[:, None] + rng.normal(0.0, 0.4, size=(n, dims))
    silent = rng.random(n) < 0.2
    X[silent] = -9.0 + rng.normal(0.0, 0.4, size=(int(silent.sum()), dims))
    return X


class Timer:
    """Wall and process-CPU seconds of repeated calls; medians of each."""

    def __init__(self) -> None:
        self.wall: list[float] = []
        self.cpu: list[float] = []

    def __call__(self, fn: Callable[[], Any]) -> Any:
        wall, cpu = time.perf_counter(), time.process_time()
        result = fn()
        self.wall.append(time.perf_counter() - wall)
        self.cpu.append(time.process_time() - cpu)
        return result

    @property
    def median(self) -> float:
        return statistics.median(self.wall)

    @property
    def median_cpu(self) -> float:
        return statistics.median(self.cpu)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add = parser.add_argument
    add("--vectors", type=int, default=200_000, help="training vectors (default 200000)")
    add("--dims", type=int, default=33, help="vector dimension (default 33)")
    add("--epochs", type=int, default=5)
    add("--map-vectors", type=int, default=1_000_000, help="vectors to map to BMUs, timed")
    add("--repeats", type=int, default=3, help="interleaved rounds of warm calls (medians)")
    add("--seed", type=int, default=0)
    add("--warm-cache", action="store_true", help="use numba's normal on-disk cache")
    add("--smoke", action="store_true", help="a tiny run (5000 vectors) to check it works")
    args = parser.parse_args(argv)
    if args.smoke:
        args.vectors, args.map_vectors, args.repeats = 5000, 20_000, 1

    cache_dir = None
    if not args.warm_cache:
        # Must precede the first numba import, so that the first fit really compiles.
        cache_dir = tempfile.mkdtemp(prefix="bench-som-numba-")
        os.environ["NUMBA_CACHE_DIR"] = cache_dir
    try:
        return _run(args)
    finally:
        if cache_dir is not None:
            shutil.rmtree(cache_dir, ignore_errors=True)


def _run(args: argparse.Namespace) -> int:
    from sensorimotor.features.som import SOMQuantizer

    try:
        from minisom import MiniSom
    except ImportError:
        MiniSom = None

    X = make_spectrogram_like(args.vectors, args.dims, args.seed)
    fraction = 0.2
    n_sample = max(1, round(fraction * len(X)))
    # The very rows SOMQuantizer draws (its first use of RandomState(seed)).
    rows = np.sort(np.random.RandomState(args.seed).choice(len(X), size=n_sample, replace=False))
    sample = X[rows]
    n_iter = args.epochs * n_sample
    print(
        f"data: {len(X)} x {args.dims} log-spectrogram-like vectors; 6x6 map, {args.epochs} epochs "
        f"on {n_sample} sampled vectors ({n_iter} updates); numba cache "
        f"{'warm' if args.warm_cache else 'fresh'}; {os.cpu_count()} CPUs",
        file=sys.stderr,
    )

    def ours(**kw: Any) -> SOMQuantizer:
        som = SOMQuantizer(
            n_epochs=args.epochs, sample_fraction=fraction, random_state=args.seed, **kw
        )
        return som.fit(X)

    def peer() -> Any:
        m = MiniSom(
            6, 6, args.dims, sigma=3.0, learning_rate=0.7, neighborhood_function="gaussian",
            topology="rectangular", activation_distance="euclidean",
            decay_function="linear_decay_to_zero", sigma_decay_function="linear_decay_to_one",
            random_seed=args.seed,
        )
        m.pca_weights_init(sample)
        m.train_random(sample, n_iter)
        return m

    first, t_ours, t_like, t_peer = Timer(), Timer(), Timer(), Timer()
    first(ours)
    som = som_like = peer_som = None
    # Interleaved rounds, so that a noisy spell on the machine hits both sides alike.
    for _ in range(args.repeats):
        som = t_ours(ours)
        som_like = t_like(lambda: ours(sigma_final=1.0))
        if MiniSom is not None:
            peer_som = t_peer(peer)
    qe_ours = som.quantization_error(X)
    qe_like = som_like.quantization_error(X)
    qe_peer = float(peer_som.quantization_error(X)) if peer_som is not None else None

    def ratio(t: Timer, base: Timer, cpu: bool = False) -> str:
        if not base.wall:
            return "n/a"
        r = base.median_cpu / t.median_cpu if cpu else base.median / t.median
        return f"{r:.0f}x" if r >= 10 else f"{r:.2f}x"

    rows_out: list[tuple[str, str, Timer, Timer | None, str]] = []
    warm = f"train, median of {args.repeats}"
    rows_out += [
        ("train, first call (with numba compile)", "SOMQuantizer", first, t_peer, ""),
        (warm, "SOMQuantizer, sigma 3 -> 0.5 (default)", t_ours, t_peer, f"{qe_ours:.4f}"),
        (warm, "SOMQuantizer, sigma 3 -> 1 (as MiniSom)", t_like, t_peer, f"{qe_like:.4f}"),
    ]
    if qe_peer is not None:
        impl = "MiniSom train_random, sigma 3 -> 1"
        rows_out.append((warm, impl, t_peer, t_peer, f"{qe_peer:.4f}"))

    # BMU mapping, again interleaved round by round.
    big = make_spectrogram_like(args.map_vectors, args.dims, args.seed + 1)
    big32 = big.astype(np.float32)
    label = f"map {args.map_vectors:,} vectors"
    cases = [(d, n) for d in ("float32", "float64") for n in (None, -1)]
    t_map = {case: Timer() for case in cases}
    t_peer_map = Timer()
    inputs = {"float32": big32, "float64": big}
    for n_jobs in (None, -1):  # warm up: compile each dtype's kernels
        som.set_params(n_jobs=n_jobs).predict(big32[:10])
        som.predict(big[:10])
    for _ in range(args.repeats):
        for dtype_name, n_jobs in cases:
            som.set_params(n_jobs=n_jobs)
            t_map[dtype_name, n_jobs](lambda d=inputs[dtype_name]: som.predict(d))
        if peer_som is not None:
            # What MiniSom's quantization() and quantization_error() use: a float64
            # distance matrix.
            t_peer_map(lambda: np.argmin(peer_som._distance_from_weights(big), axis=1))
    som.set_params(n_jobs=None)
    for (dtype_name, n_jobs), timer in t_map.items():
        threads = "1 thread" if n_jobs is None else f"n_jobs=-1 ({os.cpu_count()} threads)"
        impl = f"SOMQuantizer.predict, {threads}"
        rows_out.append((f"{label}, {dtype_name}", impl, timer, t_peer_map, ""))
    if peer_som is not None:
        impl = "MiniSom distance matrix + argmin"
        rows_out.append((f"{label}, float64", impl, t_peer_map, t_peer_map, ""))

    check = big32[: min(len(big32), 200_000)]
    diff = check.astype(np.float64)[:, None, :] - som.weights_[None]
    exact = (diff**2).sum(axis=2).argmin(axis=1)
    mismatches = int((som.predict(check) != exact).sum())

    print(
        "| step | implementation | wall s (median) | vs MiniSom, wall | CPU s (median) "
        "| vs MiniSom, CPU | QE (full data) |"
    )
    print("|---|---|---|---|---|---|---|")
    for step, impl, timer, base, qe in rows_out:
        print(
            f"| {step} | {impl} | {timer.median:.3f} | {ratio(timer, base)} | "
            f"{timer.median_cpu:.3f} | {ratio(timer, base, cpu=True)} | {qe} |"
        )
    print(
        f"\nfloat32 BMUs differing from the exact float64 argmin on {len(check):,} vectors: "
        f"{mismatches}"
    )
    if peer_som is None:
        print("MiniSom is not installed: no peer rows.")
    return 0 if mismatches == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
