"""``sinapov2016``: learning to order objects by weight, height and width.

Sinapov, Khante, Svetlik & Stone (2016), methods.md section 4. Per context (behaviour,
modality) every trial becomes one feature vector: a stream is the mean of each channel in
``n_bins`` equal time bins (:func:`~sensorimotor.features.temporal.temporal_bin_means`),
or its last sample for the ``end_value_modalities`` (the paper's end finger positions);
stored feature vectors are used as they are. Vectors are reduced by PCA to
``pca_variance`` of their variance (the authors' code), and each context's kNN-count
similarity ``R^c`` (k = 25) gives an order of the objects by the Kemp-Tenenbaum chain form
and by spectral seriation (:mod:`sensorimotor.models.structural_form`).

Grounding and evaluation (:mod:`sensorimotor.tasks.ordering`): a series of objects is
described by its distance to every context's order. Per concept and run, 50 positive
series (every step up by more than the concept's threshold) and 50 negative ones
(direction changes) of length 5 are drawn, and k-NN, a quadratic-kernel SVM and an entropy
decision tree are scored by 5-fold CV (Table 1), averaged over ``n_runs`` runs. Also:
the tree's accuracy as the threshold changes (Fig. 5), object insertion into 500 series
per concept (Fig. 6), the discovered orders with each cluster's property means (Fig. 4),
and, beyond the paper, both discovery methods compared in recognition accuracy and in
Spearman's rho with the true property (and in insertion, on the same tasks), recognition
of series of other lengths (the distance per object pair, so that one tree serves every
length), and insertion with and without the concept given.

One unit per context does the (costly) order discovery. The grounding units need every
order unit: per concept, Table 1 in chunks of runs, one unit per threshold of the sweep, per
insertion model set and per test length, and one unit relating the orders to the properties.
They draw their series from the run's seed and a tag naming the series (so insertion and the
length test draw Table 1's training series again rather than wait for it), and
:meth:`Sinapov2016Experiment.summarize` only aggregates their outputs.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from sklearn.base import clone
from sklearn.decomposition import PCA

from sensorimotor.data.dataset import Dataset
from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.evaluation.results import Spread
from sensorimotor.experiments._sinapov2016_paper import (
    PAPER_INSERTION_WITHIN_ONE,
    PAPER_TABLE1,
    PAPER_THRESHOLDS,
    PAPER_TREE_CONTEXTS,
    paper_threshold,
    shape_checks,
)
from sensorimotor.experiments._streams import fill_missing_samples
from sensorimotor.experiments.base import Experiment, Summary, Unit, UnitOutput, register
from sensorimotor.experiments.config import ExperimentConfig, option
from sensorimotor.experiments.metrics.sinapov2016 import (
    ClusterMeans,
    ExampleOrder,
    Sinapov2016Metrics,
    SpreadJSON,
    SweepRow,
    TreeContexts,
)
from sensorimotor.experiments.options import (
    flag,
    integer,
    mapping,
    names,
    number,
    number_list,
    one_of,
)
from sensorimotor.experiments.requirements import (
    Condition,
    DistinctValues,
    KnownNames,
    NumericProperties,
    Requirement,
    SelectedContexts,
)
from sensorimotor.features.temporal import temporal_bin_means
from sensorimotor.seeding import derive_seed
from sensorimotor.tasks.ordering import (
    DISCOVERY_METHODS,
    ORDER_CLASSIFIERS,
    count_increasing_series,
    discover_order,
    insert_objects,
    knn_count_similarity,
    make_order_classifier,
    recognition_accuracy,
    sample_series,
    series_distances,
    spearman_by_context,
)

#: Table 1 runs per recognition unit (a unit of 10 runs takes seconds; more units, more parallel).
RUNS_PER_UNIT = 10


@dataclass(frozen=True)
class Sinapov2016Config(ExperimentConfig):
    """The options of ``sinapov2016``: contexts, features, order discovery, grounding and its evaluation."""

    behaviors: list[str] | None = option(
        None, "behaviours (None: every one of the dataset but skip_behaviors)", names(none=True, empty=False)
    )
    skip_behaviors: list[str] | None = option(["look"], "behaviours left out when behaviors is None", names(none=True))
    modalities: list[str] | None = option(None, "modalities (None: all)", names(none=True, empty=False))
    only_in: dict[str, list[str]] | None = option(
        {"fingers": ["grasp"]},
        "modalities used only in some behaviours (the paper: finger positions of grasp only)",
        mapping(names(), none=True),
    )
    end_value_modalities: list[str] | None = option(
        ["fingers"],
        "stream modalities summarised by their last sample (end finger positions) instead of bins",
        names(none=True),
    )
    n_bins: int = option(10, "temporal bins per stream channel", integer(1))
    standardize: bool = option(
        False,
        "z-score every feature dimension over the context's trials first (the paper: raw features, so the "
        "dimensions with the largest spread dominate the L2 distances)",
        flag(),
    )
    pca_variance: float | None = option(
        0.975, "PCA to this share of variance before the kNN counts (None: no PCA)",
        number(0, 1, closed="right", none=True),
    )  # fmt: skip
    k: int = option(25, "neighbours per trial in the kNN-count similarity", integer(1))
    methods: list[str] = option(
        list(DISCOVERY_METHODS), "discovery methods run per context", names(DISCOVERY_METHODS, empty=False)
    )
    main_method: str = option("structural", "the discovery method the paper's results use", one_of(DISCOVERY_METHODS))
    chain_features: float = option(1000.0, "Kemp-Tenenbaum chain form: virtual features m", number(0, closed="neither"))
    chain_prior_mean: float = option(
        0.4, "chain form: prior mean of the edge lengths and of 1/sigma", number(0, closed="neither")
    )
    chain_cluster_cost: float = option(3.0, "chain form: log cost of each extra cluster", number(0))
    chain_tol: float = option(0.01, "chain form: stopping gain (nats)", number(0))
    # --quick searches less (one seed pair, one reversal pass): the chain form is most of the run's time.
    chain_seed_pairs: int = option(4, "chain form: random seed pairs per split", integer(1), quick=1)
    chain_reversal_passes: int = option(
        5, "chain form: block-reversal (2-opt) passes of the search (0: splits and single-object moves only)",
        integer(0), quick=1,
    )  # fmt: skip
    concepts: list[str] | None = option(
        None, "concepts (None: weight, width, height where the dataset has them)", names(none=True, empty=False)
    )
    thresholds: dict[str, float] | None = option(
        None, "each concept's threshold in the data's units (None: the paper's 50 g, 15 mm, 50 mm converted)",
        mapping(number(0), none=True),
    )  # fmt: skip
    sweep_factors: list[float] = option(
        [0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0],
        "Fig. 5: thresholds as multiples of each concept's threshold",
        number_list(0, empty=False),
    )
    series_length: int = option(5, "objects per series", integer(3))
    n_positive: int = option(50, "positive series per data set", integer(1))
    n_negative: int = option(50, "negative series per data set", integer(1))
    n_folds: int = option(5, "CV folds of order recognition", integer(2))
    n_runs: int = option(100, "Table 1: runs averaged", integer(1), quick=3)
    n_sweep_runs: int = option(20, "Fig. 5: runs averaged per threshold", integer(1), quick=2)
    classifiers: list[str] = option(
        list(ORDER_CLASSIFIERS), "classifiers of Table 1", names(ORDER_CLASSIFIERS, empty=False)
    )
    knn_k: int = option(1, "k of k-NN (WEKA IBk's default 1)", integer(1))
    n_insertion_tasks: int = option(500, "insertion: tasks per concept", integer(1), quick=20)
    n_insertion_models: int = option(5, "insertion: trained model sets the tasks are split over", integer(1), quick=2)
    # Lengths below 3 have no negatives that change direction (as series_length).
    test_lengths: list[int] = option(
        [3, 4, 6, 7], "beyond the paper: series of other lengths recognised by trees trained on series_length",
        number_list(3, integral=True),
    )  # fmt: skip
    n_length_runs: int = option(20, "runs averaged per test length", integer(1), quick=2)

    def __post_init__(self) -> None:
        # Options that must agree with each other: one line at once, before the data is read.
        if self.main_method not in self.methods:
            raise InvalidOptionError("main_method", self.main_method, self.methods)
        if "tree" not in self.classifiers:
            raise SensorimotorError("classifiers: 'tree' is needed (threshold sweep, insertion and tree contexts)")
        for key in ("n_positive", "n_negative"):
            if int(getattr(self, key)) < int(self.n_folds):
                raise SensorimotorError(f"{key}={getattr(self, key)}: expected at least n_folds={self.n_folds} series")


def insertion_model_sets(n_tasks: int, n_models: int) -> list[tuple[int, int, int]]:
    """The insertion tasks of one concept split over model sets: ``(model set, first task, tasks)``.

    Sets that get no task (more sets than tasks) are left out.
    """
    out = []
    first = 0
    for j in range(n_models):
        count = n_tasks // n_models + (1 if j < n_tasks % n_models else 0)
        if count:
            out.append((j, first, count))
            first += count
    return out


@register
class Sinapov2016Experiment(Experiment[Sinapov2016Config, Sinapov2016Metrics]):
    """Order discovery, grounding, recognition and insertion; see the module docstring."""

    name = "sinapov2016"
    summary = (
        "learning to order objects: kNN-count similarity, chain-form (Kemp-Tenenbaum) and spectral orders per "
        "context, order recognition (Table 1), threshold sweep (Fig 5), insertion (Fig 6)"
    )
    paper = (
        "Sinapov, Khante, Svetlik, Stone (2016), Learning to Order Objects Using Haptic and Proprioceptive "
        "Exploratory Behaviors"
    )

    # -- what the run is made of -----------------------------------------------------------

    def _contexts(self, dataset: Dataset, config: Sinapov2016Config) -> list[tuple[str, str]]:
        behaviors = config.behaviors
        skip = set(config.skip_behaviors or [])
        mods = config.modalities
        only_in = dict(config.only_in or {})
        out = []
        for b, m in dataset.contexts():
            if (behaviors is not None and b not in behaviors) or (behaviors is None and b in skip):
                continue
            if mods is not None and m not in mods:
                continue
            if m in only_in and b not in only_in[m]:
                continue
            out.append((b, m))
        return out

    def _order_keys(self, dataset: Dataset, config: Sinapov2016Config) -> list[str]:
        return [f"order-{b}-{m}" for b, m in self._contexts(dataset, config)]

    def _concepts(self, dataset: Dataset, config: Sinapov2016Config) -> list[str]:
        if config.concepts is not None:
            return list(config.concepts)
        return [c for c in ("weight", "width", "height") if c in dataset.property_specs]

    def _thresholds(self, dataset: Dataset, config: Sinapov2016Config) -> dict[str, float]:
        given = dict(config.thresholds or {})
        out = {}
        for c in self._concepts(dataset, config):
            if c in given:
                out[c] = float(given[c])
                continue
            t = paper_threshold(c, dataset.property_specs[c].unit)
            if t is None:
                raise SensorimotorError(
                    f"thresholds: concept {c!r} (unit {dataset.property_specs[c].unit!r}) has no paper threshold to "
                    "convert; give one with --set thresholds='{\"" + c + "\": VALUE}'"
                )
            out[c] = t
        return out

    def _values(self, dataset: Dataset, concept: str) -> np.ndarray:
        vals = dataset.property_values(concept)
        return np.array([float(vals.get(o, np.nan)) for o in dataset.object_names], dtype=np.float64)  # type: ignore[arg-type]

    def requirements(self) -> tuple[Requirement, ...]:
        return (
            KnownNames("behaviors", "behavior"),
            KnownNames("modalities", "modality"),
            SelectedContexts(self._contexts, options="behaviors/skip_behaviors/modalities/only_in"),
            NumericProperties(
                self._concepts,
                option="concepts",
                default="by default weight, width and height, where the objects have them",
            ),
            Condition("thresholds", "a threshold for every concept, in its unit", self._thresholds_problem),
            DistinctValues(
                self._concepts,
                lambda c: c.series_length,
                because="the objects of one series, series_length",
                fix="--set series_length=N (at least 3), or concepts",
            ),
            Condition(
                "series",
                "a series of series_length objects increasing by more than the threshold, per concept",
                self._series_problem,
            ),
        )

    def _thresholds_problem(self, dataset: Dataset, config: Sinapov2016Config) -> str | None:
        concepts = self._concepts(dataset, config)
        # A threshold of a concept not studied would be silently ignored.
        unknown = [c for c in config.thresholds or {} if c not in concepts]
        if unknown:
            return (
                f"thresholds: {', '.join(map(repr, unknown))} is not among the concepts studied "
                f"({', '.join(concepts) or 'none'}); --set thresholds or concepts"
            )
        given = dict(config.thresholds or {})
        for c in concepts:
            spec = dataset.property_specs.get(c)
            if spec is not None and spec.type == "number" and c not in given and paper_threshold(c, spec.unit) is None:
                return (
                    f"thresholds: concept {c!r} (unit {spec.unit!r}) has no paper threshold to convert; give one "
                    "with --set thresholds='{\"" + c + "\": VALUE}'"
                )
        return None

    def _series_problem(self, dataset: Dataset, config: Sinapov2016Config) -> str | None:
        L = config.series_length
        given = dict(config.thresholds or {})
        for c in self._concepts(dataset, config):
            spec = dataset.property_specs.get(c)
            t = None if spec is None else given.get(c, paper_threshold(c, spec.unit))
            if spec is None or spec.type != "number" or t is None:
                continue  # NumericProperties and the thresholds say why
            values = self._values(dataset, c)
            if np.unique(values[np.isfinite(values)]).size < L:
                continue  # DistinctValues says so
            if count_increasing_series(values, L, float(t)) < 1:
                return (
                    f"thresholds: no series of {L} objects increases in {c} by more than {float(t):g} "
                    f"{spec.unit} at every step; lower thresholds[{c!r}] (--set thresholds='{{\"{c}\": VALUE}}')"
                )
        return None

    def units(self, dataset: Dataset, config: Sinapov2016Config) -> list[Unit]:
        """One order unit per context, then the grounding units, each needing every order unit.

        Per concept: Table 1 in chunks of :data:`RUNS_PER_UNIT` runs, one unit per threshold of
        the sweep, per insertion model set and per test length; and one unit relating the
        orders to the properties.
        """
        orders = [Unit(f"order-{b}-{m}", {"behavior": b, "modality": m}) for b, m in self._contexts(dataset, config)]
        needs = tuple(u.key for u in orders)
        out = [*orders, Unit("properties", {"kind": "properties"}, needs)]
        for c in self._concepts(dataset, config):
            for start in range(0, config.n_runs, RUNS_PER_UNIT):
                stop = min(start + RUNS_PER_UNIT, config.n_runs)
                params = {"kind": "recognition", "concept": c, "start": start, "stop": stop}
                out.append(Unit(f"recognition-{c}-runs{start}-{stop - 1}", params, needs))
            for i, f in enumerate(config.sweep_factors):
                out.append(Unit(f"sweep-{c}-{i}", {"kind": "sweep", "concept": c, "factor": f}, needs))
            for j, first, count in insertion_model_sets(config.n_insertion_tasks, config.n_insertion_models):
                params = {"kind": "insertion", "concept": c, "model_set": j, "first_task": first, "count": count}
                out.append(Unit(f"insertion-{c}-{j}", params, needs))
            for i, length in enumerate(config.test_lengths):
                out.append(Unit(f"length-{c}-{i}", {"kind": "length", "concept": c, "length": length}, needs))
        return out

    def run_unit(
        self, dataset: Dataset, config: Sinapov2016Config, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        kind = str(unit.params.get("kind", "order"))
        if kind == "order":
            return self._run_order(dataset, config, unit, seed)
        work = {
            "properties": self._run_properties,
            "recognition": self._run_recognition,
            "sweep": self._run_sweep,
            "insertion": self._run_insertion,
            "length": self._run_length,
        }[kind]
        # The grounding units draw their series from the run's seed and a tag (not from the
        # unit's own seed), as the summary did before they were units: the same series and folds.
        return work(dataset, config, unit.params, self._positions(dataset, config, inputs))

    # -- the order units: a context's orders ------------------------------------------------

    def context_features(
        self, dataset: Dataset, config: Sinapov2016Config, behavior: str, modality: str
    ) -> tuple[np.ndarray, np.ndarray]:
        """One feature vector per trial of a context, and the trials' objects."""
        spec = dataset.modality_specs[modality]
        if spec.has_features and any(
            modality in r.feature_modalities for r in dataset.records if r.behavior == behavior
        ):
            data = dataset.context(behavior, modality, kind="features")
            assert data.X is not None
            X = np.asarray(data.X, dtype=np.float64).reshape(len(data), -1)
        else:
            data = dataset.context(behavior, modality, kind="streams")
            assert data.streams is not None
            if modality in (config.end_value_modalities or []):
                X = np.stack([fill_missing_samples(s)[-1] for s in data.streams])
            else:
                X = np.stack([temporal_bin_means(fill_missing_samples(s), n_bins=config.n_bins) for s in data.streams])
        return np.where(np.isfinite(X), X, 0.0), data.objects

    def _run_order(self, dataset: Dataset, config: Sinapov2016Config, unit: Unit, seed: int) -> UnitOutput:
        """A context's kNN-count similarity and its order by every discovery method."""
        t0 = time.perf_counter()
        b, m = str(unit.params["behavior"]), str(unit.params["modality"])
        X, objects = self.context_features(dataset, config, b, m)
        dim = int(X.shape[1])
        if config.standardize:
            sd = X.std(axis=0)
            X = (X - X.mean(axis=0)) / np.where(sd > 0, sd, 1.0)
        pv = config.pca_variance
        if pv is not None and float(pv) < 1 and X.shape[1] > 1 and X.shape[0] > 2:
            X = PCA(n_components=float(pv), svd_solver="full").fit_transform(X)
        names = list(dataset.object_names)
        R = knn_count_similarity(X, list(objects), names, k=config.k)
        present = np.isin(np.array(names, dtype=object), objects)
        t_sim = time.perf_counter() - t0
        arrays: dict[str, np.ndarray] = {"similarity": R, "present": present}
        values: dict[str, Any] = {"context": f"{b}/{m}", "dimension": dim, "pca_dimension": int(X.shape[1])}
        chain = {
            "n_features": float(config.chain_features),
            "prior_mean": float(config.chain_prior_mean),
            "cluster_cost": float(config.chain_cluster_cost),
            "tol": float(config.chain_tol),
            "n_seed_pairs": config.chain_seed_pairs,
            "max_reversal_passes": config.chain_reversal_passes,
        }
        for method in config.methods:
            t1 = time.perf_counter()
            positions, est = discover_order(
                R, method=method, present=present, params=chain if method == "structural" else None, random_state=seed
            )
            arrays[f"positions.{method}"] = positions
            values[f"{method}.n_clusters"] = int(est.n_clusters_)
            values[f"{method}.seconds"] = time.perf_counter() - t1
            if method == "structural":
                arrays["score_history"] = est.score_history_
                values["structural.score"] = float(est.score_)
        values["seconds_similarity"] = t_sim
        values["seconds"] = time.perf_counter() - t0
        return UnitOutput(values=values, arrays=arrays)

    # -- the grounding units: series described by their distances to the orders ------------

    def _positions(
        self, dataset: Dataset, config: Sinapov2016Config, inputs: Mapping[str, UnitOutput]
    ) -> dict[str, np.ndarray]:
        """Each method's orders of every context, shape (n_contexts, n_objects), from the order units."""
        keys = self._order_keys(dataset, config)
        return {me: np.stack([inputs[k].arrays[f"positions.{me}"] for k in keys]) for me in config.methods}

    def _draw(
        self, dataset: Dataset, config: Sinapov2016Config, concept: str, tag: str, threshold: float,
        length: int | None = None,
    ) -> tuple[np.ndarray, np.ndarray, bool]:  # fmt: skip
        """Labelled series of ``concept``, drawn from the run's seed and ``tag`` (the same series wherever drawn)."""
        rng = np.random.default_rng(derive_seed(config.seed, f"sinapov2016/{tag}"))
        return sample_series(
            self._values(dataset, concept),
            n_positive=config.n_positive,
            n_negative=config.n_negative,
            length=config.series_length if length is None else length,
            threshold=threshold,
            rng=rng,
            exclude=None,
        )

    def _training_series(
        self, dataset: Dataset, config: Sinapov2016Config, concept: str, run: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Table 1's series of ``concept`` in ``run`` (the training series of insertion and of other lengths)."""
        series, y, _ = self._draw(
            dataset, config, concept, f"{concept}/run{run}", self._thresholds(dataset, config)[concept]
        )
        return series, y

    def _tree(self, config: Sinapov2016Config) -> Any:
        return make_order_classifier("tree", knn_k=config.knn_k)

    def _run_properties(
        self, dataset: Dataset, config: Sinapov2016Config, params: Mapping[str, Any], positions: dict[str, np.ndarray]
    ) -> UnitOutput:
        """Spearman's rho of every order with every property, the clusters' property means (Fig. 4)."""
        cnames = [f"{b}/{m}" for b, m in self._contexts(dataset, config)]
        concepts = self._concepts(dataset, config)
        thresholds = self._thresholds(dataset, config)
        values = {c: self._values(dataset, c) for c in concepts}
        spearman = {
            me: {
                cn: {c: float(v) for c, v in zip(concepts, col, strict=True)}
                for cn, col in zip(
                    cnames, np.stack([spearman_by_context(positions[me], values[c]) for c in concepts], axis=1),
                    strict=True,
                )
            }
            for me in config.methods
        }  # fmt: skip
        main = config.main_method
        cluster_means: dict[str, ClusterMeans] = {}
        for ci, cn in enumerate(cnames):
            p = positions[main][ci]
            K = int(p.max()) + 1 if (p >= 0).any() else 0
            cluster_means[cn] = {
                "sizes": [int((p == k).sum()) for k in range(K)],
                "means": {c: [float(np.nanmean(values[c][p == k])) for k in range(K)] for c in concepts},
            }
        available = {c: count_increasing_series(values[c], config.series_length, thresholds[c]) for c in concepts}
        out = {"spearman": spearman, "cluster_means": cluster_means, "positive_series_available": available}
        return UnitOutput(values=out)

    def _run_recognition(
        self, dataset: Dataset, config: Sinapov2016Config, params: Mapping[str, Any], positions: dict[str, np.ndarray]
    ) -> UnitOutput:
        """Table 1 for some runs of one concept: every classifier's CV accuracy, and the main method's tree."""
        c = str(params["concept"])
        cnames = [f"{b}/{m}" for b, m in self._contexts(dataset, config)]
        classifiers = {n: make_order_classifier(n, knn_k=config.knn_k) for n in config.classifiers}
        runs = range(int(params["start"]), int(params["stop"]))
        acc = np.zeros((len(runs), len(config.methods), len(classifiers)))
        roots = np.full(len(runs), -1, dtype=np.int64)  # -1: the tree is one leaf
        root_share = np.full(len(runs), np.nan)
        importance = np.zeros((len(runs), len(cnames)))
        distinct = np.zeros(len(runs), dtype=bool)
        for i, r in enumerate(runs):
            series, y, distinct[i] = self._draw(dataset, config, c, f"{c}/run{r}", self._thresholds(dataset, config)[c])
            for mi, me in enumerate(config.methods):
                X = series_distances(series, positions[me])
                res = recognition_accuracy(
                    X, y, classifiers, n_folds=config.n_folds, random_state=derive_seed(config.seed, f"folds/{c}/{r}")
                )
                acc[i, mi] = [res[n] for n in classifiers]
                if me == config.main_method:
                    fitted = clone(classifiers["tree"]).fit(X, y)
                    if fitted.tree_.node_count > 1:
                        roots[i] = int(fitted.tree_.feature[0])
                        depth = np.asarray(fitted.decision_path(X).sum(axis=1)).ravel() - 1
                        root_share[i] = float(np.mean(depth == 1))
                    importance[i] = fitted.feature_importances_
        arrays = {
            "accuracy": acc,
            "root": roots,
            "root_share": root_share,
            "importance": importance,
            "distinct": distinct,
        }
        return UnitOutput(arrays=arrays)

    def _run_sweep(
        self, dataset: Dataset, config: Sinapov2016Config, params: Mapping[str, Any], positions: dict[str, np.ndarray]
    ) -> UnitOutput:
        """Fig. 5 at one threshold of one concept: the tree's CV accuracy in every sweep run."""
        c, f = str(params["concept"]), params["factor"]
        th = float(f) * self._thresholds(dataset, config)[c]
        available = count_increasing_series(self._values(dataset, c), config.series_length, th)
        accs: list[float] = []
        if available >= 1:
            tree = {"tree": self._tree(config)}
            for r in range(config.n_sweep_runs):
                # ``f`` as configured (0.0 or 0) names the series, as it always has
                series, y, _ = self._draw(dataset, config, c, f"{c}/sweep{f}/run{r}", th)
                X = series_distances(series, positions[config.main_method])
                seed = derive_seed(config.seed, f"sweep/{c}/{f}/{r}")
                accs.append(recognition_accuracy(X, y, tree, n_folds=config.n_folds, random_state=seed)["tree"])
        return UnitOutput(values={"threshold": th, "positive_series": available, "accuracy": accs})

    def _run_insertion(
        self, dataset: Dataset, config: Sinapov2016Config, params: Mapping[str, Any], positions: dict[str, np.ndarray]
    ) -> UnitOutput:
        """Fig. 6 for one model set of one concept: the slot chosen for each removed object, by every method.

        The models are trees trained on one Table 1 run's series of every concept; the tasks are
        positive series not among that run's training series of this concept.
        """
        c, j, count = str(params["concept"]), int(params["model_set"]), int(params["count"])
        concepts = self._concepts(dataset, config)
        L, run = config.series_length, j % config.n_runs
        train = {c2: self._training_series(dataset, config, c2, run) for c2 in concepts}
        used = {tuple(s.tolist()) for s in train[c][0]}
        rng = np.random.default_rng(derive_seed(config.seed, f"sinapov2016/insert/{c}/{j}"))
        full, _, _ = sample_series(
            self._values(dataset, c), n_positive=count, n_negative=0, length=L,
            threshold=self._thresholds(dataset, config)[c], rng=rng, exclude=used,
        )  # fmt: skip
        removed = rng.integers(0, L, size=count)
        rest = np.stack([np.delete(s, p) for s, p in zip(full, removed, strict=True)])
        objs = full[np.arange(count), removed]
        arrays: dict[str, np.ndarray] = {"removed": removed}
        for me in config.methods:
            tree = self._tree(config)
            models = [clone(tree).fit(series_distances(s, positions[me]), y) for s, y in train.values()]
            ties = np.random.default_rng(derive_seed(config.seed, f"sinapov2016/insert-ties/{me}/{c}/{j}"))
            arrays[f"slot_any.{me}"], _ = insert_objects(rest, objs, positions[me], models, ties)
            arrays[f"slot_given.{me}"], _ = insert_objects(rest, objs, positions[me], [models[concepts.index(c)]], ties)
        return UnitOutput(arrays=arrays)

    def _run_length(
        self, dataset: Dataset, config: Sinapov2016Config, params: Mapping[str, Any], positions: dict[str, np.ndarray]
    ) -> UnitOutput:
        """Beyond the paper: series of another length, recognised by trees trained on ``series_length``.

        The paper's d sums over length^2 object pairs, so a tree's thresholds learnt at one
        length do not fit others; "per_pair" divides d by length^2 (trees are unaffected at one
        length), "raw" scales every length's d as the training length's.
        """
        c, length = str(params["concept"]), params["length"]
        n_len, L = int(length), config.series_length
        threshold = self._thresholds(dataset, config)[c]
        accs: dict[str, list[float]] = {"per_pair": [], "raw": []}
        if n_len < 3 or count_increasing_series(self._values(dataset, c), n_len, threshold) < 1:
            return UnitOutput(values=accs)
        main = positions[config.main_method]
        for r in range(config.n_length_runs):
            series_r, y_r = self._training_series(dataset, config, c, r % config.n_runs)
            model = clone(self._tree(config)).fit(series_distances(series_r, main) / L**2, y_r)
            test, y_t, _ = self._draw(dataset, config, c, f"{c}/length{length}/run{r}", threshold, length=n_len)
            d_test = series_distances(test, main)
            accs["per_pair"].append(float(np.mean(model.predict(d_test / n_len**2) == y_t)))
            accs["raw"].append(float(np.mean(model.predict(d_test / L**2) == y_t)))
        return UnitOutput(values=accs)

    # -- summary: the units' outputs aggregated ---------------------------------------------

    def _unit_params(
        self, dataset: Dataset, config: Sinapov2016Config, kind: str, concept: str
    ) -> list[tuple[str, Mapping[str, Any]]]:
        """Keys and params of one concept's units of ``kind``, in the order of :meth:`units`."""
        return [
            (u.key, u.params)
            for u in self.units(dataset, config)
            if u.params.get("kind") == kind and u.params.get("concept") == concept
        ]

    def _recognition_metrics(
        self, dataset: Dataset, config: Sinapov2016Config, outputs: Mapping[str, UnitOutput]
    ) -> tuple[dict[str, dict[str, dict[str, list[float]]]], dict[str, TreeContexts], dict[str, bool]]:
        """Table 1's accuracies (method -> concept -> classifier -> one per run), the tree's contexts, distinctness."""
        cnames = [f"{b}/{m}" for b, m in self._contexts(dataset, config)]
        acc: dict[str, dict[str, dict[str, list[float]]]] = {me: {} for me in config.methods}
        tree_contexts: dict[str, TreeContexts] = {}
        distinct: dict[str, bool] = {}
        runs = config.n_runs
        for c in self._concepts(dataset, config):
            parts = [outputs[k].arrays for k, _ in self._unit_params(dataset, config, "recognition", c)]
            run = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
            for mi, me in enumerate(config.methods):
                acc[me][c] = {n: run["accuracy"][:, mi, ni].tolist() for ni, n in enumerate(config.classifiers)}
            roots: dict[str, int] = {}
            for r in run["root"]:  # counted in run order, so that ties keep the first seen first
                if r >= 0:
                    roots[cnames[r]] = roots.get(cnames[r], 0) + 1
            shares = run["root_share"][run["root"] >= 0].tolist()
            importances = np.zeros(len(cnames))
            for row in run["importance"]:  # summed run by run, as the runs were once done
                importances += row / runs
            tree_contexts[c] = {
                "root": {k: v / runs for k, v in sorted(roots.items(), key=lambda kv: -kv[1])},
                "root_decision_share": float(np.mean(shares)) if shares else float("nan"),
                "importance": {
                    cnames[i]: float(importances[i]) for i in np.argsort(-importances)[:5] if importances[i] > 0
                },
            }
            distinct[c] = bool(run["distinct"].all())
        return acc, tree_contexts, distinct

    def _sweep_metrics(
        self, dataset: Dataset, config: Sinapov2016Config, outputs: Mapping[str, UnitOutput]
    ) -> dict[str, list[SweepRow]]:
        """Fig. 5: per concept, one row per threshold factor."""
        sweep = {}
        for c in self._concepts(dataset, config):
            rows: list[SweepRow] = []
            for key, params in self._unit_params(dataset, config, "sweep", c):
                v = outputs[key].values
                rows.append({
                    "factor": float(params["factor"]), "threshold": v["threshold"],
                    "positive_series": v["positive_series"], "accuracy": Spread.json_of(v["accuracy"]),
                })  # fmt: skip
            sweep[c] = rows
        return sweep

    def _insertion_metrics(
        self, dataset: Dataset, config: Sinapov2016Config, outputs: Mapping[str, UnitOutput]
    ) -> tuple[dict[str, dict[str, dict[str, list[int]]]], dict[str, list[Any]]]:
        """Fig. 6: each method's histogram of |error| per mode and concept, and one prediction row per task."""
        L = config.series_length
        hist_by: dict[str, dict[str, dict[str, list[int]]]] = {me: {"any": {}, "given": {}} for me in config.methods}
        cols: dict[str, list[Any]] = {
            k: [] for k in ("method", "concept", "task", "model_set", "true_slot", "slot_any", "slot_given")
        }
        for c in self._concepts(dataset, config):
            errors: dict[str, dict[str, list[int]]] = {me: {"any": [], "given": []} for me in config.methods}
            for key, params in self._unit_params(dataset, config, "insertion", c):
                arrays = outputs[key].arrays
                removed = arrays["removed"]
                for me in config.methods:
                    slots = {mode: arrays[f"slot_{mode}.{me}"] for mode in ("any", "given")}
                    for mode, s in slots.items():
                        errors[me][mode] += np.abs(s - removed).tolist()
                    for t, true in enumerate(removed.tolist()):
                        row = (me, c, int(params["first_task"]) + t, int(params["model_set"]), int(true),
                               int(slots["any"][t]), int(slots["given"][t]))  # fmt: skip
                        for col, v in zip(cols, row, strict=True):
                            cols[col].append(v)
            for me in config.methods:
                for mode in ("any", "given"):
                    hist_by[me][mode][c] = np.bincount(
                        np.asarray(errors[me][mode], dtype=np.int64), minlength=L
                    ).tolist()
        return hist_by, cols

    def _length_metrics(
        self,
        dataset: Dataset,
        config: Sinapov2016Config,
        outputs: Mapping[str, UnitOutput],
        tree_accuracy: Mapping[str, list[float]],
    ) -> dict[str, dict[str, dict[str, SpreadJSON]]]:
        """Recognition of series of other lengths ("per_pair" and "raw" distances); the training length from Table 1."""
        by_length: dict[str, dict[str, dict[str, SpreadJSON]]] = {"per_pair": {}, "raw": {}}
        for c in self._concepts(dataset, config):
            for kind in by_length:
                by_length[kind][c] = {}
            for key, params in self._unit_params(dataset, config, "length", c):
                for kind in by_length:
                    by_length[kind][c][str(params["length"])] = Spread.json_of(outputs[key].values[kind])
            for kind in by_length:
                by_length[kind][c][str(config.series_length)] = Spread.json_of(tree_accuracy[c])
        return by_length

    @staticmethod
    def _example_orders(
        names: Sequence[str], cnames: Sequence[str], positions: np.ndarray,
        spearman: Mapping[str, Mapping[str, float]], cluster_means: Mapping[str, ClusterMeans], concepts: Sequence[str],
    ) -> dict[str, ExampleOrder]:  # fmt: skip
        """Fig. 4: per concept, the context whose order best follows it, with its clusters and their means."""
        out: dict[str, ExampleOrder] = {}
        for c in concepts:
            rhos = {cn: abs(spearman[cn][c]) for cn in cnames if np.isfinite(spearman[cn][c])}
            if not rhos:
                continue
            best = max(rhos, key=lambda k: rhos[k])
            p = positions[list(cnames).index(best)]
            out[c] = {
                "context": best,
                "rho": spearman[best][c],
                "clusters": [[names[int(i)] for i in np.flatnonzero(p == k)] for k in range(int(p.max()) + 1)],
                "means": cluster_means[best]["means"][c],
            }
        return out

    def summarize(
        self, dataset: Dataset, config: Sinapov2016Config, outputs: Mapping[str, UnitOutput]
    ) -> Summary[Sinapov2016Metrics]:
        t0 = time.perf_counter()
        contexts = self._contexts(dataset, config)
        cnames = [f"{b}/{m}" for b, m in contexts]
        outs = [outputs[k] for k in self._order_keys(dataset, config)]
        methods, main = list(config.methods), config.main_method
        names = list(dataset.object_names)
        concepts = self._concepts(dataset, config)
        clf_names = list(config.classifiers)
        props = outputs["properties"].values  # _run_properties's: held to the contract below
        spearman: dict[str, dict[str, dict[str, float]]] = props["spearman"]
        cluster_means: dict[str, ClusterMeans] = props["cluster_means"]
        acc, tree_contexts, distinct = self._recognition_metrics(dataset, config, outputs)
        hist_by, pred_cols = self._insertion_metrics(dataset, config, outputs)
        hist = hist_by[main]
        by_length = self._length_metrics(dataset, config, outputs, {c: acc[main][c]["tree"] for c in concepts})
        main_positions = np.stack([o.arrays[f"positions.{main}"] for o in outs])

        def within_one(hists: Mapping[str, Sequence[int]]) -> dict[str, float]:
            return {c: float(sum(h[:2]) / max(sum(h), 1)) for c, h in hists.items()}

        metrics: Sinapov2016Metrics = {
            "n_objects": len(names),
            "contexts": cnames,
            "concepts": concepts,
            "thresholds": self._thresholds(dataset, config),
            "units": {c: str(dataset.property_specs[c].unit) for c in concepts},  # a number property has a unit
            "main_method": main,
            "positive_series_available": props["positive_series_available"],
            "series_distinct": distinct,
            "order_recognition": {c: {n: float(np.mean(acc[main][c][n])) for n in clf_names} for c in concepts},
            "order_recognition_std": {
                c: {n: float(np.std(acc[main][c][n])) for n in clf_names} for c in concepts
            },
            "order_recognition_by_method": {
                me: {c: {n: Spread.json_of(acc[me][c][n]) for n in clf_names} for c in concepts} for me in methods
            },
            "tree_contexts": tree_contexts,
            "threshold_sweep": self._sweep_metrics(dataset, config, outputs),
            "insertion_error_histogram": hist["any"],
            "insertion_within_one": within_one(hist["any"]),
            "insertion_error_histogram_given_concept": hist["given"],
            "insertion_within_one_given_concept": within_one(hist["given"]),
            "insertion_within_one_by_method": {
                me: {"any": within_one(hb["any"]), "given": within_one(hb["given"])} for me, hb in hist_by.items()
            },
            "recognition_by_length": by_length["per_pair"],
            "recognition_by_length_raw": by_length["raw"],
            "spearman_by_context": spearman,
            "spearman_best": {
                me: {
                    c: max((abs(v[c]) for v in spearman[me].values() if np.isfinite(v[c])), default=None)
                    for c in concepts
                }
                for me in methods
            },
            "n_clusters": {me: {cn: int(o.values[f"{me}.n_clusters"]) for cn, o in zip(cnames, outs, strict=True)}
                           for me in methods},
            "cluster_means": cluster_means,
            "example_orders": self._example_orders(
                names, cnames, main_positions, spearman[main], cluster_means, concepts
            ),
            "discovery_seconds": {
                me: Spread.json_of(float(o.values[f"{me}.seconds"]) for o in outs) for me in methods
            },
            "unit_seconds": Spread.json_of(float(o.values["seconds"]) for o in outs),
            "summary_seconds": time.perf_counter() - t0,
            "shape_checks": [],  # filled in below, from the metrics above
        }  # fmt: skip
        metrics["shape_checks"] = shape_checks(metrics)
        predictions = {k: np.asarray(v, dtype=object) for k, v in pred_cols.items()}
        return Summary(metrics=metrics, predictions=predictions)

    def reference(self, config: Sinapov2016Config) -> dict[str, Any]:
        return {
            "source": (
                "Sinapov et al. (2016), Kinova Mico arm, 32 objects x 7 behaviours x 5 trials, 15 contexts; "
                "percent; thresholds 50 g, 15 mm (width), 50 mm (height)"
            ),
            "order_recognition": PAPER_TABLE1,
            "insertion_within_one": PAPER_INSERTION_WITHIN_ONE,
            "tree_contexts": PAPER_TREE_CONTEXTS,
            "thresholds": {c: f"{v:g} {u}" for c, (v, u) in PAPER_THRESHOLDS.items()},
        }

    def deviations(self, config: Sinapov2016Config) -> list[str]:
        out = [
            "Order discovery: our own implementation of the Kemp-Tenenbaum chain form (not the authors' MATLAB code): "
            "every object-to-cluster edge shares one length, and the search's splits and single-object moves are "
            "scored at the current lengths, with L-BFGS on the log lengths of the best "
            "candidate splits only; a move may take an object to the cluster of one of its 5 most similar objects "
            "or to a cluster beside its own"
            + (
                f"; beyond the methods page, up to {config.chain_reversal_passes} block reversals (2-opt on the "
                "path) after each split and at the end undo folds that single-object moves cannot."
                if config.chain_reversal_passes > 0
                else "."
            ),
            "Classifiers: scikit-learn, not WEKA. k-NN with k = "
            f"{config.knn_k} and the SVM (polynomial kernel (x.y)^2, C = 1) on min-max scaled features; the "
            "C4.5 tree is an entropy tree (information gain, not gain ratio; no pruning; >= 2 series per leaf).",
            "Negative series: random arrangements of distinct objects whose property both rises and falls; "
            "positives are drawn uniformly over all series that rise by more than the threshold at every step.",
            "Insertion: 500 tasks per concept split over "
            f"{config.n_insertion_models} model sets (each trained on one run's series of every concept); the "
            "removed object's true slot is where it was; ties between slots are broken at random.",
            "An object a context has no data for (e.g. 17 objects lack hold/haptic in CY101) is tied with every "
            "other object in that context's order (h = 0).",
        ]
        if config.pca_variance is not None:
            out.append(f"Features reduced by PCA to {config.pca_variance} of their variance (the authors' code).")
        if config.thresholds:
            out.append(f"Thresholds set by hand: {', '.join(f'{c} {v:g}' for c, v in config.thresholds.items())}.")
        if config.standardize:
            out.append("Feature dimensions z-scored over each context's trials before PCA (the paper: raw features).")
        return out


__all__ = [
    "PAPER_TABLE1",
    "RUNS_PER_UNIT",
    "Sinapov2016Config",
    "Sinapov2016Experiment",
    "insertion_model_sets",
    "paper_threshold",
]
