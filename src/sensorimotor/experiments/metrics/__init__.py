"""Metrics contracts: the typed shape of what each experiment writes to ``results.json``.

:mod:`~sensorimotor.experiments.metrics.check` holds the checker and explains the
contracts; each other module holds one experiment's contract (``koonce.KoonceMetrics``),
which the experiment names as its second type argument and its report sections take as
``ReportInput[KoonceMetrics]``.
"""

from sensorimotor.experiments.metrics.check import MetricsContractError, check_metrics, mismatches
from sensorimotor.experiments.metrics.common import ShapeCheck, SpreadJSON

__all__ = ["MetricsContractError", "ShapeCheck", "SpreadJSON", "check_metrics", "mismatches"]
