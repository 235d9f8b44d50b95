"""Needleman-Wunsch distances between token sequences (the hot loop of sinapov2011).

The distance between two token sequences is their minimum global alignment cost: substitution
cost ``costs[a_i, b_j]`` for aligning two tokens, a linear cost ``gap`` per token aligned to a
gap, both ends global, no normalisation (an empty sequence against one of length L costs
``gap * L``). sinapov2011 takes the substitution cost between two SOM states to be the
Euclidean distance between their nodes on the map's grid (:func:`grid_costs`); the paper gives
no gap cost, and our default is the mean off-diagonal substitution cost (:func:`default_gap`).

Kernels
-------
``precision="float64"``
    The reference DP in float64, parallel over pairs. Exact for integral costs.
``precision="int16"`` / ``"int32"``
    Inter-sequence SIMD kernels: one query against 32 (int16) or 16 (int32) targets at once
    with AVX-512 (16 / 8 otherwise), targets grouped by length. Costs are integerised as
    ``rint(costs * scale)``, ``rint(gap * scale)`` and the integer cost is divided by
    ``scale``. The result equals the float64 reference run on the integerised costs
    *exactly*; relative to the real-valued costs each alignment step is off by at most
    ``0.5 / scale``, so a distance is off by at most ``(len(a) + len(b)) * 0.5 / scale``.
    With integral costs and ``scale=1`` the results are exact. No value can overflow: the
    scale is chosen (or an explicit one checked) against worst-case bounds on every DP cell
    (:func:`int_dp_range`, :func:`plan_kernel`).
``precision="auto"`` (default)
    int16 when the worst case fits with a scale of at least :data:`MIN_INT16_SCALE`
    (or with ``scale=1`` for integral costs), else int32, else float64.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from sensorimotor.align import _kernels
from sensorimotor.errors import DataFormatError, InvalidOptionError

PRECISIONS = ("auto", "float64", "int16", "int32")

MAX_SCALE = 1000
"""Largest automatic scale: integer costs resolve 1/1000 of a cost unit at most."""

MIN_INT16_SCALE = 4
"""Below this automatic scale (1/4 of a cost unit) ``"auto"`` prefers int32 to int16."""

INT16_SPAN_LIMIT = 65000
"""Largest span of DP values an int16 kernel may meet (margin below 65535): it stores them
with an offset that uses the whole int16 range (see :func:`int_dp_range`)."""

INT16_STEP_LIMIT = 32000
"""Largest single step (a substitution cost, or two gaps) an int16 kernel may meet."""

INT32_LIMIT = 2_000_000_000
"""Largest span and step an int32 kernel may meet (margin below 2**31)."""

_SPAN_LIMITS = {"int16": INT16_SPAN_LIMIT, "int32": INT32_LIMIT}
_STEP_LIMITS = {"int16": INT16_STEP_LIMIT, "int32": INT32_LIMIT}
_DTYPES = {"int16": np.int16, "int32": np.int32}
_MAX_TOKENS = 65536  # tokens travel to the kernels as uint16

SequenceCollection = Sequence[np.ndarray] | np.ndarray


@dataclass(frozen=True, eq=False)  # eq=False: ndarray fields have no truth value
class KernelPlan:
    """Which kernel :func:`alignment_distances` runs, and the integer costs it uses.

    Attributes
    ----------
    precision : str
        ``"float64"``, ``"int16"`` or ``"int32"``.
    scale : float
        Integer cost units per cost unit (1.0 for float64).
    int_costs : ndarray (n_tokens, n_tokens) int64 or None
        ``rint(costs * scale)``, the substitution costs the integer kernel uses (None for float64).
    int_gap : int or None
        ``rint(gap * scale)`` (None for float64).
    exact : bool
        Whether the integerisation is exact, i.e. results equal the float64 reference on the
        given costs (always True for float64).
    max_error_per_step : float
        Largest error of one alignment step's cost after integerisation, in cost units
        (0 when exact, else ``0.5 / scale``). A distance is off by at most
        ``(len(a) + len(b)) * max_error_per_step``.
    """

    precision: str
    scale: float
    int_costs: np.ndarray | None
    int_gap: int | None
    exact: bool
    max_error_per_step: float


# ----------------------------------------------------------------------------- costs


def grid_costs(n_rows: int = 6, n_cols: int = 6) -> np.ndarray:
    """Euclidean distances between the nodes of an ``n_rows x n_cols`` planar grid.

    Node ``r * n_cols + c`` sits at ``(r, c)``; this is sinapov2011's substitution cost
    between the states of a self-organising map.

    Parameters
    ----------
    n_rows, n_cols : int
        Grid shape (default 6 x 6: 36 tokens).

    Returns
    -------
    ndarray (n_rows * n_cols, n_rows * n_cols) float64
        Symmetric, zero diagonal.
    """
    if int(n_rows) != n_rows or int(n_cols) != n_cols or n_rows < 1 or n_cols < 1:
        raise DataFormatError(
            None, "grid shape", f"two integers >= 1, found {n_rows!r} x {n_cols!r}"
        )
    rows, cols = np.divmod(np.arange(int(n_rows) * int(n_cols)), int(n_cols))
    return np.hypot(rows[:, None] - rows[None, :], cols[:, None] - cols[None, :])


def default_gap(costs: np.ndarray) -> float:
    """Our default linear gap cost: the mean off-diagonal substitution cost.

    Parameters
    ----------
    costs : ndarray (n_tokens, n_tokens)

    Returns
    -------
    float
        0.0 for a 1 x 1 matrix.
    """
    c = _check_costs(costs)
    n = c.shape[0]
    if n < 2:
        return 0.0
    return float(c[~np.eye(n, dtype=bool)].mean())


def integerize(costs: np.ndarray, gap: float, scale: float) -> tuple[np.ndarray, int]:
    """Integer costs ``rint(costs * scale)`` and gap ``rint(gap * scale)`` (round half to even).

    Parameters
    ----------
    costs : ndarray (n_tokens, n_tokens)
    gap : float
    scale : float
        Integer units per cost unit, > 0.

    Returns
    -------
    int_costs : ndarray (n_tokens, n_tokens) int64
    int_gap : int
    """
    c = _check_costs(costs)
    g = _check_gap(gap)
    s = _check_scale(scale)
    return np.rint(c * s).astype(np.int64), int(np.rint(g * s))


def int_dp_range(int_costs: np.ndarray, int_gap: int, max_length: int) -> tuple[int, int]:
    """Worst-case range of the values inside an integer kernel.

    The kernels run the shifted recurrence ``H'[i, j] = H[i, j] - (i + j) * gap`` (see
    ``sensorimotor.align._kernels``). Every path to cell (i, j) has at least ``|i - j|`` gaps
    and the best path costs at most ``min(i, j)`` substitution-or-two-gaps steps plus
    ``|i - j|`` gaps, so ``-2 gap min(i, j) <= H'[i, j] <= 0``; a diagonal candidate
    ``H' + C - 2 gap`` exceeds 0 by at most ``max(0, max C - 2 gap)``. Padding lanes and
    columns stay inside the same bounds.

    Parameters
    ----------
    int_costs : ndarray (n_tokens, n_tokens) int
    int_gap : int
    max_length : int
        The longest ``min(len(query), len(target block))`` the kernel meets; the longest
        sequence is always a safe value.

    Returns
    -------
    span : int
        ``2 gap max(max_length, 1) + max(0, max C - 2 gap)``: the width of the range of
        DP values and candidates.
    step : int
        ``max(max C, 2 gap)``: the largest magnitude of one profile entry ``C - 2 gap``.
    """
    max_cost = int(np.max(int_costs)) if int_costs.size else 0
    g2 = 2 * int(int_gap)
    return g2 * max(int(max_length), 1) + max(0, max_cost - g2), max(max_cost, g2)


def _fits(int_costs: np.ndarray, int_gap: int, max_length: int, precision: str) -> bool:
    span, step = int_dp_range(int_costs, int_gap, max_length)
    return span <= _SPAN_LIMITS[precision] and step <= _STEP_LIMITS[precision]


def choose_scale(
    costs: np.ndarray, gap: float, max_length: int, *, precision: str = "int16"
) -> float | None:
    """The automatic scale for an integer kernel, or None when no scale >= 1 fits.

    Integral costs (and gap) get ``1.0`` (exact) when it fits. Otherwise the largest integer
    scale ``s <= MAX_SCALE`` whose integerised costs keep every DP value within the kernel's
    limits (:func:`int_dp_range` against :data:`INT16_SPAN_LIMIT` and
    :data:`INT16_STEP_LIMIT`, or :data:`INT32_LIMIT`); integer scales keep integral costs
    proportional.

    Parameters
    ----------
    costs : ndarray (n_tokens, n_tokens)
    gap : float
    max_length : int
        See :func:`int_dp_range`.
    precision : {"int16", "int32"}

    Returns
    -------
    float or None
    """
    if precision not in _SPAN_LIMITS:
        raise InvalidOptionError("precision", precision, tuple(_SPAN_LIMITS))
    c = _check_costs(costs)
    g = _check_gap(gap)

    def fits(s: float) -> bool:
        ic, ig = np.rint(c * s).astype(np.int64), int(np.rint(g * s))
        return _fits(ic, ig, max_length, precision)

    if _is_integral(c, g):
        return 1.0 if fits(1.0) else None
    if not fits(1.0):
        return None
    lo, hi = 1, MAX_SCALE  # fits(lo) holds; rint(x * s) is non-decreasing in s
    if fits(hi):
        return float(hi)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if fits(mid):
            lo = mid
        else:
            hi = mid
    return float(lo)


def plan_kernel(
    costs: np.ndarray,
    gap: float,
    max_length: int,
    *,
    precision: str = "auto",
    scale: float | None = None,
) -> KernelPlan:
    """Decide the kernel and integer costs for sequences up to ``max_length``.

    Parameters
    ----------
    costs : ndarray (n_tokens, n_tokens)
    gap : float
    max_length : int
        See :func:`int_dp_range`.
    precision : {"auto", "float64", "int16", "int32"}
    scale : float or None
        None chooses one (:func:`choose_scale`); an explicit scale is checked against the
        kernel's limit.

    Returns
    -------
    KernelPlan

    Raises
    ------
    DataFormatError
        (a ValueError) when the requested integer kernel cannot hold the worst case.
    """
    if precision not in PRECISIONS:
        raise InvalidOptionError("precision", precision, PRECISIONS)
    c = _check_costs(costs)
    g = _check_gap(gap)
    if precision == "float64":
        if scale is not None:
            raise DataFormatError(
                None, "scale", f"no scale with precision='float64', found {scale!r}"
            )
        return KernelPlan("float64", 1.0, None, None, True, 0.0)
    if scale is not None:
        s = _check_scale(scale)
        ic, ig = integerize(c, g, s)
        candidates = ("int16", "int32") if precision == "auto" else (precision,)
        for p in candidates:
            if _fits(ic, ig, max_length, p):
                return _plan(p, s, c, g)
        span, step = int_dp_range(ic, ig, max_length)
        p = candidates[-1]
        raise DataFormatError(
            None,
            "scale",
            f"a scale that fits {p} (span <= {_SPAN_LIMITS[p]}, step <= {_STEP_LIMITS[p]}) for "
            f"sequences of length {max_length}; scale={s} gives span {span}, step {step}",
        )
    if precision == "auto":
        s16 = choose_scale(c, g, max_length, precision="int16")
        if s16 is not None and (s16 >= MIN_INT16_SCALE or _is_integral(c, g)):
            return _plan("int16", s16, c, g)
        s32 = choose_scale(c, g, max_length, precision="int32")
        if s32 is not None:
            return _plan("int32", s32, c, g)
        return KernelPlan("float64", 1.0, None, None, True, 0.0)
    chosen = choose_scale(c, g, max_length, precision=precision)
    if chosen is None:
        span, step = int_dp_range(*integerize(c, g, 1.0), max_length)
        instead = "'auto' or 'int32'" if precision == "int16" else "'float64'"
        raise DataFormatError(
            None,
            "precision",
            f"sequences of length {max_length} overflow {precision} even at scale 1 (span "
            f"{span}, step {step}; limits {_SPAN_LIMITS[precision]}, {_STEP_LIMITS[precision]}); "
            f"use precision={instead}",
        )
    return _plan(precision, chosen, c, g)


def _plan(precision: str, scale: float, c: np.ndarray, g: float) -> KernelPlan:
    ic, ig = np.rint(c * scale).astype(np.int64), int(np.rint(g * scale))
    exact = bool(np.array_equal(ic, c * scale) and ig == g * scale)
    return KernelPlan(precision, float(scale), ic, ig, exact, 0.0 if exact else 0.5 / scale)


# ----------------------------------------------------------------------------- distances


def needleman_wunsch(a: np.ndarray, b: np.ndarray, costs: np.ndarray, gap: float) -> float:
    """Minimum global alignment cost of two token sequences (float64 reference).

    Parameters
    ----------
    a : ndarray (len_a,) int
        Tokens in ``[0, n_tokens)``.
    b : ndarray (len_b,) int
    costs : ndarray (n_tokens, n_tokens)
        Substitution costs, finite and >= 0; ``costs[a_i, b_j]`` is used.
    gap : float
        Linear gap cost, finite and >= 0.

    Returns
    -------
    float
        ``H[len_a, len_b]`` of ``H[i, j] = min(H[i-1, j-1] + costs[a_i, b_j],
        H[i-1, j] + gap, H[i, j-1] + gap)``, ``H[i, 0] = i gap``, ``H[0, j] = j gap``.
        Memory O(min(len_a, len_b)).
    """
    c = _check_costs(costs)
    g = _check_gap(gap)
    (sa, sb), _ = _check_sequences([a, b], c.shape[0], "sequence")
    # uint16 tokens: the same compiled specialisation as the batched kernels
    return float(
        _kernels.nw_float(
            sa.astype(np.uint16), sb.astype(np.uint16), c, np.ascontiguousarray(c.T), g
        )
    )


def alignment_distances(
    queries: SequenceCollection,
    targets: SequenceCollection | None = None,
    *,
    costs: np.ndarray,
    gap: float,
    precision: str = "auto",
    scale: float | None = None,
    n_threads: int | None = None,
) -> np.ndarray:
    """Needleman-Wunsch costs between every query and every target.

    Parameters
    ----------
    queries : sequence of ndarray (len_i,) int, or ndarray (n_queries, length) int
        Token sequences, tokens in ``[0, n_tokens)``; lengths may differ (and be 0).
    targets : same as queries, or None
        None: all pairs among ``queries``; each unordered pair is computed once, the result
        is symmetric with a zero diagonal (``costs`` must then be symmetric with a zero
        diagonal).
    costs : ndarray (n_tokens, n_tokens)
        Substitution costs, finite and >= 0 (e.g. :func:`grid_costs`).
    gap : float
        Linear gap cost, finite and >= 0 (e.g. :func:`default_gap`).
    precision : {"auto", "float64", "int16", "int32"}
        Kernel; see the module docstring and :func:`plan_kernel`.
    scale : float or None
        Integer kernels: integer units per cost unit; None chooses the largest safe one
        (capped at :data:`MAX_SCALE`, 1 for integral costs).
    n_threads : int or None
        numba threads for this call (None: numba's current setting, itself
        ``NUMBA_NUM_THREADS`` by default); the previous setting is restored afterwards.

    Returns
    -------
    ndarray (n_queries, n_targets) float64
        ``D[i, j]`` = cost of aligning query i with target j.
    """
    if precision not in PRECISIONS:
        raise InvalidOptionError("precision", precision, PRECISIONS)
    c = _check_costs(costs)
    g = _check_gap(gap)
    n_tokens = c.shape[0]
    q_seqs, q_lengths = _check_sequences(queries, n_tokens, "query")
    symmetric = targets is None
    if symmetric:
        t_seqs, t_lengths = q_seqs, q_lengths
        if not np.array_equal(c, c.T) or np.any(np.diag(c) != 0):
            raise DataFormatError(
                None,
                "costs",
                "a symmetric matrix with a zero diagonal when targets is None (each pair is "
                "computed once); pass targets=queries for general costs",
            )
    else:
        t_seqs, t_lengths = _check_sequences(targets, n_tokens, "target")
    n_q, n_t = len(q_seqs), len(t_seqs)
    threads = _check_threads(n_threads)
    out = np.zeros((n_q, n_t))
    if n_q == 0 or n_t == 0:
        return out

    if symmetric:
        # The longest query a block meets is the second-longest sequence (pairs p < q only).
        max_length = int(np.sort(q_lengths)[-2]) if n_q > 1 else 0
    else:
        max_length = int(min(q_lengths.max(), t_lengths.max()))
    plan = plan_kernel(c, g, max_length, precision=precision, scale=scale)

    previous = numba.get_num_threads()
    try:
        if threads is not None:
            numba.set_num_threads(threads)
        n_workers = numba.get_num_threads()
        if plan.precision == "float64":
            _float_distances(q_seqs, t_seqs, c, g, symmetric, out)
        else:
            _integer_distances(
                q_seqs, q_lengths, t_seqs, t_lengths, plan, symmetric, n_workers, out
            )
    finally:
        numba.set_num_threads(previous)
    return out


def _float_distances(
    q_seqs: list[np.ndarray],
    t_seqs: list[np.ndarray],
    c: np.ndarray,
    g: float,
    symmetric: bool,
    out: np.ndarray,
) -> None:
    q_tok, q_off = _concatenate(q_seqs)
    t_tok, t_off = (q_tok, q_off) if symmetric else _concatenate(t_seqs)
    n_q, n_t = len(q_seqs), len(t_seqs)
    if symmetric:
        pair_q, pair_t = np.triu_indices(n_q, k=1)
    else:
        pair_q, pair_t = np.divmod(np.arange(n_q * n_t), n_t)
    pair_q = np.ascontiguousarray(pair_q, dtype=np.int64)
    pair_t = np.ascontiguousarray(pair_t, dtype=np.int64)
    values = np.empty(pair_q.shape[0])
    _kernels.pairs_float(
        q_tok, q_off, t_tok, t_off, pair_q, pair_t, c, np.ascontiguousarray(c.T), float(g), values
    )
    out[pair_q, pair_t] = values
    if symmetric:
        out[pair_t, pair_q] = values


def _integer_distances(
    q_seqs: list[np.ndarray],
    q_lengths: np.ndarray,
    t_seqs: list[np.ndarray],
    t_lengths: np.ndarray,
    plan: KernelPlan,
    symmetric: bool,
    n_workers: int,
    out: np.ndarray,
) -> None:
    assert plan.int_costs is not None and plan.int_gap is not None
    int_costs = plan.int_costs
    # Lanes hold targets: put the larger set there so blocks are full (costs transposed to match).
    swap = not symmetric and len(t_seqs) < len(q_seqs)
    if swap:
        q_seqs, t_seqs = t_seqs, q_seqs
        q_lengths, t_lengths = t_lengths, q_lengths
        int_costs = int_costs.T
    q_tok, q_off = _concatenate(q_seqs)
    t_tok, t_off = (q_tok, q_off) if symmetric else _concatenate(t_seqs)
    t_order = np.argsort(t_lengths, kind="stable").astype(np.int64)
    q_order = np.argsort(-q_lengths, kind="stable").astype(np.int64)  # longest first: a short tail
    raw = np.zeros((len(q_seqs), len(t_seqs)), np.int64)
    lane_type = np.zeros(0, _DTYPES[plan.precision])
    offset = 0
    if plan.precision == "int16":
        offset = _kernels.int16_offset(int(int_costs.max()), int(plan.int_gap))
    _kernels.align_blocks(
        q_tok,
        q_off,
        q_order,
        t_tok,
        t_off,
        t_order,
        np.ascontiguousarray(int_costs),
        int(plan.int_gap),
        offset,
        lane_type,
        symmetric,
        int(n_workers),
        raw,
    )
    values = raw.T if swap else raw
    out[...] = values / plan.scale
    if symmetric:
        np.fill_diagonal(out, 0.0)


def _concatenate(seqs: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    lengths = np.array([s.shape[0] for s in seqs], dtype=np.int64)
    offsets = np.zeros(len(seqs) + 1, np.int64)
    np.cumsum(lengths, out=offsets[1:])
    tokens = np.concatenate(seqs).astype(np.uint16) if seqs else np.zeros(0, np.uint16)
    return tokens, offsets


# ----------------------------------------------------------------------------- validation


def _check_costs(costs: Any) -> np.ndarray:
    c = np.asarray(costs)
    if c.ndim != 2 or c.shape[0] != c.shape[1] or c.shape[0] == 0:
        raise DataFormatError(
            None,
            "costs",
            f"a square (n_tokens, n_tokens) matrix with n_tokens >= 1, found shape {c.shape}",
        )
    if c.shape[0] > _MAX_TOKENS:
        raise DataFormatError(None, "costs", f"at most {_MAX_TOKENS} tokens, found {c.shape[0]}")
    if not (np.issubdtype(c.dtype, np.number) and not np.issubdtype(c.dtype, np.complexfloating)):
        raise DataFormatError(None, "costs", f"real numbers, found dtype {c.dtype}")
    c = np.ascontiguousarray(c, dtype=np.float64)
    bad = ~np.isfinite(c)
    if bad.any():
        r, k = np.argwhere(bad)[0]
        raise DataFormatError(None, f"costs[{r}, {k}]", f"a finite cost, found {c[r, k]}")
    if (c < 0).any():
        r, k = np.argwhere(c < 0)[0]
        raise DataFormatError(None, f"costs[{r}, {k}]", f"a cost >= 0, found {c[r, k]}")
    return c


def _check_number(value: Any, name: str, *, zero_ok: bool) -> float:
    """A finite float, >= 0 (``zero_ok``) or > 0, else an error naming ``name``."""
    expected = f"a finite number {'>=' if zero_ok else '>'} 0, found {value!r}"
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise DataFormatError(None, name, expected) from None
    if not np.isfinite(v) or v < 0 or (v == 0 and not zero_ok):
        raise DataFormatError(None, name, expected)
    return v


def _check_gap(gap: Any) -> float:
    return _check_number(gap, "gap", zero_ok=True)


def _check_scale(scale: Any) -> float:
    return _check_number(scale, "scale", zero_ok=False)


def _check_threads(n_threads: int | None) -> int | None:
    if n_threads is None:
        return None
    top = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]  # numba.config sets its options at import
    if (
        isinstance(n_threads, bool)
        or not isinstance(n_threads, int | np.integer)
        or not 1 <= n_threads <= top
    ):
        raise DataFormatError(
            None, "n_threads", f"an integer in [1, {top}] (NUMBA_NUM_THREADS), found {n_threads!r}"
        )
    return int(n_threads)


def _check_sequences(seqs: Any, n_tokens: int, kind: str) -> tuple[list[np.ndarray], np.ndarray]:
    if isinstance(seqs, np.ndarray):
        if seqs.ndim != 2:
            raise DataFormatError(
                None,
                f"{kind} sequences",
                "a list of 1-D token arrays or a 2-D array (n_sequences, length), "
                f"found a {seqs.ndim}-D array",
            )
        items = list(seqs)
    else:
        try:
            items = list(seqs)
        except TypeError:
            raise DataFormatError(
                None,
                f"{kind} sequences",
                f"a list of 1-D token arrays, found {type(seqs).__name__}",
            ) from None
    out = []
    for idx, item in enumerate(items):
        x = np.asarray(item)
        where = f"{kind} {idx}"
        if x.ndim != 1:
            raise DataFormatError(None, where, f"a 1-D token sequence, found shape {x.shape}")
        if x.size == 0:
            out.append(np.zeros(0, np.int64))
            continue
        if not np.issubdtype(x.dtype, np.integer) or x.dtype == np.bool_:
            raise DataFormatError(None, where, f"integer tokens, found dtype {x.dtype}")
        bad = (x < 0) | (x >= n_tokens)
        if bad.any():
            pos = int(np.argmax(bad))
            raise DataFormatError(
                None, f"{where}, position {pos}", f"a token in [0, {n_tokens}), found {x[pos]}"
            )
        out.append(x.astype(np.int64, copy=False))
    lengths = np.array([s.shape[0] for s in out], dtype=np.int64)
    return out, lengths


def _is_integral(c: np.ndarray, g: float) -> bool:
    return bool(np.array_equal(c, np.rint(c)) and g == np.rint(g))
