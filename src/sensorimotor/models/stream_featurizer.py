"""MiniRocket features of a context's raw streams, fitted on a fold's training rows and saved without pickles.

A context's streams (one per interaction, each ``(n_samples, n_channels)``) become fixed-length
multichannel series, then the multivariate MiniRocket transform (Dempster, Schmidt & Webb, KDD
2021; sktime's ``MiniRocketMultivariate``, the ``peers`` extra) turns each into PPV features:

* :func:`stream_series`: one stream as a series of ``length`` timepoints. A slow stream (rate
  below :data:`AUDIO_RATE_THRESHOLD`, or no rate) is resampled to ``length`` samples
  (:func:`~sensorimotor.models.timeseries.to_fixed_length`); audio becomes its log power
  spectrogram in ``n_bands`` log-spaced bands over ``length`` time frames
  (:func:`~sensorimotor.features.spectral.binned_log_spectrogram`, the grid of the binned
  features), the bands as channels: MiniRocket's dilations reach at most ``length / 8``
  timepoints, so convolving 44.1 kHz samples would see only milliseconds of sound.
* :func:`stream_panel`: a list of streams as one panel ``(n, n_channels', length)``.
* :class:`MiniRocketFeaturizer`: the two as a scikit-learn transformer of lists of streams,
  whose features are MiniRocket's followed by each series channel's mean in a few time bins
  (the levels, which MiniRocket's zero-sum kernels mostly ignore), with
  :meth:`~MiniRocketFeaturizer.to_state` / :meth:`~MiniRocketFeaturizer.from_state` (JSON
  metadata plus five plain arrays) for saved models.

The transform is unsupervised: fitted on a fold's training rows, it serves every model fitted
inside that fold. The stream-to-series step uses nothing fitted, so a caller that fits one
featurizer per fold can compute :func:`stream_panel` once per context and use
:meth:`~MiniRocketFeaturizer.fit_panel` / :meth:`~MiniRocketFeaturizer.transform_panel`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from itertools import pairwise
from numbers import Integral, Real
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

from sensorimotor.errors import DataFormatError, SensorimotorError
from sensorimotor.features.spectral import binned_log_spectrogram
from sensorimotor.models.timeseries import MINIROCKET_MIN_LENGTH, MiniRocketTransformer, to_fixed_length
from sensorimotor.optional import missing_extra

#: Streams at or above this rate (Hz) are audio. The same value as
#: ``sensorimotor.tasks.context_models.AUDIO_RATE_THRESHOLD``, which this layer cannot import
#: (a test keeps the two equal).
AUDIO_RATE_THRESHOLD = 4000.0

#: ``meta["format"]`` and ``meta["version"]`` written by :meth:`MiniRocketFeaturizer.to_state`.
STATE_FORMAT = "sensorimotor.minirocket_featurizer"
STATE_VERSION = 1

#: The fitted MiniRocket parameters, in the order sktime's compiled transform takes them.
PARAMETER_KEYS = (
    "num_channels_per_combination",
    "channel_indices",
    "dilations",
    "num_features_per_dilation",
    "biases",
)

#: MiniRocket's fixed kernels (the 84 ways to place three weights of 2 among nine taps), and the
#: most channels one kernel combines.
N_MINIROCKET_KERNELS = 84
MAX_COMBINED_CHANNELS = 9


# -- parameters ----------------------------------------------------------------------------------
def _check_int(name: str, value: Any, low: int) -> int:
    """``value`` as an int >= ``low``, or a one-line error naming the parameter."""
    if isinstance(value, bool) or not isinstance(value, Integral) or value < low:
        raise DataFormatError(None, f"parameter {name}", f"expected an integer >= {low}, got {value!r}")
    return int(value)


def _check_rate(rate: Any) -> float | None:
    """``rate`` as a finite float > 0, or None (a slow stream); else a one-line error."""
    if rate is None:
        return None
    # math.isfinite takes any Real (a Fraction too), where np.isfinite raised TypeError.
    if isinstance(rate, bool) or not isinstance(rate, Real) or not math.isfinite(rate) or rate <= 0:
        raise DataFormatError(None, "parameter rate", f"expected a finite number > 0 (Hz) or None, got {rate!r}")
    return float(rate)


def _check_series_shape(length: Any, n_bands: Any) -> tuple[int, int]:
    """``(length, n_bands)`` checked: MiniRocket's kernels need ``length >= 9``."""
    return _check_int("length", length, MINIROCKET_MIN_LENGTH), _check_int("n_bands", n_bands, 1)


def is_audio(rate: float | None) -> bool:
    """Whether a stream of this rate (Hz; None: unknown, slow) is audio."""
    return rate is not None and rate >= AUDIO_RATE_THRESHOLD


# -- streams to series ---------------------------------------------------------------------------
def _checked_stream(samples: Any, where: str) -> np.ndarray:
    """``samples`` as a 2-D numeric array ``(n_samples >= 1, n_channels >= 1)``, finite; 1-D is one channel."""
    x = np.asarray(samples)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] < 1 or x.shape[1] < 1:
        raise DataFormatError(None, where, f"expected shape (n_samples >= 1, n_channels >= 1), got {np.shape(samples)}")
    if x.dtype.kind not in "fiu":
        raise DataFormatError(None, where, f"expected real numbers (float or integer PCM), got dtype {x.dtype}")
    if x.dtype.kind == "f" and not np.isfinite(x).all():
        raise DataFormatError(None, where, "expected finite values, found NaN or infinity")
    return x


def _series(x: np.ndarray, rate: float | None, length: int, n_bands: int) -> np.ndarray:
    """One checked stream as its series ``(n_channels', length)`` (parameters already checked)."""
    if is_audio(rate):
        assert rate is not None
        grid = binned_log_spectrogram(x, rate=rate, n_time_bins=length, n_freq_bins=n_bands)
        return np.ascontiguousarray(grid.reshape(length, n_bands).T)
    return to_fixed_length([x], length)[0]


def stream_series(samples: np.ndarray, rate: float | None, *, length: int = 128, n_bands: int = 16) -> np.ndarray:
    """One stream as a fixed-length multichannel series that MiniRocket can convolve.

    Parameters
    ----------
    samples : ndarray of shape (n_samples, n_channels) or (n_samples,)
        The stream (``n_samples >= 1``); 1-D is one channel. Float, or integer PCM for audio
        (scaled by its full range).
    rate : float or None
        Its sampling rate in Hz. At least :data:`AUDIO_RATE_THRESHOLD`: audio. None: a slow
        stream of unknown rate.
    length : int
        Timepoints of the series (>= 9, MiniRocket's kernel length).
    n_bands : int
        Audio only: frequency bands, equal in log frequency between 50 Hz and the Nyquist
        frequency.

    Returns
    -------
    ndarray of float64, shape (n_channels, length) for a slow stream, (n_bands, length) for audio
        A slow stream linearly resampled to ``length`` samples (its first and last kept; a
        stream shorter than ``length`` is stretched, one sample repeated). Audio: the mean
        log10 power (+1e-10) of each band in each of ``length`` equal time bins of a
        half-overlapping 26.6 ms STFT, channels averaged first; a clip shorter than
        ``length`` frames repeats its frames, one shorter than a window is zero-padded.

    Raises
    ------
    DataFormatError
        ``samples`` is empty, not 1-D or 2-D, not real numbers, or not finite; or a parameter
        is out of range.
    """
    rate = _check_rate(rate)
    length, n_bands = _check_series_shape(length, n_bands)
    return _series(_checked_stream(samples, "samples"), rate, length, n_bands)


def stream_panel(
    streams: Sequence[np.ndarray], rate: float | None, *, length: int = 128, n_bands: int = 16
) -> np.ndarray:
    """Streams of one modality (any lengths) as one panel of series, by :func:`stream_series`.

    Parameters
    ----------
    streams : sequence of ndarray, each of shape (n_samples_i, n_channels) or (n_samples_i,)
        At least one stream. An ndarray must be 3-D ``(n, n_samples, n_channels)``: a single
        2-D stream passed alone would otherwise be read as one stream per sample.
    rate, length, n_bands
        As in :func:`stream_series`.

    Returns
    -------
    ndarray of float64, shape (n, n_channels', length)
        ``n_channels'`` is the streams' channel count (slow) or ``n_bands`` (audio).

    Raises
    ------
    DataFormatError
        No stream; a stream as :func:`stream_series` refuses it (the message names its index);
        slow streams whose channel counts differ; or a parameter out of range.
    """
    rate = _check_rate(rate)
    length, n_bands = _check_series_shape(length, n_bands)
    if isinstance(streams, np.ndarray) and streams.ndim != 3:
        raise DataFormatError(
            None, "streams", f"expected a list of streams or an array (n, n_samples, n_channels), got {streams.shape}"
        )
    if len(streams) == 0:
        raise DataFormatError(None, "streams", "expected at least one stream")
    out: np.ndarray | None = None
    for i, samples in enumerate(streams):
        series = _series(_checked_stream(samples, f"stream {i}"), rate, length, n_bands)
        if out is None:
            out = np.empty((len(streams), *series.shape))
        elif series.shape[0] != out.shape[1]:
            raise DataFormatError(
                None, f"stream {i}", f"expected {out.shape[1]} channel(s) (as stream 0), got {series.shape[0]}"
            )
        out[i] = series
    assert out is not None
    return out


# -- sktime's compiled transform -----------------------------------------------------------------
def _compiled_transform() -> Any:
    """sktime's numba MiniRocket transform ``f(X float32 (n, c, t), parameters) -> float32 (n, n_features)``.

    It is a module-level function of sktime (not a public name); the same call that
    ``MiniRocketMultivariate.transform`` makes, minus its pandas conversion. Its absence is a
    one-line error rather than an AttributeError deep in a run.
    """
    try:
        import sktime
    except ImportError as exc:
        raise missing_extra("peers", exc) from None
    try:
        from sktime.transformations.rocket._minirocket_multi_numba import _transform_multi
    except ImportError:
        raise SensorimotorError(
            f"sktime {getattr(sktime, '__version__', '?')} no longer provides MiniRocket's compiled transform "
            "(sktime.transformations.rocket._minirocket_multi_numba._transform_multi), which "
            "MiniRocketFeaturizer calls on its fitted parameters; install sktime>=1.3,<2 (the peers extra)"
        ) from None
    return _transform_multi


def _minirocket_features(panel32: np.ndarray, parameters: tuple[np.ndarray, ...], n_jobs: int) -> np.ndarray:
    """PPV features ``(n, n_features)`` float64 of a float32 panel, on ``n_jobs`` numba threads (-1: all)."""
    transform = _compiled_transform()
    import numba

    # numba.config sets NUMBA_NUM_THREADS at import (through globals()), which mypy cannot see.
    max_threads: int = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]
    threads = max_threads if n_jobs == -1 else min(n_jobs, max_threads)
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        features = transform(panel32, parameters)
    except TypeError as exc:  # numba found no compiled signature: sktime changed its parameters
        raise SensorimotorError(
            f"sktime's MiniRocket transform refused the fitted parameters ({str(exc).splitlines()[0]}); "
            "MiniRocketFeaturizer was written for sktime>=1.3,<2 (the peers extra)"
        ) from None
    finally:
        numba.set_num_threads(before)
    return np.asarray(features, dtype=np.float64)


# -- the featurizer ------------------------------------------------------------------------------
class MiniRocketFeaturizer(TransformerMixin, BaseEstimator):
    """MiniRocket PPV features of a modality's raw streams (a list of ``(n_samples, n_channels)`` arrays).

    Each stream becomes a series by :func:`stream_series`, then sktime's multivariate MiniRocket
    transform (:class:`~sensorimotor.models.timeseries.MiniRocketTransformer`, the ``peers``
    extra) gives its PPV features, followed by the series' levels: each channel's mean in
    ``level_bins`` equal time bins. ``fit`` uses no labels: it draws each kernel/dilation's
    channel combination and takes the biases from quantiles of the convolution outputs of
    random fit streams, and only those.

    Parameters
    ----------
    rate : float or None
        The modality's sampling rate in Hz (at least :data:`AUDIO_RATE_THRESHOLD`: audio; None:
        a slow stream). A hyperparameter, not a fit parameter, because ``transform`` needs it
        too and ``clone`` must keep it.
    num_kernels : int
        PPV features wanted; MiniRocket makes ``84 * max(1, num_kernels // 84)`` (the default
        2,016 is 84 x 24, so exactly that many). The transform's cost hardly depends on it (about
        1 ms per 7-channel stream on one core); the classifier's after it and a saved model's
        size grow with it: a multinomial logistic regression on 400 rows takes 3.4 times as long
        on the paper's 9,996.
    length : int
        Timepoints of every series (>= 9). 128: 3 s of a slow stream at about 43 Hz, and of
        audio in 23 ms frames, near the STFT's own 13 ms hop; dilations then reach 15
        timepoints, so one kernel spans the whole series.
    n_bands : int
        Audio only: log-spaced frequency bands (channels of the series); 16 gives bands of
        about half an octave from 50 Hz to 22 kHz.
    level_bins : int
        Time bins of the level features appended after the PPV features (0: none; at most
        ``length``). MiniRocket's kernels sum to zero: half its features (those that skip the
        series' padded ends) ignore a constant offset of a channel, and the other half see it
        only where a kernel overlaps the zero padding. The levels give a sensor's level, an
        object's offset or a sound's average spectrum directly. One bin (the default) is each
        channel's mean over the stream.
    random_state : int or None
        Seed of the kernels' channel combinations and of the streams their biases come from
        (0 <= seed < 2**32; NumPy's global RNG is left as it was). None: drawn from NumPy's
        global RNG.
    n_jobs : int
        numba threads of ``transform`` (-1: all). 1 by default: experiment units already run
        one per core. The features do not depend on it.

    Attributes
    ----------
    parameters_ : tuple of 5 ndarray
        sktime's fitted MiniRocket parameters, named by :data:`PARAMETER_KEYS`: channels per
        combination (int32, ``84 * n_dilations``), channel indices (int32), dilations (int32),
        features per dilation (int32), biases (float32, one per PPV feature).
    n_channels_ : int
        Channels of the series fit saw (the streams' channels, or ``n_bands`` for audio).
    n_timepoints_ : int
        ``length`` at fit.
    n_features_out_ : int
        Features per stream: the PPV features (``parameters_[4].size``), then
        ``level_bins * n_channels_`` levels, time-major (bin t, channel c at
        ``n_ppv + t * n_channels_ + c``).

    Notes
    -----
    Arithmetic is float32, as in the authors' code; :meth:`transform` returns float64. A
    stream's duration is not a feature: every stream is resampled to ``length``.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> streams = [rng.normal(size=(int(n), 3)) for n in rng.integers(20, 60, size=6)]
    >>> f = MiniRocketFeaturizer(rate=100.0, num_kernels=84, length=32).fit(streams)  # doctest: +SKIP
    >>> f.transform(streams[:2]).shape  # doctest: +SKIP
    (2, 87)
    """

    def __init__(
        self,
        *,
        rate: float | None = None,
        num_kernels: int = 2_016,
        length: int = 128,
        n_bands: int = 16,
        level_bins: int = 1,
        random_state: int | None = 0,
        n_jobs: int = 1,
    ) -> None:
        self.rate = rate
        self.num_kernels = num_kernels
        self.length = length
        self.n_bands = n_bands
        self.level_bins = level_bins
        self.random_state = random_state
        self.n_jobs = n_jobs

    # -- checks ----------------------------------------------------------------------------
    def _checked_params(self) -> tuple[float | None, int, int]:
        """Every hyperparameter checked (before any work); returns ``(rate, length, n_bands)``."""
        rate = _check_rate(self.rate)
        length, n_bands = _check_series_shape(self.length, self.n_bands)
        _check_int("num_kernels", self.num_kernels, 1)
        if _check_int("level_bins", self.level_bins, 0) > length:
            raise DataFormatError(
                None, "parameter level_bins", f"expected at most length ({length}) bins, got {self.level_bins}"
            )
        _checked_n_jobs(self.n_jobs)
        rs = self.random_state
        if isinstance(rs, bool) or not (rs is None or isinstance(rs, Integral | np.random.RandomState)):
            raise DataFormatError(None, "parameter random_state", f"expected an integer seed or None, got {rs!r}")
        if isinstance(rs, Integral) and not 0 <= rs < 2**32:
            raise DataFormatError(None, "parameter random_state", f"expected 0 <= seed < 2**32, got {rs}")
        return rate, length, n_bands

    def _checked_panel(self, panel: Any, *, reset: bool) -> np.ndarray:
        """``panel`` as a finite float32 array ``(n, n_channels, length)``; after fit, of fit's shape."""
        p = np.asarray(panel)
        if p.ndim != 3 or p.shape[0] < 1 or p.shape[1] < 1 or p.dtype.kind not in "fiu":
            raise DataFormatError(
                None, "panel", f"expected real numbers of shape (n >= 1, n_channels, length), got {p.shape} {p.dtype}"
            )
        expected = (p.shape[1], int(self.length)) if reset else (self.n_channels_, self.n_timepoints_)
        if p.shape[1:] != expected:
            source = "this length" if reset else "as in fit"
            got = f"got {p.shape[1]} x {p.shape[2]}"
            raise DataFormatError(
                None,
                "panel",
                f"expected series of {expected[0]} channel(s) x {expected[1]} timepoints ({source}), {got}",
            )
        # float32 can overflow where float64 did not (checked next); MiniRocket would give NaN features.
        with np.errstate(over="ignore", invalid="ignore"):
            p32 = np.ascontiguousarray(p, dtype=np.float32)
        if not np.isfinite(p32).all():
            raise DataFormatError(None, "panel", "expected finite values within float32's range")
        return p32

    # -- fitting ---------------------------------------------------------------------------
    def fit(self, X: Sequence[np.ndarray], y: Any = None) -> MiniRocketFeaturizer:
        """Draw the kernels' channel combinations, dilations and biases from the streams ``X``.

        Parameters
        ----------
        X : sequence of ndarray, each of shape (n_samples_i, n_channels)
            The fit streams (the fold's training rows), of any lengths.
        y : ignored

        Returns
        -------
        self
        """
        rate, length, n_bands = self._checked_params()
        return self.fit_panel(stream_panel(X, rate, length=length, n_bands=n_bands))

    def fit_panel(self, panel: np.ndarray, y: Any = None) -> MiniRocketFeaturizer:
        """:meth:`fit` on series already made by :func:`stream_panel` with this ``rate``, ``length`` and ``n_bands``.

        Parameters
        ----------
        panel : ndarray of shape (n, n_channels', length)
        y : ignored

        Returns
        -------
        self
        """
        self._checked_params()
        p32 = self._checked_panel(panel, reset=True)
        # MiniRocketTransformer: sktime's fit, seeded, with NumPy's global RNG restored.
        fitted = MiniRocketTransformer(num_kernels=self.num_kernels, random_state=self.random_state).fit(p32)
        self.parameters_ = tuple(np.array(a, copy=True) for a in fitted.minirocket_.parameters)
        self.n_channels_ = int(p32.shape[1])
        self.n_timepoints_ = int(p32.shape[2])
        self.n_features_out_ = int(self.parameters_[4].shape[0]) + int(self.level_bins) * self.n_channels_
        return self

    def fit_transform(self, X: Sequence[np.ndarray], y: Any = None, **fit_params: Any) -> np.ndarray:
        """:meth:`fit`, then :meth:`transform` of the same streams, making their series once.

        Parameters
        ----------
        X : sequence of ndarray, each of shape (n_samples_i, n_channels)
        y : ignored

        Returns
        -------
        ndarray of float64, shape (n, n_features_out_)
        """
        rate, length, n_bands = self._checked_params()
        panel = stream_panel(X, rate, length=length, n_bands=n_bands)
        return self.fit_panel(panel).transform_panel(panel)

    # -- transforming ----------------------------------------------------------------------
    def transform(self, X: Sequence[np.ndarray]) -> np.ndarray:
        """PPV features of each stream.

        Parameters
        ----------
        X : sequence of ndarray, each of shape (n_samples_i, n_channels)
            Streams of the modality fit saw (for slow streams, as many channels).

        Returns
        -------
        ndarray of float64, shape (n, n_features_out_)
            Each in [0, 1]: the proportion of positive values of one kernel/dilation/bias.
        """
        check_is_fitted(self, "parameters_")
        rate, length, n_bands = self._checked_params()
        return self.transform_panel(stream_panel(X, rate, length=length, n_bands=n_bands))

    def transform_panel(self, panel: np.ndarray) -> np.ndarray:
        """:meth:`transform` of series already made by :func:`stream_panel`.

        Parameters
        ----------
        panel : ndarray of shape (n, n_channels_, n_timepoints_)

        Returns
        -------
        ndarray of float64, shape (n, n_features_out_)
        """
        check_is_fitted(self, "parameters_")
        n_bins = _check_int("level_bins", self.level_bins, 0)
        if self.parameters_[4].size + n_bins * self.n_channels_ != self.n_features_out_:
            raise DataFormatError(None, "parameter level_bins", f"changed to {n_bins} since fit; fit again")
        p32 = self._checked_panel(panel, reset=False)
        ppv = _minirocket_features(p32, self.parameters_, self.n_jobs)
        return np.hstack([ppv, _levels(np.asarray(panel, dtype=np.float64), n_bins)])

    # -- saving ----------------------------------------------------------------------------
    def to_state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """The fitted featurizer as JSON-able metadata and plain arrays (no pickles).

        Returns
        -------
        meta : dict
            ``format``, ``version``, the hyperparameters (``random_state``: the int seed, or
            None when it was None or a RandomState), ``n_channels`` and ``n_features``.
        arrays : dict of str to ndarray
            The five :data:`PARAMETER_KEYS`: four int32 arrays and the float32 biases, copies.
        """
        check_is_fitted(self, "parameters_")
        rs = self.random_state
        meta = {
            "format": STATE_FORMAT,
            "version": STATE_VERSION,
            "rate": None if self.rate is None else float(self.rate),
            "num_kernels": int(self.num_kernels),
            "length": int(self.length),
            "n_bands": int(self.n_bands),
            "level_bins": int(self.level_bins),
            "random_state": int(rs) if isinstance(rs, Integral) and not isinstance(rs, bool) else None,
            "n_jobs": int(self.n_jobs),
            "n_channels": self.n_channels_,
            "n_features": self.n_features_out_,
        }
        return meta, {k: np.array(a, copy=True) for k, a in zip(PARAMETER_KEYS, self.parameters_, strict=True)}

    @classmethod
    def from_state(
        cls,
        meta: Mapping[str, Any],
        arrays: Mapping[str, np.ndarray],
        *,
        file: str | os.PathLike[str] | None = None,
        where: str = "",
    ) -> MiniRocketFeaturizer:
        """A fitted featurizer rebuilt from :meth:`to_state`'s output; its transform is bit-identical.

        Parameters
        ----------
        meta : mapping
            The metadata (after a JSON round trip or not).
        arrays : mapping of str to ndarray
            Exactly the five :data:`PARAMETER_KEYS` (as ``np.load`` of a ``.npz`` gives them).
        file : str or path-like or None
            The file they were read from, for the error message.
        where : str
            Where in it (a prefix such as ``"ctx/grasp/audio/featurizer"``), for the message.

        Returns
        -------
        MiniRocketFeaturizer

        Raises
        ------
        DataFormatError
            A field or array is missing, of the wrong type, shape or dtype, out of range, not
            finite, or disagrees with another; the one-line message names it
            (``meta.length``, ``arrays.biases``).
        """
        prefix = f"{where}." if where else ""
        path = None if file is None else os.fspath(file)
        params, n_ppv, n_channels, n_features = _state_meta(path, meta, f"{prefix}meta")
        parameters = _state_arrays(path, arrays, f"{prefix}arrays", params["length"], n_channels, n_ppv)
        featurizer = cls(**params)
        featurizer.parameters_ = parameters
        featurizer.n_channels_ = n_channels
        featurizer.n_timepoints_ = params["length"]
        featurizer.n_features_out_ = n_features
        return featurizer


def _levels(panel: np.ndarray, n_bins: int) -> np.ndarray:
    """Each channel's mean in ``n_bins`` equal time bins, ``(n, n_bins * n_channels)`` time-major."""
    edges = np.arange(n_bins + 1) * panel.shape[2] // max(n_bins, 1)  # strictly increasing: n_bins <= length
    bins = [panel[:, :, a:b].mean(axis=2) for a, b in pairwise(edges.tolist())]
    return np.stack(bins, axis=1).reshape(panel.shape[0], -1) if bins else np.empty((panel.shape[0], 0))


def _checked_n_jobs(n_jobs: Any) -> int:
    """``n_jobs`` as an int >= 1 or -1 (all threads)."""
    # int() is exact for an Integral (whose stub has no __ge__).
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, Integral) or not (int(n_jobs) >= 1 or n_jobs == -1):
        raise DataFormatError(None, "parameter n_jobs", f"expected an integer >= 1, or -1 (all), got {n_jobs!r}")
    return int(n_jobs)


# -- reading a state -----------------------------------------------------------------------------
def _state_field(path: str | None, meta: Mapping[str, Any], key: str, where: str, kinds: tuple[type, ...]) -> Any:
    """``meta[key]``, present and of one of ``kinds`` (a bool is no number), named as ``expect_field`` names it."""
    name = f"{where}.{key}"
    if key not in meta:
        raise DataFormatError(path, name, "this field")
    value = meta[key]
    if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
        allowed = " or ".join("null" if k is type(None) else k.__name__ for k in kinds)
        raise DataFormatError(path, name, f"a value of type {allowed}, found {value!r}")
    return value


def _state_int(path: str | None, meta: Mapping[str, Any], key: str, where: str, low: int) -> int:
    """``meta[key]``, an int >= ``low``."""
    value = int(_state_field(path, meta, key, where, (int,)))
    if value < low:
        raise DataFormatError(path, f"{where}.{key}", f"an integer >= {low}, found {value}")
    return value


def _state_meta(path: str | None, meta: Any, where: str) -> tuple[dict[str, Any], int, int, int]:
    """The hyperparameters, the PPV features' count, ``n_channels`` and ``n_features`` of a state's metadata."""
    if not isinstance(meta, Mapping):
        raise DataFormatError(path, where, f"a JSON object, found {type(meta).__name__}")
    for key, value in (("format", STATE_FORMAT), ("version", STATE_VERSION)):
        found = _state_field(path, meta, key, where, (type(value),))
        if found != value:
            raise DataFormatError(path, f"{where}.{key}", f"{value!r}, found {found!r}")
    rate = _state_field(path, meta, "rate", where, (int, float, type(None)))
    if rate is not None and (not np.isfinite(rate) or rate <= 0):
        raise DataFormatError(path, f"{where}.rate", f"a finite rate > 0 (Hz) or null, found {rate!r}")
    seed = _state_field(path, meta, "random_state", where, (int, type(None)))
    if seed is not None and not 0 <= seed < 2**32:
        raise DataFormatError(path, f"{where}.random_state", f"an integer seed in [0, 2**32) or null, found {seed!r}")
    n_jobs = _state_field(path, meta, "n_jobs", where, (int,))
    if not (n_jobs >= 1 or n_jobs == -1):
        raise DataFormatError(path, f"{where}.n_jobs", f"an integer >= 1 or -1, found {n_jobs}")
    params = {
        "rate": None if rate is None else float(rate),
        "num_kernels": _state_int(path, meta, "num_kernels", where, 1),
        "length": _state_int(path, meta, "length", where, MINIROCKET_MIN_LENGTH),
        "n_bands": _state_int(path, meta, "n_bands", where, 1),
        "level_bins": _state_int(path, meta, "level_bins", where, 0),
        "random_state": seed,
        "n_jobs": int(n_jobs),
    }
    n_channels = _state_int(path, meta, "n_channels", where, 1)
    if is_audio(params["rate"]) and n_channels != params["n_bands"]:
        raise DataFormatError(
            path, f"{where}.n_channels", f"n_bands ({params['n_bands']}) for audio, found {n_channels}"
        )
    if params["level_bins"] > params["length"]:
        raise DataFormatError(
            path, f"{where}.level_bins", f"at most length ({params['length']}), found {params['level_bins']}"
        )
    n_features = _state_int(path, meta, "n_features", where, N_MINIROCKET_KERNELS)
    n_ppv = N_MINIROCKET_KERNELS * max(1, params["num_kernels"] // N_MINIROCKET_KERNELS)
    made = n_ppv + params["level_bins"] * n_channels
    if n_features != made:
        raise DataFormatError(
            path, f"{where}.n_features", f"{made} (from num_kernels, level_bins and n_channels), found {n_features}"
        )
    return params, n_ppv, n_channels, n_features


def _state_array(path: str | None, arrays: Mapping[str, Any], key: str, where: str, size: int | None) -> np.ndarray:
    """``arrays[key]``: a 1-D numeric array (of ``size`` values if given)."""
    a = np.asarray(arrays[key])
    name = f"{where}.{key}"
    if a.dtype.kind not in "fiu":
        raise DataFormatError(path, name, f"a numeric array, found dtype {a.dtype}")
    if a.ndim != 1 or a.size == 0 or (size is not None and a.size != size):
        want = "a non-empty 1-D array" if size is None else f"shape ({size},)"
        raise DataFormatError(path, name, f"{want}, found shape {a.shape}")
    return a


def _state_ints(
    path: str | None, arrays: Mapping[str, Any], key: str, where: str, size: int | None, low: int, high: int
) -> np.ndarray:
    """``arrays[key]``: a 1-D integer array with values in [low, high], as a writable int32 copy."""
    a = _state_array(path, arrays, key, where, size)
    if a.dtype.kind not in "iu":
        raise DataFormatError(path, f"{where}.{key}", f"integers, found dtype {a.dtype}")
    if a.min() < low or a.max() > high:
        raise DataFormatError(path, f"{where}.{key}", f"values in [{low}, {high}], found [{a.min()}, {a.max()}]")
    return np.array(a, dtype=np.int32, copy=True)


def _state_arrays(
    path: str | None, arrays: Any, where: str, length: int, n_channels: int, n_ppv: int
) -> tuple[np.ndarray, ...]:
    """The five MiniRocket parameters of a state, checked against each other and the metadata.

    The checks keep sktime's compiled transform, which does not check bounds, inside its arrays:
    channel indices below ``n_channels``, dilations whose padding leaves at least one timepoint.
    """
    if not isinstance(arrays, Mapping):
        raise DataFormatError(path, where, f"a mapping of names to arrays, found {type(arrays).__name__}")
    for key in arrays:
        if key not in PARAMETER_KEYS:
            raise DataFormatError(path, f"{where}.{key}", f"no such array (expected only {', '.join(PARAMETER_KEYS)})")
    for key in PARAMETER_KEYS:
        if key not in arrays:
            raise DataFormatError(path, f"{where}.{key}", "this array")
    dilations = _state_ints(path, arrays, "dilations", where, None, 1, (length - 1) // 8)
    if np.any(np.diff(dilations) <= 0):
        raise DataFormatError(path, f"{where}.dilations", "strictly increasing dilations")
    n_dil = dilations.size
    per_dilation = _state_ints(path, arrays, "num_features_per_dilation", where, n_dil, 1, n_ppv)
    if N_MINIROCKET_KERNELS * int(per_dilation.sum()) != n_ppv:
        total = f"the PPV features / 84 = {n_ppv // N_MINIROCKET_KERNELS}"
        raise DataFormatError(
            path, f"{where}.num_features_per_dilation", f"values summing to {total}, found {int(per_dilation.sum())}"
        )
    high = min(n_channels, MAX_COMBINED_CHANNELS)
    per_combination = _state_ints(
        path, arrays, "num_channels_per_combination", where, N_MINIROCKET_KERNELS * n_dil, 1, high
    )
    channels = _state_ints(path, arrays, "channel_indices", where, int(per_combination.sum()), 0, n_channels - 1)
    biases = _state_array(path, arrays, "biases", where, n_ppv)
    if biases.dtype != np.float32 or not np.isfinite(biases).all():
        raise DataFormatError(path, f"{where}.biases", f"finite float32 values, found dtype {biases.dtype}")
    return per_combination, channels, dilations, per_dilation, np.array(biases, dtype=np.float32, copy=True)


__all__ = [
    "AUDIO_RATE_THRESHOLD",
    "PARAMETER_KEYS",
    "STATE_FORMAT",
    "STATE_VERSION",
    "MiniRocketFeaturizer",
    "is_audio",
    "stream_panel",
    "stream_series",
]
