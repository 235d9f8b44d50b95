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
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sensorimotor.data.dataset import Dataset, InteractionRecord
from sensorimotor.data.importers._text import iter_csv_rows, parse_float
from sensorimotor.data.records import Quantity
from sensorimotor.errors import DataFormatError, InvalidOptionError, SensorimotorError
from sensorimotor.seeding import generator
from sensorimotor.tasks.online import confusion, entropy, entropy_after

__all__ = [
    "BUCKET_NAMES",
    "POLICIES",
    "BehaviorModel",
    "PolicyRuns",
    "Session",
    "StopRule",
    "accuracy_by_cost",
    "best_fixed_order",
    "evaluate_policies",
    "expected_gain",
    "log_posterior",
    "query_labels",
    "read_costs_csv",
    "recorded_costs",
    "run_session",
]

#: Policy names, in the order reports list them.
POLICIES = ("info-gain-per-cost", "greedy-entropy", "random", "best-fixed", "all")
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
    """

    confidence: float = 0.9
    min_gain_per_cost: float = 0.0
    budget: float = math.inf

    def stops(self, confidence: float, n_done: int, gain_per_cost: float, spent: float, cost: float) -> bool:
        """Whether to stop before performing a behaviour of ``cost`` with that expected gain."""
        if n_done > 0 and confidence >= self.confidence:
            return True
        if gain_per_cost < self.min_gain_per_cost:
            return True
        return spent + cost > self.budget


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


def _softmax(logits: np.ndarray) -> np.ndarray:
    z = logits - logits.max(axis=-1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=-1, keepdims=True)


def log_posterior(log_prior: np.ndarray, logliks: Sequence[np.ndarray]) -> np.ndarray:
    """The belief's log-probabilities (normalised) after the behaviours' ``logliks``."""
    total = np.asarray(log_prior, dtype=np.float64) + sum((np.asarray(v, dtype=np.float64) for v in logliks), 0.0)
    return np.log(np.clip(_softmax(total), 1e-300, None))


def expected_gain(log_post: np.ndarray, model: BehaviorModel) -> float:
    """Expected information gain (bits) of performing the behaviour of ``model`` now.

    ``H(belief) - sum_y' P(y') H(belief | the models say y')``, the outcome modelled by the
    behaviour's confusion matrix: a behaviour whose models answer alike whatever the class
    (uninformative, or confidently wrong) is expected to gain nothing, however sharp its
    probabilities are.
    """
    post = np.exp(log_post)
    assert model.confusion is not None
    return max(0.0, float(entropy(post)) - entropy_after(post, model.confusion))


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


def run_session(
    choose: Chooser,
    item_logliks: Mapping[str, np.ndarray],
    models: Mapping[str, BehaviorModel],
    log_prior: np.ndarray,
    rule: StopRule | None,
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
    """
    behaviors = [b for b in models if b in item_logliks]
    log_post = log_posterior(log_prior, [])
    order: list[str] = []
    costs, preds, conf, gains = [0.0], [int(np.argmax(log_post))], [float(np.exp(log_post.max()))], []
    stop: int | None = None
    while len(order) < len(behaviors):
        untried = [b for b in behaviors if b not in order]
        b = choose(log_post, untried)
        gpc = expected_gain(log_post, models[b]) / models[b].cost
        if stop is None and rule is not None and rule.stops(conf[-1], len(order), gpc, costs[-1], models[b].cost):
            stop = len(order)
        order.append(b)
        gains.append(gpc)
        log_post = log_posterior(log_post, [item_logliks[b]])
        costs.append(costs[-1] + models[b].cost)
        preds.append(int(np.argmax(log_post)))
        conf.append(float(np.exp(log_post.max())))
    return Session(
        tuple(order),
        np.asarray(costs),
        np.asarray(preds, dtype=np.int64),
        np.asarray(conf),
        np.asarray(gains),
        len(order) if stop is None else stop,
    )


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
    """

    cumulative_cost: np.ndarray
    correct: np.ndarray
    stop: np.ndarray
    first: np.ndarray

    @property
    def accuracy_at_stop(self) -> float:
        rows = np.arange(self.stop.shape[0])
        return float(self.correct[rows, self.stop].mean())

    @property
    def cost_at_stop(self) -> float:
        rows = np.arange(self.stop.shape[0])
        return float(self.cumulative_cost[rows, self.stop].mean())


def _collect(sessions: Sequence[Session], truth: Sequence[int]) -> PolicyRuns:
    return PolicyRuns(
        np.stack([s.cumulative_cost for s in sessions]),
        np.stack([s.predictions == t for s, t in zip(sessions, truth, strict=True)]),
        np.asarray([s.stop for s in sessions], dtype=np.int64),
        np.asarray([s.order[0] if s.order else "" for s in sessions], dtype=object),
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
    choosers: dict[str, Chooser] = {
        "info-gain-per-cost": _by_gain(models, per_cost=True),
        "greedy-entropy": _by_gain(models, per_cost=False),
        "best-fixed": _in_order(fixed_order),
        "all": _in_order(behaviors),
    }
    for p in policies:
        if p == "random":
            sessions, truths = [], []
            for i, item in enumerate(items):
                for r in range(random_repeats):
                    order = [behaviors[j] for j in generator(seed, "random", i, r).permutation(len(behaviors))]
                    sessions.append(run_session(_in_order(order), item, models, log_prior, rule))
                    truths.append(int(truth[i]))
            out[p] = _collect(sessions, truths)
            continue
        stop_rule = None if p == "all" else rule
        out[p] = _collect([run_session(choosers[p], item, models, log_prior, stop_rule) for item in items], truth)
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


def read_costs_csv(path: str | Path, behaviors: Sequence[str]) -> dict[str, float]:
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
