"""Metrics and result records shared by the experiments."""

from sensorimotor.evaluation.results import ExperimentResult, Spread, Timing

__all__ = ["ExperimentResult", "Spread", "Timing"]
