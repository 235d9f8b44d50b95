"""Benchmark the Needleman-Wunsch kernels against parasail and Biopython.

Random token sequences over the 36 states of a 6x6 SOM (seeded; lengths uniform in
``L * (1 +- spread)``), integerised grid costs ``rint(cost_scale * grid_costs())`` and gap
``rint(cost_scale * default_gap)`` so that every implementation computes the same integers.
Rows of the table:

- ours, all pairs among ``n`` sequences, int16 SIMD kernel (and int32), ``--threads`` threads;
- ours, ``precision="auto"`` with the real-valued grid costs (integerised at the automatic
  scale; its error against float64 is printed, not marked exact);
- ours, query-vs-set (the first quarter of the sequences against the rest);
- ours, float64 reference, parallel over pairs (a subset of the sequences);
- parasail ``nw_scan_profile_16`` (``nw_scan`` with the query profile built once per query;
  ``nw_striped_*`` is wrong for linear gaps), all pairs, ``--threads`` worker processes,
  matrix ``score = -cost``, ``open = extend = gap``;
- Biopython ``PairwiseAligner`` (global, substitution matrix ``-cost``, linear gap), a subset
  of pairs, ``--threads`` worker processes.

GCUPS = 1e9 DP cells (``len(a) * len(b)`` summed over the pairs asked for) per second, median
of ``--repeats`` rounds; each round runs every row once, so all rows share the same stretch of
a noisy machine. "exact" says whether the costs agree exactly: ours against the float64
reference and against parasail on every pair, parasail and Biopython against ours. Before
the table, small cases check ``-parasail score == our cost`` (and count how often
``nw_striped_16`` is wrong). The machine is shared and noisy: compare ratios within one run.

    python benchmarks/bench_alignment.py --lengths 300 1000 2000 --n 128 --threads 2
    python benchmarks/bench_alignment.py --smoke
    python benchmarks/bench_alignment.py --no-peers --n 500 --lengths 1000   # Table I size

Not collected by pytest (its testpaths are ``tests``).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from contextlib import ExitStack
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sensorimotor.align import (
    alignment_distances,
    default_gap,
    grid_costs,
    needleman_wunsch,
    plan_kernel,
)

ALPHABET = "ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789"  # token t <-> ALPHABET[t]

# ----------------------------------------------------------------------------- peers (worker side)

_WORKER: dict[str, Any] = {}


def _init_parasail(costs: np.ndarray, gap: int, seqs: list[str]) -> None:
    import parasail

    matrix = parasail.matrix_create(ALPHABET, 0, -1)
    for i in range(costs.shape[0]):
        for j in range(costs.shape[1]):
            matrix.set_value(i, j, int(-costs[i, j]))
    _WORKER.update(parasail=parasail, matrix=matrix, gap=gap, seqs=seqs)


def _parasail_rows(rows: list[int]) -> list[tuple[int, int, int, bool]]:
    """All pairs (i, j > i) for the given query rows: (i, j, -score, saturated)."""
    ps, matrix, gap, seqs = _WORKER["parasail"], _WORKER["matrix"], _WORKER["gap"], _WORKER["seqs"]
    out = []
    for i in rows:
        profile = ps.profile_create_16(seqs[i], matrix)
        for j in range(i + 1, len(seqs)):
            r = ps.nw_scan_profile_16(profile, seqs[j], gap, gap)
            out.append((i, j, -r.score, bool(r.saturated)))
    return out


def _init_biopython(costs: np.ndarray, gap: int, seqs: list[str]) -> None:
    from Bio import Align
    from Bio.Align import substitution_matrices

    aligner = Align.PairwiseAligner(mode="global")
    aligner.substitution_matrix = substitution_matrices.Array(
        alphabet=ALPHABET, dims=2, data=-costs.astype(float)
    )
    aligner.open_gap_score = -float(gap)
    aligner.extend_gap_score = -float(gap)
    _WORKER.update(aligner=aligner, seqs=seqs)


def _biopython_pairs(pairs: list[tuple[int, int]]) -> list[float]:
    aligner, seqs = _WORKER["aligner"], _WORKER["seqs"]
    return [-aligner.score(seqs[i], seqs[j]) for i, j in pairs]


def _noop(_: int) -> int:
    return 0


# ----------------------------------------------------------------------------- helpers


def _all_pair_cells(lengths: np.ndarray) -> float:
    total = float(lengths.sum())
    return (total * total - float((lengths.astype(float) ** 2).sum())) / 2


def _random_sequences(
    rng: np.random.Generator, n: int, length: int, spread: float
) -> list[np.ndarray]:
    lo, hi = max(1, round(length * (1 - spread))), max(1, round(length * (1 + spread)))
    return [rng.integers(0, 36, rng.integers(lo, hi + 1)) for _ in range(n)]


def _to_str(seq: np.ndarray) -> str:
    return "".join(ALPHABET[t] for t in seq)


def _check_parasail_small(
    costs: np.ndarray, gap: int, rng: np.random.Generator, n_cases: int
) -> tuple[bool, int]:
    """-parasail nw_scan_16 == our cost on small cases; and how often nw_striped_16 is wrong."""
    import parasail

    matrix = parasail.matrix_create(ALPHABET, 0, -1)
    for i in range(36):
        for j in range(36):
            matrix.set_value(i, j, int(-costs[i, j]))
    agree, striped_wrong = True, 0
    for _ in range(n_cases):
        a, b = (rng.integers(0, 36, rng.integers(1, 40)) for _ in range(2))
        ours = needleman_wunsch(a, b, costs, gap)
        scan = -parasail.nw_scan_16(_to_str(a), _to_str(b), gap, gap, matrix).score
        striped = -parasail.nw_striped_16(_to_str(a), _to_str(b), gap, gap, matrix).score
        agree &= scan == ours
        striped_wrong += striped != ours
    return agree, striped_wrong


# ----------------------------------------------------------------------------- main


@dataclass
class Job:
    """One timed row: ``run()`` returns its result; ``cells`` DP cells per run."""

    name: str
    cells: float
    run: Callable[[], Any]
    times: list[float] = field(default_factory=list)
    result: Any = None


def _time_interleaved(jobs: list[Job], repeats: int) -> None:
    """Run every job once per round, so each sees the same stretch of a noisy machine."""
    for _ in range(repeats):
        for job in jobs:
            t0 = time.perf_counter()
            job.result = job.run()
            job.times.append(time.perf_counter() - t0)


def _gcups(job: Job) -> float:
    return job.cells / float(np.median(job.times)) / 1e9


def _bench_length(
    length: int,
    seqs: list[np.ndarray],
    costs: np.ndarray,
    gap: int,
    args: argparse.Namespace,
) -> list[tuple[str, int, float, float | None, bool | None]]:
    n, threads = len(seqs), args.threads
    lengths = np.array([len(s) for s in seqs])
    cells = _all_pair_cells(lengths)
    plan = plan_kernel(costs, gap, int(np.sort(lengths)[-2]))
    print(
        f"\nL={length}: {n} sequences, lengths {lengths.min()}-{lengths.max()}, "
        f"{n * (n - 1) // 2} pairs, {cells / 1e9:.2f} G cells; "
        f"auto: {plan.precision}, scale {plan.scale:g}, exact {plan.exact}"
    )

    def ours(queries: list[np.ndarray], targets: list[np.ndarray] | None, precision: str) -> Job:
        def run() -> np.ndarray:
            return alignment_distances(
                queries, targets, costs=costs, gap=gap, precision=precision, n_threads=threads
            )

        q = np.array([len(s) for s in queries])
        c = _all_pair_cells(q) if targets is None else q.sum() * sum(len(s) for s in targets)
        return Job("", float(c), run)

    jobs: dict[str, Job] = {}
    for precision in ("int16", "int32"):
        try:
            plan_kernel(costs, gap, int(np.sort(lengths)[-2]), precision=precision)
        except ValueError as err:
            print(f"  {precision}: skipped ({err})")
            continue
        jobs[precision] = ours(seqs, None, precision)
        jobs[precision].name = f"ours {precision}, all pairs, {threads} threads"
    real, real_gap = grid_costs(), default_gap(grid_costs())
    real_plan = plan_kernel(real, real_gap, int(np.sort(lengths)[-2]))
    jobs["real"] = Job(
        f"ours auto ({real_plan.precision}, scale {real_plan.scale:g}), real grid costs, "
        f"{threads} threads",
        cells,
        lambda: alignment_distances(seqs, costs=real, gap=real_gap, n_threads=threads),
    )
    nq = max(1, n // 4)
    jobs["query"] = ours(seqs[:nq], seqs[nq:], "auto")
    jobs["query"].name = f"ours auto, {nq} x {n - nq} query-vs-set, {threads} threads"
    m = min(args.reference_n, n)
    jobs["float64"] = ours(seqs[:m], None, "float64")
    jobs["float64"].name = f"ours float64 reference ({m} seqs), {threads} threads"

    with ExitStack() as stack:
        if not args.no_peers:
            strs = [_to_str(s) for s in seqs]
            ctx = mp.get_context("spawn")  # numba's threads are running: do not fork
            ps_pool = stack.enter_context(
                ProcessPoolExecutor(threads, ctx, _init_parasail, (costs, gap, strs))
            )
            bio_pool = stack.enter_context(
                ProcessPoolExecutor(threads, ctx, _init_biopython, (costs, gap, strs))
            )
            for pool in (ps_pool, bio_pool):  # workers started before the clock
                list(pool.map(_noop, range(threads)))
            # Queries dealt round-robin, so each worker gets the same mix of row lengths.
            rows_by_worker = [list(range(w, n - 1, threads)) for w in range(threads)]
            jobs["parasail"] = Job(
                f"parasail nw_scan_profile_16, {threads} processes",
                cells,
                lambda: [r for part in ps_pool.map(_parasail_rows, rows_by_worker) for r in part],
            )
            pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
            n_bio = int(min(len(pairs), max(2 * threads, args.bio_cells // (cells / len(pairs)))))
            subset = [pairs[k] for k in np.linspace(0, len(pairs) - 1, n_bio).astype(int)]
            bio_chunks = [subset[w::threads] for w in range(threads)]
            jobs["biopython"] = Job(
                f"Biopython PairwiseAligner ({n_bio} pairs), {threads} processes",
                float(sum(lengths[i] * lengths[j] for i, j in subset)),
                lambda: list(bio_pool.map(_biopython_pairs, bio_chunks)),
            )
        _time_interleaved(list(jobs.values()), args.repeats)

    # Exactness. Ours (integer) must equal the float64 reference and parasail on every pair.
    truth = jobs["int16" if "int16" in jobs else "int32"].result
    ref = jobs["float64"].result
    exact: dict[str, bool | None] = {"float64": None}
    ps = None
    if "parasail" in jobs:
        ps = np.zeros((n, n))
        saturated = False
        for i, j, cost, sat in jobs["parasail"].result:
            ps[i, j] = ps[j, i] = cost
            saturated |= sat
        exact["parasail"] = bool(np.array_equal(ps, truth)) and not saturated
        exact["float64"] = bool(np.array_equal(ref, ps[:m, :m]))
        bio = [
            c
            for w, part in enumerate(jobs["biopython"].result)
            for c in zip(bio_chunks[w], part, strict=True)
        ]
        exact["biopython"] = all(cost == truth[i, j] for (i, j), cost in bio)
    for precision in ("int16", "int32"):
        if precision in jobs:
            d = jobs[precision].result
            exact[precision] = bool(np.array_equal(d[:m, :m], ref)) and (
                ps is None or bool(np.array_equal(d, ps))
            )
    exact["query"] = bool(np.array_equal(jobs["query"].result, truth[:nq, nq:]))
    # Real-valued costs are integerised: within the documented bound of the float64 result.
    exact["real"] = None
    real_ref = alignment_distances(seqs[:m], costs=real, gap=real_gap, precision="float64")
    err = np.abs(jobs["real"].result[:m, :m] - real_ref)
    rel = np.max(err / np.maximum(real_ref, 1e-300))
    bound = (lengths[:m, None] + lengths[None, :m]) * real_plan.max_error_per_step
    print(
        f"  real grid costs ({real_plan.precision}, scale {real_plan.scale:g}) vs float64 on "
        f"{m} seqs: max |error| {err.max():.4g}, max relative {rel:.2e}, "
        f"within the bound (len_a + len_b) * {real_plan.max_error_per_step:g}: "
        f"{'yes' if np.all(err <= bound + 1e-9) else 'NO'}"
    )
    base = _gcups(jobs["parasail"]) if "parasail" in jobs else None
    return [
        (job.name, length, _gcups(job), None if base is None else _gcups(job) / base, exact[key])
        for key, job in jobs.items()
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add = parser.add_argument
    add("--lengths", type=int, nargs="+", default=[300, 1000, 2000], help="typical lengths L")
    add("--n", type=int, default=128, help="sequences per length (all pairs among them)")
    add("--spread", type=float, default=0.1, help="lengths uniform in L * (1 +- spread)")
    add("--threads", type=int, default=2, help="our numba threads; peer worker processes")
    add("--repeats", type=int, default=3, help="timed rounds (median)")
    add("--cost-scale", type=float, default=2.0, help="integer costs = rint(scale * grid)")
    add("--reference-n", type=int, default=32, help="sequences for the float64 row")
    add("--bio-cells", type=float, default=5e8, help="DP cells for the Biopython subset")
    add("--no-peers", action="store_true", help="skip parasail and Biopython")
    add("--seed", type=int, default=0)
    add("--smoke", action="store_true", help="tiny sizes, one round: checks that it runs")
    args = parser.parse_args(argv)
    if args.smoke:
        args.lengths, args.n, args.repeats, args.reference_n, args.bio_cells = (
            [40, 120],
            20,
            1,
            8,
            2e5,
        )

    rng = np.random.default_rng(args.seed)
    costs = np.rint(args.cost_scale * grid_costs())
    gap = int(np.rint(args.cost_scale * default_gap(grid_costs())))
    print(f"costs: rint({args.cost_scale:g} * 6x6 grid distances), max {costs.max():g}; gap {gap}")
    # Compile (or load from numba's cache) outside the timings.
    warm = _random_sequences(rng, 3, 10, 0.5)
    for precision in ("int16", "int32", "float64"):
        kw = {"costs": costs, "gap": gap, "precision": precision, "n_threads": args.threads}
        alignment_distances(warm, **kw)
        alignment_distances(warm[:1], warm, **kw)
    if not args.no_peers:
        agree, striped_wrong = _check_parasail_small(costs, gap, rng, 200)
        print(
            "small cases (200, lengths 1-39): -parasail nw_scan_16 == ours: "
            f"{'yes' if agree else 'NO'}; nw_striped_16 wrong on {striped_wrong}"
        )

    rows = []
    for length in args.lengths:
        seqs = _random_sequences(rng, args.n, length, args.spread)
        rows += _bench_length(length, seqs, costs, gap, args)

    print("\n| implementation | L | GCUPS | x parasail | exact |")
    print("|---|---|---|---|---|")
    for name, length, gcups, ratio, ok in rows:
        flag = "-" if ok is None else ("yes" if ok else "NO")
        print(
            f"| {name} | {length} | {gcups:.2f} | {'-' if ratio is None else f'{ratio:.2f}'} "
            f"| {flag} |"
        )
    return 1 if any(r[4] is False for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
