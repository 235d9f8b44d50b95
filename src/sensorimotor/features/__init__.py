"""Features: pure functions from streams to vectors."""

from sensorimotor.features.spectral import binned_log_spectrogram
from sensorimotor.features.temporal import temporal_bin_means

__all__ = ["binned_log_spectrogram", "temporal_bin_means"]
