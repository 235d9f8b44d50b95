"""``active``: answer a query about an object with as little exploration as possible.

Beyond the papers. A query (the object, its category, a property bucketed into classes, or a
word label) is answered by performing behaviours one at a time on a held-out item (an object
and a trial number: its recorded trial of every behaviour) until a policy stops
(:mod:`sensorimotor.tasks.active`). Each fold trains, on the training items only, one
classifier per (behaviour, modality) context, its reliability and its out-of-fold outputs
(for the confusion matrices the policies expect information gains from); the fold's policy
unit then plays every policy on every test item: ``info-gain-per-cost``, ``greedy-entropy``,
``random``, ``best-fixed`` and ``all``.

Protocols, as ``recognition``: trial folds for the object query, object folds within each
class for the others (a property class plays the part of a category). Costs are each
behaviour's mean recorded duration in the fold's training items (``end - start``), or a
user's costs CSV; a dataset without durations (feature tables) counts one per behaviour.

Metrics: ``accuracy_at_stop`` and ``cost_to_decision`` per policy, ``accuracy_by_cost``
(``[cost, accuracy]`` over a grid of budgets, each session answering with what it did within
the budget), ``cost_at_accuracy`` (the smallest budget at which a policy reaches the
all-behaviours accuracy less 2 points) and which behaviour each policy chose first.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sensorimotor.data.dataset import ContextData, Dataset
from sensorimotor.data.splits import ObjectFoldSplitter, TrialFoldSplitter
from sensorimotor.errors import SensorimotorError
from sensorimotor.experiments.base import Experiment, Summary, Unit, UnitOutput, register
from sensorimotor.experiments.config import ExperimentConfig, option
from sensorimotor.experiments.options import integer, names, number, one_of, text
from sensorimotor.experiments.recognition import cached_context_features
from sensorimotor.experiments.requirements import Condition, KnownNames, Requirement, SelectedContexts
from sensorimotor.models.classifiers import CLASSIFIERS
from sensorimotor.seeding import derive_seed
from sensorimotor.tasks.active import (
    POLICIES,
    PROBABILITY_FLOOR,
    BehaviorModel,
    PolicyRuns,
    StopRule,
    accuracy_by_cost,
    best_fixed_order,
    evaluate_policies,
    query_labels,
    read_costs_csv,
    recorded_costs,
)
from sensorimotor.tasks.recognition import Splitter, run_context_fold

#: Points of the ``accuracy_by_cost`` grid (budgets 0 .. the cost of every behaviour).
GRID_POINTS = 21
#: Objects per answer (trials per object, for the object query) the folds need: one held
#: out and two for the folds inside the training part.
MIN_PER_CLASS = 3
#: ``cost_at_accuracy`` asks for the all-behaviours accuracy less this.
ACCURACY_MARGIN = 0.02


@dataclass(frozen=True)
class ActiveConfig(ExperimentConfig):
    """Options of :class:`ActiveExperiment`."""

    query: str = option(
        "object", "object | category | property:NAME (numeric: bucketed) | word:WORD", text()
    )
    buckets: int = option(3, "classes of a numeric property query (quantiles of the objects' values)", integer(2))
    classifier: str = option(
        "logreg", "per-context classifier (models.classifiers.CLASSIFIERS)", one_of(sorted(CLASSIFIERS))
    )
    C: float = option(1.0, "inverse regularisation of svm and logreg", number(0, closed="neither"))
    k: int = option(3, "neighbours of knn", integer(1))
    behaviors: list[str] | None = option(None, "behaviours to explore with (None: all)", names(none=True, empty=False))
    modalities: list[str] | None = option(None, "modalities to use (None: all)", names(none=True, empty=False))
    stream_bins: int = option(10, "temporal bins for contexts that hold streams", integer(1))
    costs: str = option("", "CSV of behavior,cost (empty: mean recorded durations, else 1 each)", text())
    confidence: float = option(0.9, "stop once the top class has this probability", number(0, 1, closed="right"))
    min_gain_per_cost: float = option(
        0.0, "stop when the next behaviour's expected gain (bits) per cost is below this", number(0)
    )
    budget: float = option(0.0, "stop before exceeding this cost (0: no budget)", number(0))
    random_repeats: int = option(10, "random orders per test item", integer(1), quick=3)
    n_folds: int = option(
        5, "object folds (at most the largest answer's objects) of queries but object (a fold per trial)", integer(2)
    )


def _relabelled(data: ContextData, labels: Mapping[str, str]) -> ContextData:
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


def _finite(data: ContextData) -> ContextData:
    """The context with each missing feature (NaN) set to its column's mean over the rows that have it."""
    if data.X is None or np.isfinite(data.X).all():
        return data
    X = np.where(np.isfinite(data.X), data.X, np.nan)
    with np.errstate(all="ignore"):
        fill = np.nan_to_num(np.nanmean(X, axis=0), nan=0.0)
    X = np.where(np.isnan(X), fill[None, :], X)
    return ContextData(data.behavior, data.modality, data.ids, data.objects, data.categories, data.trials, X=X)


@register
class ActiveExperiment(Experiment):
    """Cost-aware active exploration on recorded data; see the module docstring."""

    name = "active"
    summary = "answer a query with as little exploration as possible: info gain per cost against baselines"
    paper = "beyond the papers (the online recogniser of sinapov2011, with costs, queries and stopping)"
    Config = ActiveConfig

    # -- what it needs --------------------------------------------------------------------
    def requirements(self) -> tuple[Requirement, ...]:
        return (
            KnownNames("behaviors", "behavior"),
            KnownNames("modalities", "modality"),
            SelectedContexts(
                self._contexts, options="behaviors/modalities", fix="--set behaviors=null modalities=null"
            ),
            Condition("query", "a query with at least two answers among the objects", self._query_problem),
            Condition("behaviours", "at least two behaviours, tried on common trials", self._behavior_problem),
        )

    def _query_problem(self, dataset: Dataset, config: ActiveConfig) -> str | None:
        try:
            labels = query_labels(dataset, config.query, buckets=config.buckets)
        except SensorimotorError as exc:
            return f"query={config.query!r}: {exc}"
        classes = sorted(set(labels.values()))
        if len(classes) < 2:
            return f"query={config.query!r}: every object has the answer {classes}; ask another query (--set query=...)"
        # Three of each: one held out, and two for the folds inside the training part that
        # give the reliabilities and the out-of-fold outputs the policies expect gains from.
        if config.query != "object":
            per_class = {c: sum(v == c for v in labels.values()) for c in classes}
            fewest = min(per_class, key=per_class.__getitem__)
            if per_class[fewest] < MIN_PER_CLASS:
                return (
                    f"query={config.query!r}: the object folds and the folds inside them need {MIN_PER_CLASS} objects "
                    f"per answer, and {fewest!r} has {per_class[fewest]}; --set buckets=N with fewer classes, "
                    "or another query"
                )
            return None
        trials = {r.trial for r in dataset.records}
        if len(trials) < MIN_PER_CLASS:
            return (
                f"query='object': the trial folds and the folds inside them need {MIN_PER_CLASS} trials per object, "
                f"and the dataset has {len(trials)}; record more trials, or --set query=category"
            )
        return None

    def _behavior_problem(self, dataset: Dataset, config: ActiveConfig) -> str | None:
        behaviors = self._behaviors(dataset, config)
        if len(behaviors) >= 2:
            return None
        if len(dataset.behaviors) < 2:
            return (
                f"the dataset has one behaviour ({', '.join(dataset.behaviors)}): choosing what to do next needs "
                "two; record (or import) more behaviours"
            )
        return f"only {behaviors} selected: choosing what to do next needs two behaviours (--set behaviors=...)"

    # -- the work -------------------------------------------------------------------------
    def _contexts(self, dataset: Dataset, config: ActiveConfig) -> list[tuple[str, str]]:
        behaviors = set(config.behaviors or dataset.behaviors)
        modalities = set(config.modalities or dataset.modalities)
        return [(b, m) for b, m in dataset.contexts() if b in behaviors and m in modalities]

    def _behaviors(self, dataset: Dataset, config: ActiveConfig) -> list[str]:
        return list(dict.fromkeys(b for b, _ in self._contexts(dataset, config)))

    def _target(self, config: ActiveConfig) -> str:
        return "object" if config.query == "object" else "category"

    def _splitter(self, dataset: Dataset, config: ActiveConfig) -> Splitter:
        if config.query == "object":
            return TrialFoldSplitter()
        # A property class may hold dozens of objects: a fold per object would be as many folds.
        labels = list(query_labels(dataset, config.query, buckets=config.buckets).values())
        largest = max(labels.count(c) for c in set(labels))
        return ObjectFoldSplitter(n_splits=min(config.n_folds, largest))

    def _labelled(self, dataset: Dataset, config: ActiveConfig, context: tuple[str, str], kind: str) -> ContextData:
        labels = query_labels(dataset, config.query, buckets=config.buckets)
        if kind == "labels":
            return _relabelled(dataset.context(*context, kind="labels"), labels)
        return _finite(_relabelled(cached_context_features(dataset, *context, config.stream_bins), labels))

    def units(self, dataset: Dataset, config: ActiveConfig) -> list[Unit]:
        contexts = self._contexts(dataset, config)
        first = self._labelled(dataset, config, contexts[0], "labels")
        n_folds = len(list(self._splitter(dataset, config).split_context(first)))
        out: list[Unit] = []
        for k in range(n_folds):
            keys = []
            for b, m in contexts:
                keys.append(f"fold{k}-{b}-{m}")
                out.append(Unit(keys[-1], {"fold": k, "behavior": b, "modality": m}))
            out.append(Unit(f"policies-fold{k}", {"fold": k}, needs=tuple(keys)))
        return out

    def run_unit(
        self, dataset: Dataset, config: ActiveConfig, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        if "behavior" in unit.params:
            return self._context_unit(dataset, config, unit, seed)
        return self._policy_unit(dataset, config, unit, seed, inputs)

    def _classes(self, dataset: Dataset, config: ActiveConfig) -> np.ndarray:
        return np.array(sorted(set(query_labels(dataset, config.query, buckets=config.buckets).values())), dtype=object)

    def _context_unit(self, dataset: Dataset, config: ActiveConfig, unit: Unit, seed: int) -> UnitOutput:
        b, m, k = unit.params["behavior"], unit.params["modality"], int(unit.params["fold"])
        data = self._labelled(dataset, config, (b, m), "features")
        params = {"C": config.C} if config.classifier in ("svm", "logreg") else {"k": config.k}
        target = self._target(config)
        res = run_context_fold(
            data,
            target=target,
            fold=k,
            classes=self._classes(dataset, config),
            classifier=config.classifier,
            classifier_params=params,
            seed=seed,
            splitter=self._splitter(dataset, config),
        )
        return UnitOutput(
            values={"reliability": res.reliability, "behavior": b, "modality": m},
            arrays={
                "test_objects": data.objects[res.test_rows].astype(str),
                "test_trials": data.trials[res.test_rows],
                "test_proba": res.proba,
                "train_objects": data.objects[res.train_rows].astype(str),
                "train_trials": data.trials[res.train_rows],
                "train_proba": res.oof_proba,
            },
        )

    def _costs(self, dataset: Dataset, config: ActiveConfig, behaviors: Sequence[str], train: set[str]) -> tuple[
        dict[str, float], str
    ]:
        if config.costs:
            return read_costs_csv(config.costs, behaviors), "costs CSV"
        recorded = recorded_costs((r for r in dataset.records if r.object in train), behaviors)
        if recorded is None:
            return dict.fromkeys(behaviors, 1.0), "one per behaviour (no recorded durations)"
        return recorded, "mean recorded duration in the training items (s)"

    def _policy_unit(
        self, dataset: Dataset, config: ActiveConfig, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        classes = self._classes(dataset, config)
        labels = query_labels(dataset, config.query, buckets=config.buckets)
        code = {c: i for i, c in enumerate(classes)}
        behaviors = self._behaviors(dataset, config)
        test = _behavior_logliks(inputs.values(), "test", behaviors)
        train = _behavior_logliks(inputs.values(), "train", behaviors)
        test_items = _common_items(test)
        train_items = _common_items(train)
        if not test_items or not train_items:
            raise SensorimotorError(
                f"fold {unit.params['fold']}: no item (object, trial) has every behaviour in both its training and "
                "test parts; select behaviours recorded on the same trials (--set behaviors=...)"
            )
        truth = np.array([code[labels[o]] for o, _ in test_items], dtype=np.int64)
        train_codes = np.array([code[labels[o]] for o, _ in train_items], dtype=np.int64)
        costs, cost_source = self._costs(dataset, config, behaviors, {o for o, _ in train_items})
        models = {b: BehaviorModel(costs[b], _stack(train[b], train_items), train_codes) for b in behaviors}
        frequency = np.bincount(train_codes, minlength=len(classes)) + 1.0
        log_prior = np.log(frequency / frequency.sum())
        order = best_fixed_order({b: m.train_loglik for b, m in models.items()}, train_codes, log_prior, costs)
        rule = StopRule(config.confidence, config.min_gain_per_cost, config.budget or float("inf"))
        runs = evaluate_policies(
            {b: _stack(test[b], test_items) for b in behaviors},
            truth,
            models,
            log_prior,
            rule,
            fixed_order=order,
            seed=derive_seed(seed, "random-orders"),
            random_repeats=config.random_repeats,
        )
        arrays: dict[str, np.ndarray] = {}
        for p, r in runs.items():
            arrays |= {f"{p}/cost": r.cumulative_cost, f"{p}/correct": r.correct, f"{p}/stop": r.stop}
            arrays[f"{p}/first"] = r.first.astype(str)
        return UnitOutput(
            values={"costs": costs, "cost_source": cost_source, "best_fixed_order": list(order), "n_items": len(truth)},
            arrays=arrays,
        )

    def summarize(self, dataset: Dataset, config: ActiveConfig, outputs: Mapping[str, UnitOutput]) -> Summary:
        folds = [o for key, o in sorted(outputs.items()) if key.startswith("policies-")]
        runs = {p: _concatenated(folds, p) for p in POLICIES}
        total = max(float(r.cumulative_cost[:, -1].max()) for r in runs.values())
        budgets = np.linspace(0.0, total, GRID_POINTS)
        curves = {p: accuracy_by_cost(r.cumulative_cost, r.correct, budgets) for p, r in runs.items()}
        target = runs["all"].accuracy_at_stop - ACCURACY_MARGIN
        behaviors = self._behaviors(dataset, config)
        metrics = {
            "query": config.query,
            "classes": [str(c) for c in self._classes(dataset, config)],
            "chance": 1.0 / len(self._classes(dataset, config)),
            "n_folds": len(folds),
            "n_items": int(sum(int(o.values["n_items"]) for o in folds)),
            "behaviors": behaviors,
            "costs": _mean_costs(folds, behaviors),
            "cost_source": str(folds[0].values["cost_source"]),
            "stop_rule": {"confidence": config.confidence, "min_gain_per_cost": config.min_gain_per_cost,
                          "budget": config.budget or None},
            "accuracy_at_stop": {p: r.accuracy_at_stop for p, r in runs.items()},
            "cost_to_decision": {p: r.cost_at_stop for p, r in runs.items()},
            "behaviors_to_decision": {p: float(r.stop.mean()) for p, r in runs.items()},
            "accuracy_by_cost": {p: [[float(b), float(a)] for b, a in zip(budgets, c, strict=True)]
                                 for p, c in curves.items()},
            "cost_at_accuracy": _cost_at(budgets, curves, target),
            "first_behavior": {p: _shares(r.first) for p, r in runs.items()},
            "best_fixed_orders": [list(o.values["best_fixed_order"]) for o in folds],
        }  # fmt: skip
        return Summary(metrics=metrics)

    def deviations(self, config: ActiveConfig) -> list[str]:
        return [
            "No paper defines this experiment; its policies, costs and stopping rule follow the issue that asked "
            "for it, on the online recogniser's models (sinapov2011).",
            "best-fixed is built greedily (the behaviour that most raises training accuracy next), not by trying "
            "every order, which is factorial in the behaviours.",
        ]


def _behavior_logliks(
    outputs: Sequence[UnitOutput] | Any, part: str, behaviors: Sequence[str]
) -> dict[str, dict[tuple[str, int], np.ndarray]]:
    """Per behaviour, each item's weighted log-probabilities summed over the behaviour's modalities."""
    out: dict[str, dict[tuple[str, int], np.ndarray]] = {b: {} for b in behaviors}
    for o in outputs:
        b = str(o.values["behavior"])
        w = float(o.values["reliability"])
        w = w if np.isfinite(w) else 1.0
        proba = o.arrays[f"{part}_proba"]
        for obj, trial, p in zip(o.arrays[f"{part}_objects"], o.arrays[f"{part}_trials"], proba, strict=True):
            if not np.isfinite(p).all():
                continue  # an inner fold that could not be fitted: no out-of-fold output
            key = (str(obj), int(trial))
            ll = w * np.log(np.clip(p, PROBABILITY_FLOOR, 1.0))
            out[b][key] = out[b].get(key, 0.0) + ll
    return out


def _common_items(per_behavior: Mapping[str, Mapping[tuple[str, int], np.ndarray]]) -> list[tuple[str, int]]:
    """The items every behaviour saw, in a fixed (object, trial) order."""
    sets = [set(v) for v in per_behavior.values()]
    return sorted(set.intersection(*sets)) if sets else []


def _stack(values: Mapping[tuple[str, int], np.ndarray], items: Sequence[tuple[str, int]]) -> np.ndarray:
    return np.stack([values[i] for i in items])


def _concatenated(folds: Sequence[UnitOutput], policy: str) -> PolicyRuns:
    return PolicyRuns(
        np.concatenate([o.arrays[f"{policy}/cost"] for o in folds]),
        np.concatenate([o.arrays[f"{policy}/correct"] for o in folds]),
        np.concatenate([o.arrays[f"{policy}/stop"] for o in folds]),
        np.concatenate([o.arrays[f"{policy}/first"] for o in folds]).astype(object),
    )


def _mean_costs(folds: Sequence[UnitOutput], behaviors: Sequence[str]) -> dict[str, float]:
    return {b: float(np.mean([o.values["costs"][b] for o in folds])) for b in behaviors}


def _first_budget(budgets: np.ndarray, curve: np.ndarray, target: float) -> float | None:
    reached = np.flatnonzero(curve >= target - 1e-12)
    return float(budgets[reached[0]]) if reached.size else None


def _cost_at(budgets: np.ndarray, curves: Mapping[str, np.ndarray], target: float) -> dict[str, Any]:
    return {"accuracy": target} | {p: _first_budget(budgets, c, target) for p, c in curves.items()}


def _shares(first: np.ndarray) -> dict[str, float]:
    names_, counts = np.unique(first.astype(str), return_counts=True)
    return {str(n): float(c) / float(first.shape[0]) for n, c in zip(names_, counts, strict=True)}
