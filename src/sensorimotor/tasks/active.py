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

The belief and the expected gains are in ``_active_belief``, what a dataset feeds the policies
(training outputs, a query's classes, costs) in ``_active_inputs``; every name is imported from here.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.seeding import generator
from sensorimotor.tasks._active_belief import (
    BehaviorModel,
    BeliefCalibration,
    accuracy_gain_per_cost,
    behavior_temperatures,
    calibrated,
    expected_accuracy_gain,
    expected_gain,
    log_posterior,
    step_temperatures,
)
from sensorimotor.tasks._active_inputs import (
    BUCKET_NAMES,
    behavior_costs,
    behavior_logliks,
    common_items,
    filled,
    log_class_prior,
    query_labels,
    query_splitter,
    read_costs_csv,
    recorded_costs,
    relabelled,
    stacked,
    weighted_loglik,
)
from sensorimotor.tasks._active_inputs import PROBABILITY_FLOOR as PROBABILITY_FLOOR
from sensorimotor.tasks._active_inputs import ContextOutputs as ContextOutputs
from sensorimotor.tasks._active_inputs import cost_unit as cost_unit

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
    "cost_unit",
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

