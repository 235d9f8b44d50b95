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
class for the others (a property class plays the part of a category).

Closed loop (``--scene PRESET``, on a dataset that preset simulated): the recorded trials
train, and the preset's robot performs new trials live (``live-<behaviour>`` units: every
object, ``live_trials`` trials numbered after the recorded ones, so seeds never used in
training); their features are computed as the recorded ones' and they are the test items,
in one fold for the object query and in the same object folds for the others. Costs are each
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
from sensorimotor.errors import SensorimotorError
from sensorimotor.experiments.base import Experiment, Summary, Unit, UnitOutput, register
from sensorimotor.experiments.config import ExperimentConfig, option
from sensorimotor.experiments.metrics.active import ActiveMetrics
from sensorimotor.experiments.options import integer, names, number, one_of, text
from sensorimotor.experiments.recognition import (
    MINIROCKET_DEVIATION,
    c_option,
    cached_context_features,
    check_stream_features,
    k_option,
    selected_params,
)
from sensorimotor.experiments.requirements import Condition, KnownNames, Requirement, SelectedContexts
from sensorimotor.fusion.calibration import expected_calibration_error, reliability_record
from sensorimotor.models.classifiers import CLASSIFIERS
from sensorimotor.seeding import derive_seed
from sensorimotor.tasks.active import (
    ACCURACY_GAIN_STOP,
    POLICIES,
    BehaviorModel,
    BeliefCalibration,
    PolicyRuns,
    StopRule,
    accuracy_by_cost,
    accuracy_within_budgets,
    behavior_costs,
    behavior_logliks,
    best_fixed_order,
    common_items,
    evaluate_policies,
    filled,
    log_class_prior,
    query_labels,
    query_splitter,
    relabelled,
    stacked,
)
from sensorimotor.tasks.context_models import (
    STREAM_FEATURES,
    LiveSplitter,
    Splitter,
    fold_features,
    fold_rows,
    run_context_fold,
    stream_row,
)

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
    C: float | str = c_option()
    k: int | str = k_option()
    calibration: str = option(
        "temperature",
        '"temperature": the belief after n behaviours divided by a temperature fitted on the training items; '
        '"none": as fused',
        one_of(("temperature", "none")),
    )
    behaviors: list[str] | None = option(None, "behaviours to explore with (None: all)", names(none=True, empty=False))
    modalities: list[str] | None = option(None, "modalities to use (None: all)", names(none=True, empty=False))
    stream_bins: int = option(10, "temporal bins for contexts that hold streams", integer(1))
    features: str = option(
        "binned",
        'features of contexts that hold streams (feature-vector contexts keep theirs): "binned" (stream_bins), '
        'or "minirocket", fitted per fold on its training rows (the peers extra)',
        one_of(tuple(STREAM_FEATURES)),
    )
    costs: str = option("", "CSV of behavior,cost (empty: mean recorded durations, else 1 each)", text())
    confidence: float = option(0.9, "stop once the top class has this probability", number(0, 1, closed="right"))
    min_gain_per_cost: float = option(
        0.0, "stop when the next behaviour's expected gain (bits) per cost is below this", number(0)
    )
    budget: float = option(0.0, "stop before exceeding this cost (0: no budget)", number(0))
    min_accuracy_gain: float = option(
        ACCURACY_GAIN_STOP,
        "stop when no untried behaviour is expected to raise the chance of a right answer by this much per mean "
        "behaviour's cost (0.01 is one point; 0: never)",
        number(0, 1),
    )
    random_repeats: int = option(10, "random orders per test item", integer(1), quick=3)
    n_folds: int = option(
        5, "object folds (at most the largest answer's objects) of queries but object (a fold per trial)", integer(2)
    )
    scene: str = option(
        "",
        "closed loop: the preset that simulated the dataset; its robot performs the test trials live (empty: recorded)",
        text(),
    )
    live_trials: int = option(
        2, "closed loop: new trials per object, numbered after the recorded ones", integer(1), quick=1
    )


@register
class ActiveExperiment(Experiment[ActiveConfig, ActiveMetrics]):
    """Cost-aware active exploration on recorded data; see the module docstring."""

    name = "active"
    summary = "answer a query with as little exploration as possible: info gain per cost against baselines"
    paper = "beyond the papers (the online recogniser of sinapov2011, with costs, queries and stopping)"

    # -- what it needs --------------------------------------------------------------------
    def requirements(self) -> tuple[Requirement, ...]:
        return (
            KnownNames("behaviors", "behavior"),
            KnownNames("modalities", "modality"),
            SelectedContexts(
                self._contexts, options="behaviors/modalities", fix="--set behaviors=null --set modalities=null"
            ),
            Condition("query", "a query with at least two answers among the objects", self._query_problem),
            Condition("behaviours", "at least two behaviours, tried on common trials", self._behavior_problem),
            Condition("answers", "every context recorded on objects of two answers or more", self._context_problem),
            Condition("scene", "closed loop: a dataset simulated by the preset --scene names", self._scene_problem),
        )

    def check_config(self, dataset: Dataset, config: ActiveConfig) -> None:
        check_stream_features(config.features)

    def _scene_problem(self, dataset: Dataset, config: ActiveConfig) -> str | None:
        if not config.scene:
            return None
        generation = _generation(dataset)
        made_by = generation.get("preset")
        if made_by is None:
            return (
                f"scene={config.scene!r}: the closed loop trains on a dataset the simulator made, and this one was "
                "not simulated; simulate the preset (sensorimotor simulate PRESET --out DIR), or drop --scene"
            )
        if made_by != config.scene:
            return (
                f"scene={config.scene!r}: the dataset was simulated by preset {made_by!r}, whose objects the model "
                f"knows; run with --scene {made_by}"
            )
        missing = [k for k in ("seed", "n_objects") if k not in generation]
        if missing:
            return f"scene={config.scene!r}: the dataset's generation parameters lack {missing}; simulate it again"
        return None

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

    def _context_problem(self, dataset: Dataset, config: ActiveConfig) -> str | None:
        """A context whose objects all share one answer: its classifier has one class to learn (from the index)."""
        try:
            labels = query_labels(dataset, config.query, buckets=config.buckets)
        except SensorimotorError:
            return None  # the query's own problem says so
        answers: dict[tuple[str, str], set[str]] = {c: set() for c in self._contexts(dataset, config)}
        objects: dict[tuple[str, str], set[str]] = {c: set() for c in answers}
        for r in dataset.records:
            for m in r.modalities:
                if (r.behavior, m) in answers and r.object in labels:
                    answers[(r.behavior, m)].add(labels[r.object])
                    objects[(r.behavior, m)].add(r.object)
        for (b, m), seen in answers.items():
            if len(seen) < 2:
                where = ", ".join(sorted(objects[(b, m)])) or "no object"
                return (
                    f"context {b}/{m} is recorded on {where} only, so its classifier would learn "
                    f"{len(seen)} answer of query={config.query!r}; leave it out (--set behaviors=... or "
                    "--set modalities=...) or record it on more objects"
                )
        return None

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
        labels = query_labels(dataset, config.query, buckets=config.buckets)
        protocol = query_splitter(labels, config.query, n_folds=config.n_folds)
        if not config.scene:
            return protocol
        # Closed loop: the recorded trials train; the live ones (after them) test. The object
        # query has one fold (every object is known); the others hold out objects by folds.
        outer = None if config.query == "object" else protocol
        return LiveSplitter(first_live_trial=_first_live_trial(dataset), inner=protocol, outer=outer)  # type: ignore[arg-type]

    def _labelled(self, dataset: Dataset, config: ActiveConfig, context: tuple[str, str], kind: str) -> ContextData:
        labels = query_labels(dataset, config.query, buckets=config.buckets)
        if kind == "labels":
            return relabelled(dataset.context(*context, kind="labels"), labels)
        return filled(relabelled(cached_context_features(dataset, *context, config.stream_bins, config.features),
                                 labels))  # fmt: skip

    def _n_folds(self, dataset: Dataset, config: ActiveConfig, first: ContextData) -> int:
        if config.scene and config.query == "object":
            return 1
        protocol = query_splitter(query_labels(dataset, config.query, buckets=config.buckets), config.query,
                                  n_folds=config.n_folds)  # fmt: skip
        return len(list(protocol.split_context(first)))

    def units(self, dataset: Dataset, config: ActiveConfig) -> list[Unit]:
        contexts = self._contexts(dataset, config)
        first = self._labelled(dataset, config, contexts[0], "labels")
        n_folds = self._n_folds(dataset, config, first)
        out: list[Unit] = []
        if config.scene:
            # Each behaviour performed live on every object, once for every fold and policy.
            out += [Unit(f"live-{b}", {"live": b}) for b in self._behaviors(dataset, config)]
        for k in range(n_folds):
            keys = []
            for b, m in contexts:
                keys.append(f"fold{k}-{b}-{m}")
                needs = (f"live-{b}",) if config.scene else ()
                out.append(Unit(keys[-1], {"fold": k, "behavior": b, "modality": m}, needs=needs))
            out.append(Unit(f"policies-fold{k}", {"fold": k}, needs=tuple(keys)))
        return out

    def run_unit(
        self, dataset: Dataset, config: ActiveConfig, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        if "live" in unit.params:
            return self._live_unit(dataset, config, str(unit.params["live"]))
        if "behavior" in unit.params:
            return self._context_unit(dataset, config, unit, seed, inputs)
        return self._policy_unit(dataset, config, unit, seed, inputs)

    def _live_unit(self, dataset: Dataset, config: ActiveConfig, behavior: str) -> UnitOutput:
        """The robot performs ``behavior`` on every object as new trials; their features and durations.

        With ``features="minirocket"`` a modality of streams gets each trial's series (as the
        recorded rows' panel holds them), which the context unit's featurizer, fitted on
        recorded training rows, transforms.
        """
        from sensorimotor.sim.generate import LiveSimulator

        generation = _generation(dataset)
        sim = LiveSimulator(
            config.scene,
            seed=int(generation["seed"]),
            n_objects=int(generation["n_objects"]),
            config_overrides=generation.get("config_overrides") or {},
        )
        first = _first_live_trial(dataset)
        modalities = [m for b, m in self._contexts(dataset, config) if b == behavior]
        rows: dict[str, list[np.ndarray]] = {m: [] for m in modalities}
        objects, trials, durations = [], [], []
        for obj in dataset.object_names:
            for trial in range(first, first + config.live_trials):
                it = sim.perform(obj, behavior, trial)
                for m in modalities:
                    rows[m].append(stream_row(np.asarray(it.signals[m].samples), dataset.modality_specs[m].rate,
                                              n_bins=config.stream_bins, features=config.features))  # fmt: skip
                objects.append(obj)
                trials.append(trial)
                durations.append(float(it.end - it.start) if it.end is not None and it.start is not None else np.nan)
        arrays = {f"X/{m}": np.stack(v) for m, v in rows.items()}
        arrays |= {"objects": np.array(objects, dtype=str), "trials": np.array(trials, dtype=np.int64),
                   "durations": np.array(durations)}  # fmt: skip
        return UnitOutput(values={"behavior": behavior}, arrays=arrays)

    def _classes(self, dataset: Dataset, config: ActiveConfig) -> np.ndarray:
        return np.array(sorted(set(query_labels(dataset, config.query, buckets=config.buckets).values())), dtype=object)

    def _context_unit(
        self, dataset: Dataset, config: ActiveConfig, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        b, m, k = unit.params["behavior"], unit.params["modality"], int(unit.params["fold"])
        data = self._labelled(dataset, config, (b, m), "features")
        if config.scene:
            live = inputs[f"live-{b}"]
            data = _with_live_rows(data, live, m, query_labels(dataset, config.query, buckets=config.buckets))
        splitter = self._splitter(dataset, config)
        # A MiniRocket panel is fitted on this fold's training rows (recorded ones, in closed loop).
        train, _ = fold_rows(data, splitter, k)
        data, _ = fold_features(data, rate=dataset.modality_specs[m].rate, train_rows=train, seed=seed)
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
            splitter=splitter,
        )
        return UnitOutput(
            values={"reliability": res.reliability, "behavior": b, "modality": m, "selected": dict(res.selected)},
            arrays={
                "test_objects": data.objects[res.test_rows].astype(str),
                "test_trials": data.trials[res.test_rows],
                "test_proba": res.proba,
                "train_objects": data.objects[res.train_rows].astype(str),
                "train_trials": data.trials[res.train_rows],
                "train_proba": res.oof_proba,
            },
        )

    def _policy_unit(
        self, dataset: Dataset, config: ActiveConfig, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        classes = self._classes(dataset, config)
        labels = query_labels(dataset, config.query, buckets=config.buckets)
        code = {c: i for i, c in enumerate(classes)}
        behaviors = self._behaviors(dataset, config)
        test = behavior_logliks(_outputs(inputs.values(), "test"), behaviors)
        train = behavior_logliks(_outputs(inputs.values(), "train"), behaviors)
        test_items = common_items(test)
        train_items = common_items(train)
        if not test_items or not train_items:
            raise SensorimotorError(
                f"fold {unit.params['fold']}: no item (object, trial) has every behaviour in both its training and "
                "test parts; select behaviours recorded on the same trials (--set behaviors=...)"
            )
        truth = np.array([code[labels[o]] for o, _ in test_items], dtype=np.int64)
        train_codes = np.array([code[labels[o]] for o, _ in train_items], dtype=np.int64)
        train_objects = {o for o, _ in train_items}
        costs, cost_source = behavior_costs(
            (r for r in dataset.records if r.object in train_objects), behaviors, config.costs
        )
        log_prior = log_class_prior(train_codes, len(classes))
        train_logliks = {b: stacked(train[b], train_items) for b in behaviors}
        test_logliks = {b: stacked(test[b], test_items) for b in behaviors}
        temperatures = None
        behavior_temps = dict.fromkeys(behaviors, 1.0)
        if config.calibration == "temperature":
            calibration = BeliefCalibration.fit(train_logliks, train_codes, log_prior,
                                                seed=derive_seed(seed, "calibration"))  # fmt: skip
            train_logliks, test_logliks = calibration.scaled(train_logliks), calibration.scaled(test_logliks)
            temperatures, behavior_temps = np.asarray(calibration.steps), dict(calibration.behavior)
        models = {b: BehaviorModel(costs[b], train_logliks[b], train_codes) for b in behaviors}
        order = best_fixed_order(train_logliks, train_codes, log_prior, costs)
        rule = StopRule(config.confidence, config.min_gain_per_cost, config.budget or float("inf"),
                        config.min_accuracy_gain)  # fmt: skip
        runs = evaluate_policies(
            test_logliks,
            truth,
            models,
            log_prior,
            rule,
            fixed_order=order,
            seed=derive_seed(seed, "random-orders"),
            random_repeats=config.random_repeats,
            temperatures=temperatures,
        )
        budgets = np.linspace(0.0, float(sum(costs.values())), GRID_POINTS)
        within = accuracy_within_budgets(
            test_logliks, truth, models, log_prior, rule, budgets,
            fixed_order=order, seed=derive_seed(seed, "random-orders"), random_repeats=config.random_repeats,
            temperatures=temperatures,
        )  # fmt: skip
        arrays: dict[str, np.ndarray] = {"budgets": budgets, "temperatures": np.ones(len(behaviors) + 1)
                                         if temperatures is None else temperatures}  # fmt: skip
        for p, r in runs.items():
            assert r.confidence is not None
            arrays |= {f"{p}/cost": r.cumulative_cost, f"{p}/correct": r.correct, f"{p}/stop": r.stop,
                       f"{p}/confidence": r.confidence}  # fmt: skip
            arrays[f"{p}/first"] = r.first.astype(str)
            arrays[f"{p}/within"], arrays[f"{p}/within_cost"] = within[p]
        return UnitOutput(
            values={
                "costs": costs,
                "cost_source": cost_source,
                "best_fixed_order": list(order),
                "n_items": len(truth),
                "behavior_temperatures": behavior_temps,
            },
            arrays=arrays,
        )

    def summarize(
        self, dataset: Dataset, config: ActiveConfig, outputs: Mapping[str, UnitOutput]
    ) -> Summary[ActiveMetrics]:
        folds = [o for key, o in sorted(outputs.items()) if key.startswith("policies-")]
        runs = {p: _concatenated(folds, p) for p in POLICIES}
        total = max(float(r.cumulative_cost[:, -1].max()) for r in runs.values())
        budgets = np.linspace(0.0, total, GRID_POINTS)
        curves = {p: accuracy_by_cost(r.cumulative_cost, r.correct, budgets) for p, r in runs.items()}
        target = runs["all"].accuracy_at_stop - ACCURACY_MARGIN
        behaviors = self._behaviors(dataset, config)
        temperatures: list[float] = np.mean([o.arrays["temperatures"] for o in folds], axis=0).tolist()
        metrics: ActiveMetrics = {
            "query": config.query,
            "classes": [str(c) for c in self._classes(dataset, config)],
            "chance": 1.0 / len(self._classes(dataset, config)),
            "n_folds": len(folds),
            "n_items": int(sum(int(o.values["n_items"]) for o in folds)),
            "behaviors": behaviors,
            "costs": _mean_costs(folds, behaviors),
            "cost_source": str(folds[0].values["cost_source"]),
            "stop_rule": {"confidence": config.confidence, "min_gain_per_cost": config.min_gain_per_cost,
                          "min_accuracy_gain": config.min_accuracy_gain, "budget": config.budget or None},
            "accuracy_at_stop": {p: r.accuracy_at_stop for p, r in runs.items()},
            "calibration": config.calibration,
            "ece_at_stop": {p: expected_calibration_error(r.confidence_at_stop, r.correct_at_stop)
                            for p, r in runs.items()},
            "calibration_at_stop": {p: reliability_record(r.confidence_at_stop, r.correct_at_stop)
                                    for p, r in runs.items()},
            "temperatures": temperatures,
            "behavior_temperatures": {b: float(np.mean([o.values["behavior_temperatures"][b] for o in folds]))
                                      for b in behaviors},
            "selected_params": selected_params(outputs),
            "cost_to_decision": {p: r.cost_at_stop for p, r in runs.items()},
            "behaviors_to_decision": {p: float(r.stop.mean()) for p, r in runs.items()},
            "accuracy_by_cost": {p: [[float(b), float(a)] for b, a in zip(budgets, c, strict=True)]
                                 for p, c in curves.items()},
            "cost_at_accuracy": _cost_at(budgets, curves, target),
            "accuracy_within_budget": _within_budget(folds),
            "first_behavior": {p: _shares(r.first) for p, r in runs.items()},
            "best_fixed_orders": [list(o.values["best_fixed_order"]) for o in folds],
            "mode": "closed loop" if config.scene else "recorded",
        }  # fmt: skip
        if config.scene:
            live = [o for key, o in sorted(outputs.items()) if key.startswith("live-")]
            metrics["closed_loop"] = {
                "scene": config.scene,
                "first_live_trial": _first_live_trial(dataset),
                "live_trials": config.live_trials,
                "live_interactions": int(sum(o.arrays["trials"].shape[0] for o in live)),
                "live_durations": {str(o.values["behavior"]): float(np.nanmean(o.arrays["durations"])) for o in live},
            }
        return Summary(metrics=metrics)

    def deviations(self, config: ActiveConfig) -> list[str]:
        loop = (
            ["Closed loop: each (object, behaviour, new trial) is simulated once and every policy chooses from those "
             "interactions (an interaction is a deterministic function of its seed, so it is the one the policy "
             "would have got by asking for it then)."]
            if config.scene
            else []
        )  # fmt: skip
        features = [MINIROCKET_DEVIATION] if config.features == "minirocket" else []
        return [
            *loop,
            *features,
            "No paper defines this experiment; its policies, costs and stopping rule follow the issue that asked "
            "for it, on the online recogniser's models (sinapov2011).",
            "best-fixed is built greedily (the behaviour that most raises training accuracy next), not by trying "
            "every order, which is factorial in the behaviours.",
        ]


def _outputs(outputs: Any, part: str) -> list[tuple[str, float, Any, Any, np.ndarray]]:
    """The context units' outputs of ``part`` (``test`` or ``train``) as :func:`behavior_logliks` takes them."""
    return [
        (str(o.values["behavior"]), float(o.values["reliability"]), o.arrays[f"{part}_objects"],
         o.arrays[f"{part}_trials"], o.arrays[f"{part}_proba"])
        for o in outputs
        if "reliability" in o.values
    ]  # fmt: skip


def _generation(dataset: Dataset) -> Mapping[str, Any]:
    """How the simulator made the dataset (``schema.json`` info.extra.generation), or {}."""
    generation = dataset.info.extra.get("generation")
    return generation if isinstance(generation, Mapping) else {}


def _first_live_trial(dataset: Dataset) -> int:
    """The first trial number no recorded interaction uses: live trials are new ones."""
    return max(r.trial for r in dataset.records) + 1


def _with_live_rows(data: ContextData, live: UnitOutput, modality: str, labels: Mapping[str, str]) -> ContextData:
    """The recorded context with the live unit's rows of ``modality`` appended (the query's labels)."""
    objects = live.arrays["objects"].astype(object)
    trials = live.arrays["trials"]
    ids = np.array([f"{o}/{data.behavior}/{t}" for o, t in zip(objects, trials, strict=True)], dtype=object)
    assert data.X is not None
    return ContextData(
        data.behavior,
        data.modality,
        np.concatenate([data.ids, ids]),
        np.concatenate([data.objects, objects]),
        np.concatenate([data.categories, np.array([labels[o] for o in objects], dtype=object)]),
        np.concatenate([data.trials, trials]),
        X=np.concatenate([data.X, live.arrays[f"X/{modality}"]]),
    )


def _concatenated(folds: Sequence[UnitOutput], policy: str) -> PolicyRuns:
    return PolicyRuns(
        np.concatenate([o.arrays[f"{policy}/cost"] for o in folds]),
        np.concatenate([o.arrays[f"{policy}/correct"] for o in folds]),
        np.concatenate([o.arrays[f"{policy}/stop"] for o in folds]),
        np.concatenate([o.arrays[f"{policy}/first"] for o in folds]).astype(object),
        np.concatenate([o.arrays[f"{policy}/confidence"] for o in folds]),
    )


def _within_budget(folds: Sequence[UnitOutput]) -> dict[str, list[list[float]]]:
    """Per policy, ``[budget, accuracy, mean cost spent]`` of the runs told their budget.

    The budgets are a grid from 0 to the cost of every behaviour in each fold (whose costs
    come from its own training items); the mean of the folds' grids is reported.
    """
    budgets = np.mean([o.arrays["budgets"] for o in folds], axis=0)
    out: dict[str, list[list[float]]] = {}
    for p in POLICIES:
        correct = np.concatenate([o.arrays[f"{p}/within"] for o in folds], axis=1).mean(axis=1)
        spent = np.concatenate([o.arrays[f"{p}/within_cost"] for o in folds], axis=1).mean(axis=1)
        out[p] = [[float(b), float(a), float(c)] for b, a, c in zip(budgets, correct, spent, strict=True)]
    return out


def _mean_costs(folds: Sequence[UnitOutput], behaviors: Sequence[str]) -> dict[str, float]:
    return {b: float(np.mean([o.values["costs"][b] for o in folds])) for b in behaviors}


def _first_budget(budgets: np.ndarray, curve: np.ndarray, target: float) -> float | None:
    reached = np.flatnonzero(curve >= target - 1e-12)
    return float(budgets[reached[0]]) if reached.size else None


def _cost_at(budgets: np.ndarray, curves: Mapping[str, np.ndarray], target: float) -> dict[str, float | None]:
    """The target accuracy (``"accuracy"``), and by policy the smallest budget whose accuracy reaches it."""
    out: dict[str, float | None] = {"accuracy": target}
    return out | {p: _first_budget(budgets, c, target) for p, c in curves.items()}


def _shares(first: np.ndarray) -> dict[str, float]:
    names_, counts = np.unique(first.astype(str), return_counts=True)
    return {str(n): float(c) / float(first.shape[0]) for n, c in zip(names_, counts, strict=True)}
