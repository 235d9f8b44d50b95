"""The belief of active exploration and what a behaviour is expected to add to it.

Part of :mod:`sensorimotor.tasks.active` (which re-exports every public name): a behaviour's
model from training data (:class:`BehaviorModel`), the belief and its calibration, and the
expected information and accuracy gains the policies and the stopping rule weigh.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from sensorimotor.errors import SensorimotorError
from sensorimotor.fusion.calibration import fit_temperature
from sensorimotor.seeding import generator
from sensorimotor.tasks.behavior_choice import confusion, entropy


@dataclass(frozen=True)
class BehaviorModel:
    """What a policy knows of one behaviour, all from training data.

    Attributes
    ----------
    cost : float
        Its cost (seconds, or the user's unit).
    train_loglik : ndarray of shape (n_train, n_classes)
        The weighted log-probabilities its contexts gave the training items they did not
        train on (out-of-fold), summed over its modalities.
    train_codes : ndarray of int, shape (n_train,)
        The true class of each of those items.
    confusion : ndarray of shape (n_classes, n_classes)
        ``C[y, y'] ~ P(the behaviour's models say y' | the class is y)``: the mean normalised
        output for the training items of each class, smoothed
        (:func:`sensorimotor.tasks.behavior_choice.confusion`). Set from the two above when not given.
    """

    cost: float
    train_loglik: np.ndarray
    train_codes: np.ndarray
    confusion: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.cost) and self.cost > 0):
            raise SensorimotorError(f"a behaviour's cost must be a positive number, got {self.cost!r}")
        if self.confusion is None:
            k = self.train_loglik.shape[1]
            object.__setattr__(self, "confusion", confusion(_softmax(self.train_loglik), self.train_codes, k))

    @cached_property
    def row_entropy(self) -> np.ndarray:
        """``H(C[y, :])`` for each class ``y`` (bits), shape (n_classes,)."""
        assert self.confusion is not None
        return entropy(self.confusion)


def _softmax(logits: np.ndarray) -> np.ndarray:
    z = logits - logits.max(axis=-1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=-1, keepdims=True)


def log_posterior(log_prior: np.ndarray, logliks: Sequence[np.ndarray]) -> np.ndarray:
    """The belief's log-probabilities (normalised) after the behaviours' ``logliks``."""
    total = np.asarray(log_prior, dtype=np.float64) + sum((np.asarray(v, dtype=np.float64) for v in logliks), 0.0)
    return np.log(np.clip(_softmax(total), 1e-300, None))


def calibrated(log_post: np.ndarray, temperatures: Sequence[float] | np.ndarray | None, n_done: int) -> np.ndarray:
    """The belief's calibrated log-probabilities after ``n_done`` behaviours: ``log softmax(log_post / T[n_done])``.

    Parameters
    ----------
    log_post : ndarray of shape (n_classes,)
        The belief as fused (:func:`log_posterior`).
    temperatures : sequence of float or None
        ``T[n]`` for 0, 1, ... behaviours done (:func:`step_temperatures`); None: as fused.
    n_done : int
    """
    if temperatures is None:
        return log_post
    t = float(temperatures[min(n_done, len(temperatures) - 1)])
    return log_post if t == 1.0 else np.log(np.clip(_softmax(log_post / t), 1e-300, None))


def behavior_temperatures(train_logliks: Mapping[str, np.ndarray], train_codes: np.ndarray) -> dict[str, float]:
    """Each behaviour's own temperature: what calibrates its out-of-fold outputs alone.

    Behaviours differ in how far their reliability-weighted log-probabilities can be
    trusted (one is sharp and right, another sharp and often wrong); a temperature per
    behaviour puts their contributions to the belief on one footing before
    :func:`step_temperatures` calibrates their sum. Dividing a behaviour's log-probabilities
    by its temperature is a re-weighting of its contexts, so the belief stays a weighted
    product.

    Parameters
    ----------
    train_logliks : mapping of str to ndarray of shape (n_train, n_classes)
        Each behaviour's out-of-fold weighted log-probabilities of the training items.
    train_codes : ndarray of int, shape (n_train,)

    Returns
    -------
    dict of str to float
    """
    return {b: fit_temperature(np.asarray(v, dtype=np.float64), train_codes) for b, v in train_logliks.items()}


def step_temperatures(
    train_logliks: Mapping[str, np.ndarray],
    train_codes: np.ndarray,
    log_prior: np.ndarray,
    *,
    seed: int,
    orders: int = 8,
) -> np.ndarray:
    """The temperature that calibrates the belief after each number of behaviours, fitted on training items.

    A belief that multiplies the reliability-weighted probabilities of several behaviours is
    not calibrated, and errs differently early and late: one behaviour's models may be too
    sure, and the product of nine too unsure when each spreads its mass over many classes.
    For each count ``n`` of behaviours done, the training items' out-of-fold beliefs after the
    first ``n`` behaviours of ``orders`` random orders per item are pooled, and ``T[n]`` is
    the temperature that minimises their negative log-likelihood
    (:func:`~sensorimotor.fusion.calibration.fit_temperature`). Only training items take part.

    Parameters
    ----------
    train_logliks : mapping of str to ndarray of shape (n_train, n_classes)
        Each behaviour's out-of-fold weighted log-probabilities of the same training items.
    train_codes : ndarray of int, shape (n_train,)
    log_prior : ndarray of shape (n_classes,)
    seed : int
        Seeds the random orders (``generator(seed, "calibration-orders")``).
    orders : int
        Random orders per item.

    Returns
    -------
    ndarray of shape (n_behaviors + 1,)
        ``T[0]`` is 1 (the prior is the training frequencies).
    """
    behaviors = list(train_logliks)
    n_items = train_codes.shape[0]
    stacked_ll = np.stack([np.asarray(train_logliks[b], dtype=np.float64) for b in behaviors])  # (B, n, K)
    rng = generator(seed, "calibration-orders")
    perms = np.stack([rng.permutation(len(behaviors)) for _ in range(orders * n_items)])  # (R n, B)
    items = np.tile(np.arange(n_items), orders)
    codes = train_codes[items]
    total = np.broadcast_to(np.asarray(log_prior, dtype=np.float64), (items.shape[0], log_prior.shape[0])).copy()
    out = [1.0]
    for n in range(len(behaviors)):
        total += stacked_ll[perms[:, n], items]
        out.append(fit_temperature(total, codes))
    return np.asarray(out)


@dataclass(frozen=True)
class BeliefCalibration:
    """How the belief is calibrated: a temperature per behaviour, then one per count of behaviours done.

    Attributes
    ----------
    behavior : dict of str to float
        Each behaviour's log-probabilities are divided by its temperature
        (:func:`behavior_temperatures`) before they enter the belief.
    steps : tuple of float
        The belief after n behaviours is divided by ``steps[n]`` (:func:`step_temperatures`).
    """

    behavior: Mapping[str, float]
    steps: tuple[float, ...]

    @classmethod
    def fit(
        cls, train_logliks: Mapping[str, np.ndarray], train_codes: np.ndarray, log_prior: np.ndarray, *, seed: int
    ) -> BeliefCalibration:
        """Both temperatures from the training items' out-of-fold outputs (no test item takes part)."""
        behavior = behavior_temperatures(train_logliks, train_codes)
        scaled = {b: np.asarray(v) / behavior[b] for b, v in train_logliks.items()}
        steps = step_temperatures(scaled, train_codes, log_prior, seed=seed)
        return cls(behavior, tuple(float(t) for t in steps))

    def scaled(self, logliks: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Each behaviour's log-probabilities divided by its temperature."""
        return {b: np.asarray(v) / float(self.behavior[b]) for b, v in logliks.items()}


def expected_gain(log_post: np.ndarray, model: BehaviorModel) -> float:
    """Expected information gain (bits) of performing the behaviour of ``model`` now.

    ``H(belief) - sum_y' P(y') H(belief | the models say y')``, the outcome modelled by the
    behaviour's confusion matrix: a behaviour whose models answer alike whatever the class
    (uninformative, or confidently wrong) is expected to gain nothing, however sharp its
    probabilities are.
    """
    post = np.exp(log_post)
    assert model.confusion is not None
    # H(belief) - E[H(belief | y')] is the mutual information of the class and the outcome,
    # H(P(y')) - sum_y P(y) H(C[y, :]), since C's rows sum to one: one product with C instead
    # of the posterior of every outcome (tasks.behavior_choice.entropy_after gives the same).
    return max(0.0, float(entropy(post @ model.confusion)) - float(post @ model.row_entropy))


def expected_accuracy_gain(log_post: np.ndarray, model: BehaviorModel) -> float:
    """Expected rise of the chance that the belief's top class is right, from performing ``model``'s behaviour now.

    ``sum_y' max_y P(y) C[y, y'] - max_y P(y)``: the chance of a right answer after the
    outcome ``y'`` (modelled by the behaviour's confusion matrix, as in
    :func:`expected_gain`), less the chance now. It is the value of the behaviour's outcome
    under a 0-1 loss, so it is zero when no outcome could change the answer.
    """
    post = np.exp(log_post)
    assert model.confusion is not None
    return max(0.0, float((post[:, None] * model.confusion).max(axis=0).sum()) - float(post.max()))


def accuracy_gain_per_cost(log_post: np.ndarray, untried: Sequence[str], models: Mapping[str, BehaviorModel]) -> float:
    """The best untried behaviour's expected accuracy gain per mean behaviour's cost (0 when none is left).

    ``max_b expected_accuracy_gain(b) * mean_cost / cost_b`` over ``untried``, with the mean
    over every behaviour of ``models``: a gain weighed against what it costs, in a unit that
    does not depend on the costs' unit (:attr:`StopRule.min_accuracy_gain`).
    """
    if not untried:
        return 0.0
    mean_cost = float(np.mean([m.cost for m in models.values()]))
    return max(expected_accuracy_gain(log_post, models[b]) * mean_cost / models[b].cost for b in untried)
