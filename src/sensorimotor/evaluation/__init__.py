"""The papers' cross-validation protocols (splits), result records and method comparisons."""

from sensorimotor.evaluation.results import ExperimentResult, Spread, Timing

__all__ = ["ExperimentResult", "Spread", "Timing"]
