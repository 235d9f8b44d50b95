"""Stream preparation shared by the experiments that summarise raw streams (``higy2016``, ``sinapov2016``)."""

from __future__ import annotations

import numpy as np


def fill_missing_samples(stream: np.ndarray) -> np.ndarray:
    """A stream as (T, C) float64 with NaN samples replaced by their channel's mean (0 for an all-NaN channel).

    Parameters
    ----------
    stream : ndarray of shape (T,) or (T, C)

    Returns
    -------
    ndarray of shape (T, C)
        A 1-D stream becomes one channel; non-finite samples take their channel's mean.
    """
    x = np.asarray(stream, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    bad = ~np.isfinite(x)
    if bad.any():
        with np.errstate(all="ignore"):
            fill = np.nan_to_num(np.nanmean(np.where(bad, np.nan, x), axis=0), nan=0.0)
        x = np.where(bad, fill[None, :], x)
    return x


__all__ = ["fill_missing_samples"]
