"""Encoder-decoder projection of one context's features onto another's (tatiya2019).

An MLP maps a source robot's feature vector (e.g. *shake-haptic*, 70-D) to the feature
vector a target robot would observe on the same object (e.g. *hold-haptic*): encoder
``d_in -> 1000 -> 500 -> 250 -> code 125``, decoder mirrored ``125 -> 250 -> 500 -> 1000 ->
d_out``, trained on source/target pairs of shared objects by minimising the RMSE.

Choices, following the paper and the authors' TensorFlow code (``EncoderDecoderNetwork`` in
gtatiya/Knowledge-Transfer-in-Robots, ``tf.layers.dense`` throughout):

* ELU after every hidden layer of encoder and decoder; the code layer and the output layer
  are linear (the authors leave ``activation`` unset on both, so the output can take any
  real value, as the features do).
* Glorot-uniform weights and zero biases (``tf.layers.dense``'s defaults), drawn from a
  ``torch.Generator`` seeded from ``random_state``, layer by layer, so that a seed fixes
  the initial network on every device.
* Loss ``sqrt(mean((Y_hat - Y)**2))`` over all rows and outputs, full batch, Adam with
  betas (0.9, 0.999) and eps 1e-8 (TensorFlow's defaults; TF adds eps before the bias
  correction, torch after, a difference far below anything measurable here), lr 1e-4,
  1000 epochs.
* No standardisation of inputs or outputs: the authors feed the feature vectors as they
  are, and projected features must live in the target's own units for the downstream
  classifier trained on them.
* float32 arithmetic for training (TensorFlow's default); :meth:`predict` evaluates the
  trained float32 weights in float64 so that a row's prediction does not depend on which
  other rows are predicted with it.

:func:`fit_many` trains P independent networks as one stack (weights of shape
``(P, fan_in, fan_out)``, ``torch.baddbmm``); the single estimator is the same code with
P = 1, so a task trained in a batch gets the predictions it would get alone (up to float32
summation order); that trainer is :mod:`sensorimotor.models.encoder_decoder_training`.
Optional early stopping holds out rows (grouped, e.g. by object) and keeps the weights with
the best validation RMSE.
"""

from __future__ import annotations

from collections.abc import Sequence
from numbers import Integral, Real
from typing import Any, ClassVar

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, _fit_context
from sklearn.utils import TransformerTags
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from sensorimotor.models._shared import invalid_parameter, positive_ints, resolve_seed, torch_settings
from sensorimotor.models.encoder_decoder_training import (
    Task,
    activated_layers,
    init_weights,
    layer_sizes,
    train_stack,
    validation_split,
)
from sensorimotor.models.saved import check_float_arrays, check_keys, check_meta, finish_meta
from sensorimotor.optional import missing_extra

try:
    import torch
except ImportError as _exc:  # the torch extra
    raise missing_extra("torch", _exc) from None

#: Values of ``activation``.
ACTIVATIONS = ("elu", "relu", "tanh", "sigmoid", "identity")
#: Values of ``device``.
DEVICES = ("auto", "cpu", "cuda")
#: Values of ``precision``: float32 throughout, or bfloat16 matrix products (autocast) with
#: float32 weights, loss and Adam state.
PRECISIONS = ("float32", "bfloat16")
#: ``meta["format"]`` written by :meth:`EncoderDecoderRegressor.to_arrays`.
ARRAYS_FORMAT = "sensorimotor.EncoderDecoderRegressor/1"


def _np_act(name: str, h: np.ndarray) -> np.ndarray:
    if name == "elu":
        return np.where(h > 0, h, np.expm1(np.minimum(h, 0.0)))
    if name == "relu":
        return np.maximum(h, 0.0)
    if name == "tanh":
        return np.tanh(h)
    if name == "sigmoid":
        return 1.0 / (1.0 + np.exp(-h))
    return h


# ----------------------------------------------------------------------------------------
# Hyperparameter checks, shared by the estimator and fit_many
# ----------------------------------------------------------------------------------------


def _training_params(model: EncoderDecoderRegressor) -> dict[str, Any]:
    """``model``'s hyperparameters as training takes them, after ``_validate_params()``.

    Checks what the constraints cannot: the entries of ``hidden`` and ``checkpoints``, the
    parameters that must agree, and that a GPU asked for is there.
    """
    p = model.get_params()
    p["hidden"] = positive_ints(model, "hidden", p["hidden"])
    cps = positive_ints(model, "checkpoints", p["checkpoints"])
    p["checkpoints"] = tuple(sorted(set(cps)))
    for name in ("code_size", "n_epochs", "patience"):
        p[name] = int(p[name])
    for name in ("batch_size", "n_threads"):
        p[name] = None if p[name] is None else int(p[name])
    if p["checkpoints"] and p["checkpoints"][-1] > p["n_epochs"]:
        raise invalid_parameter(model, "checkpoints", f"epochs <= n_epochs={p['n_epochs']}", list(cps))
    if p["checkpoints"] and p["early_stopping"]:
        # a stopped network has no later epochs
        raise invalid_parameter(model, "checkpoints", "() with early_stopping=True", list(cps))
    if p["device"] == "cuda" and not torch.cuda.is_available():
        raise invalid_parameter(model, "device", "'auto' or 'cpu' where torch.cuda.is_available() is False", "cuda")
    return p


def _resolve_device(device: str) -> torch.device:
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


# ----------------------------------------------------------------------------------------
# The estimator
# ----------------------------------------------------------------------------------------


class EncoderDecoderRegressor(RegressorMixin, BaseEstimator):
    """Encoder-decoder MLP projecting source features onto target features (tatiya2019).

    Parameters
    ----------
    hidden : sequence of int, default (1000, 500, 250)
        Encoder hidden widths; the decoder uses them in reverse.
    code_size : int, default 125
        Width of the (linear) code layer.
    activation : {"elu", "relu", "tanh", "sigmoid", "identity"}, default "elu"
        Activation after each hidden layer (not after the code or the output layer).
    learning_rate : float, default 1e-4
        Adam's step size.
    n_epochs : int, default 1000
        Training epochs (the most, with early stopping).
    batch_size : int or None, default None
        Rows per Adam step; None trains on the full batch (the paper). Mini-batches are
        drawn from a per-epoch shuffle seeded by ``random_state``.
    early_stopping : bool, default False
        Hold out ``validation_fraction`` of the rows (whole groups when ``fit`` gets
        ``groups``), stop once the validation RMSE has not improved by ``tol`` (relative)
        for ``patience`` epochs and keep the best weights. Off in the paper.
    patience : int, default 50
    tol : float, default 1e-3
        An epoch improves when its validation RMSE is below ``best * (1 - tol)``.
    validation_fraction : float, default 0.2
    checkpoints : sequence of int, default ()
        Epochs at which to keep a copy of the weights as well (1..n_epochs; not with
        early stopping): :meth:`at_epoch` then gives the network trained for that many
        epochs, from the same run. Not saved by :meth:`to_arrays`.
    random_state : int, RandomState or None, default None
        Seeds the initial weights, the validation split and the shuffles: the same seed
        gives identical weights on the CPU (with the same ``n_threads``).
    device : {"auto", "cpu", "cuda"}, default "auto"
        Where to train; "auto" is cuda when available. Prediction runs in numpy.
    n_threads : int or None, default None
        torch intra-op threads during ``fit`` (restored afterwards); None leaves torch's.
    precision : {"float32", "bfloat16"}, default "float32"
        float32 is TensorFlow's default and the paper's. bfloat16 runs the matrix products
        in bfloat16 (``torch.autocast``; AMX/AVX-512-BF16 CPUs and GPUs do them 2-3x
        faster) while weights, loss and Adam stay float32: mixed-precision training.

    Attributes
    ----------
    n_features_in_ : int
    n_outputs_ : int
    coefs_ : list of ndarray of float32, shapes (fan_in, fan_out)
        Layer weights, input layer first.
    intercepts_ : list of ndarray of float32, shapes (fan_out,)
    loss_curve_ : ndarray of shape (n_epochs_,)
        Training RMSE per epoch (full batch: of the weights the epoch started from, as the
        authors' ``cost_log``; mini-batch: the mean over the epoch's batches).
    validation_curve_ : ndarray of shape (n_epochs_,) or None
        Validation RMSE per epoch, with early stopping.
    best_epoch_ : int or None
        With early stopping, the epoch whose starting weights were kept.
    n_epochs_ : int
        Epochs actually run.
    checkpoint_epochs_ : tuple of int
        The epochs :meth:`at_epoch` can give.
    """

    _parameter_constraints: ClassVar[dict[str, list[Any]]] = {
        "hidden": ["array-like"],
        "code_size": [Interval(Integral, 1, None, closed="left")],
        "activation": [StrOptions(set(ACTIVATIONS))],
        "learning_rate": [Interval(Real, 0, None, closed="neither")],
        "n_epochs": [Interval(Integral, 1, None, closed="left")],
        "batch_size": [Interval(Integral, 1, None, closed="left"), None],
        "early_stopping": ["boolean"],
        "patience": [Interval(Integral, 1, None, closed="left")],
        "tol": [Interval(Real, 0, 1, closed="left")],
        "validation_fraction": [Interval(Real, 0, 1, closed="neither")],
        "checkpoints": ["array-like"],
        "random_state": ["random_state"],
        "device": [StrOptions(set(DEVICES))],
        "n_threads": [Interval(Integral, 1, None, closed="left"), None],
        "precision": [StrOptions(set(PRECISIONS))],
    }

    def __init__(
        self,
        *,
        hidden: Sequence[int] = (1000, 500, 250),
        code_size: int = 125,
        activation: str = "elu",
        learning_rate: float = 1e-4,
        n_epochs: int = 1000,
        batch_size: int | None = None,
        early_stopping: bool = False,
        patience: int = 50,
        tol: float = 1e-3,
        validation_fraction: float = 0.2,
        checkpoints: Sequence[int] = (),
        random_state: int | np.random.RandomState | None = None,
        device: str = "auto",
        n_threads: int | None = None,
        precision: str = "float32",
    ) -> None:
        self.hidden = hidden
        self.code_size = code_size
        self.activation = activation
        self.learning_rate = learning_rate
        self.n_epochs = n_epochs
        self.batch_size = batch_size
        self.early_stopping = early_stopping
        self.patience = patience
        self.tol = tol
        self.validation_fraction = validation_fraction
        self.checkpoints = checkpoints
        self.random_state = random_state
        self.device = device
        self.n_threads = n_threads
        self.precision = precision

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        # At the paper's lr 1e-4 a few epochs do not fit the checks' data well.
        tags.regressor_tags.poor_score = True
        # transform (= predict, always 2-D) makes it a transformer to sklearn's checks too
        tags.transformer_tags = TransformerTags(preserves_dtype=["float64"])
        return tags

    def _validated_data(self, X: Any, Y: Any, *, reset: bool) -> tuple[np.ndarray, np.ndarray, bool]:
        X, Y = validate_data(self, X, Y, multi_output=True, y_numeric=True, dtype=np.float64, reset=reset)
        y_1d = Y.ndim == 1
        Y = Y.reshape(-1, 1) if y_1d else Y
        for name, arr in (("X", X), ("Y", Y)):
            if np.abs(arr).max(initial=0.0) > np.finfo(np.float32).max:
                raise ValueError(f"{name} has values too large for float32 training")
        return X, Y, y_1d

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X: Any, y: Any, groups: Any = None) -> EncoderDecoderRegressor:
        """Train on source/target pairs.

        Parameters
        ----------
        X : array-like of shape (n, d_in)
            Source features.
        y : array-like of shape (n, d_out) or (n,)
            Target features of the same rows (1-D = one output); named ``y`` as
            scikit-learn passes it by keyword.
        groups : array-like of shape (n,), optional
            Group of each row (e.g. the object), used only by early stopping so that the
            validation rows are whole groups.

        Returns
        -------
        self
        """
        p = _training_params(self)
        X, Y, y_1d = self._validated_data(X, y, reset=True)
        seed = resolve_seed(self.random_state)
        task = _make_task(X, Y, p, seed, _check_groups(groups, X.shape[0]))
        with torch_settings(p["n_threads"]):
            train_stack([task], **_train_kwargs(p))
        self._set_fitted(task, Y.shape[1], y_1d)
        return self

    def _set_fitted(self, task: Task, n_outputs: int, y_1d: bool) -> None:
        assert task.final_weights is not None and task.final_biases is not None and task.loss_curve is not None
        self._set_weights(
            task.final_weights,
            task.final_biases,
            task.loss_curve,
            n_outputs=n_outputs,
            y_1d=y_1d,
            validation_curve=task.val_curve,
            best_epoch=task.best_epoch,
            snapshots=task.snapshots or {},
        )

    def _set_weights(
        self,
        weights: list[np.ndarray],
        biases: list[np.ndarray],
        loss_curve: Sequence[float] | np.ndarray,
        *,
        n_outputs: int,
        y_1d: bool,
        validation_curve: Sequence[float] | np.ndarray | None = None,
        best_epoch: int | None = None,
        snapshots: dict[int, tuple[list[np.ndarray], list[np.ndarray]]] | None = None,
    ) -> None:
        self.n_outputs_ = n_outputs
        self._y_1d = y_1d
        self.coefs_ = weights
        self.intercepts_ = biases
        self.loss_curve_ = np.asarray(loss_curve, dtype=np.float64)
        self.validation_curve_ = None if validation_curve is None else np.asarray(validation_curve, dtype=np.float64)
        self.best_epoch_ = best_epoch
        self.n_epochs_ = len(self.loss_curve_)
        self._snapshots = dict(snapshots or {})
        self.checkpoint_epochs_ = tuple(sorted(self._snapshots))

    def at_epoch(self, epoch: int) -> EncoderDecoderRegressor:
        """The network as it was after ``epoch`` epochs of this fit, as a fitted estimator.

        Parameters
        ----------
        epoch : int
            One of ``checkpoint_epochs_``.

        Returns
        -------
        EncoderDecoderRegressor
            A new estimator with ``n_epochs=epoch``, those weights and the loss curve up to
            that epoch; ``self`` is unchanged.
        """
        check_is_fitted(self, "coefs_")
        snaps = getattr(self, "_snapshots", {})
        if epoch not in snaps:
            raise ValueError(f"no checkpoint at epoch {epoch!r}; fitted with checkpoints at {sorted(snaps)}")
        model = type(self)(**{**self.get_params(), "n_epochs": int(epoch), "checkpoints": ()})
        model.n_features_in_ = self.n_features_in_
        if hasattr(self, "feature_names_in_"):
            model.feature_names_in_ = self.feature_names_in_
        ws, bs = snaps[epoch]
        model._set_weights(ws, bs, self.loss_curve_[:epoch], n_outputs=self.n_outputs_, y_1d=self._y_1d)
        return model

    def _forward(self, X: Any) -> np.ndarray:
        check_is_fitted(self, "coefs_")
        X = validate_data(self, X, dtype=np.float64, reset=False)
        n_layers = len(self.coefs_)
        activated = activated_layers(n_layers, len(tuple(self.hidden)))
        h = X
        for layer, (w, b) in enumerate(zip(self.coefs_, self.intercepts_, strict=True)):
            h = h @ w.astype(np.float64) + b.astype(np.float64)
            if activated[layer]:
                h = _np_act(self.activation, h)
        return h

    def predict(self, X: Any) -> np.ndarray:
        """Projected target features.

        Parameters
        ----------
        X : array-like of shape (n, d_in)

        Returns
        -------
        ndarray of shape (n, d_out), or (n,) when ``fit`` got a 1-D ``Y``
        """
        out = self._forward(X)
        return out[:, 0] if getattr(self, "_y_1d", False) else out

    def transform(self, X: Any) -> np.ndarray:
        """Projected target features, always 2-D: ndarray of shape (n, d_out)."""
        return self._forward(X)

    def fit_transform(self, X: Any, y: Any, groups: Any = None) -> np.ndarray:
        """``fit(X, y, groups)`` then ``transform(X)``: ndarray of shape (n, d_out)."""
        return self.fit(X, y, groups=groups).transform(X)

    # -- arrays + JSON, no pickle ------------------------------------------------------

    def to_arrays(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The fitted model as named arrays and JSON-ready metadata.

        Returns
        -------
        arrays : dict of str to ndarray
            ``coef_<i>`` (fan_in, fan_out) and ``intercept_<i>`` (fan_out,) per layer,
            ``loss_curve`` (n_epochs_,) and, with early stopping, ``validation_curve``.
        meta : dict
            Format tag, hyperparameters and fitted scalars (``json.dumps``-able).
        """
        check_is_fitted(self, "coefs_")
        arrays: dict[str, np.ndarray] = {}
        for i, (w, b) in enumerate(zip(self.coefs_, self.intercepts_, strict=True)):
            arrays[f"coef_{i}"] = np.asarray(w)
            arrays[f"intercept_{i}"] = np.asarray(b)
        arrays["loss_curve"] = np.asarray(self.loss_curve_)
        if self.validation_curve_ is not None:
            arrays["validation_curve"] = np.asarray(self.validation_curve_)
        params = self.get_params()
        params["hidden"] = [int(h) for h in params["hidden"]]
        params["checkpoints"] = [int(c) for c in params["checkpoints"]]
        rs = params["random_state"]
        params["random_state"] = int(rs) if isinstance(rs, Integral) and not isinstance(rs, bool) else None
        meta = {
            "format": ARRAYS_FORMAT,
            "params": params,
            "n_features_in": int(self.n_features_in_),
            "n_outputs": int(self.n_outputs_),
            "y_1d": bool(self._y_1d),
            "n_epochs_run": int(self.n_epochs_),
            "best_epoch": self.best_epoch_,
        }
        return arrays, finish_meta(meta, self)

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> EncoderDecoderRegressor:
        """Rebuild a fitted model from :meth:`to_arrays` output.

        Raises
        ------
        ValueError
            Naming the key that is missing, unexpected or of the wrong shape.
        """
        check_meta(meta, ARRAYS_FORMAT, ("params", "n_features_in", "n_outputs", "y_1d", "n_epochs_run"))
        try:
            model = cls(**meta["params"])
        except TypeError as exc:
            raise ValueError(f"meta['params'] is not a set of EncoderDecoderRegressor parameters: {exc}") from exc
        model._validate_params()
        p = _training_params(model)
        sizes = layer_sizes(int(meta["n_features_in"]), int(meta["n_outputs"]), p["hidden"], p["code_size"])
        n_layers = len(sizes) - 1
        n_epochs = int(meta["n_epochs_run"])
        expected: dict[str, tuple[int, ...]] = {"loss_curve": (n_epochs,)}
        for i in range(n_layers):
            expected[f"coef_{i}"] = (sizes[i], sizes[i + 1])
            expected[f"intercept_{i}"] = (sizes[i + 1],)
        if "validation_curve" in arrays:
            expected["validation_curve"] = (n_epochs,)
        check_keys(arrays, expected)
        check_float_arrays(arrays, expected)
        model.n_features_in_ = int(meta["n_features_in"])
        if "feature_names_in" in meta:
            model.feature_names_in_ = np.asarray(meta["feature_names_in"], dtype=object)
        model._set_weights(
            [np.asarray(arrays[f"coef_{i}"], dtype=np.float32) for i in range(n_layers)],
            [np.asarray(arrays[f"intercept_{i}"], dtype=np.float32) for i in range(n_layers)],
            arrays["loss_curve"],
            n_outputs=int(meta["n_outputs"]),
            y_1d=bool(meta["y_1d"]),
            validation_curve=arrays.get("validation_curve"),
            best_epoch=meta.get("best_epoch"),
        )
        return model


def _check_groups(groups: Any, n: int) -> np.ndarray | None:
    if groups is None:
        return None
    g = np.asarray(groups)
    if g.ndim != 1 or g.shape[0] != n:
        raise ValueError(f"groups must have shape ({n},), got {g.shape}")
    return g


def _make_task(X: np.ndarray, Y: np.ndarray, p: dict[str, Any], seed: int, groups: np.ndarray | None) -> Task:
    sizes = layer_sizes(X.shape[1], Y.shape[1], p["hidden"], p["code_size"])
    weights, biases, gen = init_weights(sizes, seed)
    val_mask = validation_split(X.shape[0], p["validation_fraction"], groups, seed) if p["early_stopping"] else None
    return Task(
        X=np.ascontiguousarray(X, dtype=np.float32),
        Y=np.ascontiguousarray(Y, dtype=np.float32),
        weights=weights,
        biases=biases,
        gen=gen,
        val_mask=val_mask,
    )


def _train_kwargs(p: dict[str, Any]) -> dict[str, Any]:
    return {
        "activation": p["activation"],
        "n_hidden": len(p["hidden"]),
        "learning_rate": float(p["learning_rate"]),
        "n_epochs": p["n_epochs"],
        "batch_size": p["batch_size"],
        "patience": p["patience"],
        "tol": float(p["tol"]),
        "device": _resolve_device(p["device"]),
        "checkpoints": p["checkpoints"],
        "precision": p["precision"],
    }


def fit_many(
    X_list: Sequence[Any],
    Y_list: Sequence[Any],
    *,
    seeds: Sequence[int],
    hidden: Sequence[int] = (1000, 500, 250),
    code_size: int = 125,
    activation: str = "elu",
    learning_rate: float = 1e-4,
    n_epochs: int = 1000,
    batch_size: int | None = None,
    early_stopping: bool = False,
    patience: int = 50,
    tol: float = 1e-3,
    validation_fraction: float = 0.2,
    checkpoints: Sequence[int] = (),
    groups: Any = None,
    device: str = "auto",
    n_threads: int | None = None,
    precision: str = "float32",
) -> list[EncoderDecoderRegressor]:
    """Train P independent encoder-decoders in one batched computation.

    Task ``i`` ends exactly where ``EncoderDecoderRegressor(random_state=seeds[i],
    ...).fit(X_list[i], Y_list[i], groups=groups)`` would (same initial weights, same
    validation split, same shuffles, its own gradient and Adam state), up to float32
    summation order; its early stopping, if on, is its own too.

    Parameters
    ----------
    X_list : sequence of P array-likes of shape (n, d_in_i)
        Source features; all with the same n, widths may differ.
    Y_list : sequence of P array-likes of shape (n, d_out_i) or (n,)
        Target features; widths may differ.
    seeds : sequence of P int
        Each task's ``random_state``.
    hidden, code_size, activation, learning_rate, n_epochs, batch_size, early_stopping,
    patience, tol, validation_fraction, checkpoints, device, n_threads, precision
        As in :class:`EncoderDecoderRegressor`, shared by all tasks.
    groups : array-like of shape (n,), optional
        Row groups for the early-stopping split (shared by all tasks, as their rows are).

    Returns
    -------
    list of P fitted EncoderDecoderRegressor
    """
    P = len(X_list)
    if P == 0:
        raise ValueError("fit_many needs at least one task")
    if len(Y_list) != P or len(seeds) != P:
        raise ValueError(f"X_list, Y_list and seeds must have the same length, got {P}, {len(Y_list)}, {len(seeds)}")
    models = [
        EncoderDecoderRegressor(
            hidden=hidden,
            code_size=code_size,
            activation=activation,
            learning_rate=learning_rate,
            n_epochs=n_epochs,
            batch_size=batch_size,
            early_stopping=early_stopping,
            patience=patience,
            tol=tol,
            validation_fraction=validation_fraction,
            checkpoints=checkpoints,
            random_state=seed,
            device=device,
            n_threads=n_threads,
            precision=precision,
        )
        for seed in seeds
    ]
    for model in models:  # each one's seed, the rest shared
        model._validate_params()
    p = _training_params(models[0])
    tasks, shapes = [], []
    n_rows: int | None = None
    for i, model in enumerate(models):
        try:
            X, Y, y_1d = model._validated_data(X_list[i], Y_list[i], reset=True)
        except ValueError as exc:
            raise ValueError(f"task {i}: {exc}") from exc
        if n_rows is None:
            n_rows = X.shape[0]
        elif X.shape[0] != n_rows:
            raise ValueError(f"task {i} has {X.shape[0]} rows, task 0 has {n_rows}: all tasks need the same n")
        g = _check_groups(groups, X.shape[0])
        tasks.append(_make_task(X, Y, p, resolve_seed(seeds[i]), g))
        shapes.append((Y.shape[1], y_1d))
    with torch_settings(p["n_threads"]):
        train_stack(tasks, **_train_kwargs(p))
    for model, task, (n_out, y_1d) in zip(models, tasks, shapes, strict=True):
        model._set_fitted(task, n_out, y_1d)
    return models
