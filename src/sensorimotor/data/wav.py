"""Writing streams as WAV files a person can listen to."""

from __future__ import annotations

import io
import wave
from os import PathLike
from pathlib import Path

import numpy as np

from sensorimotor.data.store import atomic_write_bytes


def write_wav(path: str | PathLike[str], samples: np.ndarray, rate: float) -> None:
    """Write samples as 16-bit PCM WAV, atomically (temporary file, then rename).

    Parameters
    ----------
    path : path-like
        Destination file.
    samples : ndarray of shape (n,) or (n, n_channels)
        Integer samples are written as int16 (clipped); floats are taken in [-1, 1].
    rate : float
        Sample rate in Hz (rounded to an integer).
    """
    x = np.asarray(samples)
    if x.ndim == 1:
        x = x[:, None]
    if not np.issubdtype(x.dtype, np.integer):
        x = np.round(np.clip(x, -1.0, 1.0) * 32767.0)
    pcm = np.clip(x, -32768, 32767).astype("<i2")
    buf = io.BytesIO()
    with wave.open(buf, "wb") as w:
        w.setnchannels(int(pcm.shape[1]))
        w.setsampwidth(2)
        w.setframerate(round(rate))
        w.writeframes(pcm.tobytes())
    atomic_write_bytes(Path(path), buf.getvalue())
