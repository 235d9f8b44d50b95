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
summation order). Optional early stopping holds out rows (grouped, e.g. by object) and
keeps the weights with the best validation RMSE.
"""

from __future__ import annotations

import contextlib
import itertools
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.model_selection import GroupShuffleSplit, ShuffleSplit
from sklearn.utils import TransformerTags, check_random_state, check_scalar
from sklearn.utils.validation import check_is_fitted, validate_data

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

_TORCH_ACT: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    "elu": torch.nn.functional.elu,
    "relu": torch.relu,
    "tanh": torch.tanh,
    "sigmoid": torch.sigmoid,
    "identity": lambda t: t,
}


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


# A floor under the MSE before the square root: sqrt has an infinite slope at 0, so an
# exact fit would otherwise turn the gradient into NaN.
_MSE_FLOOR = 1e-30


# ----------------------------------------------------------------------------------------
# Hyperparameter checks, shared by the estimator and fit_many
# ----------------------------------------------------------------------------------------


def _check_params(p: dict[str, Any]) -> dict[str, Any]:
    """Validated copy of the hyperparameters, with clear messages."""
    hidden = p["hidden"]
    if isinstance(hidden, str) or not isinstance(hidden, Sequence | np.ndarray):
        raise ValueError(f"hidden must be a sequence of layer widths (e.g. (1000, 500, 250)), got {hidden!r}")
    hidden = tuple(int(check_scalar(h, "each entry of hidden", Integral, min_val=1)) for h in hidden)
    out = dict(p)
    out["hidden"] = hidden
    out["code_size"] = int(check_scalar(p["code_size"], "code_size", Integral, min_val=1))
    if p["activation"] not in ACTIVATIONS:
        raise ValueError(f"activation must be one of {ACTIVATIONS}, got {p['activation']!r}")
    lr = p["learning_rate"]
    # numbers.Real's stub declares only __lt__/__le__: a comparison with the Real on the right does not type.
    if isinstance(lr, bool) or not isinstance(lr, Real) or not (math.isfinite(lr) and lr > 0):  # type: ignore[operator]
        raise ValueError(f"learning_rate must be a positive finite number, got {lr!r}")
    out["n_epochs"] = int(check_scalar(p["n_epochs"], "n_epochs", Integral, min_val=1))
    if p["batch_size"] is not None:
        out["batch_size"] = int(check_scalar(p["batch_size"], "batch_size", Integral, min_val=1))
    if p["early_stopping"] not in (True, False):
        raise ValueError(f"early_stopping must be True or False, got {p['early_stopping']!r}")
    out["patience"] = int(check_scalar(p["patience"], "patience", Integral, min_val=1))
    cps = p["checkpoints"]
    if isinstance(cps, str) or not isinstance(cps, Sequence | np.ndarray):
        raise ValueError(f"checkpoints must be a sequence of epochs (e.g. (100, 200)), got {cps!r}")
    entries = (int(check_scalar(c, "each entry of checkpoints", Integral, min_val=1)) for c in cps)
    out["checkpoints"] = tuple(sorted(set(entries)))
    if out["checkpoints"] and out["checkpoints"][-1] > out["n_epochs"]:
        raise ValueError(f"checkpoints must not exceed n_epochs={out['n_epochs']}, got {list(cps)}")
    if out["checkpoints"] and p["early_stopping"]:
        raise ValueError("checkpoints and early_stopping cannot be combined (a stopped network has no later epochs)")
    tol = p["tol"]
    if isinstance(tol, bool) or not isinstance(tol, Real) or not (0 <= tol < 1):  # type: ignore[operator]  # as above
        raise ValueError(f"tol must be a number in [0, 1) (a relative improvement), got {tol!r}")
    vf = p["validation_fraction"]
    if isinstance(vf, bool) or not isinstance(vf, Real) or not (0 < vf < 1):  # type: ignore[operator]  # as above
        raise ValueError(f"validation_fraction must be in (0, 1), got {vf!r}")
    if p["device"] not in DEVICES:
        raise ValueError(f"device must be one of {DEVICES}, got {p['device']!r}")
    if p["device"] == "cuda" and not torch.cuda.is_available():
        raise ValueError("device='cuda' was asked for but torch.cuda.is_available() is False")
    if p["n_threads"] is not None:
        out["n_threads"] = int(check_scalar(p["n_threads"], "n_threads", Integral, min_val=1))
    if p["precision"] not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {p['precision']!r}")
    return out


def _resolve_device(device: str) -> torch.device:
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


def _resolve_seed(random_state: Any) -> int:
    """An integer seed: an int is used as is, otherwise one is drawn from the RandomState."""
    if isinstance(random_state, Integral) and not isinstance(random_state, bool):
        if random_state < 0:
            raise ValueError(f"random_state must be a non-negative integer, got {random_state!r}")
        return int(random_state)
    return int(check_random_state(random_state).randint(0, 2**31 - 1))


@contextlib.contextmanager
def _torch_settings(n_threads: int | None) -> Iterator[None]:
    """Intra-op threads and deterministic algorithms for the duration of a fit, then restore."""
    old_threads = torch.get_num_threads()
    old_det = torch.are_deterministic_algorithms_enabled()
    old_warn = torch.is_deterministic_algorithms_warn_only_enabled()
    try:
        if n_threads is not None:
            torch.set_num_threads(n_threads)
        # warn_only: an op without a deterministic kernel should not abort a fit on a GPU.
        torch.use_deterministic_algorithms(True, warn_only=True)
        yield
    finally:
        torch.use_deterministic_algorithms(old_det, warn_only=old_warn)
        torch.set_num_threads(old_threads)


def _layer_sizes(d_in: int, d_out: int, hidden: tuple[int, ...], code_size: int) -> list[int]:
    return [d_in, *hidden, code_size, *hidden[::-1], d_out]


def _activated(n_layers: int, n_hidden: int) -> list[bool]:
    """Which layers are followed by the activation: all but the code layer and the output."""
    return [i not in (n_hidden, n_layers - 1) for i in range(n_layers)]


def _init_weights(sizes: list[int], seed: int) -> tuple[list[torch.Tensor], list[torch.Tensor], torch.Generator]:
    """Glorot-uniform weights (fan_in, fan_out) and zero biases, in layer order, from ``seed``.

    Returns the generator too: it goes on to draw the mini-batch shuffles, so one seed
    fixes the whole fit.
    """
    gen = torch.Generator(device="cpu").manual_seed(seed)
    weights, biases = [], []
    for fan_in, fan_out in itertools.pairwise(sizes):
        limit = math.sqrt(6.0 / (fan_in + fan_out))
        w = (torch.rand((fan_in, fan_out), generator=gen, dtype=torch.float32) * 2.0 - 1.0) * limit
        weights.append(w)
        biases.append(torch.zeros(fan_out, dtype=torch.float32))
    return weights, biases, gen


def _validation_split(n: int, fraction: float, groups: np.ndarray | None, seed: int) -> np.ndarray:
    """Boolean mask of the validation rows (whole groups when ``groups`` is given)."""
    if groups is None:
        splitter: Any = ShuffleSplit(n_splits=1, test_size=fraction, random_state=seed)
        _, val = next(splitter.split(np.zeros(n)))
    else:
        if len(np.unique(groups)) < 2:
            raise ValueError("early stopping with groups needs at least 2 distinct groups")
        splitter = GroupShuffleSplit(n_splits=1, test_size=fraction, random_state=seed)
        _, val = next(splitter.split(np.zeros(n), groups=groups))
    mask = np.zeros(n, dtype=bool)
    mask[val] = True
    if mask.all() or not mask.any():
        raise ValueError(f"validation_fraction={fraction} leaves no training or no validation rows of {n}")
    return mask


# ----------------------------------------------------------------------------------------
# The batched trainer: P networks of one architecture, padded to common input/output widths
# ----------------------------------------------------------------------------------------


@dataclass
class _Task:
    """One network to train: its data, initial weights and bookkeeping."""

    X: np.ndarray  # (n, d_in) float32
    Y: np.ndarray  # (n, d_out) float32
    weights: list[torch.Tensor]
    biases: list[torch.Tensor]
    gen: torch.Generator
    val_mask: np.ndarray | None  # (n,) bool, None = no early stopping
    # results
    loss_curve: list[float] | None = None
    val_curve: list[float] | None = None
    best_epoch: int | None = None
    final_weights: list[np.ndarray] | None = None
    final_biases: list[np.ndarray] | None = None
    # epoch -> (weights, biases) after that many epochs, for the requested checkpoints
    snapshots: dict[int, tuple[list[np.ndarray], list[np.ndarray]]] | None = None


def _pad_tasks(tasks: list[_Task]) -> tuple[torch.Tensor, ...]:
    """The tasks' data zero-padded to common widths, (P, n, ·) each, and their masks.

    Returns ``X``, ``Y``, ``out_mask`` (P, 1, d_out: 1 on a task's real outputs),
    ``train_rows`` (P, n, 1: 1 on its training rows), ``val_rows`` (the others) and ``n_out``
    (P,: its number of real outputs).
    """
    P, n = len(tasks), tasks[0].X.shape[0]
    d_in = max(t.X.shape[1] for t in tasks)
    d_out = max(t.Y.shape[1] for t in tasks)
    X = torch.zeros((P, n, d_in), dtype=torch.float32)
    Y = torch.zeros((P, n, d_out), dtype=torch.float32)
    out_mask = torch.zeros((P, 1, d_out), dtype=torch.float32)
    train_rows = torch.ones((P, n, 1), dtype=torch.float32)
    for p, t in enumerate(tasks):
        X[p, :, : t.X.shape[1]] = torch.from_numpy(t.X)
        Y[p, :, : t.Y.shape[1]] = torch.from_numpy(t.Y)
        out_mask[p, 0, : t.Y.shape[1]] = 1.0
        if t.val_mask is not None:
            train_rows[p, :, 0] = torch.from_numpy((~t.val_mask).astype(np.float32))
    val_rows = 1.0 - train_rows
    n_out = out_mask.sum(dim=(1, 2))
    return X, Y, out_mask, train_rows, val_rows, n_out


def _pad_weights(tasks: list[_Task], d_in: int, d_out: int) -> list[torch.Tensor]:
    """Every layer's weights (P, fan_in, fan_out) and biases (P, 1, fan_out), zero-padded."""
    P = len(tasks)
    n_layers = len(tasks[0].weights)
    params: list[torch.Tensor] = []
    for layer in range(n_layers):
        fan_in = d_in if layer == 0 else tasks[0].weights[layer].shape[0]
        fan_out = d_out if layer == n_layers - 1 else tasks[0].weights[layer].shape[1]
        W = torch.zeros((P, fan_in, fan_out), dtype=torch.float32)
        b = torch.zeros((P, 1, fan_out), dtype=torch.float32)
        for p, t in enumerate(tasks):
            w = t.weights[layer]
            W[p, : w.shape[0], : w.shape[1]] = w
            b[p, 0, : w.shape[1]] = t.biases[layer]
        params += [W, b]
    return params


def _rmse(pred: torch.Tensor, y: torch.Tensor, rows: torch.Tensor, om: torch.Tensor, no: torch.Tensor) -> torch.Tensor:
    """Each slot's RMSE over its ``rows`` and real outputs ``om`` (``no`` of them), (S,)."""
    sse = ((pred - y).square() * om * rows).sum(dim=(1, 2))
    count = rows.sum(dim=(1, 2)).clamp_min(1.0) * no
    return (sse / count).clamp_min(_MSE_FLOOR).sqrt()


class _Stack:
    """The state of :func:`_train_stack`: the padded stack of the tasks still training.

    Slot ``s`` of every stacked tensor holds task ``alive[s]``; a task that stops early is
    cut out of all of them (:meth:`drop`).
    """

    def __init__(
        self,
        tasks: list[_Task],
        *,
        activation: str,
        n_hidden: int,
        learning_rate: float,
        tol: float,
        device: torch.device,
        precision: str,
    ) -> None:
        self.tasks = tasks
        self.n = tasks[0].X.shape[0]
        self.act = _TORCH_ACT[activation]
        self.n_layers = len(tasks[0].weights)
        self.activated = _activated(self.n_layers, n_hidden)
        self.early = tasks[0].val_mask is not None
        self.learning_rate = learning_rate
        self.tol = tol
        self.device = device
        self.low = precision == "bfloat16"
        data = _pad_tasks(tasks)
        params = _pad_weights(tasks, data[0].shape[2], data[1].shape[2])
        self.X, self.Y, self.out_mask, self.train_rows, self.val_rows, self.n_out = (a.to(device) for a in data)
        self.params = [q.to(device).requires_grad_(True) for q in params]
        self.optimiser = _adam(self.params, learning_rate)
        self.alive = list(range(len(tasks)))
        for t in tasks:
            t.loss_curve = []
            t.val_curve = [] if self.early else None
        P = len(tasks)
        self.best = [q.detach().clone() for q in self.params] if self.early else None
        self.best_val = torch.full((P,), math.inf, device=device)
        self.best_epoch = torch.zeros(P, dtype=torch.long, device=device)
        self.stale = torch.zeros(P, dtype=torch.long, device=device)
        for t in tasks:
            t.snapshots = {}

    def forward(self, xb: torch.Tensor) -> torch.Tensor:
        with torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.low):
            h = xb
            for layer in range(self.n_layers):
                h = torch.baddbmm(self.params[2 * layer + 1], h, self.params[2 * layer])
                if self.activated[layer]:
                    h = self.act(h)
        return h.float()

    def _step(self, loss: torch.Tensor) -> None:
        self.optimiser.zero_grad(set_to_none=True)
        loss.sum().backward()
        self.optimiser.step()

    def full_batch_epoch(self, epoch: int) -> torch.Tensor:
        """One step on all rows; the per-slot training RMSE."""
        pred = self.forward(self.X)
        train_loss = _rmse(pred, self.Y, self.train_rows, self.out_mask, self.n_out)
        if self.early:
            # The validation RMSE of the weights this epoch starts from, from the same
            # forward pass; those weights are the ones kept if it is the best so far.
            with torch.no_grad():
                self.record_val(_rmse(pred.detach(), self.Y, self.val_rows, self.out_mask, self.n_out), epoch)
        self._step(train_loss)
        return train_loss.detach()

    def minibatch_epoch(self, epoch: int, batch_size: int) -> torch.Tensor:
        """Steps on each task's own shuffle of the rows; the per-slot mean batch RMSE."""
        S = len(self.alive)
        perms = torch.stack([torch.randperm(self.n, generator=self.tasks[a].gen) for a in self.alive])
        perms = perms.to(self.device)
        ar = torch.arange(S, device=self.device)[:, None]
        total = torch.zeros(S, device=self.device)
        n_batches = 0
        for start in range(0, self.n, batch_size):
            idx = perms[:, start : start + batch_size]
            pred = self.forward(self.X[ar, idx])
            batch_loss = _rmse(pred, self.Y[ar, idx], self.train_rows[ar, idx], self.out_mask, self.n_out)
            self._step(batch_loss)
            total += batch_loss.detach()
            n_batches += 1
        if self.early:
            with torch.no_grad():
                self.record_val(_rmse(self.forward(self.X), self.Y, self.val_rows, self.out_mask, self.n_out), epoch)
        return total / n_batches

    def record_val(self, val: torch.Tensor, epoch: int) -> None:
        """Keep the current weights of every slot whose validation RMSE improved by tol."""
        assert self.best is not None
        vals = val.cpu().tolist()
        for s, a in enumerate(self.alive):
            self.tasks[a].val_curve.append(float(vals[s]))  # type: ignore[union-attr]
        improved = val < self.best_val * (1.0 - self.tol)
        if bool(improved.any()):
            idx = improved.nonzero().squeeze(1)
            for b_q, q in zip(self.best, self.params, strict=True):
                b_q[idx] = q.detach()[idx]
        self.best_val.copy_(torch.where(improved, val, self.best_val))
        self.best_epoch.copy_(torch.where(improved, torch.full_like(self.best_epoch, epoch), self.best_epoch))
        self.stale.copy_(torch.where(improved, torch.zeros_like(self.stale), self.stale + 1))

    def record_epoch(self, epoch: int, epoch_loss: torch.Tensor, checkpoints: tuple[int, ...]) -> None:
        """Append each task's training loss; at a checkpoint, copy its weights."""
        losses = epoch_loss.cpu().tolist()
        for s, a in enumerate(self.alive):
            self.tasks[a].loss_curve.append(float(losses[s]))  # type: ignore[union-attr]
            if epoch in checkpoints:
                self.tasks[a].snapshots[epoch] = self.unpadded(s, self.params)  # type: ignore[index]

    def unpadded(self, s: int, src: list[torch.Tensor]) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Slot ``s``'s weights and biases in ``src``, cut to its task's real widths (copies)."""
        t = self.tasks[self.alive[s]]
        qs = [q[s].detach().cpu().numpy() for q in src]
        ws, bs = qs[0::2], qs[1::2]
        ws[0] = ws[0][: t.X.shape[1]]
        ws[-1] = ws[-1][:, : t.Y.shape[1]]
        bs = [b[0] for b in bs]
        bs[-1] = bs[-1][: t.Y.shape[1]]
        return [np.array(w, copy=True) for w in ws], [np.array(b, copy=True) for b in bs]

    def stopped(self, patience: int) -> list[int]:
        """The slots whose validation RMSE has not improved for ``patience`` epochs."""
        return [s for s in range(len(self.alive)) if int(self.stale[s]) >= patience]

    def finish(self, slots: list[int]) -> None:
        """Write the final (or, with early stopping, the best) weights of ``slots``' tasks."""
        src = self.best if self.early else self.params
        assert src is not None
        for s in slots:
            t = self.tasks[self.alive[s]]
            t.final_weights, t.final_biases = self.unpadded(s, src)
            t.best_epoch = int(self.best_epoch[s]) if self.early else None

    def drop(self, slots: list[int]) -> None:
        """Cut ``slots`` out of the stack (weights, Adam moments, data, bookkeeping)."""
        keep_slots = [s for s in range(len(self.alive)) if s not in slots]
        if not keep_slots:
            self.alive = []
            return
        keep = torch.tensor(keep_slots, device=self.device)
        self.params, self.optimiser = _compact(self.params, self.optimiser, keep, self.learning_rate)
        assert self.best is not None
        self.best = [q[keep].clone() for q in self.best]
        self.X, self.Y, self.out_mask, self.train_rows, self.val_rows, self.n_out = (
            a[keep] for a in (self.X, self.Y, self.out_mask, self.train_rows, self.val_rows, self.n_out)
        )
        self.best_val, self.best_epoch, self.stale = self.best_val[keep], self.best_epoch[keep], self.stale[keep]
        self.alive = [self.alive[s] for s in keep_slots]


def _train_stack(
    tasks: list[_Task],
    *,
    activation: str,
    n_hidden: int,
    learning_rate: float,
    n_epochs: int,
    batch_size: int | None,
    patience: int,
    tol: float,
    device: torch.device,
    checkpoints: tuple[int, ...] = (),
    precision: str = "float32",
) -> None:
    """Train all tasks as one stack, writing each task's results into it.

    Every task's loss is its own RMSE over its real (unpadded) outputs and its training
    rows; the stack minimises their sum, so each task receives exactly its own gradient,
    and Adam, being elementwise, updates each task as if it were alone. Zero-padded inputs
    meet zero-initialised weight rows and padded outputs are masked out of the loss, so the
    padding gets no gradient and never touches the real units. With early stopping a task
    that stops leaves the stack (its weights, Adam moments included, are cut out), so the
    remaining ones run on a smaller, cheaper stack until all have stopped. At each epoch in
    ``checkpoints`` every task's weights after that many epochs are copied into its
    ``snapshots``, so one run yields the networks of several training lengths.
    """
    stack = _Stack(
        tasks,
        activation=activation,
        n_hidden=n_hidden,
        learning_rate=learning_rate,
        tol=tol,
        device=device,
        precision=precision,
    )
    full_batch = batch_size is None or batch_size >= stack.n
    for epoch in range(1, n_epochs + 1):
        if full_batch:
            epoch_loss = stack.full_batch_epoch(epoch)
        else:
            assert batch_size is not None
            epoch_loss = stack.minibatch_epoch(epoch, batch_size)
        stack.record_epoch(epoch, epoch_loss, checkpoints)
        if not stack.early or epoch == n_epochs:
            continue
        stopped = stack.stopped(patience)
        if stopped:
            stack.finish(stopped)
            stack.drop(stopped)
            if not stack.alive:
                break
    if stack.alive:
        stack.finish(list(range(len(stack.alive))))


def _adam(params: list[torch.Tensor], learning_rate: float) -> torch.optim.Adam:
    """torch's Adam, fused where the build supports it (3-4x faster steps on a CPU, same rule)."""
    try:
        return torch.optim.Adam(params, lr=learning_rate, betas=(0.9, 0.999), eps=1e-8, fused=True)
    except (RuntimeError, ValueError):
        return torch.optim.Adam(params, lr=learning_rate, betas=(0.9, 0.999), eps=1e-8)


def _compact(
    params: list[torch.Tensor], optimiser: torch.optim.Adam, keep: torch.Tensor, learning_rate: float
) -> tuple[list[torch.Tensor], torch.optim.Adam]:
    """The stack cut down to the slots ``keep``, Adam's moments and step count carried over."""
    new_params = [q.detach()[keep].clone().requires_grad_(True) for q in params]
    new_opt = _adam(new_params, learning_rate)
    for old, new in zip(params, new_params, strict=True):
        state = optimiser.state.get(old)
        if state:
            new_opt.state[new] = {
                "step": state["step"].clone(),
                "exp_avg": state["exp_avg"][keep].clone(),
                "exp_avg_sq": state["exp_avg_sq"][keep].clone(),
            }
    return new_params, new_opt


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
        p = _check_params(self.get_params())
        X, Y, y_1d = self._validated_data(X, y, reset=True)
        seed = _resolve_seed(self.random_state)
        task = _make_task(X, Y, p, seed, _check_groups(groups, X.shape[0]))
        with _torch_settings(p["n_threads"]):
            _train_stack([task], **_train_kwargs(p))
        self._set_fitted(task, Y.shape[1], y_1d)
        return self

    def _set_fitted(self, task: _Task, n_outputs: int, y_1d: bool) -> None:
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
        activated = _activated(n_layers, len(tuple(self.hidden)))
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
            p = _check_params(model.get_params())
        except TypeError as exc:
            raise ValueError(f"meta['params'] is not a set of EncoderDecoderRegressor parameters: {exc}") from exc
        sizes = _layer_sizes(int(meta["n_features_in"]), int(meta["n_outputs"]), p["hidden"], p["code_size"])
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


def _make_task(X: np.ndarray, Y: np.ndarray, p: dict[str, Any], seed: int, groups: np.ndarray | None) -> _Task:
    sizes = _layer_sizes(X.shape[1], Y.shape[1], p["hidden"], p["code_size"])
    weights, biases, gen = _init_weights(sizes, seed)
    val_mask = _validation_split(X.shape[0], p["validation_fraction"], groups, seed) if p["early_stopping"] else None
    return _Task(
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
    p = _check_params(models[0].get_params())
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
        tasks.append(_make_task(X, Y, p, _resolve_seed(seeds[i]), g))
        shapes.append((Y.shape[1], y_1d))
    with _torch_settings(p["n_threads"]):
        _train_stack(tasks, **_train_kwargs(p))
    for model, task, (n_out, y_1d) in zip(models, tasks, shapes, strict=True):
        model._set_fitted(task, n_out, y_1d)
    return models
