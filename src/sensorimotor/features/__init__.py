"""Features: pure functions from streams to vectors."""

from sensorimotor.features.temporal import temporal_bin_means

__all__ = ["temporal_bin_means"]
