"""The batched trainer of :mod:`sensorimotor.models.encoder_decoder`: P networks as one stack.

P independent encoder-decoders of one architecture are trained together: their data and
weights are zero-padded to common input/output widths and stacked (weights of shape
``(P, fan_in, fan_out)``, ``torch.baddbmm``), each with its own loss, gradient and Adam state.
:class:`~sensorimotor.models.encoder_decoder.EncoderDecoderRegressor` is the same code with
P = 1. Also here: the layer widths, the seeded initial weights and the early-stopping split.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from sklearn.model_selection import GroupShuffleSplit, ShuffleSplit

from sensorimotor.optional import missing_extra

try:
    import torch
except ImportError as _exc:  # the torch extra
    raise missing_extra("torch", _exc) from None

__all__ = ["Task", "activated_layers", "init_weights", "layer_sizes", "train_stack", "validation_split"]

_TORCH_ACT: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    "elu": torch.nn.functional.elu,
    "relu": torch.relu,
    "tanh": torch.tanh,
    "sigmoid": torch.sigmoid,
    "identity": lambda t: t,
}


# A floor under the MSE before the square root: sqrt has an infinite slope at 0, so an
# exact fit would otherwise turn the gradient into NaN.
_MSE_FLOOR = 1e-30


def layer_sizes(d_in: int, d_out: int, hidden: tuple[int, ...], code_size: int) -> list[int]:
    """Widths of every layer's input and output: encoder, code, mirrored decoder."""
    return [d_in, *hidden, code_size, *hidden[::-1], d_out]


def activated_layers(n_layers: int, n_hidden: int) -> list[bool]:
    """Which layers are followed by the activation: all but the code layer and the output."""
    return [i not in (n_hidden, n_layers - 1) for i in range(n_layers)]


def init_weights(sizes: list[int], seed: int) -> tuple[list[torch.Tensor], list[torch.Tensor], torch.Generator]:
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


def validation_split(n: int, fraction: float, groups: np.ndarray | None, seed: int) -> np.ndarray:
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
class Task:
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


def _pad_tasks(tasks: list[Task]) -> tuple[torch.Tensor, ...]:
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


def _pad_weights(tasks: list[Task], d_in: int, d_out: int) -> list[torch.Tensor]:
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
    """The state of :func:`train_stack`: the padded stack of the tasks still training.

    Slot ``s`` of every stacked tensor holds task ``alive[s]``; a task that stops early is
    cut out of all of them (:meth:`drop`).
    """

    def __init__(
        self,
        tasks: list[Task],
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
        self.activated = activated_layers(self.n_layers, n_hidden)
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


def train_stack(
    tasks: list[Task],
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
