"""Needleman-Wunsch kernels: float64 reference, exact integer SIMD kernels, scaling, validation."""

from __future__ import annotations

from functools import cache

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sensorimotor.align import (
    INT16_SPAN_LIMIT,
    MAX_SCALE,
    MIN_INT16_SCALE,
    alignment_distances,
    choose_scale,
    default_gap,
    grid_costs,
    int_dp_range,
    integerize,
    needleman_wunsch,
    plan_kernel,
)
from sensorimotor.errors import InvalidOptionError

INT_COSTS = np.rint(2 * grid_costs())  # integral grid costs: integer kernels must be exact
INT_GAP = 6.0


def brute_force(a: np.ndarray, b: np.ndarray, costs: np.ndarray, gap: float) -> float:
    """Minimum over all alignments, written as a recursion (independent of the row DP)."""

    @cache
    def best(i: int, j: int) -> float:
        if i == 0:
            return j * gap
        if j == 0:
            return i * gap
        return min(
            best(i - 1, j - 1) + costs[a[i - 1], b[j - 1]],
            best(i - 1, j) + gap,
            best(i, j - 1) + gap,
        )

    return float(best(len(a), len(b)))


def random_sequences(
    rng: np.random.Generator, lengths: list[int], n_tokens: int = 36
) -> list[np.ndarray]:
    return [rng.integers(0, n_tokens, n) for n in lengths]


# ----------------------------------------------------------------------------- costs


def test_grid_costs_and_default_gap() -> None:
    c = grid_costs()
    assert c.shape == (36, 36) and c.dtype == np.float64
    np.testing.assert_array_equal(c, c.T)
    assert np.all(np.diag(c) == 0)
    assert c[0, 1] == 1.0 and c[0, 6] == 1.0 and c[0, 7] == pytest.approx(np.sqrt(2))
    assert c[0, 35] == pytest.approx(np.hypot(5, 5))
    small = grid_costs(2, 3)  # nodes (0,0) (0,1) (0,2) (1,0) (1,1) (1,2)
    assert small.shape == (6, 6) and small[2, 3] == pytest.approx(np.hypot(1, 2))
    assert default_gap(c) == pytest.approx(c[~np.eye(36, dtype=bool)].mean())
    assert default_gap(np.zeros((1, 1))) == 0.0


def test_integerize_rounds_half_to_even() -> None:
    ic, ig = integerize(np.array([[0.0, 0.25], [0.75, 1.2]]), 0.625, 2.0)
    np.testing.assert_array_equal(ic, [[0, 0], [2, 2]])
    assert ig == 1 and ic.dtype == np.int64


# ----------------------------------------------------------------------------- float64 reference


def test_reference_matches_brute_force_on_tiny_cases() -> None:
    rng = np.random.default_rng(1)
    costs = rng.uniform(0, 3, (5, 5))  # asymmetric, real-valued
    for _ in range(60):
        a, b = random_sequences(rng, list(rng.integers(0, 7, 2)), 5)
        gap = float(rng.uniform(0, 2))
        assert needleman_wunsch(a, b, costs, gap) == pytest.approx(
            brute_force(a, b, costs, gap), abs=1e-12
        )


def test_reference_edge_cases() -> None:
    a = np.array([0, 5, 7, 35])
    assert needleman_wunsch(a, a, grid_costs(), 3.0) == 0.0
    assert needleman_wunsch(a, np.array([], dtype=int), grid_costs(), 3.0) == 12.0
    assert (
        needleman_wunsch(np.array([], dtype=int), np.array([], dtype=int), grid_costs(), 3.0) == 0.0
    )
    # A gap pair is cheaper than a substitution of 7.07: 0 -> 35 costs 2 gaps.
    assert needleman_wunsch(np.array([0]), np.array([35]), grid_costs(), 3.0) == 6.0
    assert needleman_wunsch(np.array([0]), np.array([35]), grid_costs(), 4.0) == pytest.approx(
        np.hypot(5, 5)
    )


# ----------------------------------------------------------------------------- integer kernels


def test_integer_kernels_equal_the_reference_exactly() -> None:
    rng = np.random.default_rng(2)
    # Lengths 0 and 1, very different lengths, more targets than one block (32 lanes).
    lengths = [
        0,
        1,
        1,
        2,
        3,
        5,
        8,
        13,
        40,
        41,
        60,
        150,
        7,
        0,
        25,
        *rng.integers(0, 90, 30).tolist(),
    ]
    seqs = random_sequences(rng, lengths)
    seqs.append(seqs[8].copy())  # an identical pair
    ref = alignment_distances(seqs, costs=INT_COSTS, gap=INT_GAP, precision="float64")
    for precision in ("int16", "int32", "auto"):
        got = alignment_distances(seqs, costs=INT_COSTS, gap=INT_GAP, precision=precision)
        np.testing.assert_array_equal(got, ref)
    assert ref[8, -1] == 0.0 and ref[0, 13] == 0.0
    assert ref[0, 10] == 60 * INT_GAP
    np.testing.assert_array_equal(ref, ref.T)
    np.testing.assert_array_equal(np.diag(ref), 0.0)
    i, j = 5, 11
    assert ref[i, j] == needleman_wunsch(seqs[i], seqs[j], INT_COSTS, INT_GAP)


def test_query_against_set_and_asymmetric_costs() -> None:
    rng = np.random.default_rng(3)
    costs = rng.integers(0, 9, (36, 36)).astype(float)  # asymmetric: a swap of roles must transpose
    queries = random_sequences(rng, rng.integers(0, 50, 40).tolist())
    targets = random_sequences(rng, rng.integers(0, 50, 7).tolist())
    for q, t in ((queries, targets), (targets, queries)):
        ref = np.array([[needleman_wunsch(a, b, costs, 5.0) for b in t] for a in q])
        for precision in ("float64", "int16", "int32"):
            got = alignment_distances(q, t, costs=costs, gap=5.0, precision=precision)
            assert got.shape == (len(q), len(t))
            np.testing.assert_array_equal(got, ref)


@pytest.mark.parametrize("n_threads", [1, 2])
def test_many_blocks_one_block_per_worker(n_threads: int) -> None:
    # >= BLOCKS_PER_WORKER blocks per thread: workers take whole blocks (a second code path).
    if n_threads > numba.config.NUMBA_NUM_THREADS:
        pytest.skip("needs 2 numba threads")
    rng = np.random.default_rng(8)
    seqs = random_sequences(rng, rng.integers(0, 25, 300).tolist())
    ref = alignment_distances(seqs, costs=INT_COSTS, gap=INT_GAP, precision="float64")
    got = alignment_distances(seqs, costs=INT_COSTS, gap=INT_GAP, n_threads=n_threads)
    np.testing.assert_array_equal(got, ref)
    one = alignment_distances(seqs[:1], seqs, costs=INT_COSTS, gap=INT_GAP, n_threads=n_threads)
    np.testing.assert_array_equal(one, ref[:1])


@settings(max_examples=40, deadline=None)
@given(
    lengths=st.lists(st.integers(0, 40), min_size=1, max_size=40),
    gap=st.integers(0, 12),
    seed=st.integers(0, 2**32 - 1),
)
def test_integer_kernels_exact_property(lengths: list[int], gap: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    costs = rng.integers(0, 20, (7, 7)).astype(float)
    costs = np.minimum(costs, costs.T)
    np.fill_diagonal(costs, 0)
    seqs = random_sequences(rng, lengths, 7)
    ref = alignment_distances(seqs, costs=costs, gap=gap, precision="float64")
    np.testing.assert_array_equal(
        alignment_distances(seqs, costs=costs, gap=gap, precision="int16"), ref
    )
    np.testing.assert_array_equal(
        alignment_distances(seqs, costs=costs, gap=gap, precision="int32"), ref
    )


def test_real_costs_are_integerised_with_a_bounded_error() -> None:
    rng = np.random.default_rng(4)
    costs, gap = grid_costs(), default_gap(grid_costs())
    seqs = random_sequences(rng, [30, 31, 45, 0, 12, 60])
    exact = alignment_distances(seqs, costs=costs, gap=gap, precision="float64")
    plan = plan_kernel(costs, gap, 60)
    assert plan.precision == "int16" and plan.scale == 170 and not plan.exact  # 2 g 60 s <= 65000
    approx = alignment_distances(seqs, costs=costs, gap=gap, precision="int16", scale=plan.scale)
    lengths = np.array([len(s) for s in seqs])
    bound = (lengths[:, None] + lengths[None, :]) * plan.max_error_per_step
    assert np.all(np.abs(approx - exact) <= bound + 1e-9)
    auto = alignment_distances(
        seqs, costs=costs, gap=gap
    )  # its own (finer) scale: within the same bound
    assert np.all(np.abs(auto - exact) <= bound + 1e-9)
    # Equal to the reference run on the integerised costs, divided by the scale.
    ref_int = alignment_distances(seqs, costs=plan.int_costs, gap=plan.int_gap, precision="float64")
    np.testing.assert_array_equal(approx, ref_int / plan.scale)
    # An explicit scale is used as given.
    coarse = alignment_distances(seqs, costs=costs, gap=gap, precision="int32", scale=3)
    ic, ig = integerize(costs, gap, 3)
    np.testing.assert_array_equal(
        coarse, alignment_distances(seqs, costs=ic, gap=ig, precision="float64") / 3
    )


# ----------------------------------------------------------------------------- scale and headroom


def test_choose_scale_and_plan() -> None:
    costs, gap = grid_costs(), default_gap(grid_costs())
    s = choose_scale(costs, gap, 1000)
    assert s == 10  # 2 * 3.17 * 1000 * s <= 65000
    assert int_dp_range(*integerize(costs, gap, s), 1000)[0] <= INT16_SPAN_LIMIT
    assert int_dp_range(*integerize(costs, gap, s + 1), 1000)[0] > INT16_SPAN_LIMIT
    assert plan_kernel(costs, gap, 1000).precision == "int16"
    assert plan_kernel(costs, gap, 2400).precision == "int16"  # scale 4
    # At 3000 tokens int16 would leave less than MIN_INT16_SCALE: auto takes int32.
    assert choose_scale(costs, gap, 3000) < MIN_INT16_SCALE
    plan = plan_kernel(costs, gap, 3000)
    assert plan.precision == "int32" and plan.scale == MAX_SCALE
    # Integral costs: scale 1, exact; too long for int16 at scale 1 -> int32; int16 refuses.
    plan = plan_kernel(INT_COSTS, INT_GAP, 2000)
    assert plan.precision == "int16" and plan.scale == 1 and plan.exact
    assert plan.max_error_per_step == 0
    np.testing.assert_array_equal(plan.int_costs, INT_COSTS)
    assert plan_kernel(INT_COSTS, 20, 2000).precision == "int32"
    with pytest.raises(ValueError, match="overflow int16"):
        plan_kernel(INT_COSTS, 20, 2000, precision="int16")
    # A single step too large for int16 (a cost above 32000) also means int32.
    huge = INT_COSTS.copy()
    huge[0, 1] = huge[1, 0] = 40000
    assert plan_kernel(huge, INT_GAP, 5).precision == "int32"
    with pytest.raises(ValueError, match="scale"):
        plan_kernel(costs, gap, 1000, precision="int16", scale=50)
    assert plan_kernel(costs, gap, 1000, scale=50).precision == "int32"
    assert plan_kernel(costs, gap, 10**9).precision == "float64"
    assert plan_kernel(costs, gap, 10, precision="float64").exact


def test_overflow_prone_case_falls_back_to_int32_and_stays_exact() -> None:
    rng = np.random.default_rng(5)
    gap = 20.0  # span 2 * 20 * 1690 = 67600 > INT16_SPAN_LIMIT: int16 could wrap around
    seqs = random_sequences(rng, [1700, 1690])
    assert plan_kernel(INT_COSTS, gap, 1690).precision == "int32"
    got = alignment_distances(seqs, costs=INT_COSTS, gap=gap)
    ref = needleman_wunsch(seqs[0], seqs[1], INT_COSTS, gap)
    assert got[0, 1] == ref == got[1, 0]
    with pytest.raises(ValueError, match="int16"):
        alignment_distances(seqs, costs=INT_COSTS, gap=gap, precision="int16")


def test_worst_case_at_the_int16_limit_is_exact() -> None:
    # Identical sequences drive the shifted DP value H - (i + j) gap to its bound
    # -2 gap min(i, j) = -INT16_SPAN_LIMIT exactly; one token more and auto must take int32.
    costs = np.array([[0.0, 200.0], [200.0, 0.0]])
    gap = 100.0
    n = INT16_SPAN_LIMIT // 200
    for length, precision in ((n, "int16"), (n + 1, "int32")):
        seqs = [np.zeros(length, int), np.zeros(length, int), np.ones(length, int)]
        seqs.append(np.zeros(length - 3, int))
        assert plan_kernel(costs, gap, length).precision == precision
        got = alignment_distances(seqs, costs=costs, gap=gap)
        assert got[0, 1] == 0.0 and got[0, 2] == 200.0 * length and got[0, 3] == 3 * gap
        assert got[2, 3] == 200.0 * (length - 3) + 3 * gap
        forced = alignment_distances(seqs, costs=costs, gap=gap, precision="int32")
        np.testing.assert_array_equal(got, forced)


# ----------------------------------------------------------------------------- API details


def test_empty_inputs_and_single_sequence() -> None:
    assert alignment_distances([], costs=INT_COSTS, gap=1.0).shape == (0, 0)
    assert alignment_distances([np.arange(3)], [], costs=INT_COSTS, gap=1.0).shape == (1, 0)
    np.testing.assert_array_equal(
        alignment_distances([np.arange(3)], costs=INT_COSTS, gap=1.0), [[0.0]]
    )
    both_empty = alignment_distances([np.zeros(0, int)] * 2, costs=INT_COSTS, gap=1.0)
    np.testing.assert_array_equal(both_empty, np.zeros((2, 2)))


def test_two_dimensional_array_is_a_batch_of_rows() -> None:
    rng = np.random.default_rng(6)
    batch = rng.integers(0, 36, (5, 20))
    np.testing.assert_array_equal(
        alignment_distances(batch, costs=INT_COSTS, gap=INT_GAP),
        alignment_distances(list(batch), costs=INT_COSTS, gap=INT_GAP),
    )


def test_n_threads_is_restored() -> None:
    before = numba.get_num_threads()
    seqs = random_sequences(np.random.default_rng(7), [10, 20, 30])
    one = alignment_distances(seqs, costs=INT_COSTS, gap=INT_GAP, n_threads=1)
    assert numba.get_num_threads() == before
    np.testing.assert_array_equal(one, alignment_distances(seqs, costs=INT_COSTS, gap=INT_GAP))
    with pytest.raises(ValueError, match="n_threads"):
        alignment_distances(seqs, costs=INT_COSTS, gap=INT_GAP, n_threads=0)
    with pytest.raises(ValueError, match="n_threads"):
        alignment_distances(
            seqs, costs=INT_COSTS, gap=INT_GAP, n_threads=numba.config.NUMBA_NUM_THREADS + 1
        )
    assert numba.get_num_threads() == before


@pytest.mark.parametrize(
    ("queries", "match"),
    [
        ([np.array([0, 1, 36])], r"query 0, position 2.*\[0, 36\).*36"),
        ([np.array([0]), np.array([-1, 2])], r"query 1, position 0.*found -1"),
        ([np.array([0.0, 1.0])], r"query 0.*integer tokens.*float64"),
        ([np.array([True, False])], r"query 0.*integer tokens.*bool"),
        ([np.zeros((2, 3), int)], r"query 0.*1-D.*\(2, 3\)"),
        ([np.int64(3)], r"query 0.*1-D.*\(\)"),
        (np.zeros((2, 3, 4), int), r"3-D array"),
        (5, r"list of 1-D token arrays, found int"),
    ],
)
def test_bad_sequences(queries: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        alignment_distances(queries, costs=INT_COSTS, gap=1.0)  # type: ignore[arg-type]


def test_bad_targets_name_the_target() -> None:
    with pytest.raises(ValueError, match=r"target 1, position 1"):
        alignment_distances(
            [np.arange(3)], [np.arange(3), np.array([0, 99])], costs=INT_COSTS, gap=1.0
        )


@pytest.mark.parametrize(
    ("costs", "match"),
    [
        (np.zeros((3, 4)), r"square.*\(3, 4\)"),
        (np.zeros(3), r"square.*\(3,\)"),
        (np.zeros((0, 0)), r"square"),
        (np.array([[0.0, np.nan], [1.0, 0.0]]), r"costs\[0, 1\].*finite.*nan"),
        (np.array([[0.0, np.inf], [1.0, 0.0]]), r"finite"),
        (np.array([[0.0, -1.0], [-1.0, 0.0]]), r"costs\[0, 1\].*>= 0.*-1"),
        (np.array([["a", "b"], ["c", "d"]]), r"real numbers"),
    ],
)
def test_bad_costs(costs: np.ndarray, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        alignment_distances([np.array([0, 1])], costs=costs, gap=1.0)
    with pytest.raises(ValueError, match=match):
        needleman_wunsch(np.array([0]), np.array([1]), costs, 1.0)


def test_all_pairs_needs_symmetric_costs_with_zero_diagonal() -> None:
    seqs = [np.array([0, 1]), np.array([1, 0])]
    asym = np.array([[0.0, 1.0], [2.0, 0.0]])
    with pytest.raises(ValueError, match="symmetric"):
        alignment_distances(seqs, costs=asym, gap=1.0)
    with pytest.raises(ValueError, match="zero diagonal"):
        alignment_distances(seqs, costs=np.ones((2, 2)), gap=1.0)
    assert alignment_distances(seqs, seqs, costs=asym, gap=1.0).shape == (2, 2)


@pytest.mark.parametrize("gap", [-1.0, np.nan, np.inf, "x", None])
def test_bad_gap(gap: object) -> None:
    with pytest.raises(ValueError, match=r"gap.*finite number >= 0"):
        alignment_distances([np.array([0, 1])], costs=INT_COSTS, gap=gap)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="gap"):
        needleman_wunsch(np.array([0]), np.array([1]), INT_COSTS, gap)  # type: ignore[arg-type]


def test_bad_options() -> None:
    seqs = [np.array([0, 1])]
    with pytest.raises(InvalidOptionError, match=r"'int8'.*'auto', 'float64', 'int16', 'int32'"):
        alignment_distances(seqs, costs=INT_COSTS, gap=1.0, precision="int8")
    for scale in (0, -2.0, np.nan, "big"):
        with pytest.raises(ValueError, match=r"scale.*> 0"):
            alignment_distances(seqs * 2, costs=INT_COSTS, gap=1.0, scale=scale)  # type: ignore
    with pytest.raises(ValueError, match="no scale with precision='float64'"):
        alignment_distances(seqs * 2, costs=INT_COSTS, gap=1.0, precision="float64", scale=2)
    with pytest.raises(ValueError, match="grid shape"):
        grid_costs(0, 6)
