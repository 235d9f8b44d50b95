"""``benchmark``: every method of :data:`~sensorimotor.tasks.benchmark.METHODS` on one dataset, identical folds.

The folds are the recognition protocol's (:func:`~sensorimotor.tasks.context_models.protocol_splitter`):
fold k tests trial k of every object (``target="object"``) or object k of every category
(``target="category"``), the same for every method; ``folds`` caps their number. Units:

- ``prep-METHOD-MODALITY``: work a method shares between its folds, once per modality (the
  SOM and alignments of sinapov2011, the DTW distances of dtw-knn);
- ``foldK-METHOD``: one method on outer fold K over every context it reads, fused; it needs
  the method's ``prep`` units. Its output is the fold's accuracy, expected calibration error,
  wall time and predictions.

A method that cannot run on the dataset (a stream method on feature vectors, a missing extra,
too few rows of a class for its calibration) gets no unit; :meth:`BenchmarkExperiment.summarize`
lists it with its reason. ``sensorimotor benchmark`` runs this experiment once per dataset
and compares the methods across them (:mod:`sensorimotor.experiments.benchmark_suite`).
"""

from __future__ import annotations

import json
import time
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from sensorimotor.data.dataset import Dataset
from sensorimotor.evaluation.results import Spread
from sensorimotor.experiments.base import Experiment, Summary, Unit, UnitOutput, register
from sensorimotor.experiments.config import ExperimentConfig, option
from sensorimotor.experiments.metrics.benchmark import BenchmarkMetrics, MethodMetrics, MethodRan
from sensorimotor.experiments.options import integer, names, number, one_of
from sensorimotor.experiments.requirements import Condition, KnownNames, Requirement, SelectedContexts
from sensorimotor.experiments.sinapov2011 import Sinapov2011Config
from sensorimotor.fusion.calibration import expected_calibration_error
from sensorimotor.tasks.benchmark import (
    HYPERPARAMETER_SELECTION,
    METHODS,
    FoldInput,
    FoldOutcome,
    MethodOptions,
    MethodSetup,
    MethodSkipped,
    ProtocolSplitter,
)
from sensorimotor.tasks.sequence_knn import SequenceOptions

#: The SOM and alignment settings sinapov2011 runs with, for its method here.
_SOM_KEYS = ("som_rows", "som_cols", "som_learning_rate", "som_epochs", "som_sample_fraction", "precision")
#: Columns of ``predictions.parquet``: every fused prediction of every method.
PREDICTION_COLUMNS = ("method", "fold", "object", "trial", "truth", "predicted", "confidence")


@dataclass(frozen=True)
class BenchmarkConfig(ExperimentConfig):
    """Options of :class:`BenchmarkExperiment`."""

    target: str = option(
        "object",
        '"object": trial folds (fold k = trial k); "category": object folds within categories',
        one_of(("object", "category")),
    )
    methods: list[str] | None = option(
        None,
        "methods to run (tasks.benchmark.METHODS; None: every one)",
        names(sorted(METHODS), none=True, empty=False),
    )
    behaviors: list[str] | None = option(None, "behaviours to use (None: all)", names(none=True, empty=False))
    modalities: list[str] | None = option(None, "modalities to use (None: all)", names(none=True, empty=False))
    max_behaviors: int | None = option(
        None, "keep only the first N selected behaviours (None: all; a size cut)", integer(1, none=True), quick=1
    )
    max_objects: int | None = option(
        None,
        "keep the first N objects, by category then name (None: all; a size cut)",
        integer(2, none=True),
        quick=8,
    )
    max_trials: int | None = option(
        None,
        "keep the N first trials (by number) of every object (None: all; a size cut)",
        integer(2, none=True),
        quick=5,
    )
    folds: int | None = option(
        None,
        "most outer folds: None = the protocol's (one per trial, or per object of a category); N deals the trials "
        "(objects) into N folds, and again inside the training rows",
        integer(2, none=True),
        quick=5,
    )
    stream_bins: int = option(10, "temporal bins of the features of a stream context (feature methods)", integer(1))
    C: float = option(
        1.0, "svm and logreg: C where it is not chosen inside the training folds", number(0, closed="neither")
    )
    k: int = option(3, "neighbours of dtw-knn and sinapov2011, and of knn where k is not chosen", integer(1))
    peer_length: int | None = option(
        128,
        "minirocket and cnn1d: samples each vector sequence is resampled to (None: the context's median length)",
        integer(1, none=True),
    )
    minirocket_kernels: int = option(10_000, "minirocket: features of the transform", integer(84))
    cnn_epochs: int = option(60, "cnn1d: training epochs of each network", integer(1), quick=20)
    cnn_inner_folds: int | None = option(
        2, "cnn1d: inner folds of its reliabilities (None: the protocol's)", integer(2, none=True)
    )
    dtw_max_cells: float = option(
        5e9,
        "dtw-knn: most DTW cells (pairs x length x length) of one modality's contexts; above, it does not run",
        number(0, closed="neither"),
    )
    spike_width: int = option(10, "stream methods: spike filter window (samples) of torques", integer(1))
    smooth_width: int = option(10, "stream methods: moving-average width (samples); 1 disables it", integer(1))


# -- the plan: which methods run, on which contexts and folds ------------------------------------
@dataclass(frozen=True)
class _Plan:
    setup: MethodSetup
    runs: Mapping[str, tuple[tuple[str, str], ...]]  # method -> the contexts it reads
    folds: Mapping[str, tuple[int, ...]]  # method -> its outer folds
    skipped: Mapping[str, str]  # method -> why it cannot run here


_SELECTED: weakref.WeakKeyDictionary[Dataset, dict[tuple[int | None, int | None], Dataset]] = (
    weakref.WeakKeyDictionary()
)
_PLANS: weakref.WeakKeyDictionary[Dataset, dict[str, _Plan]] = weakref.WeakKeyDictionary()


def _data(dataset: Dataset, config: BenchmarkConfig) -> Dataset:
    """The dataset cut to ``max_objects`` objects and ``max_trials`` trials (one object per cut, so caches hold)."""
    n_objects = config.max_objects if config.max_objects and config.max_objects < len(dataset.object_names) else None
    trials = sorted({r.trial for r in dataset.records})
    n_trials = config.max_trials if config.max_trials and config.max_trials < len(trials) else None
    if n_objects is None and n_trials is None:
        return dataset
    cuts = _SELECTED.setdefault(dataset, {})
    key = (n_objects, n_trials)
    if key not in cuts:
        by_category = sorted(dataset.object_names, key=lambda o: (dataset.objects[o].category, o))
        cuts[key] = dataset.select(
            object=by_category[:n_objects] if n_objects else None, trial=trials[:n_trials] if n_trials else None
        )
    return cuts[key]


def _contexts(dataset: Dataset, config: BenchmarkConfig) -> list[tuple[str, str]]:
    behaviors = list(config.behaviors or dataset.behaviors)
    if config.max_behaviors:
        behaviors = behaviors[: config.max_behaviors]
    modalities = set(config.modalities or dataset.modalities)
    return [(b, m) for b, m in dataset.contexts() if b in behaviors and m in modalities]


def _classes(dataset: Dataset, target: str) -> np.ndarray:
    names_ = dataset.object_names if target == "object" else dataset.categories
    return np.array(sorted(names_), dtype=object)


def method_options(config: BenchmarkConfig) -> MethodOptions:
    """The methods' settings from a configuration (sinapov2011's own SOM and spectrogram settings)."""
    paper = Sinapov2011Config.defaults(quick=False)
    sequences = SequenceOptions(
        spike_width=config.spike_width,
        spike_std=float(paper["spike_std"]),
        smooth_width=config.smooth_width,
        n_bins=int(paper["n_bins"]),
        window_s=float(paper["window_s"]),
        hop_s=float(paper["hop_s"]),
    )
    return MethodOptions(
        stream_bins=config.stream_bins,
        C=float(config.C),
        k=config.k,
        peer_length=config.peer_length,
        minirocket_kernels=config.minirocket_kernels,
        cnn_epochs=config.cnn_epochs,
        cnn_inner_folds=config.cnn_inner_folds,
        dtw_max_cells=float(config.dtw_max_cells),
        sequences=sequences,
        som={k: paper[k] for k in _SOM_KEYS},
    )


def _plan(dataset: Dataset, config: BenchmarkConfig) -> _Plan:
    """Which methods run on which contexts and folds, and why the others cannot (cached per dataset)."""
    data = _data(dataset, config)
    key = json.dumps(config.to_dict(), sort_keys=True)
    plans = _PLANS.setdefault(data, {})
    if key in plans:
        return plans[key]
    splitter = ProtocolSplitter(config.target, config.folds)
    setup = MethodSetup(
        data,
        tuple(_contexts(data, config)),
        config.target,
        splitter,
        _classes(data, config.target),
        method_options(config),
    )
    runs: dict[str, tuple[tuple[str, str], ...]] = {}
    folds: dict[str, tuple[int, ...]] = {}
    skipped: dict[str, str] = {}
    n_folds = {c: splitter.n_folds(data.context(*c, kind="labels")) for c in setup.contexts}
    for name in config.methods or list(METHODS):
        method = METHODS.lookup(name)
        problem = method.problem(setup)
        if problem is not None:
            skipped[name] = problem
            continue
        runs[name] = method.contexts(setup)
        folds[name] = tuple(range(max(n_folds[c] for c in runs[name])))
    plans[key] = _Plan(setup, runs, folds, skipped)
    return plans[key]


def _prep_key(method: str, modality: str) -> str:
    return f"prep-{method}-{modality}"


def _fold_problem(dataset: Dataset, config: BenchmarkConfig) -> str | None:
    data = _data(dataset, config)
    splitter = ProtocolSplitter(config.target, config.folds)
    for b, m in _contexts(data, config):
        if splitter.n_folds(data.context(b, m, kind="labels")) < 2:
            if config.target == "category":
                return (
                    f"target='category': the object folds need a category with at least 2 objects, and context "
                    f"{b}/{m} has none; group the objects into categories, or --target object"
                )
            return f"target='object': the trial folds need at least 2 distinct trials, and context {b}/{m} has one"
    return None


def _methods_problem(dataset: Dataset, config: BenchmarkConfig) -> str | None:
    if _fold_problem(dataset, config) is not None or not _contexts(_data(dataset, config), config):
        return None  # said by the folds and contexts requirements
    # The methods without an extra first: when one of them runs, that settles it without importing
    # the extras (torch, sktime), which would take most of `data info`'s time.
    names = config.methods or list(METHODS)
    light = [n for n in names if not METHODS.lookup(n).extras and METHODS.lookup(n).needs_module is None]
    if light and _plan(dataset, replace(config, methods=light)).runs:
        return None
    plan = _plan(dataset, config)
    if plan.runs:
        return None
    return "no method can run: " + "; ".join(f"{m}: {why}" for m, why in plan.skipped.items())


# -- the outputs of a fold unit ------------------------------------------------------------------
def _fold_output(outcome: FoldOutcome, classes: np.ndarray, seconds: float) -> UnitOutput:
    """A fold's metrics (accuracy, ECE before and after calibration, wall time) and predictions."""
    predicted = classes[outcome.predicted]
    correct = predicted == outcome.truth
    confidence = outcome.proba[np.arange(len(outcome.items)), outcome.predicted]
    values: dict[str, Any] = {
        "accuracy": float(np.mean(correct)),
        "ece": expected_calibration_error(confidence, correct),
        "seconds": seconds,
        "n_items": len(outcome.items),
        **dict(outcome.details),
    }
    arrays = {
        "objects": np.array([o for o, _ in outcome.items], dtype=str),
        "trials": np.array([t for _, t in outcome.items], dtype=np.int64),
        "truth": outcome.truth.astype(str),
        "predicted": predicted.astype(str),
        "confidence": confidence,
    }
    if outcome.calibrated is not None:
        calibrated = outcome.calibrated[np.arange(len(outcome.items)), outcome.predicted]
        values["ece_calibrated"] = expected_calibration_error(calibrated, correct)
        arrays["confidence_calibrated"] = calibrated
    return UnitOutput(values, arrays)


def _skip_reason(name: str, plan: _Plan, outputs: Mapping[str, UnitOutput]) -> str | None:
    """Why the method's own units found it cannot run here (its shared work said so), or None.

    A fold unit's ``skipped`` is that reason (a string) when the method could not run, and the
    contexts it left out (a list, reported as ``contexts_skipped``) when it ran.
    """
    for k in plan.folds[name]:
        reason = outputs[f"fold{k}-{name}"].values.get("skipped")
        if isinstance(reason, str) and reason:
            return reason
    return None


def _method_metrics(name: str, plan: _Plan, outputs: Mapping[str, UnitOutput]) -> MethodMetrics:
    """One method's metrics over its folds (only aggregation)."""
    method = METHODS[name]
    reason = _skip_reason(name, plan, outputs)
    if reason is not None:
        return {"status": "inapplicable", "summary": method.summary, "reason": reason}
    fold_out = [outputs[f"fold{k}-{name}"].values for k in plan.folds[name]]
    modalities = sorted({m for _, m in plan.runs[name]})
    prep = (
        [float(outputs[_prep_key(name, m)].values["seconds"]) for m in modalities] if method.prepare is not None else []
    )
    fold_seconds = [float(v["seconds"]) for v in fold_out]
    out: MethodRan = {
        "status": "ran",
        "summary": method.summary,
        "reads": method.reads,
        "fusion": method.fusion,
        "contexts": [f"{b}/{m}" for b, m in plan.runs[name]],
        "folds": list(plan.folds[name]),
        "accuracy": Spread.json_of(v["accuracy"] for v in fold_out),
        "ece": Spread.json_of(v["ece"] for v in fold_out),
        "seconds": float(sum(prep) + sum(fold_seconds)),
        "seconds_prepare": float(sum(prep)),
        "seconds_per_fold": Spread.json_of(fold_seconds),
    }
    if any("ece_calibrated" in v for v in fold_out):
        out["ece_calibrated"] = Spread.json_of(v.get("ece_calibrated", np.nan) for v in fold_out)
        out["temperature"] = Spread.json_of(v.get("temperature", np.nan) for v in fold_out)
    if any(v.get("selected") for v in fold_out):
        out["selected"] = _selected_by_context([v.get("selected", {}) for v in fold_out])
    skipped = sorted({c for v in fold_out for c in v.get("skipped", [])})
    if skipped:
        out["contexts_skipped"] = skipped
    return out


def _selected_by_context(per_fold: Sequence[Mapping[str, Mapping[str, float]]]) -> dict[str, dict[str, list[float]]]:
    """Hyperparameters chosen per context: parameter -> the value of each fold (C a float, k an int)."""
    out: dict[str, dict[str, list[float]]] = {}
    for chosen in per_fold:
        for ctx, params in chosen.items():
            for p, v in params.items():
                out.setdefault(ctx, {}).setdefault(p, []).append(v)
    return out


@register
class BenchmarkExperiment(Experiment[BenchmarkConfig, BenchmarkMetrics]):
    """Every benchmark method on one dataset, on identical folds; see the module docstring."""

    name = "benchmark"
    summary = "methods x one dataset on identical recognition folds: accuracy, calibration, wall time per fold"
    paper = "Demšar (2006) for the comparison over datasets (sensorimotor benchmark)"

    def requirements(self) -> tuple[Requirement, ...]:
        return (
            KnownNames("behaviors", "behavior"),
            KnownNames("modalities", "modality"),
            SelectedContexts(
                lambda ds, cfg: _contexts(_data(ds, cfg), cfg),
                options="behaviors/modalities/max_behaviors",
                fix="--set behaviors=null --set modalities=null to use every context",
            ),
            Condition("folds", "the protocol's folds: 2 trials per context, or 2 objects in a category", _fold_problem),
            Condition("methods", "at least one method that can run on the data (each says why not)", _methods_problem),
        )

    def units(self, dataset: Dataset, config: BenchmarkConfig) -> list[Unit]:
        plan = _plan(dataset, config)
        prep: list[Unit] = []
        needs: dict[str, tuple[str, ...]] = {}
        for name, contexts in plan.runs.items():
            if METHODS[name].prepare is None:
                needs[name] = ()
                continue
            by_modality: dict[str, list[str]] = {}
            for b, m in contexts:
                by_modality.setdefault(m, []).append(b)
            units = [
                Unit(_prep_key(name, m), {"kind": "prepare", "method": name, "modality": m, "behaviors": bs})
                for m, bs in by_modality.items()
            ]
            prep += units
            needs[name] = tuple(u.key for u in units)
        n_folds = max((len(f) for f in plan.folds.values()), default=0)
        folds = [
            Unit(f"fold{k}-{name}", {"kind": "fold", "method": name, "fold": k}, needs[name])
            for k in range(n_folds)
            for name in plan.runs
            if k in plan.folds[name]
        ]
        return prep + folds

    def run_unit(
        self, dataset: Dataset, config: BenchmarkConfig, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        plan = _plan(dataset, config)
        method = METHODS[unit.params["method"]]
        t0 = time.perf_counter()
        if unit.params["kind"] == "prepare":
            assert method.prepare is not None
            try:
                arrays = method.prepare(plan.setup, unit.params["modality"], unit.params["behaviors"], seed)
            except MethodSkipped as exc:
                return UnitOutput({"seconds": time.perf_counter() - t0, "skipped": str(exc)})
            return UnitOutput({"seconds": time.perf_counter() - t0}, arrays)
        skipped = [inputs[key].values["skipped"] for key in unit.needs if "skipped" in inputs[key].values]
        if skipped:  # its shared work found it cannot run here: nothing to fit
            return UnitOutput({"seconds": 0.0, "skipped": skipped[0]})
        modalities = {m for _, m in plan.runs[method.name]} if method.prepare is not None else set()
        prepared = {m: inputs[_prep_key(method.name, m)].arrays for m in modalities}
        fold = FoldInput(plan.setup, plan.runs[method.name], int(unit.params["fold"]), seed, prepared)
        outcome = method.run_fold(fold)
        return _fold_output(outcome, plan.setup.classes, time.perf_counter() - t0)

    def summarize(
        self, dataset: Dataset, config: BenchmarkConfig, outputs: Mapping[str, UnitOutput]
    ) -> Summary[BenchmarkMetrics]:
        plan = _plan(dataset, config)
        methods: dict[str, MethodMetrics] = {}
        for name in config.methods or list(METHODS):
            if name in plan.skipped:
                methods[name] = {
                    "status": "inapplicable",
                    "summary": METHODS[name].summary,
                    "reason": plan.skipped[name],
                }
            else:
                methods[name] = _method_metrics(name, plan, outputs)
        data = plan.setup.dataset
        metrics: BenchmarkMetrics = {
            "target": config.target,
            "dataset": data.info.name,
            "n_objects": len(data.object_names),
            "n_classes": int(plan.setup.classes.size),
            "chance": 1.0 / plan.setup.classes.size,
            "n_folds": max((len(f) for f in plan.folds.values()), default=0),
            "contexts": [f"{b}/{m}" for b, m in plan.setup.contexts],
            "hyperparameter_selection": HYPERPARAMETER_SELECTION,
            "methods": methods,
        }
        return Summary(metrics, _predictions(plan, outputs))

    def deviations(self, config: BenchmarkConfig) -> list[str]:
        out = []
        if not HYPERPARAMETER_SELECTION:
            out.append(
                f"logreg, svm, knn, default and minirocket-logreg ran with fixed hyperparameters (C={config.C:g}, "
                f"k={config.k}): this installation's run_context_fold chooses none inside the training folds."
            )
        if config.folds is not None:
            out.append(f"At most {config.folds} outer folds: trials (objects) dealt into them as i % {config.folds}.")
        if config.max_objects:
            out.append(f"Only the first {config.max_objects} objects (by category, then name): a size cut.")
        if config.max_trials:
            out.append(f"Only the first {config.max_trials} trials of every object: a size cut.")
        if config.max_behaviors:
            out.append(f"Only the first {config.max_behaviors} selected behaviours: a size cut.")
        out += [
            "sinapov2011: one SOM per modality trained on all its vectors (labels unused), once per run as the "
            "paper describes, and one alignment matrix per context shared by the folds; fused by its own rule, "
            "the reliability-weighted sum.",
            "dtw-knn: channels standardised over all sequences of a context (labels unused), distances shared by "
            "the folds.",
            "minirocket: the transform (no labels) fitted once per outer fold on its training rows feeds that "
            "fold's ridge classifier and the inner ones (models.timeseries' two halves of MiniRocketClassifier).",
            f"cnn1d: {config.cnn_epochs} epochs per network; reliabilities from "
            f"{config.cnn_inner_folds or 'the protocol'}'s inner folds.",
            "svm: its probability calibration uses as many folds (2 to 5) as the fewest training rows of a class.",
        ]
        return out


def _predictions(plan: _Plan, outputs: Mapping[str, UnitOutput]) -> dict[str, np.ndarray]:
    cols: dict[str, list[Any]] = {c: [] for c in PREDICTION_COLUMNS}
    for name in plan.runs:
        if _skip_reason(name, plan, outputs) is not None:
            continue
        for k in plan.folds[name]:
            a = outputs[f"fold{k}-{name}"].arrays
            n = a["objects"].shape[0]
            cols["method"] += [name] * n
            cols["fold"] += [k] * n
            cols["object"] += a["objects"].tolist()
            cols["trial"] += a["trials"].tolist()
            cols["truth"] += a["truth"].tolist()
            cols["predicted"] += a["predicted"].tolist()
            cols["confidence"] += a["confidence"].tolist()
    return {k: np.asarray(v, dtype=object) for k, v in cols.items()}


__all__ = ["PREDICTION_COLUMNS", "BenchmarkConfig", "BenchmarkExperiment", "method_options"]
