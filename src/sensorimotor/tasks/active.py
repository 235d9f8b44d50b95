"""Cost-aware active exploration: which behaviour to perform next, and when to stop.

A robot asked a question about the object in front of it (which object, which category, is it
heavy) performs behaviours one at a time. After each one its belief is updated, and a
*policy* picks the next behaviour or stops. This module holds the pieces, on models learnt
from training data only:

- **the belief** is the weighted product of every context's class probabilities seen so far
  (each context's log-probabilities times its reliability, the accuracy of out-of-fold
  predictions inside the training data; the recogniser's ``weighted-product`` rule), times
  the training classes' frequencies;
- **the expected information gain** of a behaviour is the entropy of the belief now minus
  its expected entropy after the behaviour, with the behaviour's outcome modelled by its
  confusion matrix: what its models said about the training items of each class (their
  out-of-fold outputs). A behaviour whose models are confidently wrong, or answer alike
  whatever the class, is expected to help little (the online recogniser's model);
- **a cost** per behaviour (by default its mean recorded duration, in seconds);
- **policies**: ``info-gain-per-cost`` (the largest expected gain per unit cost),
  ``greedy-entropy`` (the largest expected gain, costs ignored), ``random`` (a seeded random
  order), ``best-fixed`` (one order for every object, chosen greedily on the training items)
  and ``all`` (every behaviour);
- **a stopping rule**: stop once the belief's top class reaches a confidence, when the next
  behaviour's expected gain per cost falls below a threshold, or when it would exceed a
  budget.

:func:`run_session` plays one policy on one item; :func:`evaluate_policies` plays every
policy on every test item and gives what the metrics need: the cost and correctness after
each behaviour and where the rule stopped.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from sensorimotor.data.dataset import ContextData, Dataset, InteractionRecord
from sensorimotor.data.importers._text import iter_csv_rows, parse_float
from sensorimotor.data.records import Quantity
from sensorimotor.data.splits import ObjectFoldSplitter, TrialFoldSplitter
from sensorimotor.errors import DataFormatError, InvalidOptionError, SensorimotorError
from sensorimotor.fusion.calibration import fit_temperature
from sensorimotor.seeding import generator
from sensorimotor.tasks.online import confusion, entropy

__all__ = [
    "ACCURACY_GAIN_STOP",
    "BUCKET_NAMES",
    "POLICIES",
    "BehaviorModel",
    "BeliefCalibration",
    "Exploration",
    "PolicyRuns",
    "Session",
    "Step",
    "StopRule",
    "accuracy_by_cost",
    "accuracy_gain_per_cost",
    "accuracy_within_budgets",
    "behavior_costs",
    "behavior_logliks",
    "behavior_temperatures",
    "best_fixed_order",
    "calibrated",
    "common_items",
    "evaluate_policies",
    "expected_accuracy_gain",
    "expected_gain",
    "explore",
    "filled",
    "log_class_prior",
    "log_posterior",
    "policy_chooser",
    "query_labels",
    "query_splitter",
    "read_costs_csv",
    "recorded_costs",
    "relabelled",
    "run_session",
    "stacked",
    "step_temperatures",
    "weighted_loglik",
]

#: Policy names, in the order reports list them.
POLICIES = ("info-gain-per-cost", "greedy-entropy", "random", "best-fixed", "all")
#: The tools' default :attr:`StopRule.min_accuracy_gain`: stop when no behaviour left is
#: expected to add two points of accuracy per mean behaviour's cost.
ACCURACY_GAIN_STOP = 0.02
#: Floor of a probability before its logarithm (a model's zero is not certainty).
PROBABILITY_FLOOR = 1e-6


@dataclass(frozen=True)
class StopRule:
    """When a policy stops exploring.

    Attributes
    ----------
    confidence : float
        Stop once the belief's top class has at least this probability (after at least one
        behaviour); 1 or more never stops for confidence.
    min_gain_per_cost : float
        Stop when the next behaviour's expected information gain (bits) per unit cost is
        below this; 0 never stops for it.
    budget : float
        Stop when the next behaviour would take the spent cost past this; ``inf`` for none.
    min_accuracy_gain : float
        Stop (after at least one behaviour) when no untried behaviour is expected to raise the
        belief's chance of being right by this much per mean behaviour's cost
        (:func:`accuracy_gain_per_cost`: 0.01 is one point for a behaviour of average cost,
        half a point for one of half that); 0 never stops for it.
    """

    confidence: float = 0.9
    min_gain_per_cost: float = 0.0
    budget: float = math.inf
    min_accuracy_gain: float = 0.0

    def stops(
        self,
        confidence: float,
        n_done: int,
        gain_per_cost: float,
        spent: float,
        cost: float,
        accuracy_gain: float = math.inf,
    ) -> bool:
        """Whether to stop before performing a behaviour of ``cost`` with that expected gain."""
        return self.reason(confidence, n_done, gain_per_cost, spent, cost, accuracy_gain) is not None

    def reason(
        self,
        confidence: float,
        n_done: int,
        gain_per_cost: float,
        spent: float,
        cost: float,
        accuracy_gain: float = math.inf,
    ) -> str | None:
        """Why to stop before performing a behaviour of ``cost``, or None.

        ``confidence``, ``gain``, ``accuracy-gain`` or ``budget``; ``accuracy_gain`` is the best
        untried behaviour's :func:`accuracy_gain_per_cost` (``inf``: not computed).
        """
        if n_done > 0 and confidence >= self.confidence:
            return "confidence"
        if gain_per_cost < self.min_gain_per_cost:
            return "gain"
        if n_done > 0 and accuracy_gain < self.min_accuracy_gain:
            return "accuracy-gain"
        return "budget" if spent + cost > self.budget else None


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
        (:func:`sensorimotor.tasks.online.confusion`). Set from the two above when not given.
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
    # of the posterior of every outcome (tasks.online.entropy_after gives the same).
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


def _accuracy_gain(log_post: np.ndarray, untried: Sequence[str], models: Mapping[str, BehaviorModel],
                   rule: StopRule | None) -> float:  # fmt: skip
    """:func:`accuracy_gain_per_cost` where ``rule`` reads it, else ``inf`` (not computed)."""
    if rule is None or rule.min_accuracy_gain <= 0:
        return math.inf
    return accuracy_gain_per_cost(log_post, untried, models)


@dataclass(frozen=True)
class Session:
    """One policy's exploration of one item.

    Attributes
    ----------
    order : tuple of str
        Every behaviour, in the order the policy would perform them if it never stopped.
    cumulative_cost : ndarray of shape (n_behaviors + 1,)
        The cost spent after 0, 1, ... behaviours.
    predictions : ndarray of int, shape (n_behaviors + 1,)
        The belief's top class after 0, 1, ... behaviours.
    confidence : ndarray of shape (n_behaviors + 1,)
        Its probability.
    gain_per_cost : ndarray of shape (n_behaviors,)
        Each chosen behaviour's expected gain per unit cost when it was chosen.
    stop : int
        How many behaviours the stopping rule let it perform.
    """

    order: tuple[str, ...]
    cumulative_cost: np.ndarray
    predictions: np.ndarray
    confidence: np.ndarray
    gain_per_cost: np.ndarray
    stop: int


#: ``choose(log_post, untried) -> behaviour``
Chooser = Callable[[np.ndarray, Sequence[str]], str]


def _by_gain(models: Mapping[str, BehaviorModel], *, per_cost: bool) -> Chooser:
    def choose(log_post: np.ndarray, untried: Sequence[str]) -> str:
        def value(b: str) -> float:
            g = expected_gain(log_post, models[b])
            return g / models[b].cost if per_cost else g

        values = [value(b) for b in untried]
        return untried[int(np.argmax(values))]  # ties: the first in the dataset's order

    return choose


def _in_order(order: Sequence[str]) -> Chooser:
    def choose(log_post: np.ndarray, untried: Sequence[str]) -> str:
        return next(b for b in order if b in untried)

    return choose


def _fitting(untried: list[str], models: Mapping[str, BehaviorModel], spent: float, rule: StopRule | None) -> list[str]:
    """The untried behaviours a policy may choose from: within a budget, those that still fit in it."""
    if rule is None or not math.isfinite(rule.budget):
        return untried
    return [b for b in untried if spent + models[b].cost <= rule.budget * (1 + 1e-12) + 1e-12]


def _random_order(behaviors: Sequence[str], seed: int, item: int, repeat: int) -> list[str]:
    """Item ``item``'s random order number ``repeat``: ``generator(seed, "random", item, repeat)``."""
    return [behaviors[j] for j in generator(seed, "random", item, repeat).permutation(len(behaviors))]


def run_session(
    choose: Chooser,
    item_logliks: Mapping[str, np.ndarray],
    models: Mapping[str, BehaviorModel],
    log_prior: np.ndarray,
    rule: StopRule | None,
    temperatures: Sequence[float] | np.ndarray | None = None,
) -> Session:
    """Play one policy on one item until every behaviour is done, noting where ``rule`` stops.

    Parameters
    ----------
    choose : callable
        ``(log_belief, untried behaviours) -> behaviour``.
    item_logliks : mapping of str to ndarray of shape (n_classes,)
        The item's weighted log-probabilities from each behaviour (what performing it shows).
    models : mapping of str to BehaviorModel
        The same behaviours' costs and training outputs.
    log_prior : ndarray of shape (n_classes,)
    rule : StopRule or None
        None: the policy performs every behaviour (``all``).
    temperatures : sequence of float, optional
        The belief's calibration after 0, 1, ... behaviours (:func:`step_temperatures`): the
        policy, the rule and the recorded confidence read the calibrated belief.
    """
    behaviors = [b for b in models if b in item_logliks]
    log_post = log_posterior(log_prior, [])
    belief = calibrated(log_post, temperatures, 0)
    order: list[str] = []
    costs, preds, conf, gains = [0.0], [int(np.argmax(log_post))], [float(np.exp(belief.max()))], []
    stop: int | None = None
    while len(order) < len(behaviors):
        untried = [b for b in behaviors if b not in order]
        if stop is None:
            fits = _fitting(untried, models, costs[-1], rule)
            if not fits:
                stop = len(order)
            untried = fits or untried
        b = choose(belief, untried)
        gpc = expected_gain(belief, models[b]) / models[b].cost
        if stop is None and rule is not None:
            worth = _accuracy_gain(belief, untried, models, rule) if order else math.inf
            if rule.stops(conf[-1], len(order), gpc, costs[-1], models[b].cost, worth):
                stop = len(order)
        order.append(b)
        gains.append(gpc)
        log_post = log_posterior(log_post, [item_logliks[b]])
        belief = calibrated(log_post, temperatures, len(order))
        costs.append(costs[-1] + models[b].cost)
        preds.append(int(np.argmax(log_post)))
        conf.append(float(np.exp(belief.max())))
    return Session(
        tuple(order),
        np.asarray(costs),
        np.asarray(preds, dtype=np.int64),
        np.asarray(conf),
        np.asarray(gains),
        len(order) if stop is None else stop,
    )


@dataclass(frozen=True)
class Step:
    """One behaviour performed in a live exploration (:func:`explore`).

    Attributes
    ----------
    behavior : str
    cost : float
        Its cost (the model's: the mean recorded duration in the training data).
    spent : float
        The cost spent after it.
    gain_per_cost : float
        Its expected information gain (bits) per unit cost when it was chosen.
    posterior : ndarray of shape (n_classes,)
        The belief after it.
    """

    behavior: str
    cost: float
    spent: float
    gain_per_cost: float
    posterior: np.ndarray


@dataclass(frozen=True)
class Exploration:
    """A live exploration: the steps, the answer and why it stopped.

    Attributes
    ----------
    steps : tuple of Step
    prior : ndarray of shape (n_classes,)
    answer : int
        The belief's top class at the end.
    stopped : str
        ``confidence``, ``gain``, ``accuracy-gain``, ``budget`` (:meth:`StopRule.reason`) or ``exhausted``
        (every behaviour done).
    """

    steps: tuple[Step, ...]
    prior: np.ndarray
    answer: int
    stopped: str


def explore(
    choose: Chooser,
    observe: Callable[[str], np.ndarray],
    models: Mapping[str, BehaviorModel],
    log_prior: np.ndarray,
    rule: StopRule | None,
    *,
    on_step: Callable[[Step], None] | None = None,
    temperatures: Sequence[float] | np.ndarray | None = None,
) -> Exploration:
    """Explore live: ask ``choose`` for a behaviour, ``observe`` it, update, until ``rule`` stops.

    Unlike :func:`run_session`, a behaviour is performed only when the policy asks for it,
    and nothing is performed after the stop.

    Parameters
    ----------
    choose : callable
        ``(log_belief, untried behaviours) -> behaviour``.
    observe : callable
        ``behaviour -> ndarray of shape (n_classes,)``: performs it and returns its weighted
        log-probabilities.
    models : mapping of str to BehaviorModel
    log_prior : ndarray of shape (n_classes,)
    rule : StopRule or None
        None: every behaviour.
    on_step : callable, optional
        Called with each step as soon as it is done (progress, a log).
    temperatures : sequence of float, optional
        The belief's calibration after 0, 1, ... behaviours (:func:`step_temperatures`); the
        policy, the rule and each step's posterior are the calibrated belief.
    """
    log_post = log_posterior(log_prior, [])
    belief = calibrated(log_post, temperatures, 0)
    prior = np.exp(belief)
    steps: list[Step] = []
    stopped = "exhausted"
    spent = 0.0
    while len(steps) < len(models):
        untried = _fitting([b for b in models if b not in {s.behavior for s in steps}], models, spent, rule)
        if not untried:
            stopped = "budget"
            break
        b = choose(belief, untried)
        cost = models[b].cost
        gpc = expected_gain(belief, models[b]) / cost
        worth = _accuracy_gain(belief, untried, models, rule) if steps else math.inf
        why = None if rule is None else rule.reason(float(np.exp(belief.max())), len(steps), gpc, spent, cost, worth)
        if why is not None:
            stopped = why
            break
        log_post = log_posterior(log_post, [observe(b)])
        spent += cost
        belief = calibrated(log_post, temperatures, len(steps) + 1)
        steps.append(Step(b, cost, spent, gpc, np.exp(belief)))
        if on_step is not None:
            on_step(steps[-1])
    return Exploration(tuple(steps), prior, int(np.argmax(log_post)), stopped)


def policy_chooser(
    policy: str, models: Mapping[str, BehaviorModel], *, fixed_order: Sequence[str], seed: int
) -> Chooser:
    """The chooser of one of :data:`POLICIES` (``random``: one order drawn from ``seed``)."""
    behaviors = list(models)
    if policy == "info-gain-per-cost":
        return _by_gain(models, per_cost=True)
    if policy == "greedy-entropy":
        return _by_gain(models, per_cost=False)
    if policy == "best-fixed":
        return _in_order(fixed_order)
    if policy == "all":
        return _in_order(behaviors)
    if policy == "random":
        return _in_order([behaviors[j] for j in generator(seed, "random").permutation(len(behaviors))])
    raise InvalidOptionError("policy", policy, POLICIES)


def best_fixed_order(
    train_logliks: Mapping[str, np.ndarray], train_codes: np.ndarray, log_prior: np.ndarray, costs: Mapping[str, float]
) -> tuple[str, ...]:
    """One order for every object: greedily, the behaviour that most raises training accuracy.

    Parameters
    ----------
    train_logliks : mapping of str to ndarray of shape (n_train, n_classes)
        Each behaviour's out-of-fold weighted log-probabilities of the same training items.
    train_codes : ndarray of int, shape (n_train,)
    log_prior : ndarray of shape (n_classes,)
    costs : mapping of str to float
        Ties in accuracy go to the cheaper behaviour, then to the dataset's order.

    Returns
    -------
    tuple of str
        Every behaviour of ``train_logliks``.
    """
    behaviors = list(train_logliks)
    total = np.broadcast_to(np.asarray(log_prior, dtype=np.float64), (train_codes.shape[0], log_prior.shape[0])).copy()
    order: list[str] = []
    while len(order) < len(behaviors):
        untried = [b for b in behaviors if b not in order]
        scores = [float(np.mean(np.argmax(total + train_logliks[b], axis=1) == train_codes)) for b in untried]
        best = max(range(len(untried)), key=lambda i: (scores[i], -costs[untried[i]], -i))
        order.append(untried[best])
        total += train_logliks[untried[best]]
    return tuple(order)


@dataclass(frozen=True)
class PolicyRuns:
    """Every session of one policy over the test items (``random``: each item several times).

    Attributes
    ----------
    cumulative_cost : ndarray of shape (n_sessions, n_behaviors + 1)
    correct : ndarray of bool, shape (n_sessions, n_behaviors + 1)
        Whether the top class after 0, 1, ... behaviours is the truth.
    stop : ndarray of int, shape (n_sessions,)
    first : ndarray of str, shape (n_sessions,)
        The behaviour performed first.
    confidence : ndarray of shape (n_sessions, n_behaviors + 1), optional
        The (calibrated) probability of the top class after 0, 1, ... behaviours.
    """

    cumulative_cost: np.ndarray
    correct: np.ndarray
    stop: np.ndarray
    first: np.ndarray
    confidence: np.ndarray | None = None

    @property
    def confidence_at_stop(self) -> np.ndarray:
        """Each session's confidence in its answer at the stop, shape (n_sessions,)."""
        if self.confidence is None:
            raise SensorimotorError("these policy runs recorded no confidence")
        return self.confidence[np.arange(self.stop.shape[0]), self.stop]

    @property
    def correct_at_stop(self) -> np.ndarray:
        """Whether each session's answer at the stop is right, shape (n_sessions,)."""
        return self.correct[np.arange(self.stop.shape[0]), self.stop]

    @property
    def accuracy_at_stop(self) -> float:
        rows = np.arange(self.stop.shape[0])
        return float(self.correct[rows, self.stop].mean())

    @property
    def cost_at_stop(self) -> float:
        rows = np.arange(self.stop.shape[0])
        return float(self.cumulative_cost[rows, self.stop].mean())


def _collect(sessions: Sequence[Session], truth: Sequence[int] | np.ndarray) -> PolicyRuns:
    return PolicyRuns(
        np.stack([s.cumulative_cost for s in sessions]),
        np.stack([s.predictions == t for s, t in zip(sessions, truth, strict=True)]),
        np.asarray([s.stop for s in sessions], dtype=np.int64),
        np.asarray([s.order[0] if s.order else "" for s in sessions], dtype=object),
        np.stack([s.confidence for s in sessions]),
    )


def evaluate_policies(
    test_logliks: Mapping[str, np.ndarray],
    truth: np.ndarray,
    models: Mapping[str, BehaviorModel],
    log_prior: np.ndarray,
    rule: StopRule,
    *,
    fixed_order: Sequence[str],
    seed: int,
    random_repeats: int = 10,
    policies: Sequence[str] = POLICIES,
    all_rule: StopRule | None = None,
    temperatures: Sequence[float] | np.ndarray | None = None,
) -> dict[str, PolicyRuns]:
    """Every policy on every test item.

    Parameters
    ----------
    test_logliks : mapping of str to ndarray of shape (n_items, n_classes)
        Each behaviour's weighted log-probabilities for the test items (every behaviour of
        ``models``; the same items in the same order).
    truth : ndarray of int, shape (n_items,)
    models : mapping of str to BehaviorModel
    log_prior : ndarray of shape (n_classes,)
    rule : StopRule
        Applied to every policy but ``all``.
    fixed_order : sequence of str
        The ``best-fixed`` order (:func:`best_fixed_order`, on training items).
    seed : int
        Seeds the ``random`` orders: item i's repeat r is ``generator(seed, "random", i, r)``.
    random_repeats : int
        Random orders per item.
    policies : sequence of str
        Which of :data:`POLICIES` to run.
    all_rule : StopRule or None
        The rule of ``all`` (None: it performs every behaviour).
    temperatures : sequence of float, optional
        The belief's calibration by behaviours done (:func:`step_temperatures`).
    """
    unknown = [p for p in policies if p not in POLICIES]
    if unknown:
        raise InvalidOptionError("policies", unknown[0], POLICIES)
    if set(test_logliks) != set(models):
        raise SensorimotorError("the test items' behaviours and the models' behaviours differ")
    behaviors = list(models)
    n_items = truth.shape[0]
    items = [{b: test_logliks[b][i] for b in behaviors} for i in range(n_items)]
    out: dict[str, PolicyRuns] = {}
    for p in policies:
        if p == "random":
            sessions, truths = [], []
            for i, item in enumerate(items):
                for r in range(random_repeats):
                    order = _random_order(behaviors, seed, i, r)
                    sessions.append(run_session(_in_order(order), item, models, log_prior, rule, temperatures))
                    truths.append(int(truth[i]))
            out[p] = _collect(sessions, truths)
            continue
        stop_rule = all_rule if p == "all" else rule
        choose = policy_chooser(p, models, fixed_order=fixed_order, seed=seed)
        out[p] = _collect([run_session(choose, item, models, log_prior, stop_rule, temperatures) for item in items],
                          truth)  # fmt: skip
    return out


def accuracy_within_budgets(
    test_logliks: Mapping[str, np.ndarray],
    truth: np.ndarray,
    models: Mapping[str, BehaviorModel],
    log_prior: np.ndarray,
    rule: StopRule,
    budgets: np.ndarray,
    *,
    fixed_order: Sequence[str],
    seed: int,
    random_repeats: int = 10,
    temperatures: Sequence[float] | np.ndarray | None = None,
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each policy told its budget: whether its answer is right when it stops, and what it spent.

    Unlike :func:`accuracy_by_cost`, which reads one unbudgeted run at every budget, each
    budget here is a run of its own (:func:`explore`, which performs nothing after the stop):
    the policy chooses only among the behaviours that still fit, and stops when none does (or
    by ``rule``'s confidence and gain). ``all`` performs the behaviours in the dataset's order
    while they fit. The random orders are :func:`evaluate_policies`' (same seed, same orders).

    Returns
    -------
    dict of str to (ndarray of bool, ndarray), each of shape (n_budgets, n_sessions)
        Per policy, whether each session's answer at its stop is right, and the cost it spent.
    """
    behaviors = list(models)
    n_items = truth.shape[0]
    items = [{b: test_logliks[b][i] for b in behaviors} for i in range(n_items)]
    plays: dict[str, list[tuple[Chooser, int]]] = {
        p: [(policy_chooser(p, models, fixed_order=fixed_order, seed=seed), i) for i in range(n_items)]
        for p in POLICIES
        if p != "random"
    }
    plays["random"] = [(_in_order(_random_order(behaviors, seed, i, r)), i) for i in range(n_items)
                       for r in range(random_repeats)]  # fmt: skip
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for p in POLICIES:
        correct = np.zeros((budgets.shape[0], len(plays[p])), dtype=bool)
        spent = np.zeros((budgets.shape[0], len(plays[p])))
        unstopped = replace(rule, confidence=math.inf, min_gain_per_cost=0.0, min_accuracy_gain=0.0)
        for j, budget in enumerate(budgets):
            told = unstopped if p == "all" else rule
            told = replace(told, budget=float(budget))
            for s, (choose, i) in enumerate(plays[p]):
                e = explore(choose, items[i].__getitem__, models, log_prior, told, temperatures=temperatures)
                correct[j, s] = e.answer == truth[i]
                spent[j, s] = e.steps[-1].spent if e.steps else 0.0
        out[p] = (correct, spent)
    return out


def accuracy_by_cost(cumulative_cost: np.ndarray, correct: np.ndarray, budgets: np.ndarray) -> np.ndarray:
    """Accuracy at each budget: each session's answer after the behaviours that fit in it.

    Parameters
    ----------
    cumulative_cost : ndarray of shape (n_sessions, n_steps)
        Non-decreasing along each row, starting at 0.
    correct : ndarray of bool, shape (n_sessions, n_steps)
    budgets : ndarray of shape (n_budgets,)

    Returns
    -------
    ndarray of shape (n_budgets,)
    """
    out = np.empty(budgets.shape[0])
    rows = np.arange(cumulative_cost.shape[0])
    for j, budget in enumerate(budgets):
        # The last step whose cumulative cost fits (a tiny tolerance for summed floats).
        k = (cumulative_cost <= budget * (1 + 1e-12) + 1e-12).sum(axis=1) - 1
        out[j] = correct[rows, np.maximum(k, 0)].mean()
    return out


# -- training data for the policies -------------------------------------------------------
def relabelled(data: ContextData, labels: Mapping[str, str]) -> ContextData:
    """The context with the query's class in place of each row's category (rows without one dropped)."""
    keep = np.array([o in labels for o in data.objects], dtype=bool)
    rows = np.flatnonzero(keep)
    return ContextData(
        data.behavior,
        data.modality,
        data.ids[rows],
        data.objects[rows],
        np.array([labels[o] for o in data.objects[rows]], dtype=object),
        data.trials[rows],
        X=None if data.X is None else data.X[rows],
    )


def filled(data: ContextData) -> ContextData:
    """The context with each missing feature (NaN) set to its column's mean over the rows that have it."""
    if data.X is None or np.isfinite(data.X).all():
        return data
    X = np.where(np.isfinite(data.X), data.X, np.nan)
    with np.errstate(all="ignore"):
        fill = np.nan_to_num(np.nanmean(X, axis=0), nan=0.0)
    X = np.where(np.isnan(X), fill[None, :], X)
    return ContextData(data.behavior, data.modality, data.ids, data.objects, data.categories, data.trials, X=X)


def weighted_loglik(proba: np.ndarray, reliability: float) -> np.ndarray:
    """A context's contribution to the belief: its log-probabilities (floored) times its reliability (NaN: 1)."""
    w = float(reliability) if np.isfinite(reliability) else 1.0
    return w * np.log(np.clip(proba, PROBABILITY_FLOOR, 1.0))


#: One context's outputs: (behaviour, reliability, objects, trials, probabilities of shape (n, n_classes)).
ContextOutputs = tuple[str, float, Sequence[str] | np.ndarray, Sequence[int] | np.ndarray, np.ndarray]


def behavior_logliks(
    parts: Iterable[ContextOutputs], behaviors: Sequence[str]
) -> dict[str, dict[tuple[str, int], np.ndarray]]:
    """Per behaviour, each item's weighted log-probabilities summed over the behaviour's modalities.

    Rows whose probabilities are not finite (an inner fold that could not be fitted) are skipped.
    """
    out: dict[str, dict[tuple[str, int], np.ndarray]] = {b: {} for b in behaviors}
    for b, reliability, objects, trials, proba in parts:
        for obj, trial, p in zip(objects, trials, proba, strict=True):
            if not np.isfinite(p).all():
                continue
            key = (str(obj), int(trial))
            out[b][key] = out[b].get(key, 0.0) + weighted_loglik(p, reliability)
    return out


def common_items(per_behavior: Mapping[str, Mapping[tuple[str, int], np.ndarray]]) -> list[tuple[str, int]]:
    """The items every behaviour saw, in a fixed (object, trial) order."""
    sets = [set(v) for v in per_behavior.values()]
    return sorted(set.intersection(*sets)) if sets else []


def stacked(values: Mapping[tuple[str, int], np.ndarray], items: Sequence[tuple[str, int]]) -> np.ndarray:
    """``values`` of ``items``, shape (n_items, n_classes)."""
    return np.stack([values[i] for i in items])


def log_class_prior(codes: np.ndarray, n_classes: int) -> np.ndarray:
    """Log of the training classes' frequencies, each count plus one."""
    frequency = np.bincount(codes, minlength=n_classes) + 1.0
    return np.log(frequency / frequency.sum())


# -- queries and costs ---------------------------------------------------------------------
#: Names of the classes of a numeric property bucketed into 2, 3, 4 or 5 (else ``q1``, ...).
BUCKET_NAMES = {
    2: ("low", "high"),
    3: ("low", "medium", "high"),
    4: ("low", "medium-low", "medium-high", "high"),
    5: ("lowest", "low", "medium", "high", "highest"),
}


def _bucketed(values: Mapping[str, float], n: int, name: str) -> dict[str, str]:
    """Each object's quantile bucket of ``values`` (ties share a bucket; edges from all objects)."""
    names = BUCKET_NAMES.get(n) or tuple(f"q{i + 1}" for i in range(n))
    v = np.array(list(values.values()), dtype=np.float64)
    edges = np.quantile(v, np.linspace(0, 1, n + 1)[1:-1])
    codes = np.searchsorted(edges, v, side="right")
    return {o: f"{name}:{names[int(c)]}" for o, c in zip(values, codes, strict=True)}


def query_labels(dataset: Dataset, query: str, *, buckets: int = 3) -> dict[str, str]:
    """The answer to ``query`` for every object of the dataset.

    Parameters
    ----------
    dataset : Dataset
    query : str
        ``"object"``, ``"category"``, ``"property:NAME"`` (a string property's value, or a
        numeric property bucketed by quantiles into ``buckets`` classes: ``weight:low`` ...)
        or ``"word:WORD"`` (whether the object's word labels hold WORD: ``yes`` / ``no``).
    buckets : int
        Classes of a numeric property.

    Returns
    -------
    dict of str to str
        Object name -> class; objects without the property are left out.
    """
    objects = dataset.objects
    if query == "object":
        return {o: o for o in objects}
    if query == "category":
        return {o: info.category for o, info in objects.items()}
    kind, _, name = query.partition(":")
    if kind == "word" and name:
        return {
            o: "yes" if any(isinstance(v, tuple) and name in v for v in info.properties.values()) else "no"
            for o, info in objects.items()
        }
    if kind != "property" or not name:
        raise InvalidOptionError("query", query, ("object", "category", "property:NAME", "word:WORD"))
    values = {o: info.properties[name] for o, info in objects.items() if name in info.properties}
    if not values:
        known = sorted({p for info in objects.values() for p in info.properties})
        raise SensorimotorError(f"no object has the property {name!r} (the objects' properties: {known or 'none'})")
    if all(isinstance(v, Quantity) for v in values.values()):
        return _bucketed({o: v.value for o, v in values.items()}, buckets, name)  # type: ignore[union-attr]
    return {o: " ".join(v) if isinstance(v, tuple) else str(v) for o, v in values.items()}


def query_splitter(
    labels: Mapping[str, str], query: str, *, n_folds: int = 5
) -> TrialFoldSplitter | ObjectFoldSplitter:
    """The folds of a query: a fold per trial for the object, else object folds within each answer.

    A property's answer may hold dozens of objects: a fold per object would be as many folds,
    so at most ``n_folds``.
    """
    if query == "object":
        return TrialFoldSplitter()
    answers = list(labels.values())
    largest = max(answers.count(c) for c in set(answers))
    return ObjectFoldSplitter(n_splits=min(n_folds, largest))


def recorded_costs(records: Iterable[InteractionRecord], behaviors: Sequence[str]) -> dict[str, float] | None:
    """Each behaviour's mean recorded duration (``end - start``, s); None if any is unrecorded."""
    total = dict.fromkeys(behaviors, 0.0)
    count = dict.fromkeys(behaviors, 0)
    for r in records:
        if r.behavior not in total:
            continue
        if r.start is None or r.end is None or not r.end > r.start:
            return None
        total[r.behavior] += r.end - r.start
        count[r.behavior] += 1
    if any(count[b] == 0 for b in behaviors):
        return None
    return {b: total[b] / count[b] for b in behaviors}


def behavior_costs(
    records: Iterable[InteractionRecord], behaviors: Sequence[str], csv: str | os.PathLike[str] | None = None
) -> tuple[dict[str, float], str]:
    """Each behaviour's cost and where it comes from: ``csv``, else the records' mean durations, else 1 each."""
    if csv:
        return read_costs_csv(csv, behaviors), "costs CSV"
    recorded = recorded_costs(records, behaviors)
    if recorded is None:
        return dict.fromkeys(behaviors, 1.0), "one per behaviour (no recorded durations)"
    return recorded, "mean recorded duration in the training items (s)"


def read_costs_csv(path: str | os.PathLike[str], behaviors: Sequence[str]) -> dict[str, float]:
    """A costs CSV: header ``behavior,cost``, a positive cost for every behaviour used."""
    f = Path(path)
    rows = iter_csv_rows(f)
    first = next(rows, None)
    if first is None or [c.strip() for c in first[1]][:2] != ["behavior", "cost"]:
        raise DataFormatError(f, "line 1", "expected the header behavior,cost")
    costs: dict[str, float] = {}
    for line, cells in rows:
        if len(cells) < 2:
            raise DataFormatError(f, f"line {line}", "expected a behaviour and its cost")
        b = cells[0].strip()
        cost = parse_float(cells[1], f, line, "cost")
        if not (math.isfinite(cost) and cost > 0):
            raise DataFormatError(f, f"line {line}, column 'cost'", f"expected a positive number, got {cells[1]!r}")
        costs[b] = cost
    missing = [b for b in behaviors if b not in costs]
    if missing:
        raise DataFormatError(f, None, f"expected a cost for every behaviour used; missing {missing}")
    return {b: costs[b] for b in behaviors}
