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
import zlib
from collections import OrderedDict
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from sensorimotor.data.dataset import ContextData, Dataset
from sensorimotor.errors import SensorimotorError
from sensorimotor.evaluation.results import Spread
from sensorimotor.experiments.base import Experiment, Summary, Unit, UnitOutput, register
from sensorimotor.experiments.config import ExperimentConfig, option
from sensorimotor.experiments.metrics.common import SpreadJSON
from sensorimotor.experiments.metrics.recognition import RecognitionMetrics, RuleAccuracy, RuleCalibration
from sensorimotor.experiments.options import auto_or, integer, names, number, one_of
from sensorimotor.experiments.requirements import Condition, KnownNames, Requirement, SelectedContexts
from sensorimotor.fusion.calibration import (
    ReliabilityRecord,
    apply_temperature,
    expected_calibration_error,
    fit_temperature,
    reliability_record,
)
from sensorimotor.fusion.weighted import FUSION_RULES
from sensorimotor.models.classifiers import CLASSIFIERS, make_classifier
from sensorimotor.optional import missing_extra
from sensorimotor.tasks.context_models import (
    STREAM_FEATURES,
    PartCounts,
    ProtocolSplitter,
    accuracy,
    class_codes,
    context_features,
    fold_counts,
    fold_features,
    fold_rows,
    fuse_items,
    run_context_fold,
    stacked_weights,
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

#: The fusion rules of ``recognition``: the reliability rules, and ``stacked`` (the weighted
#: product with weights learnt on the training folds' out-of-fold outputs).
RULES: dict[str, str] = dict(FUSION_RULES) | {
    "stacked": "sum of log probabilities, weights learnt on the training folds' out-of-fold outputs (NLL, ridge)"
}


#: Per-process cache of context feature matrices (or MiniRocket panels): the folds of a
#: context share them, and computing spectrograms of every audio stream once per fold would
#: dominate the run.
_FEATURE_CACHE: OrderedDict[tuple[int, str, str, int, str], ContextData] = OrderedDict()
_FEATURE_CACHE_SIZE = 8


def cached_context_features(
    dataset: Dataset, behavior: str, modality: str, n_bins: int, features: str = "binned"
) -> ContextData:
    """:func:`~sensorimotor.tasks.context_models.context_features`, computed once per context in a process.

    With ``features="minirocket"`` a context of streams holds its panel, which
    :func:`~sensorimotor.tasks.context_models.fold_features` fits on in each fold.
    """
    key = (id(dataset), behavior, modality, n_bins, features)
    if key in _FEATURE_CACHE:
        _FEATURE_CACHE.move_to_end(key)
        return _FEATURE_CACHE[key]
    data = context_features(dataset, behavior, modality, n_bins=n_bins, features=features)
    _FEATURE_CACHE[key] = data
    while len(_FEATURE_CACHE) > _FEATURE_CACHE_SIZE:
        _FEATURE_CACHE.popitem(last=False)
    return data


def featurised_unit(data: ContextData) -> UnitOutput:
    """A featurising unit's output: the context's interaction ids and feature matrix (or MiniRocket panel)."""
    assert data.X is not None
    return UnitOutput(
        values={"behavior": data.behavior, "modality": data.modality, "rows": len(data)},
        arrays={"ids": data.ids.astype(str), "X": data.X},
    )


def featurised_context(dataset: Dataset, behavior: str, modality: str, features: UnitOutput) -> ContextData:
    """The context's rows with the feature matrix of its featurising unit (:func:`featurised_unit`).

    Raises
    ------
    SensorimotorError
        The unit's rows are not the context's (a checkpoint of another dataset).
    """
    data = dataset.context(behavior, modality, kind="labels")
    if not np.array_equal(features.arrays["ids"], data.ids.astype(str)):
        raise SensorimotorError(
            f"the features of context {behavior}/{modality} are of other interactions than the dataset's: "
            "rerun with --fresh"
        )
    return replace(data, X=features.arrays["X"])


#: The deviation of ``features="minirocket"`` (docs/deviations.md), for ``recognition`` and ``active``.
MINIROCKET_DEVIATION = (
    "Contexts of streams use MiniRocket features (features=minirocket), an unsupervised transform fitted on each "
    "outer fold's training rows; the inner folds (reliabilities, hyperparameters) reuse that fold's featurizer "
    "(docs/deviations.md)."
)


def check_stream_features(features: str) -> None:
    """``features="minirocket"`` needs sktime (the peers extra): a one-line error before any work."""
    if features != "minirocket":
        return
    try:
        import sktime  # noqa: F401 - the featurizer names a changed sktime itself, at its first transform
    except ImportError as exc:
        raise missing_extra("peers", exc) from None


def _classes(dataset: Dataset, target: str) -> np.ndarray:
    if target == "object":
        return np.array(sorted(dataset.object_names), dtype=object)
    return np.array(sorted(dataset.categories), dtype=object)


#: The most out-of-fold training probabilities (items x classes) a fold unit keeps for its
#: fold's calibration and stacked weights: 1 Mi cells, 8 MB a context (262 items of 4,000
#: classes, 10,485 of 100). A temperature (one number) and a weight per context need no
#: more; beyond it, training outputs would grow as rows x classes in every unit, its
#: checkpoint and the calibration unit (1.15 GB a unit at 200,000 vectors of 4,000 objects).
CALIBRATION_CELLS = 1 << 20


def calibration_stride(n_rows: int, n_classes: int) -> int:
    """1 in how many training items :func:`calibration_items` keeps: 1 (all) unless items x classes exceed the bound.

    ``n_rows`` is the largest context's, so that every context keeps the same share.
    """
    return max(1, -(-n_rows * n_classes // CALIBRATION_CELLS))


def calibration_items(objects: np.ndarray, trials: np.ndarray, stride: int) -> np.ndarray:
    """Which rows' items (object, trial) calibrate: 1 in ``stride`` of them, by a hash of the item, not of the context.

    Every context keeps the same items (so they fuse), and a rerun the same (no draw).

    Parameters
    ----------
    objects, trials : ndarray of shape (n_rows,)
    stride : int
        >= 1; 1 keeps every row.

    Returns
    -------
    ndarray of bool, shape (n_rows,)
    """
    if stride <= 1:
        return np.ones(objects.shape[0], dtype=bool)
    hashes = np.array([zlib.crc32(f"{o}\x00{int(t)}".encode()) for o, t in zip(objects, trials, strict=True)],
                      dtype=np.int64)  # fmt: skip
    return hashes % stride == 0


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

    def add(self, counts: np.ndarray, where: Sequence[str]) -> None:
        """Count training folds in order: their rows of each class code, shape (n_parts, n_classes), and their places.

        Each fewest is the first part that has it, as counting the parts one at a time finds it.
        """
        parts = PartCounts.of(counts)
        if (i := _first_below(parts.rows, self.fewest_rows)) is not None:
            self.fewest_rows, self.fewest_rows_at = int(parts.rows[i]), where[i]
        if (i := _first_below(parts.classes, self.fewest_classes)) is not None:
            self.fewest_classes, self.fewest_classes_at = int(parts.classes[i]), where[i]
        rarest = np.where(parts.classes > 0, parts.per_class, sys.maxsize)  # a part without rows has no rarest
        if (i := _first_below(rarest, self.fewest_per_class)) is not None:
            self.fewest_per_class, self.fewest_per_class_at = int(rarest[i]), where[i]

    @classmethod
    def of(
        cls, dataset: Dataset, contexts: Sequence[tuple[str, str]], target: str, folds: int | None = None
    ) -> TrainingStats:
        """The folds of ``target``'s protocol (at most ``folds``) in every context, and the inner folds of each."""
        stats = cls()
        splitter = ProtocolSplitter(target, folds)
        for b, m in contexts:
            data = dataset.context(b, m, kind="labels")
            stats.contexts += 1
            try:
                counts = fold_counts(splitter, data, class_codes(data, target))
            except SensorimotorError:
                stats.unsplittable = f"{b}/{m}"
                return stats
            inner_at = f"{b}/{m} (an inner fold of the reliability estimate)"
            for outer, inner in zip(counts.outer, counts.inner, strict=True):
                # As run_context_fold: with fewer than two inner folds it skips the reliability estimate.
                if inner.shape[0] < 2:
                    inner = inner[:0]
                stats.add(np.vstack([outer[None], inner]), [f"{b}/{m}"] + [inner_at] * inner.shape[0])
        return stats


def _first_below(values: np.ndarray, bound: int) -> int | None:
    """The index of the first of the smallest ``values`` if it is below ``bound``, else None."""
    if not values.size:
        return None
    i = int(values.argmin())
    return i if int(values[i]) < bound else None


def c_option() -> Any:
    """The ``C`` option of the generic tools (``recognition``, ``active``): ``"auto"`` or a number > 0."""
    return option(
        "auto",
        'inverse regularisation of svm and logreg ("auto": chosen per context by the inner folds)',
        auto_or(number(0, closed="neither"), "a number > 0"),
    )


def k_option() -> Any:
    """The ``k`` option of the generic tools: ``"auto"`` or an integer >= 1."""
    return option(
        "auto",
        'neighbours of knn ("auto": chosen per context by the inner folds)',
        auto_or(integer(1), "an integer >= 1"),
    )


@dataclass(frozen=True)
class RecognitionConfig(ExperimentConfig):
    """Options of :class:`RecognitionExperiment`."""

    target: str = option(
        "category", '"category": object-fold CV; "object": trial-fold CV', one_of(("object", "category"))
    )
    classifier: str = option(
        "logreg", "per-context classifier (models.classifiers.CLASSIFIERS)", one_of(sorted(CLASSIFIERS))
    )
    folds: int | None = option(
        None,
        "most outer folds: None = the protocol's (one per trial, or per object of a category); N deals the trials "
        "(objects) into N folds, and again inside the training rows",
        integer(2, none=True),
    )
    C: float | str = c_option()
    k: int | str = k_option()
    calibration: str = option(
        "temperature",
        '"temperature": each fused posterior divided by a temperature fitted on the training folds\' '
        'out-of-fold fused scores; "none": as fused',
        one_of(("temperature", "none")),
    )
    fusion: str = option(
        "stacked",
        "fusion rule of accuracy_by_behavior and accuracy_all_behaviors (accuracy_by_rule has every rule; "
        "stacked: the weighted product with weights learnt on the training folds' out-of-fold outputs)",
        one_of(sorted(RULES)),
    )
    behaviors: list[str] | None = option(None, "behaviours to use (None: all)", names(none=True, empty=False))
    modalities: list[str] | None = option(None, "modalities to use (None: all)", names(none=True, empty=False))
    max_behaviors: int | None = option(
        None, "keep only the first N selected behaviours (None: all)", integer(1, none=True), quick=3
    )
    stream_bins: int = option(
        10, "temporal bins for contexts that hold streams rather than feature vectors", integer(1)
    )
    features: str = option(
        "binned",
        'features of contexts that hold streams (feature-vector contexts keep theirs): "binned" (stream_bins), '
        'or "minirocket", fitted per fold on its training rows (the peers extra)',
        one_of(tuple(STREAM_FEATURES)),
    )


@register
class RecognitionExperiment(Experiment[RecognitionConfig, RecognitionMetrics]):
    """Per-context models and their fusion; see the module docstring."""

    name = "recognition"
    summary = "object/category recognition: one model per (behaviour, modality), fused across contexts"
    paper = "sinapov2011 protocol; Sinapov et al. 2014 baseline for CY101 categories"

    def requirements(self) -> tuple[Requirement, ...]:
        return (
            KnownNames("behaviors", "behavior"),
            KnownNames("modalities", "modality"),
            SelectedContexts(
                self._contexts,
                options="behaviors/modalities/max_behaviors",
                fix="--set behaviors=null --set modalities=null to use every context",
            ),
            Condition(
                "folds",
                "the protocol's folds (object folds within categories, or trial folds) and training folds "
                "that the classifier can fit: two classes, k rows for knn, calibration rows for svm",
                self._fold_problem,
            ),
        )

    def check_config(self, dataset: Dataset, config: RecognitionConfig) -> None:
        check_stream_features(config.features)

    def _fold_problem(self, dataset: Dataset, config: RecognitionConfig) -> str | None:
        """Why some fold cannot be set up or fitted (one line), else None."""
        stats = TrainingStats.of(dataset, self._contexts(dataset, config), config.target, config.folds)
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
        if config.classifier == "knn" and isinstance(config.k, int) and config.k > stats.fewest_rows:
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

    def units(self, dataset: Dataset, config: RecognitionConfig) -> list[Unit]:
        # A context of streams is featurised once, by a unit of its own that its folds need: on
        # any backend each stream is read and featurised once, not once per worker.
        # The folds come a fold at a time, each followed by its calibration (which needs every
        # context's unit of the fold): a fold's outputs are then let go before the next
        # fold's are made, rather than all held until the last context is done.
        featurise: list[Unit] = []
        contexts = self._contexts(dataset, config)
        labels = {c: dataset.context(*c, kind="labels") for c in contexts}  # each context's index read once
        splitter = ProtocolSplitter(config.target, config.folds)
        n_folds = {c: splitter.fold_labels(data)[1] for c, data in labels.items()}
        rows = max((data.objects.shape[0] for data in labels.values()), default=0)
        stride = calibration_stride(rows, _classes(dataset, config.target).shape[0])
        bounded = {"calibration_stride": stride} if stride > 1 else {}
        needs: dict[tuple[str, str], tuple[str, ...]] = {}
        for b, m in contexts:
            needs[(b, m)] = ()
            if not dataset.modality_specs[m].has_features:
                featurise.append(Unit(f"features-{b}-{m}", {"featurise": True, "behavior": b, "modality": m}))
                needs[(b, m)] = (featurise[-1].key,)
        out = []
        for k in range(max(n_folds.values(), default=0)):
            fold = [
                Unit(f"fold{k}-{b}-{m}", {"fold": k, "behavior": b, "modality": m} | bounded, needs=needs[(b, m)])
                for b, m in contexts
                if k < n_folds[(b, m)]
            ]
            # the fold's calibration and stacked weights, from its context units' training outputs
            needed = tuple(u.key for u in fold)
            out += [*fold, Unit(f"calibrate-fold{k}", {"calibrate": k}, needs=needed, reads=TRAINING_ARRAYS)]
        return featurise + out

    def run_unit(
        self, dataset: Dataset, config: RecognitionConfig, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        if "calibrate" in unit.params:
            return self._calibration_unit(dataset, config, inputs)
        b, m = unit.params["behavior"], unit.params["modality"]
        if "featurise" in unit.params:
            return featurised_unit(context_features(dataset, b, m, n_bins=config.stream_bins, features=config.features))
        k = int(unit.params["fold"])
        splitter = ProtocolSplitter(config.target, config.folds)
        features = inputs.get(f"features-{b}-{m}")
        data = (
            cached_context_features(dataset, b, m, config.stream_bins, config.features)
            if features is None
            else featurised_context(dataset, b, m, features)
        )
        # A MiniRocket panel is fitted on this fold's training rows, as run_context_fold splits them.
        train, _ = fold_rows(data, splitter, k)
        data, _ = fold_features(data, rate=dataset.modality_specs[m].rate, train_rows=train, seed=seed)
        classes = _classes(dataset, config.target)
        params = {"C": config.C} if config.classifier in ("svm", "logreg") else {"k": config.k}
        stride = int(unit.params.get("calibration_stride", 1))
        res = run_context_fold(
            data,
            target=config.target,
            fold=k,
            classes=classes,
            classifier=config.classifier,
            classifier_params=params,
            seed=seed,
            splitter=splitter,
            keep=None if stride == 1 else calibration_items(data.objects, data.trials, stride),
        )
        truth = data.labels(config.target)[res.test_rows]  # type: ignore[arg-type]
        return UnitOutput(
            values={
                "accuracy": accuracy(truth, classes[res.proba.argmax(axis=1)]),
                "reliability": res.reliability,
                "selected": dict(res.selected),
                "behavior": b,
                "modality": m,
            },
            arrays={
                "objects": data.objects[res.test_rows].astype(str),
                "trials": data.trials[res.test_rows],
                "truth": truth.astype(str),
                "proba": res.proba,
                "train_objects": data.objects[res.train_rows].astype(str),
                "train_trials": data.trials[res.train_rows],
                "train_proba": res.oof_proba,
            },
        )

    def _calibration_unit(
        self, dataset: Dataset, config: RecognitionConfig, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        """Per fusion rule and group, the temperature that calibrates the fold's fused training outputs.

        The contexts' out-of-fold outputs of the fold's training items (each from a model that
        did not see the item) are fused by every rule, as the test items will be, and a
        temperature is fitted to them (:func:`~sensorimotor.fusion.calibration.fit_temperature`):
        no test item takes part. On a dataset of more items x classes than
        :data:`CALIBRATION_CELLS`, the items are those of :func:`calibration_items`, the same in
        every context.
        """
        classes = _classes(dataset, config.target)
        code = {c: i for i, c in enumerate(classes.tolist())}
        answer = (
            {o: o for o in dataset.object_names}
            if config.target == "object"
            else {o: info.category for o, info in dataset.objects.items()}
        )
        groups = _groups([(str(o.values["behavior"]), str(o.values["modality"])) for o in inputs.values()])
        by_context = {(str(o.values["behavior"]), str(o.values["modality"])): o for o in inputs.values()}
        temperatures: dict[str, dict[str, float]] = {rule: {} for rule in FUSION_RULES}
        stacked: dict[str, dict[str, float]] = {}
        for g, ctxs in groups.items():
            kept = [(c, _training_part(by_context[c])) for c in ctxs]
            kept = [(c, p) for c, p in kept if p[0]]
            parts = [p for _, p in kept]
            for rule in FUSION_RULES:
                temperatures[rule][g] = 1.0
                if parts:
                    items, fused = fuse_items(parts, rule=rule, classes=classes)
                    truth = np.array([code[answer[o]] for o, _ in items], dtype=np.int64)
                    temperatures[rule][g] = fit_temperature(np.log(np.clip(fused, 1e-12, 1.0)), truth)
            truth_of = {item: code[answer[item[0]]] for keys, _, _ in parts for item in keys}
            weights = stacked_weights(parts, truth_of, n_classes=classes.shape[0],
                                      temperature=temperatures["weighted-product"][g])  # fmt: skip
            stacked[g] = {f"{b}/{m}": float(w) for ((b, m), _), w in zip(kept, weights, strict=True)}
        return UnitOutput(values={"temperature": temperatures, "stacked": stacked})

    def summarize(
        self, dataset: Dataset, config: RecognitionConfig, outputs: Mapping[str, UnitOutput]
    ) -> Summary[RecognitionMetrics]:
        # Fusion here only combines the units' probabilities with their reliabilities and
        # applies the calibration units' temperatures (no fitting). A fold at a time: each
        # unit's output is read once, and only one fold's probabilities are held.
        classes = _classes(dataset, config.target)
        units = [u for u in self.units(dataset, config) if "fold" in u.params]
        folds = sorted({int(u.params["fold"]) for u in units})
        contexts = self._contexts(dataset, config)
        groups = _groups(contexts)
        temperatures: dict[int, Any] = {
            k: outputs[f"calibrate-fold{k}"].values["temperature"] if config.calibration == "temperature" else {}
            for k in folds
        }
        stacked = {k: outputs[f"calibrate-fold{k}"].values["stacked"] for k in folds}

        def key_of(u: Unit) -> tuple[int, str, str]:
            return int(u.params["fold"]), str(u.params["behavior"]), str(u.params["modality"])

        rows: dict[str, list[Any]] = {k: [] for k in PREDICTION_COLUMNS}
        context_rows: dict[str, list[Any]] = {k: [] for k in PREDICTION_COLUMNS}
        values: dict[tuple[int, str, str], Mapping[str, Any]] = {}
        per_group: dict[str, dict[str, list[float]]] = {rule: {g: [] for g in groups} for rule in RULES}
        answers: dict[str, _Answers] = {rule: _Answers() for rule in RULES}
        for k in folds:
            by_unit = {key_of(u): outputs[u.key] for u in units if u.params["fold"] == k}
            values.update({key: out.values for key, out in by_unit.items()})
            truth_of = _truth_by_item(by_unit.values())
            for rule in RULES:  # a group's fusion at a time
                for g, fused in _fused_groups(by_unit, groups, k, rule=rule, classes=classes, truth_of=truth_of,
                                              temperatures=temperatures, stacked=stacked):  # fmt: skip
                    items, truth, proba, _ = fused
                    predicted = classes[proba.argmax(axis=1)]
                    if rule == config.fusion:
                        for (o, t), y, p, conf in zip(items, truth, predicted, proba.max(axis=1), strict=True):
                            _add_row(rows, (rule, g, k, o, t, y, p, float(conf)))
                    per_group[rule][g].append(accuracy(truth, predicted))
                    if g == "all":
                        answers[rule].add(fused, classes)
            # Per-context rows too, so every prediction can be inspected.
            _add_context_rows(context_rows, by_unit, classes)
        for col, column in context_rows.items():
            rows[col] += column
        by_rule: dict[str, RuleAccuracy] = {
            rule: {
                "by_behavior": {g: Spread.json_of(v) for g, v in per_group[rule].items() if g != "all"},
                "all_behaviors": Spread.json_of(per_group[rule]["all"]),
            }
            for rule in RULES
        }
        calibration = {rule: answers[rule].metrics(folds, temperatures, rule) for rule in RULES}
        primary = by_rule[config.fusion]
        metrics: RecognitionMetrics = {
            "target": config.target,
            "chance": 1.0 / len(classes),
            "n_classes": len(classes),
            "n_folds": len(folds),
            "accuracy_by_context": _spread_by_context(values, contexts, folds, "accuracy"),
            "reliability_by_context": _spread_by_context(values, contexts, folds, "reliability"),
            "accuracy_by_behavior": primary["by_behavior"],
            "accuracy_all_behaviors": primary["all_behaviors"],
            "accuracy_by_rule": by_rule,
            "calibration": config.calibration,
            "ece_all_behaviors": calibration[config.fusion]["ece"],
            "calibration_by_rule": calibration,
            "selected_params": selected_params({u.key: UnitOutput(values[key_of(u)], {}) for u in units}),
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
        if config.features == "minirocket":
            out.append(MINIROCKET_DEVIATION)
        return out


#: Columns of ``predictions.parquet``: fused rows (rule, behaviour or "all") and per-context rows.
PREDICTION_COLUMNS = ("rule", "group", "fold", "object", "trial", "truth", "predicted", "confidence")

#: A unit's output by (fold, behaviour, modality).
ByUnit = Mapping[tuple[int, str, str], UnitOutput]


def _spread_by_context(
    values: Mapping[tuple[int, str, str], Mapping[str, Any]],
    contexts: Sequence[tuple[str, str]],
    folds: Sequence[int],
    value: str,
) -> dict[str, SpreadJSON]:
    """``value`` (accuracy or reliability) of each context over its folds, from the units' values by (fold, context)."""
    return {
        f"{b}/{m}": Spread.json_of(values[(k, b, m)][value] for k in folds if (k, b, m) in values)
        for b, m in contexts
    }


def _truth_by_item(outputs: Iterable[UnitOutput]) -> dict[tuple[str, int], str]:
    """The true label of every (object, trial) the units tested."""
    truth_of: dict[tuple[str, int], str] = {}
    for out in outputs:
        for o, t, y in zip(out.arrays["objects"], out.arrays["trials"], out.arrays["truth"], strict=True):
            truth_of[(str(o), int(t))] = str(y)
    return truth_of


#: A fold's fused predictions of one group: (items, truth, calibrated probabilities, as fused).
FusedFold = tuple[list[tuple[str, int]], list[str], np.ndarray, np.ndarray]


def _groups(contexts: Sequence[tuple[str, str]]) -> dict[str, list[tuple[str, str]]]:
    """The fusion groups: each behaviour's contexts, and ``"all"`` of them."""
    behaviors = list(dict.fromkeys(b for b, _ in contexts))
    groups: dict[str, list[tuple[str, str]]] = {b: [c for c in contexts if c[0] == b] for b in behaviors}
    groups["all"] = list(contexts)
    return groups


def _fused_groups(
    by_unit: ByUnit,
    groups: Mapping[str, Sequence[tuple[str, str]]],
    k: int,
    *,
    rule: str,
    classes: np.ndarray,
    truth_of: Mapping[tuple[str, int], str],
    temperatures: Mapping[int, Mapping[str, Mapping[str, float]]],
    stacked: Mapping[int, Mapping[str, Mapping[str, float]]],
) -> Iterator[tuple[str, FusedFold]]:
    """``rule``'s fusion of each group's contexts in fold ``k`` (groups with a prediction), one group at a time.

    A fold's calibration temperature of the rule and group (none: 1) divides the fused
    log-probabilities; the arg-max, so the accuracy, is the uncalibrated one's. ``stacked``
    is the weighted product with the fold's learnt weights (calibrated by their scale).
    """
    for g, ctxs in groups.items():
        parts = [_fusion_part(by_unit[(k, b, m)]) for b, m in ctxs if (k, b, m) in by_unit]
        if not parts:
            continue
        if rule == "stacked":
            weights = stacked[k][g]
            parts = [(keys, p, weights.get(f"{b}/{m}", 0.0)) for (keys, p, _), (b, m) in
                     zip(parts, [c for c in ctxs if (k, *c) in by_unit], strict=True)]  # fmt: skip
            items, fused = fuse_items(parts, rule="weighted-product", classes=classes)
            yield g, (items, [truth_of[i] for i in items], fused, fused)
            continue
        items, fused = fuse_items(parts, rule=rule, classes=classes)
        temperature = float(temperatures.get(k, {}).get(rule, {}).get(g, 1.0))
        calibrated = fused if temperature == 1.0 else apply_temperature(np.log(np.clip(fused, 1e-12, 1.0)),
                                                                        temperature)  # fmt: skip
        yield g, (items, [truth_of[i] for i in items], calibrated, fused)


class _Answers:
    """The all-contexts posterior's answers over the folds, calibrated and as fused (what its calibration reads)."""

    def __init__(self) -> None:
        self.confidence: list[np.ndarray] = []
        self.correct: list[np.ndarray] = []
        self.raw_confidence: list[np.ndarray] = []
        self.raw_correct: list[np.ndarray] = []

    def add(self, fused: FusedFold, classes: np.ndarray) -> None:
        """A fold's fused ``"all"`` group."""
        _, truth, calibrated, raw = fused
        labels = np.asarray(truth, dtype=object)
        for proba, confidence, correct in ((calibrated, self.confidence, self.correct),
                                           (raw, self.raw_confidence, self.raw_correct)):  # fmt: skip
            confidence.append(proba.max(axis=1))
            correct.append(classes[proba.argmax(axis=1)] == labels)

    def metrics(
        self, folds: Sequence[int], temperatures: Mapping[int, Mapping[str, Mapping[str, float]]], rule: str
    ) -> RuleCalibration:
        """ECE and reliability bins of the all-contexts posterior, calibrated and as fused, over every test item."""
        ece, confidence, bins = _posterior_calibration(np.concatenate(self.confidence), np.concatenate(self.correct))
        raw_ece, raw_confidence, raw_bins = _posterior_calibration(
            np.concatenate(self.raw_confidence), np.concatenate(self.raw_correct)
        )
        return {
            "ece": ece,
            "mean_confidence": confidence,
            "bins": bins,
            "uncalibrated_ece": raw_ece,
            "uncalibrated_mean_confidence": raw_confidence,
            "uncalibrated_bins": raw_bins,
            "accuracy": float(np.mean(np.concatenate(self.correct))),
            "temperature": Spread.json_of(
                float(temperatures[k].get(rule, {}).get("all", 1.0)) if temperatures.get(k) else 1.0 for k in folds
            ),
        }


def _posterior_calibration(conf: np.ndarray, correct: np.ndarray) -> tuple[float, float, ReliabilityRecord]:
    """The ECE, mean confidence and reliability bins of answers of confidence ``conf`` (n_items,), right or not."""
    return expected_calibration_error(conf, correct), float(conf.mean()), reliability_record(conf, correct)


def selected_params(outputs: Mapping[str, UnitOutput]) -> dict[str, dict[str, dict[str, float]]]:
    """The hyperparameters chosen inside the training folds, by context and fold (empty: none was "auto").

    ``outputs`` are context units keyed ``fold<k>-...`` whose values hold ``behavior``,
    ``modality`` and ``selected`` (``recognition``'s and ``active``'s); other units are skipped.
    """
    out: dict[str, dict[str, dict[str, float]]] = {}
    for key, o in sorted(outputs.items()):
        if o.values.get("selected"):
            fold = key.partition("-")[0]
            out.setdefault(f"{o.values['behavior']}/{o.values['modality']}", {})[fold] = dict(o.values["selected"])
    return out


#: The arrays of a fold unit's output that its fold's calibration reads (the test items' are not sent).
TRAINING_ARRAYS = ("train_objects", "train_trials", "train_proba")


def _training_part(out: UnitOutput) -> tuple[list[tuple[str, int]], np.ndarray, float]:
    """One context's out-of-fold training outputs (rows with outputs only), as :func:`fuse_items` takes them."""
    proba = out.arrays["train_proba"]
    keep = np.isfinite(proba).all(axis=1)
    keys = [(str(o), int(t)) for o, t, k in zip(out.arrays["train_objects"], out.arrays["train_trials"], keep,
                                                strict=True) if k]  # fmt: skip
    return keys, proba[keep], float(out.values["reliability"])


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
