"""Today's time-series classifiers, as scikit-learn estimators on fixed-length multichannel series.

The peers a researcher would reach for now beside the papers' pipelines (issue 19, item 6):

* :class:`MiniRocketClassifier`: the multivariate MiniRocket transform (Dempster, Schmidt &
  Webb, KDD 2021) - the 84 kernels of length 9 with weights -1 and 2, dilations spread
  exponentially up to the series length, biases drawn from quantiles of the convolution
  output of random training examples, PPV (proportion of positive values) features, each
  kernel/dilation applied to a random combination of channels - followed by a
  standardisation and ``RidgeClassifierCV(alphas=np.logspace(-3, 3, 10))``, as the paper
  recommends. Its two halves are estimators too: :class:`MiniRocketTransformer` (sktime's
  ``MiniRocketMultivariate``, the authors' code maintained there; the ``peers`` extra;
  tests/models/test_timeseries.py checks it against the authors' own repository) and
  :class:`RidgeSoftmaxClassifier`. The transform uses no labels, so one fitted on a fold's
  training rows can feed every classifier fitted inside that fold.
* :class:`CNN1DClassifier`: a small fully convolutional network (Wang, Yan & Oates 2017,
  "FCN"): three blocks of Conv1d + BatchNorm + ReLU, global average pooling, a linear
  layer; trained with Adam on the cross-entropy, on the CPU, deterministically for a seed.
  torch is the ``torch`` extra.

A collection of series is ``X`` of shape ``(n, n_channels, n_timepoints)``; a 2-D ``X`` of
shape ``(n, n_timepoints)`` is one channel. Series of different lengths are first brought
to one length by :func:`to_fixed_length`.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from numbers import Integral, Real
from typing import Any, ClassVar

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin, TransformerMixin, _fit_context
from sklearn.utils._param_validation import Interval
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from sensorimotor.errors import DataFormatError
from sensorimotor.models._shared import invalid_parameter, resolve_seed, torch_settings
from sensorimotor.optional import missing_extra

#: The shortest series MiniRocket convolves: its kernels have 9 taps. Shorter series are
#: padded to this length by repeating their last value.
MINIROCKET_MIN_LENGTH = 9


def to_fixed_length(sequences: Sequence[np.ndarray], length: int | None = None) -> np.ndarray:
    """Resample sequences of different lengths to one length by linear interpolation in time.

    Each sequence's first and last samples are kept; the ``length`` new samples are evenly
    spaced between them. A sequence of one sample is repeated.

    Parameters
    ----------
    sequences : sequence of ndarray of shape (t_i, n_channels)
        The sequences (``t_i >= 1``), all with the same number of channels.
    length : int or None
        Samples of every resampled sequence (>= 1); None: the sequences' median length.

    Returns
    -------
    ndarray of float64, shape (n, n_channels, length)

    Raises
    ------
    DataFormatError
        A sequence is not 2-D, empty, not finite, or has another number of channels; or
        ``length`` is not an integer >= 1; or there is no sequence.
    """
    if length is None and len(sequences) > 0:
        length = int(np.median([np.shape(seq)[0] for seq in sequences]))
    if isinstance(length, bool) or not isinstance(length, Integral) or length < 1:
        raise DataFormatError(None, "length", f"expected an integer >= 1, got {length!r}")
    if len(sequences) == 0:
        raise DataFormatError(None, "sequences", "expected at least one sequence")
    out: np.ndarray | None = None
    for i, seq in enumerate(sequences):
        s = np.asarray(seq, dtype=np.float64)
        if s.ndim != 2 or s.shape[0] < 1:
            raise DataFormatError(None, f"sequence {i}", f"expected shape (t >= 1, n_channels), got {s.shape}")
        if out is None:
            out = np.empty((len(sequences), s.shape[1], int(length)))
        if s.shape[1] != out.shape[1]:
            raise DataFormatError(None, f"sequence {i}", f"expected {out.shape[1]} channels, got {s.shape[1]}")
        if not np.isfinite(s).all():
            raise DataFormatError(None, f"sequence {i}", "expected finite values, found NaN or infinity")
        if s.shape[0] == 1:
            out[i] = s[0][:, None]
            continue
        at = np.linspace(0.0, s.shape[0] - 1.0, int(length))
        src = np.arange(s.shape[0], dtype=np.float64)
        out[i] = np.stack([np.interp(at, src, s[:, c]) for c in range(s.shape[1])])
    assert out is not None
    return out


# -- shared helpers ----------------------------------------------------------------------------
#: ``_panel``'s default for ``y``: no targets to validate (a ``y`` of None is an error in ``fit``).
_NO_Y = object()


def _panel(estimator: BaseEstimator, X: Any, y: Any = _NO_Y, *, reset: bool) -> Any:
    """``X`` validated as a float64 panel (n, n_channels, n_timepoints); with ``y``, ``(X, y)``.

    A 2-D ``X`` is one channel. ``n_features_in_`` is the number of channels for 3-D input
    and of timepoints for 2-D input (scikit-learn counts ``X.shape[1]``); the other axis is
    checked here against what ``fit`` saw.
    """
    if y is _NO_Y:
        X = validate_data(estimator, X, reset=reset, dtype=np.float64, allow_nd=True)
    else:
        X, y = validate_data(estimator, X, y, reset=reset, dtype=np.float64, allow_nd=True)
    if X.ndim not in (2, 3):
        raise DataFormatError(
            None, "X", f"expected shape (n, n_channels, n_timepoints) or (n, n_timepoints), got {X.shape}"
        )
    panel = X[:, None, :] if X.ndim == 2 else X
    if reset:
        estimator.n_channels_ = panel.shape[1]
        estimator.n_timepoints_ = panel.shape[2]
    elif panel.shape[1:] != (estimator.n_channels_, estimator.n_timepoints_):
        raise DataFormatError(
            None,
            "X",
            f"expected series of {estimator.n_channels_} channel(s) x {estimator.n_timepoints_} timepoints "
            f"(as in fit), got {panel.shape[1]} x {panel.shape[2]}",
        )
    return panel if y is _NO_Y else (panel, y)


def _encoded_targets(estimator: BaseEstimator, y: np.ndarray) -> np.ndarray:
    """Set ``classes_`` and return each row's class index."""
    check_classification_targets(y)
    estimator.classes_, codes = np.unique(y, return_inverse=True)
    return codes.astype(np.int64)


def _softmax(scores: np.ndarray) -> np.ndarray:
    """Row-wise softmax of ``scores`` (n, n_classes), computed stably."""
    z = scores - scores.max(axis=1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


@contextlib.contextmanager
def _numpy_global_state() -> Iterator[None]:
    """Restore NumPy's legacy global RNG afterwards: sktime's fit reseeds it (``np.random.seed``)."""
    state = np.random.get_state()
    try:
        yield
    finally:
        np.random.set_state(state)


# -- MiniRocket ----------------------------------------------------------------------------------
def _padded(panel: np.ndarray) -> np.ndarray:
    """Series shorter than MiniRocket's kernels, padded by repeating their last value."""
    short = MINIROCKET_MIN_LENGTH - panel.shape[2]
    if short <= 0:
        return panel
    return np.concatenate([panel, np.repeat(panel[:, :, -1:], short, axis=2)], axis=2)


class MiniRocketTransformer(TransformerMixin, BaseEstimator):
    """The multivariate MiniRocket transform (sktime's ``MiniRocketMultivariate``): PPV features.

    Unsupervised: ``fit`` draws the channel combinations and takes the biases from the
    convolution outputs of random training series; labels are not used. So a transform fitted
    on a fold's training rows can serve every model fitted inside that fold.

    Parameters
    ----------
    num_kernels : int
        Features (rounded down to a multiple of 84, at least 84; 10,000 gives 9,996).
    max_dilations_per_kernel : int
        Most dilations per kernel (the paper's 32).
    random_state : int, RandomState or None
        Seed of the random choices (NumPy's global RNG is restored afterwards: sktime reseeds it).

    Attributes
    ----------
    n_channels_, n_timepoints_ : int
        Shape of each training series (a 2-D ``X`` is one channel).
    minirocket_ : sktime MiniRocketMultivariate
        The fitted transform.

    Notes
    -----
    Series shorter than 9 timepoints (the kernel length) are padded by repeating their last
    value. Arithmetic is float32, as in the authors' code.
    """

    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "num_kernels": [Interval(Integral, 1, None, closed="left")],
        "max_dilations_per_kernel": [Interval(Integral, 1, None, closed="left")],
        "random_state": ["random_state"],
    }

    def __init__(
        self, num_kernels: int = 10_000, max_dilations_per_kernel: int = 32, random_state: int | None = 0
    ) -> None:
        self.num_kernels = num_kernels
        self.max_dilations_per_kernel = max_dilations_per_kernel
        self.random_state = random_state

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X: Any, y: Any = None) -> MiniRocketTransformer:
        """Draw the kernels' channel combinations, dilations and biases from ``X``.

        Parameters
        ----------
        X : array-like of shape (n, n_channels, n_timepoints) or (n, n_timepoints)
        y : ignored

        Returns
        -------
        self
        """
        num_kernels, max_dil = int(self.num_kernels), int(self.max_dilations_per_kernel)
        # sktime keeps the seed as an int32: fold the upper half of the range onto the lower.
        seed = resolve_seed(self.random_state) & 0x7FFFFFFF
        panel = _panel(self, X, reset=True)
        try:
            from sktime.transformations.rocket import MiniRocketMultivariate
        except ImportError as exc:
            raise missing_extra("peers", exc) from None
        mr = MiniRocketMultivariate(
            num_kernels=num_kernels, max_dilations_per_kernel=max_dil, n_jobs=1, random_state=seed
        )
        with _numpy_global_state():
            mr.fit(_padded(panel).astype(np.float32))
        self.minirocket_ = mr
        return self

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        # Unpickled (or memory-mapped) parameters can be read-only, which sktime's compiled
        # transform has no signature for: give it writable copies.
        mr = self.__dict__.get("minirocket_")
        if mr is not None and getattr(mr, "parameters", None) is not None:
            mr.parameters = tuple(np.array(a, copy=True) for a in mr.parameters)

    def transform(self, X: Any) -> np.ndarray:
        """PPV features of each series.

        Parameters
        ----------
        X : array-like of shape (n, n_channels, n_timepoints) or (n, n_timepoints)

        Returns
        -------
        ndarray of float64, shape (n, n_features)
        """
        check_is_fitted(self, "minirocket_")
        panel = _panel(self, X, reset=False)
        return np.asarray(self.minirocket_.transform(_padded(panel).astype(np.float32)), dtype=np.float64)


class RidgeSoftmaxClassifier(ClassifierMixin, BaseEstimator):
    """Standardised features, ``RidgeClassifierCV`` (efficient leave-one-out alpha), softmax probabilities.

    The classifier MiniRocket's paper puts after the transform.

    Parameters
    ----------
    alphas : tuple of float or None
        Penalties tried; None: the paper's ``np.logspace(-3, 3, 10)``.

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
    scale_mean_, scale_std_ : ndarray of shape (n_features,)
        Standardisation fitted on the training rows (a constant feature keeps scale 1).
    ridge_ : RidgeClassifierCV or None
        None with a single class.

    Notes
    -----
    Ridge regression gives scores, not probabilities. :meth:`predict_proba` is the softmax of
    :meth:`decision_function` over the classes; with two classes, the logistic of the one
    score (``P(classes_[1]) = 1 / (1 + exp(-score))``). They rank like the scores, so
    ``argmax(predict_proba)`` is :meth:`predict`; they are not calibrated.
    """

    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "alphas": ["array-like", Interval(Real, 0, None, closed="neither"), None],
    }

    def __init__(self, alphas: tuple[float, ...] | None = None) -> None:
        self.alphas = alphas

    def _alphas(self) -> np.ndarray:
        if self.alphas is None:
            return np.logspace(-3, 3, 10)
        alphas = np.asarray(self.alphas, dtype=np.float64).ravel()
        if alphas.size == 0 or not (np.isfinite(alphas).all() and (alphas > 0).all()):
            raise invalid_parameter(self, "alphas", "positive finite penalties", self.alphas)
        return alphas

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X: Any, y: Any) -> RidgeSoftmaxClassifier:
        """Fit the standardisation and the ridge classifier.

        Parameters
        ----------
        X : array-like of shape (n, n_features)
        y : array-like of shape (n,)

        Returns
        -------
        self
        """
        from sklearn.linear_model import RidgeClassifierCV

        alphas = self._alphas()
        X, y = validate_data(self, X, y, dtype=np.float64)
        codes = _encoded_targets(self, y)
        self.scale_mean_ = X.mean(axis=0)
        sd = X.std(axis=0)
        # A PPV feature can be constant on the training rows (a bias outside their range).
        self.scale_std_ = np.where(sd > 0, sd, 1.0)
        self.ridge_ = None
        if self.classes_.size > 1:  # one class: nothing to separate, every prediction is that class
            self.ridge_ = RidgeClassifierCV(alphas=alphas).fit((X - self.scale_mean_) / self.scale_std_, codes)
        return self

    def decision_function(self, X: Any) -> np.ndarray:
        """Ridge scores.

        Parameters
        ----------
        X : array-like of shape (n, n_features)

        Returns
        -------
        ndarray of shape (n,) with two classes (positive: ``classes_[1]``), else (n, n_classes)
        """
        check_is_fitted(self, "classes_")
        X = validate_data(self, X, dtype=np.float64, reset=False)
        if self.ridge_ is None:
            return np.zeros(X.shape[0])
        return np.asarray(self.ridge_.decision_function((X - self.scale_mean_) / self.scale_std_), dtype=np.float64)

    def predict_proba(self, X: Any) -> np.ndarray:
        """Softmax of the ridge scores (two classes: their logistic); see the class notes.

        Parameters
        ----------
        X : array-like of shape (n, n_features)

        Returns
        -------
        ndarray of shape (n, n_classes), columns in the order of ``classes_``
        """
        scores = self.decision_function(X)
        if self.classes_.size == 1:
            return np.ones((scores.shape[0], 1))
        if scores.ndim == 1:
            p1 = 1.0 / (1.0 + np.exp(-scores))
            return np.column_stack([1.0 - p1, p1])
        return _softmax(scores)

    def predict(self, X: Any) -> np.ndarray:
        """Class of each row.

        Parameters
        ----------
        X : array-like of shape (n, n_features)

        Returns
        -------
        ndarray of shape (n,)
        """
        proba = self.predict_proba(X)  # first: it raises NotFittedError before fit
        return self.classes_[np.argmax(proba, axis=1)]


class MiniRocketClassifier(ClassifierMixin, BaseEstimator):
    """Multivariate MiniRocket features, standardised, then a ridge classifier with cross-validated alpha.

    The paper's recipe (Dempster, Schmidt & Webb, KDD 2021): :class:`MiniRocketTransformer`
    (84 kernels of length 9 with weights -1 and 2, dilations, biases from quantiles of a
    training series' convolution output, PPV features, random channel combinations) then
    :class:`RidgeSoftmaxClassifier` (standardisation, ``RidgeClassifierCV(alphas=np.logspace(-3,
    3, 10))``).

    Parameters
    ----------
    num_kernels : int
        Features of the transform (rounded down to a multiple of 84, at least 84).
    max_dilations_per_kernel : int
        Most dilations per kernel.
    alphas : tuple of float or None
        Ridge penalties tried (None: ``np.logspace(-3, 3, 10)``).
    random_state : int, RandomState or None
        Seed of the transform's random choices.

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
    n_channels_, n_timepoints_ : int
        Shape of each training series (a 2-D ``X`` is one channel).
    transform_ : MiniRocketTransformer or None
        None with a single class.
    classifier_ : RidgeSoftmaxClassifier

    Notes
    -----
    Probabilities are the softmax of the ridge decision function (two classes: the logistic
    of its one score), not calibrated ones; fusion needs probabilities and weights them like
    any other context's. Series shorter than 9 timepoints are padded by repeating their last
    value.
    """

    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        **MiniRocketTransformer._parameter_constraints,
        **RidgeSoftmaxClassifier._parameter_constraints,
    }

    def __init__(
        self,
        num_kernels: int = 10_000,
        max_dilations_per_kernel: int = 32,
        alphas: tuple[float, ...] | None = None,
        random_state: int | None = 0,
    ) -> None:
        self.num_kernels = num_kernels
        self.max_dilations_per_kernel = max_dilations_per_kernel
        self.alphas = alphas
        self.random_state = random_state

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X: Any, y: Any) -> MiniRocketClassifier:
        """Fit the transform on ``X``, then the standardisation and the ridge classifier on its features.

        Parameters
        ----------
        X : array-like of shape (n, n_channels, n_timepoints) or (n, n_timepoints)
        y : array-like of shape (n,)

        Returns
        -------
        self
        """
        panel, y = _panel(self, X, y, reset=True)
        _encoded_targets(self, y)
        transform = MiniRocketTransformer(self.num_kernels, self.max_dilations_per_kernel, self.random_state)
        classifier = RidgeSoftmaxClassifier(self.alphas)
        classifier._alphas()  # a bad penalty fails before the transform's work
        if self.classes_.size == 1:
            self.transform_ = None
            self.classifier_ = classifier.fit(np.zeros((panel.shape[0], 1)), y)
            return self
        self.transform_ = transform.fit(panel)
        self.classifier_ = classifier.fit(self.transform_.transform(panel), y)
        return self

    def _features(self, X: Any) -> np.ndarray:
        check_is_fitted(self, "classifier_")
        panel = _panel(self, X, reset=False)
        if self.transform_ is None:
            return np.zeros((panel.shape[0], 1))
        return self.transform_.transform(panel)

    def decision_function(self, X: Any) -> np.ndarray:
        """Ridge scores.

        Parameters
        ----------
        X : array-like of shape (n, n_channels, n_timepoints) or (n, n_timepoints)

        Returns
        -------
        ndarray of shape (n,) with two classes (positive: ``classes_[1]``), else (n, n_classes)
        """
        features = self._features(X)  # first: it raises NotFittedError before fit
        return self.classifier_.decision_function(features)

    def predict_proba(self, X: Any) -> np.ndarray:
        """Softmax of the ridge scores (two classes: their logistic); see the class notes.

        Parameters
        ----------
        X : array-like of shape (n, n_channels, n_timepoints) or (n, n_timepoints)

        Returns
        -------
        ndarray of shape (n, n_classes), columns in the order of ``classes_``
        """
        features = self._features(X)  # first: it raises NotFittedError before fit
        return self.classifier_.predict_proba(features)

    def predict(self, X: Any) -> np.ndarray:
        """Class of each series.

        Parameters
        ----------
        X : array-like of shape (n, n_channels, n_timepoints) or (n, n_timepoints)

        Returns
        -------
        ndarray of shape (n,)
        """
        features = self._features(X)  # first: it raises NotFittedError before fit
        return self.classifier_.predict(features)


# -- the 1-D CNN ------------------------------------------------------------------------------------
#: torch intra-op threads of the CNN's fit and predict. One: a network this small gains nothing
#: from more, and on a busy machine (every experiment unit runs beside others) OpenMP's thread
#: synchronisation made a tiny fit ~100x slower with two threads than with one (measured here);
#: a thread count also cannot then change the float sums.
_CNN_THREADS = 1


def _fcn(n_channels: int, width: int, kernel_size: int, n_classes: int) -> Any:
    """The FCN: blocks of (width, k), (2 width, k - 2), (width, k - 4) (kernels at least 1), GAP, linear."""
    import torch

    layers: list[Any] = []
    c_in = n_channels
    for c_out, k in ((width, kernel_size), (2 * width, kernel_size - 2), (width, kernel_size - 4)):
        layers += [
            torch.nn.Conv1d(c_in, c_out, max(int(k), 1), padding="same"),
            torch.nn.BatchNorm1d(c_out),
            torch.nn.ReLU(),
        ]
        c_in = c_out
    layers += [torch.nn.AdaptiveAvgPool1d(1), torch.nn.Flatten(), torch.nn.Linear(c_in, n_classes)]
    return torch.nn.Sequential(*layers)


def _batches(n: int, batch_size: int, order: np.ndarray) -> list[np.ndarray]:
    """Mini-batches of the shuffled rows; a last batch of one row joins the one before.

    BatchNorm cannot normalise a batch of one row of one timepoint, and one row is a noisy step.
    """
    batches = [order[i : i + batch_size] for i in range(0, n, batch_size)]
    if len(batches) > 1 and batches[-1].size == 1:
        batches[-2] = np.concatenate([batches[-2], batches.pop()])
    return batches


class CNN1DClassifier(ClassifierMixin, BaseEstimator):
    """A small fully convolutional network on multichannel series (FCN-style), in PyTorch.

    Three blocks Conv1d + BatchNorm + ReLU with ``channels``, ``2 * channels`` and
    ``channels`` filters of ``kernel_size``, ``kernel_size - 2`` and ``kernel_size - 4`` taps
    (at least 1; "same" padding), global average pooling over time, a linear layer to the
    classes. Each channel is standardised with its mean and standard deviation over the
    training series and timepoints. Adam with ``weight_decay``, cross-entropy, mini-batches
    of shuffled rows, ``epochs`` passes, on the CPU.

    Parameters
    ----------
    channels : int
        Filters of the first and third block (the second has twice as many).
    kernel_size : int
        Taps of the first block's filters.
    epochs : int
        Passes over the training rows.
    learning_rate : float
        Adam's step size.
    batch_size : int
        Rows per step.
    weight_decay : float
        Adam's L2 penalty (>= 0).
    random_state : int, RandomState or None
        Seed of the initial weights and the shuffles: one seed, one network (on the CPU,
        with deterministic algorithms; the caller's global torch RNG is left as it was).

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
    n_channels_, n_timepoints_ : int
    channel_mean_, channel_std_ : ndarray of shape (n_channels,)
    state_dict_ : dict of str to ndarray
        The trained network's parameters and BatchNorm statistics (float32).
    loss_curve_ : ndarray of shape (epochs,)
        Mean training loss of each epoch.
    """

    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "channels": [Interval(Integral, 1, None, closed="left")],
        "kernel_size": [Interval(Integral, 1, None, closed="left")],
        "epochs": [Interval(Integral, 1, None, closed="left")],
        "learning_rate": [Interval(Real, 0, None, closed="neither")],
        "batch_size": [Interval(Integral, 1, None, closed="left")],
        "weight_decay": [Interval(Real, 0, None, closed="left")],
        "random_state": ["random_state"],
    }

    def __init__(
        self,
        channels: int = 32,
        kernel_size: int = 7,
        epochs: int = 60,
        learning_rate: float = 1e-3,
        batch_size: int = 32,
        weight_decay: float = 1e-4,
        random_state: int | None = 0,
    ) -> None:
        self.channels = channels
        self.kernel_size = kernel_size
        self.epochs = epochs
        self.learning_rate = learning_rate
        self.batch_size = batch_size
        self.weight_decay = weight_decay
        self.random_state = random_state

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        # A few epochs of a small network need not reach scikit-learn's accuracy bar on its
        # checks' data (learning is tested on series in tests/models/test_timeseries.py).
        tags.classifier_tags.poor_score = True
        return tags

    def _checked(self) -> dict[str, Any]:
        """The hyperparameters as training takes them (``fit`` has validated them)."""
        return {
            "channels": int(self.channels),
            "kernel_size": int(self.kernel_size),
            "epochs": int(self.epochs),
            "learning_rate": float(self.learning_rate),
            "batch_size": int(self.batch_size),
            "weight_decay": float(self.weight_decay),
        }

    def _network(self) -> Any:
        return _fcn(self.n_channels_, int(self.channels), int(self.kernel_size), self.classes_.size)

    def _standardised(self, panel: np.ndarray) -> np.ndarray:
        return ((panel - self.channel_mean_[:, None]) / self.channel_std_[:, None]).astype(np.float32)

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X: Any, y: Any) -> CNN1DClassifier:
        """Train the network.

        Parameters
        ----------
        X : array-like of shape (n, n_channels, n_timepoints) or (n, n_timepoints)
        y : array-like of shape (n,)

        Returns
        -------
        self
        """
        p = self._checked()
        seed = resolve_seed(self.random_state)
        panel, y = _panel(self, X, y, reset=True)
        codes = _encoded_targets(self, y)
        try:
            import torch
        except ImportError as exc:
            raise missing_extra("torch", exc) from None
        self.channel_mean_ = panel.mean(axis=(0, 2))
        sd = panel.std(axis=(0, 2))
        self.channel_std_ = np.where(sd > 0, sd, 1.0)
        Xt = torch.from_numpy(self._standardised(panel))
        yt = torch.from_numpy(codes)
        losses = []
        with torch.random.fork_rng(devices=[]), torch_settings(_CNN_THREADS):
            torch.manual_seed(seed)  # the layers' default initialisation draws from the global RNG
            net = self._network()
            opt = torch.optim.Adam(net.parameters(), lr=p["learning_rate"], weight_decay=p["weight_decay"])
            shuffle = np.random.default_rng(seed)
            net.train()
            for _ in range(p["epochs"]):
                total = 0.0
                for rows in _batches(panel.shape[0], p["batch_size"], shuffle.permutation(panel.shape[0])):
                    idx = torch.from_numpy(rows)
                    opt.zero_grad()
                    loss = torch.nn.functional.cross_entropy(net(Xt[idx]), yt[idx])
                    loss.backward()
                    opt.step()
                    total += float(loss.detach()) * rows.size
                losses.append(total / panel.shape[0])
        self.state_dict_ = {k: v.detach().cpu().numpy().copy() for k, v in net.state_dict().items()}
        self.loss_curve_ = np.asarray(losses, dtype=np.float64)
        return self

    def predict_proba(self, X: Any) -> np.ndarray:
        """Softmax of the network's outputs (BatchNorm with its training statistics).

        Parameters
        ----------
        X : array-like of shape (n, n_channels, n_timepoints) or (n, n_timepoints)

        Returns
        -------
        ndarray of shape (n, n_classes), columns in the order of ``classes_``
        """
        check_is_fitted(self, "state_dict_")
        panel = _panel(self, X, reset=False)
        try:
            import torch
        except ImportError as exc:
            raise missing_extra("torch", exc) from None
        net = self._network()
        net.load_state_dict({k: torch.from_numpy(v) for k, v in self.state_dict_.items()})
        net.eval()
        with torch.no_grad(), torch_settings(_CNN_THREADS):
            logits = net(torch.from_numpy(self._standardised(panel))).double().numpy()
        return _softmax(logits)

    def predict(self, X: Any) -> np.ndarray:
        """Class of each series.

        Parameters
        ----------
        X : array-like of shape (n, n_channels, n_timepoints) or (n, n_timepoints)

        Returns
        -------
        ndarray of shape (n,)
        """
        proba = self.predict_proba(X)  # first: it raises NotFittedError before fit
        return self.classes_[np.argmax(proba, axis=1)]


__all__ = [
    "MINIROCKET_MIN_LENGTH",
    "CNN1DClassifier",
    "MiniRocketClassifier",
    "MiniRocketTransformer",
    "RidgeSoftmaxClassifier",
    "to_fixed_length",
]
