"""Compiled Needleman-Wunsch kernels: a float64 reference and inter-sequence SIMD kernels.

Private module; :mod:`sensorimotor.align.needleman_wunsch` validates inputs and chooses a kernel.

Integer kernels (int16 or int32)
--------------------------------
One query is aligned against a *block* of ``W`` targets at once, one target per SIMD lane
(inter-sequence vectorisation): a single DP row is latency-bound, many independent rows are
not. ``W = LANE_BITS / bits``: one vector register, 32 int16 or 16 int32 lanes with AVX-512
(16 / 8 otherwise).

The recurrence is shifted so that a gap costs nothing inside the loop. With
``H'[i, j] = H[i, j] - (i + j) * g``::

    H'[i, j] = min(H'[i-1, j-1] + (C[a_i, b_j] - 2 g),  H'[i-1, j],  H'[i, j-1])
    H'[i, 0] = H'[0, j] = 0,    cost = H'[La, Lb] + (La + Lb) * g

which is one add and two mins per cell instead of three adds and two mins. Because any path
has at least ``|i - j|`` gaps and the all-gap / diagonal paths bound the optimum,
``-2 g min(i, j) <= H'[i, j] <= 0``, and a diagonal candidate exceeds 0 by at most
``max(0, max C - 2 g)``. Lanes store ``H' + offset``; int16 lanes use
``offset = 32767 - max(0, max C - 2 g)``, so they hold a span of almost 65535 values with
plain (wrapping) adds that never wrap: safe whenever
``2 g min(La, Lb) + max(0, max C - 2 g) <= 65535`` and every single cost fits int16 (checked
by the caller with margin; see ``needleman_wunsch.int_dp_range``). int32 lanes use offset 0.
(A saturating add would also be safe with offset 32767, but ``vpaddsw`` runs at about 70%
of the speed of ``vpaddw`` here.)

The hot loop is emitted as LLVM IR through a numba intrinsic rather than left to the
auto-vectoriser: written as numpy loops, numba keeps the loop-carried "up" and "diagonal"
vectors in memory (store-forwarding latency on every step) and re-checks aliasing on every
row, which ran 4-7x slower here. The intrinsic keeps them in registers as ``<W x i16>`` SSA values
and processes ``STRIP`` target columns per pass over the query, so the column buffer in
memory is read and written once per ``STRIP`` columns.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from llvmlite import binding as llvm  # numba's own code generator, installed with numba
from llvmlite import ir
from numba import njit, prange
from numba.core import types
from numba.extending import intrinsic


def _host_has_avx512() -> bool:
    # numba.config sets its options at import (globals().update): mypy cannot see them.
    if numba.config.CPU_NAME or numba.config.CPU_FEATURES:  # type: ignore[attr-defined]
        return False  # a portable (cross-CPU) build was asked for: assume 256-bit vectors
    try:
        return bool(llvm.get_host_cpu_features().get("avx512bw", False))
    except RuntimeError:
        return False


LANE_BITS = 512 if _host_has_avx512() else 256
"""Width of one lane group in bits: one vector register (32 int16 / 16 int32 lanes with
AVX-512, else 16 / 8). Each strip column keeps one lane group in registers, so the group must
fit one register or ``STRIP`` columns would spill on a 16-register machine."""

STRIP = 8
"""Target columns per pass of the query over the column buffer (one vector register each)."""


BLOCKS_PER_WORKER = 4
"""With at least this many target blocks per worker, workers take whole blocks; with fewer,
they share the queries of one block at a time."""


def int16_offset(max_cost: int, gap: int) -> int:
    """Stored value of ``H' = 0`` in int16 lanes: the largest that no candidate can overflow."""
    return 32767 - max(0, int(max_cost) - 2 * int(gap))


def _make_strip_kernel(n_cols: int) -> Callable[..., None]:
    """Build an intrinsic that advances the DP by ``n_cols`` target columns for ``W`` lanes.

    ``strip(col, n_rows, prof, j0, a, last, top)``; values are stored as ``H' + top``:

    - ``col`` : (>= n_rows, W) int, C-contiguous. On entry ``col[i] = H'[i, j0]`` for
      ``i < n_rows``; on exit ``col[i] = H'[i, j0 + n_cols]``.
    - ``n_rows`` : int, ``len(a) + 1``.
    - ``prof`` : (n_columns, n_tokens, W) int, C-contiguous target profile,
      ``prof[j, t, k] = C[t, b_k[j]] - 2 g``.
    - ``j0`` : int, index of the first target column of the strip (0-based, so the strip
      computes DP columns ``j0 + 1 .. j0 + n_cols``).
    - ``a`` : (len(a),) unsigned int query tokens.
    - ``last`` : (>= n_cols, W) int; on exit ``last[m] = H'[len(a), j0 + 1 + m]``.
    - ``top`` : int, the stored value of ``H' = 0`` (row 0).
    """

    @intrinsic
    def strip(
        typingctx: Any, col: Any, n_rows: Any, prof: Any, j0: Any, a: Any, last: Any, top: Any
    ) -> Any:
        if not (isinstance(col, types.Array) and isinstance(col.dtype, types.Integer)):
            return None
        if not (
            isinstance(a, types.Array)
            and isinstance(a.dtype, types.Integer)
            and not a.dtype.signed  # type: ignore[attr-defined]  # numba's stub of Integer omits it
            and a.dtype.bitwidth < 64  # type: ignore[attr-defined]  # numba's stub of Integer omits it
        ):
            return None  # tokens are zero-extended: unsigned only
        sig = types.void(col, n_rows, prof, j0, a, last, top)

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            col_t, n_rows_t, prof_t, j0_t, a_t, last_t, top_t = signature.args
            col_v, n_rows_v, prof_v, j0_v, a_v, last_v, top_v = args
            bits = col_t.dtype.bitwidth
            lanes = LANE_BITS // bits
            elem = ir.IntType(bits)
            vec = ir.VectorType(elem, lanes)
            i64 = ir.IntType(64)
            align = bits // 8
            col_a = context.make_array(col_t)(context, builder, col_v)
            prof_a = context.make_array(prof_t)(context, builder, prof_v)
            a_a = context.make_array(a_t)(context, builder, a_v)
            last_a = context.make_array(last_t)(context, builder, last_v)
            n_rows_i = context.cast(builder, n_rows_v, n_rows_t, types.int64)
            j0_i = context.cast(builder, j0_v, j0_t, types.int64)
            n_tokens = builder.extract_value(prof_a.shape, 1)
            width = ir.Constant(i64, lanes)

            def vload(base: Any, offset: Any) -> Any:
                ptr = builder.bitcast(builder.gep(base, [offset]), vec.as_pointer())
                return builder.load(ptr, align=align)

            def vstore(value: Any, base: Any, offset: Any) -> None:
                ptr = builder.bitcast(builder.gep(base, [offset]), vec.as_pointer())
                builder.store(value, ptr, align=align)

            def vmin(x: Any, y: Any) -> Any:
                return builder.select(builder.icmp_signed("<", x, y), x, y)

            column_stride = builder.mul(n_tokens, width)
            prof_bases = [
                builder.gep(
                    prof_a.data,
                    [builder.mul(builder.add(j0_i, ir.Constant(i64, m)), column_stride)],
                )
                for m in range(n_cols)
            ]
            # Row 0 is H' = 0, stored as ``top``, so the "up" values start there.
            top_e = context.cast(builder, top_v, top_t, col_t.dtype)
            undef = ir.Constant(vec, ir.Undefined)
            lane0 = ir.Constant(ir.IntType(32), 0)
            splat = ir.Constant(ir.VectorType(ir.IntType(32), lanes), [0] * lanes)
            zero = builder.shuffle_vector(builder.insert_element(undef, top_e, lane0), undef, splat)
            prev_left_0 = vload(col_a.data, ir.Constant(i64, 0))
            vstore(zero, col_a.data, ir.Constant(i64, 0))

            entry = builder.block
            header = builder.append_basic_block("nw.header")
            body = builder.append_basic_block("nw.body")
            done = builder.append_basic_block("nw.done")
            builder.branch(header)

            builder.position_at_end(header)
            row = builder.phi(i64)
            row.add_incoming(ir.Constant(i64, 1), entry)
            prev_left = builder.phi(vec)  # H'[i-1, j0]: the diagonal of the strip's first column
            prev_left.add_incoming(prev_left_0, entry)
            ups = []  # H'[i-1, j0+1+m]
            for _ in range(n_cols):
                up = builder.phi(vec)
                up.add_incoming(zero, entry)
                ups.append(up)
            builder.cbranch(builder.icmp_signed("<", row, n_rows_i), body, done)

            builder.position_at_end(body)
            token = builder.load(builder.gep(a_a.data, [builder.sub(row, ir.Constant(i64, 1))]))
            token_offset = builder.mul(builder.zext(token, i64), width)
            row_offset = builder.mul(row, width)
            left = vload(col_a.data, row_offset)
            first_left = left
            diagonal = prev_left
            new_ups = []
            for m in range(n_cols):
                candidate = builder.add(diagonal, vload(prof_bases[m], token_offset))
                value = vmin(vmin(candidate, left), ups[m])
                diagonal = ups[m]
                left = value
                new_ups.append(value)
            vstore(left, col_a.data, row_offset)
            next_row = builder.add(row, ir.Constant(i64, 1))
            body_end = builder.block
            builder.branch(header)
            row.add_incoming(next_row, body_end)
            prev_left.add_incoming(first_left, body_end)
            for up, new in zip(ups, new_ups, strict=True):
                up.add_incoming(new, body_end)

            builder.position_at_end(done)
            for m in range(n_cols):
                vstore(ups[m], last_a.data, builder.mul(ir.Constant(i64, m), width))
            return context.get_dummy_value()

        return sig, codegen

    return strip


_strip_main = _make_strip_kernel(STRIP)
_strip_one = _make_strip_kernel(1)


@intrinsic
def _fetch_add(typingctx: Any, counter: Any) -> Any:
    """Atomically ``counter[0] += 1``, returning the old value: a shared work queue.

    Workers take the next query from it instead of a fixed share, so a thread slowed by
    another process on a shared core does not hold the others up.
    """
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64):
        return None
    sig = types.int64(counter)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        arr = context.make_array(signature.args[0])(context, builder, args[0])
        return builder.atomic_rmw("add", arr.data, ir.Constant(ir.IntType(64), 1), "monotonic")

    return sig, codegen


@njit(nogil=True, cache=True)
def _align_query_block(
    a: np.ndarray,
    prof: np.ndarray,
    lengths: np.ndarray,
    n_lanes: int,
    gap: int,
    offset: int,
    col: np.ndarray,
    last: np.ndarray,
    out: np.ndarray,
) -> None:
    """Costs of query ``a`` against the targets of one profiled block, into ``out[:n_lanes]``.

    ``lengths[:n_lanes]`` must be ascending (targets sorted by length): each lane's cost is
    read when the strip that holds its last column is done; later columns are padding.
    """
    n_a = a.shape[0]
    n_cols = prof.shape[0]
    width = prof.shape[2]
    for i in range(n_a + 1):
        for k in range(width):
            col[i, k] = offset
    lane = 0
    while lane < n_lanes and lengths[lane] == 0:
        out[lane] = n_a * gap
        lane += 1
    j0 = 0
    while j0 < n_cols:
        step = STRIP if j0 + STRIP <= n_cols else 1
        if step == STRIP:
            _strip_main(col, n_a + 1, prof, j0, a, last, offset)
        else:
            _strip_one(col, n_a + 1, prof, j0, a, last, offset)
        while lane < n_lanes and lengths[lane] <= j0 + step:
            j = lengths[lane]
            out[lane] = np.int64(last[j - 1 - j0, lane]) - offset + (n_a + j) * gap
            lane += 1
        j0 += step


@njit(nogil=True, cache=True)
def _block_tokens(
    t_tokens: np.ndarray, t_offsets: np.ndarray, t_order: np.ndarray, start: int, width: int
) -> tuple[np.ndarray, np.ndarray]:
    """Tokens (n_cols, W) and lengths (W,) of the block of targets ``t_order[start:start+W]``.

    Lanes past the last target, and columns past a target's length, hold token 0 (padding,
    never read back).
    """
    stop = min(start + width, t_order.shape[0])
    lengths = np.zeros(width, np.int64)
    for k in range(stop - start):
        s = t_order[start + k]
        lengths[k] = t_offsets[s + 1] - t_offsets[s]
    tokens = np.zeros((lengths.max(), width), np.int64)
    for k in range(stop - start):
        s = t_order[start + k]
        for j in range(lengths[k]):
            tokens[j, k] = t_tokens[t_offsets[s] + j]
    return tokens, lengths


@njit(nogil=True, cache=True)
def _fill_profile(
    prof: np.ndarray, tokens: np.ndarray, costs: np.ndarray, gap: int, lo: int, hi: int
) -> None:
    """``prof[j, t, k] = costs[t, tokens[j, k]] - 2 gap`` for columns ``lo <= j < hi``."""
    for j in range(lo, hi):
        for t in range(costs.shape[0]):
            for k in range(tokens.shape[1]):
                prof[j, t, k] = costs[t, tokens[j, k]] - 2 * gap


@njit(nogil=True, cache=True)
def _work_block(
    q_tokens: np.ndarray,
    q_offsets: np.ndarray,
    q_order: np.ndarray,
    t_order: np.ndarray,
    start: int,
    prof: np.ndarray,
    lengths: np.ndarray,
    gap: int,
    offset: int,
    symmetric: bool,
    counter: np.ndarray,
    col: np.ndarray,
    out: np.ndarray,
) -> None:
    """One worker: take queries from ``counter`` and align each against the block."""
    width = prof.shape[2]
    stop = min(start + width, t_order.shape[0])
    # Symmetric: a query at sorted position p needs this block only if some lane is > p.
    n_use = stop - 1 if symmetric else q_order.shape[0]
    last = np.empty((STRIP, width), prof.dtype)
    res = np.empty(width, np.int64)
    while True:
        taken: int = _fetch_add(counter)  # type: ignore[call-arg]  # numba's stub keeps typingctx
        if taken >= n_use:
            break
        # Longest queries first, so the last ones to finish are short.
        p = n_use - 1 - taken if symmetric else taken
        q = t_order[p] if symmetric else q_order[p]
        a = q_tokens[q_offsets[q] : q_offsets[q + 1]]
        _align_query_block(a, prof, lengths, stop - start, gap, offset, col, last, res)
        for k in range(stop - start):
            t = t_order[start + k]
            if not symmetric:
                out[q, t] = res[k]
            elif start + k > p:
                out[q, t] = res[k]
                out[t, q] = res[k]


@njit(parallel=True, nogil=True, cache=True)
def align_blocks(
    q_tokens: np.ndarray,
    q_offsets: np.ndarray,
    q_order: np.ndarray,
    t_tokens: np.ndarray,
    t_offsets: np.ndarray,
    t_order: np.ndarray,
    costs: np.ndarray,
    gap: int,
    offset: int,
    lane_type: np.ndarray,
    symmetric: bool,
    n_workers: int,
    out: np.ndarray,
) -> None:
    """Integer alignment costs of queries against targets, written into ``out`` (int64).

    Parameters
    ----------
    q_tokens, t_tokens : ndarray (total_length,) uint16
        Concatenated token sequences; sequence ``s`` is ``tokens[offsets[s]:offsets[s + 1]]``.
    q_offsets, t_offsets : ndarray (n + 1,) int64
    q_order, t_order : ndarray (n,) int64
        Sequences sorted by length: targets ascending (blocks hold similar lengths), queries
        descending (longest first).
    costs : ndarray (n_tokens, n_tokens) int64
        Integer substitution costs.
    gap : int
        Integer linear gap cost.
    offset : int
        Stored value of ``H' = 0``: :func:`int16_offset` for int16, 0 for int32.
    lane_type : ndarray (0,) int16 or int32
        Its dtype selects the kernel.
    symmetric : bool
        Queries are the targets: only pairs with sorted position ``p < q`` are computed and
        ``out[x, y] = out[y, x]`` is written for both.
    n_workers : int
        Parallel workers (numba threads); each takes the next query from a shared counter.
    out : ndarray (n_queries, n_targets) int64
    """
    width = LANE_BITS // (8 * lane_type.itemsize)
    n_targets = t_order.shape[0]
    max_query = 0
    for q in range(q_offsets.shape[0] - 1):
        max_query = max(max_query, q_offsets[q + 1] - q_offsets[q])
    n_blocks = (n_targets + width - 1) // width
    # The parallel loops only call compiled helpers: parfor bodies are slow to compile.
    if n_blocks >= BLOCKS_PER_WORKER * n_workers:
        # Many blocks: each worker takes whole blocks (profile and all queries), so a block
        # with few queries does not leave workers idle and there is one barrier in all.
        counter = np.zeros(1, np.int64)
        for _ in prange(n_workers):
            col = np.empty((max_query + 1, width), lane_type.dtype)
            while True:
                taken: int = _fetch_add(counter)  # type: ignore[call-arg]  # numba's stub keeps typingctx
                if taken >= n_blocks:
                    break
                # Last blocks first: in the symmetric case they have the most queries.
                start = (n_blocks - 1 - taken) * width
                tokens, lengths = _block_tokens(t_tokens, t_offsets, t_order, start, width)
                prof = np.empty((tokens.shape[0], costs.shape[0], width), lane_type.dtype)
                _fill_profile(prof, tokens, costs, gap, 0, tokens.shape[0])
                own = np.zeros(1, np.int64)
                _work_block(
                    q_tokens, q_offsets, q_order, t_order, start, prof, lengths, gap, offset,
                    symmetric, own, col, out,
                )  # fmt: skip
        return
    # Few blocks: all workers share each block's queries.
    for start in range(0, n_targets, width):
        tokens, lengths = _block_tokens(t_tokens, t_offsets, t_order, start, width)
        n_cols = tokens.shape[0]
        prof = np.empty((n_cols, costs.shape[0], width), lane_type.dtype)
        chunk = (n_cols + n_workers - 1) // n_workers
        for w in prange(n_workers):
            _fill_profile(prof, tokens, costs, gap, w * chunk, min(n_cols, (w + 1) * chunk))
        counter = np.zeros(1, np.int64)
        for _ in prange(n_workers):
            col = np.empty((max_query + 1, width), lane_type.dtype)
            _work_block(
                q_tokens, q_offsets, q_order, t_order, start, prof, lengths, gap, offset,
                symmetric, counter, col, out,
            )  # fmt: skip


@njit(nogil=True, cache=True)
def _nw_rows(a: np.ndarray, b: np.ndarray, costs: np.ndarray, gap: float) -> float:
    """Float64 DP with one row over ``b``, four rows of ``a`` per pass.

    Each cell waits for its left neighbour, so one row at a time is latency-bound; four rows
    in flight (each lagging the previous by one cell) give the core four independent chains.
    The arithmetic per cell is unchanged, so results are identical to a row-by-row DP.
    """
    n_a = a.shape[0]
    n_b: int = b.shape[0]
    row = np.empty(n_b + 1)  # row[j] = H[i, j] of the last finished row i
    for j in range(n_b + 1):
        row[j] = j * gap
    i = 1
    while i + 3 <= n_a:
        c1, c2, c3, c4 = costs[a[i - 1]], costs[a[i]], costs[a[i + 1]], costs[a[i + 2]]
        d1, l1 = row[0], i * gap
        d2, l2 = l1, (i + 1) * gap
        d3, l3 = l2, (i + 2) * gap
        d4, l4 = l3, (i + 3) * gap
        row[0] = l4
        for j in range(1, n_b + 1):
            up = row[j]
            bj = b[j - 1]
            n1 = min(min(d1 + c1[bj], up + gap), l1 + gap)
            n2 = min(min(d2 + c2[bj], n1 + gap), l2 + gap)
            n3 = min(min(d3 + c3[bj], n2 + gap), l3 + gap)
            n4 = min(min(d4 + c4[bj], n3 + gap), l4 + gap)
            d1, l1, d2, l2, d3, l3, d4, l4 = up, n1, n1, n2, n2, n3, n3, n4
            row[j] = n4
        i += 4
    while i <= n_a:
        c1 = costs[a[i - 1]]
        d1, l1 = row[0], i * gap
        row[0] = l1
        for j in range(1, n_b + 1):
            up = row[j]
            l1 = min(min(d1 + c1[b[j - 1]], up + gap), l1 + gap)
            d1 = up
            row[j] = l1
        i += 1
    return row[n_b]


@njit(nogil=True, cache=True)
def nw_float(
    a: np.ndarray, b: np.ndarray, costs: np.ndarray, costs_t: np.ndarray, gap: float
) -> float:
    """Reference float64 Needleman-Wunsch cost; memory O(min(len(a), len(b))).

    ``H[i, j] = min(H[i-1, j-1] + costs[a[i-1], b[j-1]], H[i-1, j] + gap, H[i, j-1] + gap)``
    with ``H[i, 0] = i * gap`` and ``H[0, j] = j * gap``; returns ``H[len(a), len(b)]``.
    ``costs_t`` is ``costs.T`` (C-contiguous): the transposed grid gives the same cells.
    """
    if b.shape[0] <= a.shape[0]:
        return _nw_rows(a, b, costs, gap)
    return _nw_rows(b, a, costs_t, gap)


@njit(parallel=True, nogil=True, cache=True)
def pairs_float(
    q_tokens: np.ndarray,
    q_offsets: np.ndarray,
    t_tokens: np.ndarray,
    t_offsets: np.ndarray,
    pair_q: np.ndarray,
    pair_t: np.ndarray,
    costs: np.ndarray,
    costs_t: np.ndarray,
    gap: float,
    out: np.ndarray,
) -> None:
    """``out[p] = nw_float(query pair_q[p], target pair_t[p])``, in parallel over pairs."""
    for p in prange(pair_q.shape[0]):
        q = pair_q[p]
        t = pair_t[p]
        a = q_tokens[q_offsets[q] : q_offsets[q + 1]]
        b = t_tokens[t_offsets[t] : t_offsets[t + 1]]
        out[p] = nw_float(a, b, costs, costs_t, gap)
