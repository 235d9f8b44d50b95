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

One unit per context does the (costly) order discovery; the summary grounds the orders
(seconds to a minute: tiny classifiers on 100 series).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
from sklearn.base import clone
from sklearn.decomposition import PCA

from sensorimotor.data.dataset import Dataset
from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.evaluation.results import Spread
from sensorimotor.experiments.base import Experiment, Summary, Unit, UnitOutput, register, unit_seed
from sensorimotor.experiments.options import (
    Check,
    check_known,
    flag,
    integer,
    mapping,
    names,
    number,
    number_list,
    one_of,
)
from sensorimotor.features.temporal import temporal_bin_means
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

#: The paper's thresholds (value, unit) and Table 1 (percent: k-NN, SVM, decision tree).
PAPER_THRESHOLDS = {"weight": (50.0, "g"), "width": (15.0, "mm"), "height": (50.0, "mm")}
PAPER_TABLE1 = {
    "weight": {"knn": 89.48, "svm": 92.42, "tree": 96.67},
    "width": {"knn": 78.82, "svm": 82.49, "tree": 91.70},
    "height": {"knn": 86.44, "svm": 90.18, "tree": 98.42},
}
#: Share of insertion tasks with |error| <= 1 (percent, Fig. 6 / text).
PAPER_INSERTION_WITHIN_ONE = {"weight": 88.0, "width": 70.0, "height": 73.0}
#: The tree's contexts the paper names.
PAPER_TREE_CONTEXTS = {
    "weight": "hold-haptic at the root (~75% of decisions), also lift and lower",
    "width": "grasp-fingers only",
}
#: Unit conversions to the paper's units (grams, millimetres).
_TO_PAPER_UNIT = {
    "g": ("g", 1.0),
    "kg": ("g", 1000.0),
    "oz": ("g", 28.349523125),
    "lb": ("g", 453.59237),
    "mm": ("mm", 1.0),
    "cm": ("mm", 10.0),
    "m": ("mm", 1000.0),
    "in": ("mm", 25.4),
}


def paper_threshold(concept: str, unit: str | None) -> float | None:
    """The paper's threshold of ``concept`` in ``unit`` (None when the paper has none or the unit is unknown)."""
    if concept not in PAPER_THRESHOLDS or unit not in _TO_PAPER_UNIT:
        return None
    value, paper_unit = PAPER_THRESHOLDS[concept]
    base, factor = _TO_PAPER_UNIT[unit]
    return value / factor if base == paper_unit else None


def _clean(stream: np.ndarray) -> np.ndarray:
    """A stream as (T, C) float64 with NaN samples replaced by their channel's mean (0 if all NaN)."""
    x = np.asarray(stream, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    bad = ~np.isfinite(x)
    if bad.any():
        with np.errstate(all="ignore"):
            fill = np.nan_to_num(np.nanmean(np.where(bad, np.nan, x), axis=0), nan=0.0)
        x = np.where(bad, fill[None, :], x)
    return x


@register
class Sinapov2016Experiment(Experiment):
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

    options: ClassVar[Mapping[str, Check]] = {
        "behaviors": names(none=True, empty=False),
        "skip_behaviors": names(none=True),
        "modalities": names(none=True, empty=False),
        "only_in": mapping(names(), none=True),
        "end_value_modalities": names(none=True),
        "n_bins": integer(1),
        "standardize": flag(),
        "pca_variance": number(0, 1, closed="right", none=True),
        "k": integer(1),
        "methods": names(DISCOVERY_METHODS, empty=False),
        "main_method": one_of(DISCOVERY_METHODS),
        "chain_features": number(0, closed="neither"),
        "chain_prior_mean": number(0, closed="neither"),
        "chain_cluster_cost": number(0),
        "chain_tol": number(0),
        "chain_seed_pairs": integer(1),
        "chain_reversal_passes": integer(0),
        "concepts": names(none=True, empty=False),
        "thresholds": mapping(number(0), none=True),
        "sweep_factors": number_list(0, empty=False),
        "series_length": integer(3),
        "n_positive": integer(1),
        "n_negative": integer(1),
        "n_folds": integer(2),
        "n_runs": integer(1),
        "n_sweep_runs": integer(1),
        "classifiers": names(ORDER_CLASSIFIERS, empty=False),
        "knn_k": integer(1),
        "n_insertion_tasks": integer(1),
        "n_insertion_models": integer(1),
        # Lengths below 3 have no negatives that change direction (as series_length).
        "test_lengths": number_list(3, integral=True),
        "n_length_runs": integer(1),
    }

    def default_config(self, *, quick: bool) -> dict[str, Any]:
        return {
            # Behaviours (None: every one of the dataset but skip_behaviors) and modalities (None: all).
            "behaviors": None,
            "skip_behaviors": ["look"],
            "modalities": None,
            # Modalities used only in some behaviours (the paper: finger positions of grasp only).
            "only_in": {"fingers": ["grasp"]},
            # Stream modalities summarised by their last sample (end finger positions) instead of bins.
            "end_value_modalities": ["fingers"],
            # Temporal bins per stream channel.
            "n_bins": 10,
            # Z-score every feature dimension over the context's trials first (the paper: raw features,
            # so the dimensions with the largest spread dominate the L2 distances).
            "standardize": False,
            # PCA to this share of variance before the kNN counts (None: no PCA).
            "pca_variance": 0.975,
            # Neighbours per trial in the kNN-count similarity.
            "k": 25,
            # Discovery methods run per context, and the one the paper's results use.
            "methods": list(DISCOVERY_METHODS),
            "main_method": "structural",
            # Kemp-Tenenbaum chain form: virtual features m, prior mean of lengths and 1/sigma,
            # log cost of each extra cluster, stopping gain (nats), random seed pairs per split,
            # block-reversal (2-opt) passes of the search (0: splits and single-object moves only).
            "chain_features": 1000.0,
            "chain_prior_mean": 0.4,
            "chain_cluster_cost": 3.0,
            "chain_tol": 0.01,
            "chain_seed_pairs": 4,
            "chain_reversal_passes": 5,
            # Concepts (None: weight, width, height where the dataset has them) and their
            # thresholds in the data's units (None: the paper's 50 g, 15 mm, 50 mm converted).
            "concepts": None,
            "thresholds": None,
            # Fig. 5: thresholds as multiples of each concept's threshold.
            "sweep_factors": [0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0],
            # Series per data set and their length; CV folds; runs averaged.
            "series_length": 5,
            "n_positive": 50,
            "n_negative": 50,
            "n_folds": 5,
            "n_runs": 3 if quick else 100,
            "n_sweep_runs": 2 if quick else 20,
            # Classifiers of Table 1 and k of k-NN (WEKA IBk's default 1).
            "classifiers": list(ORDER_CLASSIFIERS),
            "knn_k": 1,
            # Insertion: tasks per concept, split over this many trained model sets.
            "n_insertion_tasks": 20 if quick else 500,
            "n_insertion_models": 2 if quick else 5,
            # Beyond the paper: series of other lengths recognised by trees trained on length 5.
            "test_lengths": [3, 4, 6, 7],
            "n_length_runs": 2 if quick else 20,
        }

    # -- what the run is made of -----------------------------------------------------------

    def _contexts(self, dataset: Dataset, config: Mapping[str, Any]) -> list[tuple[str, str]]:
        behaviors = config["behaviors"]
        skip = set(config["skip_behaviors"] or [])
        mods = config["modalities"]
        only_in = dict(config["only_in"] or {})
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

    def _concepts(self, dataset: Dataset, config: Mapping[str, Any]) -> list[str]:
        if config["concepts"] is not None:
            return list(config["concepts"])
        return [c for c in ("weight", "width", "height") if c in dataset.property_specs]

    def _thresholds(self, dataset: Dataset, config: Mapping[str, Any]) -> dict[str, float]:
        given = dict(config["thresholds"] or {})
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

    def check_config(self, dataset: Dataset, config: Mapping[str, Any]) -> None:
        super().check_config(dataset, config)
        if config["main_method"] not in config["methods"]:
            raise InvalidOptionError("main_method", config["main_method"], config["methods"])
        if "tree" not in config["classifiers"]:
            raise SensorimotorError("classifiers: 'tree' is needed (threshold sweep, insertion and tree contexts)")
        check_known("behaviors", config["behaviors"], dataset.behaviors)
        check_known("modalities", config["modalities"], sorted(dataset.modality_specs))
        for key in ("n_positive", "n_negative"):
            if int(config[key]) < int(config["n_folds"]):
                raise SensorimotorError(f"{key}={config[key]}: expected at least n_folds={config['n_folds']} series")
        if not self._contexts(dataset, config):
            raise SensorimotorError("no context left after behaviors/skip_behaviors/modalities/only_in")
        concepts = self._concepts(dataset, config)
        if not concepts:
            raise SensorimotorError(
                f"dataset {dataset.info.name!r} has none of the properties weight, width, height; set concepts"
            )
        for c in concepts:
            spec = dataset.property_specs.get(c)
            if spec is None or spec.type != "number":
                numeric = sorted(n for n, s in dataset.property_specs.items() if s.type == "number")
                raise InvalidOptionError("concepts", c, numeric)
        # A threshold of a concept not studied would be silently ignored.
        check_known("thresholds", list(config["thresholds"] or {}), concepts)
        L = int(config["series_length"])
        for c, t in self._thresholds(dataset, config).items():
            if count_increasing_series(self._values(dataset, c), L, t) < 1:
                raise SensorimotorError(
                    f"thresholds: no series of {L} objects increases in {c} by more than {t:g} "
                    f"{dataset.property_specs[c].unit} at every step; lower thresholds[{c!r}]"
                )

    def units(self, dataset: Dataset, config: Mapping[str, Any]) -> list[Unit]:
        return [Unit(f"order-{b}-{m}", {"behavior": b, "modality": m}) for b, m in self._contexts(dataset, config)]

    # -- one unit: a context's orders -------------------------------------------------------

    def context_features(
        self, dataset: Dataset, config: Mapping[str, Any], behavior: str, modality: str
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
            if modality in (config["end_value_modalities"] or []):
                X = np.stack([_clean(s)[-1] for s in data.streams])
            else:
                X = np.stack([temporal_bin_means(_clean(s), n_bins=int(config["n_bins"])) for s in data.streams])
        return np.where(np.isfinite(X), X, 0.0), data.objects

    def run_unit(
        self, dataset: Dataset, config: Any, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        t0 = time.perf_counter()
        b, m = str(unit.params["behavior"]), str(unit.params["modality"])
        X, objects = self.context_features(dataset, config, b, m)
        dim = int(X.shape[1])
        if config["standardize"]:
            sd = X.std(axis=0)
            X = (X - X.mean(axis=0)) / np.where(sd > 0, sd, 1.0)
        pv = config["pca_variance"]
        if pv is not None and float(pv) < 1 and X.shape[1] > 1 and X.shape[0] > 2:
            X = PCA(n_components=float(pv), svd_solver="full").fit_transform(X)
        names = list(dataset.object_names)
        R = knn_count_similarity(X, list(objects), names, k=int(config["k"]))
        present = np.isin(np.array(names, dtype=object), objects)
        t_sim = time.perf_counter() - t0
        arrays: dict[str, np.ndarray] = {"similarity": R, "present": present}
        values: dict[str, Any] = {"context": f"{b}/{m}", "dimension": dim, "pca_dimension": int(X.shape[1])}
        chain = {
            "n_features": float(config["chain_features"]),
            "prior_mean": float(config["chain_prior_mean"]),
            "cluster_cost": float(config["chain_cluster_cost"]),
            "tol": float(config["chain_tol"]),
            "n_seed_pairs": int(config["chain_seed_pairs"]),
            "max_reversal_passes": int(config["chain_reversal_passes"]),
        }
        for method in config["methods"]:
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

    # -- summary --------------------------------------------------------------------------------

    def summarize(self, dataset: Dataset, config: Mapping[str, Any], outputs: Mapping[str, UnitOutput]) -> Summary:
        t0 = time.perf_counter()
        seed = int(config.get("seed", 0))
        contexts = self._contexts(dataset, config)
        cnames = [f"{b}/{m}" for b, m in contexts]
        keys = [f"order-{b}-{m}" for b, m in contexts]
        methods = list(config["methods"])
        main = str(config["main_method"])
        names = list(dataset.object_names)
        positions = {me: np.stack([outputs[k].arrays[f"positions.{me}"] for k in keys]) for me in methods}
        concepts = self._concepts(dataset, config)
        thresholds = self._thresholds(dataset, config)
        values = {c: self._values(dataset, c) for c in concepts}
        units = {c: dataset.property_specs[c].unit for c in concepts}
        L = int(config["series_length"])
        n_pos, n_neg, folds = int(config["n_positive"]), int(config["n_negative"]), int(config["n_folds"])
        clf_names = list(config["classifiers"])
        classifiers = {n: make_order_classifier(n, knn_k=int(config["knn_k"])) for n in clf_names}
        tree = classifiers["tree"]

        def draw(concept: str, tag: str, threshold: float, length: int = L, exclude: Any = None) -> Any:
            rng = np.random.default_rng(unit_seed(seed, f"sinapov2016/{tag}"))
            return sample_series(
                values[concept],
                n_positive=n_pos,
                n_negative=n_neg,
                length=length,
                threshold=threshold,
                rng=rng,
                exclude=exclude,
            )

        # Table 1 (and the methods compared), the tree's contexts
        runs = int(config["n_runs"])
        acc: dict[str, dict[str, dict[str, list[float]]]] = {
            me: {c: {n: [] for n in clf_names} for c in concepts} for me in methods
        }
        train_sets: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {c: [] for c in concepts}
        roots: dict[str, dict[str, int]] = {c: {} for c in concepts}
        importances: dict[str, np.ndarray] = {c: np.zeros(len(contexts)) for c in concepts}
        root_share: dict[str, list[float]] = {c: [] for c in concepts}
        distinct: dict[str, bool] = {c: True for c in concepts}
        for c in concepts:
            for r in range(runs):
                series, y, ok = draw(c, f"{c}/run{r}", thresholds[c])
                distinct[c] &= ok
                train_sets[c].append((series, y))
                for me in methods:
                    X = series_distances(series, positions[me])
                    res = recognition_accuracy(
                        X, y, classifiers, n_folds=folds, random_state=unit_seed(seed, f"folds/{c}/{r}")
                    )
                    for n in clf_names:
                        acc[me][c][n].append(res[n])
                    if me == main:
                        fitted = clone(tree).fit(X, y)
                        t = fitted.tree_
                        if t.node_count > 1:
                            root = cnames[int(t.feature[0])]
                            roots[c][root] = roots[c].get(root, 0) + 1
                            depth = np.asarray(fitted.decision_path(X).sum(axis=1)).ravel() - 1
                            root_share[c].append(float(np.mean(depth == 1)))
                        importances[c] += fitted.feature_importances_ / runs

        def table(me: str) -> dict[str, dict[str, float]]:
            return {c: {n: float(np.mean(acc[me][c][n])) for n in clf_names} for c in concepts}

        tree_contexts = {
            c: {
                "root": {k: v / runs for k, v in sorted(roots[c].items(), key=lambda kv: -kv[1])},
                "root_decision_share": float(np.mean(root_share[c])) if root_share[c] else float("nan"),
                "importance": {
                    cnames[i]: float(importances[c][i])
                    for i in np.argsort(-importances[c])[:5]
                    if importances[c][i] > 0
                },
            }
            for c in concepts
        }

        # Fig. 5: the tree's accuracy by threshold
        sweep: dict[str, list[dict[str, Any]]] = {}
        for c in concepts:
            rows = []
            for f in config["sweep_factors"]:
                th = float(f) * thresholds[c]
                available = count_increasing_series(values[c], L, th)
                accs: list[float] = []
                if available >= 1:
                    for r in range(int(config["n_sweep_runs"])):
                        series, y, _ = draw(c, f"{c}/sweep{f}/run{r}", th)
                        X = series_distances(series, positions[main])
                        accs.append(
                            recognition_accuracy(
                                X, y, {"tree": tree}, n_folds=folds, random_state=unit_seed(seed, f"sweep/{c}/{f}/{r}")
                            )["tree"]
                        )
                rows.append(
                    {"factor": float(f), "threshold": th, "positive_series": available, "accuracy": Spread.of(accs)}
                )
            sweep[c] = rows

        # Fig. 6: insertion (concept not given: max over every concept's tree; and given), the same
        # tasks for every discovery method
        n_models = int(config["n_insertion_models"])
        n_tasks = int(config["n_insertion_tasks"])
        hist_by: dict[str, dict[str, dict[str, list[int]]]] = {me: {"any": {}, "given": {}} for me in methods}
        pred_cols: dict[str, list[Any]] = {
            k: [] for k in ("method", "concept", "task", "model_set", "true_slot", "slot_any", "slot_given")
        }
        for c in concepts:
            errors: dict[str, dict[str, list[int]]] = {me: {"any": [], "given": []} for me in methods}
            task = 0
            for j in range(n_models):
                count = n_tasks // n_models + (1 if j < n_tasks % n_models else 0)
                if count == 0:
                    continue
                used = {tuple(s.tolist()) for s in train_sets[c][j % runs][0]}
                rng = np.random.default_rng(unit_seed(seed, f"sinapov2016/insert/{c}/{j}"))
                full, _, _ = sample_series(
                    values[c], n_positive=count, n_negative=0, length=L, threshold=thresholds[c], rng=rng, exclude=used
                )
                removed = rng.integers(0, L, size=count)
                rest = np.stack([np.delete(s, p) for s, p in zip(full, removed, strict=True)])
                objs = full[np.arange(count), removed]
                for me in methods:
                    models = []
                    for c2 in concepts:
                        series_j, y_j = train_sets[c2][j % runs]
                        models.append(clone(tree).fit(series_distances(series_j, positions[me]), y_j))
                    ties = np.random.default_rng(unit_seed(seed, f"sinapov2016/insert-ties/{me}/{c}/{j}"))
                    slots_any, _ = insert_objects(rest, objs, positions[me], models, ties)
                    slots_given, _ = insert_objects(rest, objs, positions[me], [models[concepts.index(c)]], ties)
                    errors[me]["any"] += np.abs(slots_any - removed).tolist()
                    errors[me]["given"] += np.abs(slots_given - removed).tolist()
                    for t_ in range(count):
                        row = (me, c, task + t_, j, int(removed[t_]), int(slots_any[t_]), int(slots_given[t_]))
                        for col, v in zip(pred_cols, row, strict=True):
                            pred_cols[col].append(v)
                task += count
            for me in methods:
                for mode in ("any", "given"):
                    hist_by[me][mode][c] = np.bincount(
                        np.asarray(errors[me][mode], dtype=np.int64), minlength=L
                    ).tolist()
        hist = hist_by[main]

        def within_one(h: Sequence[int]) -> float:
            return float(sum(h[:2]) / max(sum(h), 1))

        # beyond the paper: series of other lengths, recognised by trees trained on length 5. The
        # paper's d sums over length^2 object pairs, so a tree's thresholds learnt at length 5 do not
        # fit other lengths; "per_pair" divides d by length^2 (trees are unaffected at one length).
        by_length: dict[str, dict[str, dict[str, Any]]] = {"per_pair": {}, "raw": {}}
        for c in concepts:
            for kind in by_length:
                by_length[kind][c] = {}
            for length in config["test_lengths"]:
                n_len = int(length)
                if n_len < 3 or count_increasing_series(values[c], n_len, thresholds[c]) < 1:
                    for kind in by_length:
                        by_length[kind][c][str(length)] = Spread.of([])
                    continue
                accs: dict[str, list[float]] = {kind: [] for kind in by_length}
                for r in range(int(config["n_length_runs"])):
                    series_r, y_r = train_sets[c][r % runs]
                    model = clone(tree).fit(series_distances(series_r, positions[main]) / L**2, y_r)
                    test, y_t, _ = draw(c, f"{c}/length{length}/run{r}", thresholds[c], length=n_len)
                    d_test = series_distances(test, positions[main])
                    accs["per_pair"].append(float(np.mean(model.predict(d_test / n_len**2) == y_t)))
                    accs["raw"].append(float(np.mean(model.predict(d_test / L**2) == y_t)))
                for kind in by_length:
                    by_length[kind][c][str(length)] = Spread.of(accs[kind])
            for kind in by_length:
                by_length[kind][c][str(L)] = Spread.of(acc[main][c]["tree"])

        # Spearman's rho of each context's order with each property; Fig. 4 orders
        spearman = {
            me: {
                cn: {c: float(v) for c, v in zip(concepts, col, strict=True)}
                for cn, col in zip(
                    cnames, np.stack([spearman_by_context(positions[me], values[c]) for c in concepts], axis=1),
                    strict=True,
                )
            }
            for me in methods
        }  # fmt: skip
        cluster_means: dict[str, Any] = {}
        for ci, cn in enumerate(cnames):
            p = positions[main][ci]
            K = int(p.max()) + 1 if (p >= 0).any() else 0
            cluster_means[cn] = {
                "sizes": [int((p == k).sum()) for k in range(K)],
                "means": {c: [float(np.nanmean(values[c][p == k])) for k in range(K)] for c in concepts},
            }
        example_orders = {}
        for c in concepts:
            rhos = {cn: abs(spearman[main][cn][c]) for cn in cnames if np.isfinite(spearman[main][cn][c])}
            if not rhos:
                continue
            best = max(rhos, key=lambda k: rhos[k])
            p = positions[main][cnames.index(best)]
            example_orders[c] = {
                "context": best,
                "rho": spearman[main][best][c],
                "clusters": [[names[i] for i in np.flatnonzero(p == k)] for k in range(int(p.max()) + 1)],
                "means": cluster_means[best]["means"][c],
            }

        outs = [outputs[k] for k in keys]
        metrics: dict[str, Any] = {
            "n_objects": len(names),
            "contexts": cnames,
            "concepts": concepts,
            "thresholds": thresholds,
            "units": units,
            "main_method": main,
            "positive_series_available": {c: count_increasing_series(values[c], L, thresholds[c]) for c in concepts},
            "series_distinct": distinct,
            "order_recognition": table(main),
            "order_recognition_std": {
                c: {n: float(np.std(acc[main][c][n])) for n in clf_names} for c in concepts
            },
            "order_recognition_by_method": {
                me: {c: {n: Spread.of(acc[me][c][n]) for n in clf_names} for c in concepts} for me in methods
            },
            "tree_contexts": tree_contexts,
            "threshold_sweep": sweep,
            "insertion_error_histogram": hist["any"],
            "insertion_within_one": {c: within_one(h) for c, h in hist["any"].items()},
            "insertion_error_histogram_given_concept": hist["given"],
            "insertion_within_one_given_concept": {c: within_one(h) for c, h in hist["given"].items()},
            "insertion_within_one_by_method": {
                me: {mode: {c: within_one(h) for c, h in d.items()} for mode, d in hb.items()}
                for me, hb in hist_by.items()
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
            "example_orders": example_orders,
            "discovery_seconds": {
                me: Spread.of(float(o.values[f"{me}.seconds"]) for o in outs) for me in methods
            },
            "unit_seconds": Spread.of(float(o.values["seconds"]) for o in outs),
            "summary_seconds": time.perf_counter() - t0,
        }  # fmt: skip
        metrics["shape_checks"] = self._shape_checks(metrics)
        predictions = {k: np.asarray(v, dtype=object) for k, v in pred_cols.items()}
        return Summary(metrics=metrics, predictions=predictions)

    @staticmethod
    def _shape_checks(metrics: Mapping[str, Any]) -> list[dict[str, Any]]:
        """The paper's claims next to ours (percent)."""
        out: list[dict[str, Any]] = []
        rec = metrics["order_recognition"]
        for c, row in rec.items():
            if c in PAPER_TABLE1 and "tree" in row:
                out.append(
                    {
                        "fact": f"{c}: decision tree recognises orders at the paper's level (>= 95%)",
                        "paper": f"{PAPER_TABLE1[c]['tree']:.2f}",
                        "ours": f"{100 * row['tree']:.2f}",
                        "holds": 100 * row["tree"] >= 95.0,
                    }
                )
            best = max(row, key=lambda n: row[n])
            out.append(
                {
                    "fact": f"{c}: the decision tree is the best classifier",
                    "paper": "tree",
                    "ours": f"{best} ({100 * row[best]:.1f})",
                    "holds": row["tree"] >= row[best] - 1e-12,
                }
            )
        for c, share in metrics["insertion_within_one"].items():
            if c in PAPER_INSERTION_WITHIN_ONE:
                out.append(
                    {
                        "fact": f"{c}: insertion |error| <= 1",
                        "paper": f"{PAPER_INSERTION_WITHIN_ONE[c]:.0f}",
                        "ours": f"{100 * share:.1f}",
                        "holds": 100 * share >= PAPER_INSERTION_WITHIN_ONE[c] - 3.0,
                    }
                )
        for c, rows in metrics["threshold_sweep"].items():
            means = [r["accuracy"].mean if isinstance(r["accuracy"], Spread) else r["accuracy"]["mean"] for r in rows]
            finite = [m for m in means if m is not None and np.isfinite(m)]
            if len(finite) >= 2:
                out.append(
                    {
                        "fact": f"{c}: accuracy grows with the threshold, above chance at 0",
                        "paper": "rising (Fig. 5)",
                        "ours": f"{100 * finite[0]:.1f} -> {100 * finite[-1]:.1f}",
                        "holds": finite[-1] > finite[0] and finite[0] > 0.5,
                    }
                )
        return out

    def reference(self, config: Mapping[str, Any]) -> dict[str, Any]:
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

    def deviations(self, config: Mapping[str, Any]) -> list[str]:
        out = [
            "Order discovery: our own implementation of the Kemp-Tenenbaum chain form (not the authors' MATLAB code): "
            "every object-to-cluster edge shares one length, and the search's splits and single-object moves are "
            "scored at the current lengths, with L-BFGS on the log lengths of the best "
            "candidate splits only; a move may take an object to the cluster of one of its 5 most similar objects "
            "or to a cluster beside its own"
            + (
                f"; beyond the methods page, up to {config['chain_reversal_passes']} block reversals (2-opt on the "
                "path) after each split and at the end undo folds that single-object moves cannot."
                if int(config["chain_reversal_passes"]) > 0
                else "."
            ),
            "Classifiers: scikit-learn, not WEKA. k-NN with k = "
            f"{config['knn_k']} and the SVM (polynomial kernel (x.y)^2, C = 1) on min-max scaled features; the "
            "C4.5 tree is an entropy tree (information gain, not gain ratio; no pruning; >= 2 series per leaf).",
            "Negative series: random arrangements of distinct objects whose property both rises and falls; "
            "positives are drawn uniformly over all series that rise by more than the threshold at every step.",
            "Insertion: 500 tasks per concept split over "
            f"{config['n_insertion_models']} model sets (each trained on one run's series of every concept); the "
            "removed object's true slot is where it was; ties between slots are broken at random.",
            "An object a context has no data for (e.g. 17 objects lack hold/haptic in CY101) is tied with every "
            "other object in that context's order (h = 0).",
        ]
        if config["pca_variance"] is not None:
            out.append(f"Features reduced by PCA to {config['pca_variance']} of their variance (the authors' code).")
        if config["thresholds"]:
            out.append(f"Thresholds set by hand: {config['thresholds']}.")
        if config["standardize"]:
            out.append("Feature dimensions z-scored over each context's trials before PCA (the paper: raw features).")
        return out


__all__ = ["PAPER_TABLE1", "Sinapov2016Experiment", "paper_threshold"]
