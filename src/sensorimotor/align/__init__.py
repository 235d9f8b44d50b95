"""Alignment kernels and distance matrices between token sequences (sinapov2011).

May import only numpy, numba (with its llvmlite), scipy and :mod:`sensorimotor.errors`.
"""

from sensorimotor.align.needleman_wunsch import (
    INT16_SPAN_LIMIT,
    INT16_STEP_LIMIT,
    INT32_LIMIT,
    MAX_SCALE,
    MIN_INT16_SCALE,
    PRECISIONS,
    KernelPlan,
    alignment_distances,
    choose_scale,
    default_gap,
    grid_costs,
    int_dp_range,
    integerize,
    needleman_wunsch,
    plan_kernel,
)

__all__ = [
    "INT16_SPAN_LIMIT",
    "INT16_STEP_LIMIT",
    "INT32_LIMIT",
    "MAX_SCALE",
    "MIN_INT16_SCALE",
    "PRECISIONS",
    "KernelPlan",
    "alignment_distances",
    "choose_scale",
    "default_gap",
    "grid_costs",
    "int_dp_range",
    "integerize",
    "needleman_wunsch",
    "plan_kernel",
]
