"""``recognition``: object or category recognition from per-context models and their fusion.

Protocols: trial-fold cross-validation for object recognition (fold k = trial k of every
object, sinapov2011), object-fold cross-validation for category recognition (fold k =
object k of every category, Sinapov et al. 2014 / tatiya2019). One model per context;
fusion of the modalities of each behaviour and of everything, by summed or
reliability-weighted probabilities (weights from cross-validation inside the training
folds only), or their product-rule counterparts.
"""

from __future__ import annotations

import inspect
import sys
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sensorimotor.data.dataset import ContextData, Dataset
from sensorimotor.errors import SensorimotorError
from sensorimotor.evaluation.results import Spread
from sensorimotor.experiments.base import Experiment, Summary, Unit, UnitOutput, register
from sensorimotor.experiments.config import ExperimentConfig, option
from sensorimotor.experiments.options import integer, names, number, one_of
from sensorimotor.experiments.requirements import Condition, KnownNames, Requirement, SelectedContexts
from sensorimotor.fusion.weighted import FUSION_RULES
from sensorimotor.models.classifiers import CLASSIFIERS, make_classifier
from sensorimotor.tasks.recognition import (
    accuracy,
    context_features,
    fuse_items,
    protocol_splitter,
    run_context_fold,
    select_rows,
)

#: Sinapov et al. 2014 SVM baseline on CY101 category recognition, all modalities of a
#: behaviour combined (as reported later; ../shared/specs/methods.md), by CY101 file name.
SINAPOV2014_BY_BEHAVIOR = {
    "grasp": 65.2,
    "hold": 67.0,
    "lift_slow": 79.0,
    "low_drop": 71.0,
    "poke": 85.4,
    "push": 88.8,
    "shake": 76.8,
    "tap": 82.4,
    "crush": 77.4,
}
MOSAIC_ALL_BEHAVIORS = {"mean": 95.6, "std": 3.9}


#: Per-process cache of context feature matrices: the folds of a context share its
#: features, and computing spectrograms of every audio stream once per fold would
#: dominate the run.
_FEATURE_CACHE: OrderedDict[tuple[int, str, str, int], ContextData] = OrderedDict()
_FEATURE_CACHE_SIZE = 8


def cached_context_features(dataset: Dataset, behavior: str, modality: str, n_bins: int) -> ContextData:
    key = (id(dataset), behavior, modality, n_bins)
    if key in _FEATURE_CACHE:
        _FEATURE_CACHE.move_to_end(key)
        return _FEATURE_CACHE[key]
    data = context_features(dataset, behavior, modality, n_bins=n_bins)
    _FEATURE_CACHE[key] = data
    while len(_FEATURE_CACHE) > _FEATURE_CACHE_SIZE:
        _FEATURE_CACHE.popitem(last=False)
    return data


def _classes(dataset: Dataset, target: str) -> np.ndarray:
    if target == "object":
        return np.array(sorted(dataset.object_names), dtype=object)
    return np.array(sorted(dataset.categories), dtype=object)


def svm_calibration_folds() -> int:
    """The SVM's calibration folds as :func:`make_classifier` makes it: each class needs that many rows."""
    return int(inspect.signature(make_classifier).parameters["calibration_folds"].default)


@dataclass
class TrainingStats:
    """The smallest training folds of a run, outer and inner (what the classifiers are fitted on).

    Attributes
    ----------
    contexts : int
        Contexts looked at.
    unsplittable : str or None
        The first context whose protocol gives no folds (``"lift/audio"``), if any; the
        counts stop there.
    fewest_rows, fewest_classes, fewest_per_class : int
        The fewest rows, classes, and rows of one class of any training fold, and the context
        of each (``*_at``).
    """

    contexts: int = 0
    unsplittable: str | None = None
    fewest_rows: int = sys.maxsize
    fewest_rows_at: str = ""
    fewest_classes: int = sys.maxsize
    fewest_classes_at: str = ""
    fewest_per_class: int = sys.maxsize
    fewest_per_class_at: str = ""

    def add(self, labels: np.ndarray, where: str) -> None:
        """Count one training fold's labels, shape (n_rows,)."""
        _, counts = np.unique(np.asarray(labels).astype(str), return_counts=True)
        if labels.shape[0] < self.fewest_rows:
            self.fewest_rows, self.fewest_rows_at = int(labels.shape[0]), where
        if counts.size < self.fewest_classes:
            self.fewest_classes, self.fewest_classes_at = int(counts.size), where
        if counts.size and int(counts.min()) < self.fewest_per_class:
            self.fewest_per_class, self.fewest_per_class_at = int(counts.min()), where

    @classmethod
    def of(cls, dataset: Dataset, contexts: Sequence[tuple[str, str]], target: str) -> TrainingStats:
        """The folds of ``target``'s protocol in every context, and the inner folds of each (labels only)."""
        stats = cls()
        splitter = protocol_splitter(target)
        for b, m in contexts:
            data = dataset.context(b, m, kind="labels")
            stats.contexts += 1
            try:
                folds = list(splitter.split_context(data))
            except SensorimotorError:
                stats.unsplittable = f"{b}/{m}"
                return stats
            y = data.labels(target)  # type: ignore[arg-type]
            for train, _ in folds:
                stats.add(y[train], f"{b}/{m}")
                try:
                    inner = list(splitter.split_context(select_rows(data, train)))
                except SensorimotorError:
                    inner = []
                if len(inner) >= 2:  # as run_context_fold: fewer, and it skips the reliability estimate
                    for itrain, _ in inner:
                        stats.add(y[train][itrain], f"{b}/{m} (an inner fold of the reliability estimate)")
        return stats


@dataclass(frozen=True)
class RecognitionConfig(ExperimentConfig):
    """Options of :class:`RecognitionExperiment`."""

    target: str = option(
        "category", '"category": object-fold CV; "object": trial-fold CV', one_of(("object", "category"))
    )
    classifier: str = option(
        "logreg", "per-context classifier (models.classifiers.CLASSIFIERS)", one_of(sorted(CLASSIFIERS))
    )
    C: float = option(1.0, "inverse regularisation of svm and logreg", number(0, closed="neither"))
    k: int = option(3, "neighbours of knn", integer(1))
    fusion: str = option(
        "weighted-product",
        "fusion rule of accuracy_by_behavior and accuracy_all_behaviors (accuracy_by_rule has every rule)",
        one_of(sorted(FUSION_RULES)),
    )
    behaviors: list[str] | None = option(None, "behaviours to use (None: all)", names(none=True, empty=False))
    modalities: list[str] | None = option(None, "modalities to use (None: all)", names(none=True, empty=False))
    max_behaviors: int | None = option(
        None, "keep only the first N selected behaviours (None: all)", integer(1, none=True), quick=3
    )
    stream_bins: int = option(
        10, "temporal bins for contexts that hold streams rather than feature vectors", integer(1)
    )


@register
class RecognitionExperiment(Experiment):
    """Per-context models and their fusion; see the module docstring."""

    name = "recognition"
    summary = "object/category recognition: one model per (behaviour, modality), fused across contexts"
    paper = "sinapov2011 protocol; Sinapov et al. 2014 baseline for CY101 categories"
    Config = RecognitionConfig

    def requirements(self) -> tuple[Requirement, ...]:
        return (
            KnownNames("behaviors", "behavior"),
            KnownNames("modalities", "modality"),
            SelectedContexts(
                self._contexts,
                options="behaviors/modalities/max_behaviors",
                fix="--set behaviors=null modalities=null to use every context",
            ),
            Condition(
                "folds",
                "the protocol's folds (object folds within categories, or trial folds) and training folds "
                "that the classifier can fit: two classes, k rows for knn, calibration rows for svm",
                self._fold_problem,
            ),
        )

    def _fold_problem(self, dataset: Dataset, config: RecognitionConfig) -> str | None:
        """Why some fold cannot be set up or fitted (one line), else None."""
        stats = TrainingStats.of(dataset, self._contexts(dataset, config), config.target)
        if stats.contexts == 0:
            return None  # no context: SelectedContexts says so
        if stats.unsplittable is not None and config.target == "category":
            return (
                f"target='category': the object folds need a category with at least 2 objects, and no category "
                f"of context {stats.unsplittable} has two; group the objects into categories (objects.csv), "
                "or --set target=object"
            )
        if stats.unsplittable is not None:
            return (
                f"target='object': the trial folds need at least 2 distinct trials, and context "
                f"{stats.unsplittable} has one; record more trials, or --set target=category"
            )
        unit = "object" if config.target == "object" else "category"
        if config.classifier in ("logreg", "svm") and stats.fewest_classes < 2:
            fix = (
                "give every category at least 2 objects (objects.csv), or --set target=object"
                if config.target == "category"
                else "record more trials or objects"
            )
            return (
                f"context {stats.fewest_classes_at}: a training fold holds a single {unit}; "
                f"classifier={config.classifier!r} needs two; {fix}"
            )
        if config.classifier == "knn" and config.k > stats.fewest_rows:
            return (
                f"k={config.k}: expected at most {stats.fewest_rows}, the fewest training rows of a fold "
                f"(context {stats.fewest_rows_at}); --set k={max(stats.fewest_rows, 1)}"
            )
        need = svm_calibration_folds()
        if config.classifier == "svm" and stats.fewest_per_class < need:
            return (
                f"classifier='svm': its probability calibration ({need}-fold) needs {need} training rows of "
                f"every {unit}, and a training fold of context {stats.fewest_per_class_at} has "
                f"{stats.fewest_per_class}; --set classifier=logreg, or record more trials"
            )
        return None

    def _contexts(self, dataset: Dataset, config: RecognitionConfig) -> list[tuple[str, str]]:
        behaviors = list(config.behaviors or dataset.behaviors)
        if config.max_behaviors:
            behaviors = behaviors[: config.max_behaviors]
        modalities = set(config.modalities or dataset.modalities)
        return [(b, m) for b, m in dataset.contexts() if b in behaviors and m in modalities]

    def _n_folds(self, dataset: Dataset, config: RecognitionConfig, context: tuple[str, str]) -> int:
        data = dataset.context(*context, kind="labels")
        return len(list(protocol_splitter(config.target).split_context(data)))

    def units(self, dataset: Dataset, config: RecognitionConfig) -> list[Unit]:
        out = []
        for b, m in self._contexts(dataset, config):
            for k in range(self._n_folds(dataset, config, (b, m))):
                out.append(Unit(f"fold{k}-{b}-{m}", {"fold": k, "behavior": b, "modality": m}))
        return out

    def run_unit(
        self, dataset: Dataset, config: RecognitionConfig, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        b, m, k = unit.params["behavior"], unit.params["modality"], int(unit.params["fold"])
        data = cached_context_features(dataset, b, m, config.stream_bins)
        classes = _classes(dataset, config.target)
        params = {"C": config.C} if config.classifier in ("svm", "logreg") else {"k": config.k}
        res = run_context_fold(
            data,
            target=config.target,
            fold=k,
            classes=classes,
            classifier=config.classifier,
            classifier_params=params,
            seed=seed,
        )
        truth = data.labels(config.target)[res.test_rows]  # type: ignore[arg-type]
        return UnitOutput(
            values={
                "accuracy": accuracy(truth, classes[res.proba.argmax(axis=1)]),
                "reliability": res.reliability,
            },
            arrays={
                "objects": data.objects[res.test_rows].astype(str),
                "trials": data.trials[res.test_rows],
                "truth": truth.astype(str),
                "proba": res.proba,
            },
        )

    def summarize(self, dataset: Dataset, config: RecognitionConfig, outputs: Mapping[str, UnitOutput]) -> Summary:
        # Fusion here only combines the units' probabilities with their reliabilities (no fitting).
        classes = _classes(dataset, config.target)
        units = self.units(dataset, config)
        folds = sorted({int(u.params["fold"]) for u in units})
        contexts = self._contexts(dataset, config)
        behaviors = list(dict.fromkeys(b for b, _ in contexts))
        by_unit = {(int(u.params["fold"]), u.params["behavior"], u.params["modality"]): outputs[u.key] for u in units}
        groups: dict[str, list[tuple[str, str]]] = {b: [c for c in contexts if c[0] == b] for b in behaviors}
        groups["all"] = contexts
        truth_of = _truth_by_item(outputs)

        rows: dict[str, list[Any]] = {k: [] for k in PREDICTION_COLUMNS}
        by_rule: dict[str, dict[str, Any]] = {}
        for rule in FUSION_RULES:
            per_group = _fused_accuracies(
                by_unit,
                groups,
                folds,
                rule=rule,
                classes=classes,
                truth_of=truth_of,
                rows=rows if rule == config.fusion else None,
            )
            by_rule[rule] = {
                "by_behavior": {g: Spread.of(v) for g, v in per_group.items() if g != "all"},
                "all_behaviors": Spread.of(per_group["all"]),
            }
        # Per-context rows too, so every prediction can be inspected.
        _add_context_rows(rows, by_unit, classes)
        primary = by_rule[config.fusion]
        metrics = {
            "target": config.target,
            "chance": 1.0 / len(classes),
            "n_classes": len(classes),
            "n_folds": len(folds),
            "accuracy_by_context": _spread_by_context(by_unit, contexts, folds, "accuracy"),
            "reliability_by_context": _spread_by_context(by_unit, contexts, folds, "reliability"),
            "accuracy_by_behavior": primary["by_behavior"],
            "accuracy_all_behaviors": primary["all_behaviors"],
            "accuracy_by_rule": by_rule,
        }
        return Summary(metrics=metrics, predictions={k: np.asarray(v, dtype=object) for k, v in rows.items()})

    def reference(self, config: RecognitionConfig) -> dict[str, Any]:
        if config.target != "category":
            return {}
        return {
            "dataset": "CY101 (cy101-bins / cy101-txt)",
            "accuracy_by_behavior": {
                "source": "Sinapov et al. 2014 SVM baseline, all modalities of a behaviour (percent)",
                "values": SINAPOV2014_BY_BEHAVIOR,
            },
            "accuracy_all_behaviors": {
                "source": "MOSAIC (2023, with CLIP-based vision), all behaviours combined (percent)",
                "values": MOSAIC_ALL_BEHAVIORS,
            },
        }

    def deviations(self, config: RecognitionConfig) -> list[str]:
        out = [
            "Public CY101 features (audio, haptic, SURF, vibro) stand in for the 2014 paper's own features; "
            "the 2014 baseline also had proprioception and colour features.",
        ]
        if config.classifier != "svm":
            out.append(
                f"Per-context classifier is {config.classifier} (the 2014 baseline used SVMs): "
                "chosen because it fused better on the public features (docs/deviations.md)."
            )
        return out


#: Columns of ``predictions.parquet``: fused rows (rule, behaviour or "all") and per-context rows.
PREDICTION_COLUMNS = ("rule", "group", "fold", "object", "trial", "truth", "predicted", "confidence")

#: A unit's output by (fold, behaviour, modality).
ByUnit = Mapping[tuple[int, str, str], UnitOutput]


def _spread_by_context(
    by_unit: ByUnit, contexts: Sequence[tuple[str, str]], folds: Sequence[int], value: str
) -> dict[str, Spread]:
    """``value`` (accuracy or reliability) of each context over its folds."""
    return {
        f"{b}/{m}": Spread.of(by_unit[(k, b, m)].values[value] for k in folds if (k, b, m) in by_unit)
        for b, m in contexts
    }


def _truth_by_item(outputs: Mapping[str, UnitOutput]) -> dict[tuple[str, int], str]:
    """The true label of every tested (object, trial)."""
    truth_of: dict[tuple[str, int], str] = {}
    for out in outputs.values():
        for o, t, y in zip(out.arrays["objects"], out.arrays["trials"], out.arrays["truth"], strict=True):
            truth_of[(str(o), int(t))] = str(y)
    return truth_of


def _fused_accuracies(
    by_unit: ByUnit,
    groups: Mapping[str, Sequence[tuple[str, str]]],
    folds: Sequence[int],
    *,
    rule: str,
    classes: np.ndarray,
    truth_of: Mapping[tuple[str, int], str],
    rows: dict[str, list[Any]] | None,
) -> dict[str, list[float]]:
    """Accuracy of ``rule``'s fusion of each group's contexts, one value per fold with a prediction.

    ``rows``, if given, collects every fused prediction.
    """
    per_group: dict[str, list[float]] = {g: [] for g in groups}
    for k in folds:
        for g, ctxs in groups.items():
            parts = [_fusion_part(by_unit[(k, b, m)]) for b, m in ctxs if (k, b, m) in by_unit]
            if not parts:
                continue
            items, fused = fuse_items(parts, rule=rule, classes=classes)
            predicted = classes[fused.argmax(axis=1)]
            truth = [truth_of[i] for i in items]
            per_group[g].append(accuracy(truth, predicted))
            if rows is not None:
                for (o, t), y, p, conf in zip(items, truth, predicted, fused.max(axis=1), strict=True):
                    _add_row(rows, (rule, g, k, o, t, y, p, float(conf)))
    return per_group


def _fusion_part(out: UnitOutput) -> tuple[list[tuple[str, int]], np.ndarray, float]:
    """One context's (item keys, probabilities, reliability), as :func:`fuse_items` takes them."""
    keys = [(str(o), int(t)) for o, t in zip(out.arrays["objects"], out.arrays["trials"], strict=True)]
    return keys, out.arrays["proba"], float(out.values["reliability"])


def _add_row(rows: dict[str, list[Any]], values: Sequence[Any]) -> None:
    for col, v in zip(rows, values, strict=True):
        rows[col].append(v)


def _add_context_rows(rows: dict[str, list[Any]], by_unit: ByUnit, classes: np.ndarray) -> None:
    """Each context's own predictions, as rows of rule "context"."""
    for (k, b, m), out in sorted(by_unit.items()):
        predicted = classes[out.arrays["proba"].argmax(axis=1)]
        for o, t, y, p, conf in zip(
            out.arrays["objects"],
            out.arrays["trials"],
            out.arrays["truth"],
            predicted,
            out.arrays["proba"].max(axis=1),
            strict=True,
        ):
            _add_row(rows, ("context", f"{b}/{m}", k, str(o), int(t), str(y), p, float(conf)))
