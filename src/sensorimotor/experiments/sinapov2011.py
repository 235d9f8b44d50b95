"""``sinapov2011``: interactive object recognition from proprioception and sound (section V).

Pipeline (../shared/specs/methods.md §1): per modality one 6x6 SOM turns every vector of
every interaction into a token; per (behaviour, modality) context a 3-NN over
Needleman-Wunsch distances (grid-distance substitution costs) gives object
probabilities; contexts are fused by the sum of reliability-weighted probabilities, the
weights being inner cross-validation accuracies on the training folds only.

Experiments, all from one distance matrix per context: Table I (10-fold trial CV),
accuracy vs number of objects (Figs. 9-10), 1..5 behaviours (Fig. 11), same vs different
behaviour twice (Fig. 12, 5-fold CV with two trials per fold), disagreement vs
improvement (Fig. 13), and the online recogniser's behaviour choice vs random and fixed
orders. One unit per modality: it loads that modality once, trains its SOM and computes
every context's distances.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from scipy import stats

from sensorimotor.align import PRECISIONS, alignment_distances, default_gap
from sensorimotor.data.dataset import Dataset
from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.evaluation.results import Spread
from sensorimotor.experiments.base import Experiment, Summary, Unit, UnitOutput, register
from sensorimotor.experiments.options import Check, integer, mapping, names, number, number_list, one_of, text
from sensorimotor.features.som import SOMQuantizer
from sensorimotor.models.alignment_knn import neighbour_shares
from sensorimotor.optional import require
from sensorimotor.tasks.interactive import (
    ContextScores,
    FoldNeighbours,
    SequenceOptions,
    context_scores,
    fold_neighbours,
    fuse_scores,
    modality_vectors,
    object_subsets,
    reliabilities,
    tie_broken_score,
    tokenize,
)
from sensorimotor.tasks.online import evaluate_orders
from sensorimotor.tasks.peers import PEERS, dtw_distances, summary_features, svm_fold_probabilities

#: Table I of the paper (percent): behaviour -> (audio, proprioception, combined).
PAPER_TABLE1 = {
    "lift": (17.4, 64.8, 66.4),
    "shake": (27.0, 15.2, 29.4),
    "drop": (76.4, 45.6, 80.8),
    "crush": (73.4, 84.6, 88.6),
    "push": (63.8, 15.4, 65.0),
    "average": (51.6, 45.1, 66.0),
}
PAPER_ALL_FIVE = 98.2
COSTS = ("grid", "prototype")
PROTOCOLS = {"p10": "Table I, Figs. 9-11 and 13: fold k = trial k", "p5": "Fig. 12: 5 folds of 2 trials"}


@dataclass(frozen=True)
class _RunOutputs:
    """A run's unit outputs, indexed for the summary tables."""

    arr: Mapping[str, Mapping[str, np.ndarray]]  # modality -> its unit's arrays
    ctxs: list[tuple[str, str]]
    behaviors: list[str]
    mods: list[str]
    conditions: Mapping[str, list[str]]  # condition label -> modalities fused
    items: Mapping[tuple[int, object], int]  # (object code, trial) -> item index
    truth: np.ndarray  # object code of each item
    fold_of_item: np.ndarray  # Table I fold of each item
    folds: list[int]
    classes: np.ndarray

    @property
    def n_classes(self) -> int:
        return len(self.classes)


def _fold_spread(parts: list[ContextScores], truth: np.ndarray, fold_of_item: np.ndarray, folds: list[int]) -> Spread:
    """Accuracy of the fused parts in each Table I fold (folds without items are skipped)."""
    pred, present = fuse_scores(parts)
    return Spread.of(
        float(np.mean(pred[present & (fold_of_item == f)] == truth[present & (fold_of_item == f)]))
        for f in folds
        if (present & (fold_of_item == f)).any()
    )


def _classes(dataset: Dataset) -> np.ndarray:
    return np.array(sorted(dataset.object_names), dtype=object)


@register
class Sinapov2011Experiment(Experiment):
    """SOM token sequences, alignment k-NN, reliability-weighted fusion; see the module docstring."""

    name = "sinapov2011"
    summary = (
        "interactive object recognition: SOM sequences, Needleman-Wunsch 3-NN, weighted fusion (Table I, Figs 9-13)"
    )
    paper = (
        "Sinapov, Wiemer, Stoytchev (2011), Interactive object recognition using proprioceptive and auditory feedback"
    )
    options: ClassVar[Mapping[str, Check]] = {
        "behaviors": names(none=True, empty=False),
        "modalities": names(none=True, empty=False),
        "labels": mapping(text()),
        "k": integer(1),
        "som_rows": integer(1),
        "som_cols": integer(1),
        "som_learning_rate": number(0, closed="neither"),
        "som_epochs": integer(1),
        "som_sample_fraction": number(0, 1, closed="right"),
        "costs": one_of(COSTS),
        "gap": number(0, none=True),
        "precision": one_of(PRECISIONS),
        "threads": integer(1, none=True),
        "object_counts": number_list(2, integral=True, empty=False),
        "n_subsets": integer(1),
        "subset_seed": integer(0),
        "pair_folds": integer(2, none=True),
        "spike_width": integer(1),
        "spike_std": number(0, closed="neither"),
        "smooth_width": integer(1),
        "n_bins": integer(1),
        "window_s": number(0, closed="neither"),
        "hop_s": number(0, closed="neither"),
        "folds": integer(2, none=True),
        "peers": names(sorted(PEERS)),
        "max_objects": integer(2, none=True),
    }

    def default_config(self, *, quick: bool) -> dict[str, Any]:
        return {
            # Behaviours and modalities (None: every one with streams).
            "behaviors": None,
            "modalities": None,
            # Names shown for modalities in Table I (others keep their own name).
            "labels": {"torque": "proprioception", "audio": "audio"},
            # k of the k-NN.
            "k": 3,
            # SOM: grid, initial learning rate, epochs, share of vectors trained on.
            "som_rows": 6,
            "som_cols": 6,
            "som_learning_rate": 0.7,
            "som_epochs": 5,
            "som_sample_fraction": 0.2,
            # Substitution costs: "grid" (distance of SOM nodes on the 2-D grid, the paper) or
            # "prototype" (distance of their weight vectors, rescaled to the grid's mean).
            "costs": "grid",
            # Gap cost; None: the mean off-diagonal substitution cost.
            "gap": None,
            # Alignment kernel precision (align.alignment_distances).
            "precision": "auto",
            # Threads of the alignment kernel inside a unit (None: numba's default).
            "threads": None,
            # Figs. 9-10: object-set sizes and random subsets per size.
            "object_counts": [2, 5, 10] if quick else [2, 5, 10, 15, 20, 25, 30, 35, 40, 45, 50],
            "n_subsets": 3 if quick else 20,
            # Seed of the object subsets: one draw shared by every modality's unit (a unit's own
            # seed differs per modality, and fused modalities must see the same subsets).
            "subset_seed": 0,
            # Fig. 12: folds of the same-vs-different protocol; None: two trials per fold
            # (10 trials -> 5 folds). Skipped with fewer than 4 trials.
            "pair_folds": None,
            # Preprocessing (methods.md §1).
            "spike_width": 10,
            "spike_std": 3.0,
            "smooth_width": 10,
            "n_bins": 33,
            "window_s": 0.0266,
            "hop_s": 0.010,
            # Table I folds: None = one per trial (fold k = trial k); an int groups trials.
            "folds": None,
            # Peers run on the same folds (tasks.peers.PEERS): "dtw-knn", "svm-summary".
            "peers": [],
            # quick keeps the first objects only (a method-preserving size cut).
            "max_objects": 12 if quick else None,
        }

    def _options(self, config: Mapping[str, Any]) -> SequenceOptions:
        return SequenceOptions(
            spike_width=int(config["spike_width"]),
            spike_std=float(config["spike_std"]),
            smooth_width=int(config["smooth_width"]),
            n_bins=int(config["n_bins"]),
            window_s=float(config["window_s"]),
            hop_s=float(config["hop_s"]),
        )

    def _data(self, dataset: Dataset, config: Mapping[str, Any]) -> Dataset:
        if config["max_objects"]:
            keep = sorted(dataset.object_names)[: int(config["max_objects"])]
            return dataset.select(object=keep)
        return dataset

    def _modalities(self, dataset: Dataset, config: Mapping[str, Any]) -> list[str]:
        chosen = config["modalities"] or [m for m, s in dataset.modality_specs.items() if not s.has_features]
        return [m for m in chosen if any(mm == m for _, mm in dataset.contexts())]

    def _behaviors(self, dataset: Dataset, config: Mapping[str, Any]) -> list[str]:
        mods = set(self._modalities(dataset, config))
        present = [b for b in dataset.behaviors if any((b, m) in set(dataset.contexts()) for m in mods)]
        return [b for b in (config["behaviors"] or present) if b in present]

    def check_config(self, dataset: Dataset, config: Mapping[str, Any]) -> None:
        super().check_config(dataset, config)
        if "dtw-knn" in config["peers"]:
            require("peers")  # before any work, not at the first fold
        for m in config["modalities"] or []:
            if m not in dataset.modality_specs:
                raise InvalidOptionError("modalities", m, sorted(dataset.modality_specs))
            if dataset.modality_specs[m].has_features:
                raise SensorimotorError(f"modality {m!r} holds feature vectors; sinapov2011 needs raw streams")
        for b in config["behaviors"] or []:
            if b not in dataset.behaviors:
                raise InvalidOptionError("behaviors", b, dataset.behaviors)
        data = self._data(dataset, config)
        if not self._modalities(data, config) or not self._behaviors(data, config):
            raise SensorimotorError("sinapov2011 needs at least one behaviour with a stream modality")
        if not self._object_counts(data, config):
            raise SensorimotorError(
                f"object_counts {config['object_counts']}: expected sizes from 2 to the "
                f"{len(data.object_names)} objects"
            )

    def _object_counts(self, data: Dataset, config: Mapping[str, Any]) -> list[int]:
        """Subset sizes that fit the data (larger ones are dropped, so one config serves every dataset)."""
        n_obj = len(data.object_names)
        return sorted({int(n) for n in config["object_counts"] if 2 <= int(n) <= n_obj})

    def units(self, dataset: Dataset, config: Mapping[str, Any]) -> list[Unit]:
        data = self._data(dataset, config)
        return [Unit(f"modality-{m}", {"modality": m}) for m in self._modalities(data, config)]

    def run_unit(
        self, dataset: Dataset, config: Any, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        data = self._data(dataset, config)
        m = unit.params["modality"]
        behaviors = self._behaviors(data, config)
        classes = _classes(data)
        k = int(config["k"])
        t0 = time.perf_counter()
        by_b = modality_vectors(data, m, behaviors, options=self._options(config))
        t_load = time.perf_counter() - t0
        som = SOMQuantizer(
            n_rows=int(config["som_rows"]),
            n_cols=int(config["som_cols"]),
            learning_rate=float(config["som_learning_rate"]),
            n_epochs=int(config["som_epochs"]),
            sample_fraction=float(config["som_sample_fraction"]),
            random_state=seed,
        )
        pooled = [v for _, vecs in by_b.values() for v in vecs]
        som.fit(pooled)
        t_som = time.perf_counter() - t0 - t_load
        costs = som.node_distances()
        if config["costs"] == "prototype":
            proto = np.linalg.norm(som.weights_[:, None, :] - som.weights_[None, :, :], axis=2)
            off = ~np.eye(costs.shape[0], dtype=bool)
            costs = proto * (costs[off].mean() / max(proto[off].mean(), 1e-12))
        gap = default_gap(costs) if config["gap"] is None else float(config["gap"])
        tokens = tokenize(by_b, som, classes)
        subsets = object_subsets(
            len(classes), self._object_counts(data, config), int(config["n_subsets"]), seed=int(config["subset_seed"])
        )
        arrays: dict[str, np.ndarray] = {}
        t_align = 0.0
        cells = 0
        for b, ctx in tokens.items():
            t1 = time.perf_counter()
            D = alignment_distances(
                ctx.tokens, costs=costs, gap=gap, precision=config["precision"], n_threads=config["threads"]
            )
            t_align += time.perf_counter() - t1
            lengths = np.array([t.shape[0] for t in ctx.tokens], dtype=np.int64)
            cells += int((np.outer(lengths, lengths).sum() - (lengths**2).sum()) // 2)
            arrays[f"{b}.codes"] = ctx.codes
            arrays[f"{b}.trials"] = np.asarray(ctx.trials, dtype=np.int64)
            arrays[f"{b}.lengths"] = lengths
            n10 = None if config["folds"] is None else int(config["folds"])
            n_trials = len(set(np.asarray(ctx.trials).tolist()))
            n5 = n_trials // 2 if config["pair_folds"] is None else int(config["pair_folds"])
            for name, n_folds in (("p10", n10), ("p5", n5)):
                if name == "p5" and not 2 <= n5 <= n_trials:
                    continue
                nb = fold_neighbours(D, ctx.codes, ctx.trials, n_folds=n_folds, k=k)
                arrays[f"{b}.{name}.folds"] = nb.folds
                arrays[f"{b}.{name}.test"] = nb.test
                arrays[f"{b}.{name}.inner"] = nb.inner
            sub_test = np.full((len(subsets), D.shape[0], k), -1, dtype=np.int64)
            sub_rel = []
            for s, (_, members) in enumerate(subsets):
                rows = np.isin(ctx.codes, members)
                nb = fold_neighbours(D, ctx.codes, ctx.trials, n_folds=n10, k=k, rows=rows)
                sub_test[s] = nb.test
                sub_rel.append(reliabilities(nb, ctx.codes, len(classes)))
            arrays[f"{b}.sub.test"] = sub_test
            arrays[f"{b}.sub.rel"] = np.array(sub_rel)
            vecs = by_b[b][1]
            if "dtw-knn" in config["peers"]:
                nb = fold_neighbours(dtw_distances(vecs), ctx.codes, ctx.trials, n_folds=n10, k=k)
                arrays[f"{b}.dtw-knn.folds"] = nb.folds
                arrays[f"{b}.dtw-knn.test"] = nb.test
                arrays[f"{b}.dtw-knn.inner"] = nb.inner
            if "svm-summary" in config["peers"]:
                X = np.stack([summary_features(v) for v in vecs])
                proba, folds, rel = svm_fold_probabilities(
                    X, ctx.codes, ctx.trials, n_folds=n10, n_classes=len(classes), seed=seed
                )
                arrays[f"{b}.svm-summary.proba"] = proba
                arrays[f"{b}.svm-summary.folds"] = folds
                arrays[f"{b}.svm-summary.rel"] = rel
        arrays["subset_sizes"] = np.array([n for n, _ in subsets], dtype=np.int64)
        arrays["subset_members"] = np.concatenate([members for _, members in subsets]).astype(np.int64)
        vec_sample = np.concatenate(pooled[:: max(1, len(pooled) // 50)])
        return UnitOutput(
            values={
                "quantization_error": float(som.quantization_error(vec_sample)),
                "topographic_error": float(som.topographic_error(vec_sample)),
                "gap": gap,
                "seconds_load": t_load,
                "seconds_som": t_som,
                "seconds_align": t_align,
                "gcups": cells / t_align / 1e9 if t_align > 0 else float("nan"),
                "mean_length": float(np.mean([t.shape[0] for c in tokens.values() for t in c.tokens])),
            },
            arrays=arrays,
        )

    # -- summary ---------------------------------------------------------------------------

    def summarize(self, dataset: Dataset, config: Mapping[str, Any], outputs: Mapping[str, UnitOutput]) -> Summary:
        data = self._data(dataset, config)
        classes = _classes(data)
        n_classes = len(classes)
        mods = [u.params["modality"] for u in self.units(dataset, config)]
        behaviors = self._behaviors(data, config)
        labels = {m: str(config["labels"].get(m, m)) for m in mods}
        arr = {m: outputs[f"modality-{m}"].arrays for m in mods}
        ctxs = [(b, m) for b in behaviors for m in mods if f"{b}.codes" in arr[m]]
        items: dict[tuple[int, object], int] = {}
        for b, m in ctxs:
            for c, t in zip(arr[m][f"{b}.codes"].tolist(), arr[m][f"{b}.trials"].tolist(), strict=True):
                items.setdefault((c, t), len(items))
        truth = np.array([c for c, _ in items], dtype=np.int64)

        def neighbours(b: str, m: str, p: str) -> FoldNeighbours:
            a = arr[m]
            return FoldNeighbours(a[f"{b}.{p}.folds"], a[f"{b}.{p}.test"], a[f"{b}.{p}.inner"])

        def scores(p: str) -> dict[tuple[str, str], ContextScores]:
            out = {}
            for b, m in ctxs:
                nb = neighbours(b, m, p)
                codes, trials = arr[m][f"{b}.codes"], arr[m][f"{b}.trials"]
                w = reliabilities(nb, codes, n_classes)
                out[(b, m)] = context_scores(items, codes, trials, nb.test, nb.folds, w, n_classes)
            return out

        s10 = scores("p10")
        fold_of_item = np.full(len(items), -1, dtype=np.int64)
        for (b, m), _ in s10.items():
            nb = neighbours(b, m, "p10")
            codes, trials = arr[m][f"{b}.codes"], arr[m][f"{b}.trials"]
            for r, (c, t) in enumerate(zip(codes.tolist(), trials.tolist(), strict=True)):
                fold_of_item[items[(c, t)]] = nb.folds[r]
        folds = sorted(set(fold_of_item[fold_of_item >= 0].tolist()))

        def acc_by_fold(parts: list[ContextScores]) -> Spread:
            return _fold_spread(parts, truth, fold_of_item, folds)

        def correct(parts: list[ContextScores]) -> tuple[np.ndarray, np.ndarray]:
            pred, present = fuse_scores(parts)
            return pred == truth, present

        conditions = {labels[m]: [m] for m in mods}
        if len(mods) > 1:
            conditions["combined"] = list(mods)

        # Table I: per behaviour, each modality alone and combined.
        table1: dict[str, dict[str, Any]] = {}
        reliability: dict[str, Spread] = {}
        for b in behaviors:
            row: dict[str, Any] = {}
            for cond, ms in conditions.items():
                parts = [s10[(b, m)] for m in ms if (b, m) in s10]
                if parts:
                    row[cond] = acc_by_fold(parts)
            table1[b] = row
            for m in mods:
                if (b, m) in s10:
                    nb = neighbours(b, m, "p10")
                    reliability[f"{b}/{m}"] = Spread.of(reliabilities(nb, arr[m][f"{b}.codes"], n_classes))
        table1["average"] = {
            cond: float(np.mean([table1[b][cond].mean for b in behaviors if cond in table1[b]])) for cond in conditions
        }

        # Fig. 11: 1..B behaviours, every combination, all modalities fused.
        by_set: dict[str, float] = {}
        by_n: dict[str, Spread] = {}
        for n in range(1, len(behaviors) + 1):
            accs = []
            for combo in itertools.combinations(behaviors, n):
                parts = [s10[(b, m)] for b in combo for m in mods if (b, m) in s10]
                ok, present = correct(parts)
                a = float(ok[present].mean())
                by_set["+".join(combo)] = a
                accs.append(a)
            by_n[str(n)] = Spread.of(accs)

        # Figs. 9-10: accuracy vs number of objects.
        sizes = outputs[f"modality-{mods[0]}"].arrays["subset_sizes"]
        for mm in mods[1:]:
            if not np.array_equal(arr[mm]["subset_members"], arr[mods[0]]["subset_members"]):
                raise SensorimotorError("the modality units drew different object subsets; rerun with --fresh")
        by_objects: dict[str, dict[str, dict[str, Spread]]] = {}
        by_objects_mean: dict[str, dict[str, Spread]] = {}
        for cond, ms in conditions.items():
            per_b: dict[str, list[list[float]]] = {b: [] for b in behaviors}
            for s in range(sizes.shape[0]):
                for b in behaviors:
                    parts = []
                    for m in ms:
                        if (b, m) not in s10:
                            continue
                        codes, trials = arr[m][f"{b}.codes"], arr[m][f"{b}.trials"]
                        w = arr[m][f"{b}.sub.rel"][s]
                        parts.append(
                            context_scores(
                                items,
                                codes,
                                trials,
                                arr[m][f"{b}.sub.test"][s],
                                neighbours(b, m, "p10").folds,
                                w,
                                n_classes,
                            )
                        )
                    if parts:
                        ok, present = correct(parts)
                        per_b[b].append([float(ok[present].mean()), float(sizes[s])])
            by_objects[cond] = {}
            for b in behaviors:
                pairs = np.array(per_b[b]).reshape(-1, 2)
                by_objects[cond][b] = {str(int(n)): Spread.of(pairs[pairs[:, 1] == n, 0]) for n in np.unique(sizes)}
            by_objects_mean[cond] = {}
            for n in np.unique(sizes):
                mat = np.array([[a for a, nn in per_b[b] if nn == n] for b in behaviors if per_b[b]])
                by_objects_mean[cond][str(int(n))] = Spread.of(mat.mean(axis=0)) if mat.size else Spread.of([])

        # Fig. 13: disagreement vs recognition improvement, 10-fold.
        points = []
        for cond, ms in conditions.items():
            single = {}
            for b in behaviors:
                parts = [s10[(b, m)] for m in ms if (b, m) in s10]
                if parts:
                    single[b] = correct(parts)
            for bi, bj in itertools.combinations(single, 2):
                (ci, pi), (cj, pj) = single[bi], single[bj]
                both = pi & pj
                dis = float(np.mean(ci[both] != cj[both]))
                parts = [s10[(b, m)] for b in (bi, bj) for m in ms if (b, m) in s10]
                cij, _ = correct(parts)
                ri = float(cij[both].mean() - (ci[both].mean() + cj[both].mean()) / 2)
                points.append({"condition": cond, "pair": f"{bi}+{bj}", "disagreement": dis, "improvement": ri})
        fit: dict[str, Any] = {}
        if len(points) >= 3:
            x = np.array([p["disagreement"] for p in points])
            y = np.array([p["improvement"] for p in points])
            lr = stats.linregress(x, y)
            fit = {
                "slope": float(lr.slope),
                "intercept": float(lr.intercept),
                "r": float(lr.rvalue),
                "p": float(lr.pvalue),
            }
            fit["r_by_condition"] = {}
            for cond in conditions:
                xs = np.array([p["disagreement"] for p in points if p["condition"] == cond])
                ys = np.array([p["improvement"] for p in points if p["condition"] == cond])
                if xs.size >= 3 and np.ptp(xs) > 0:
                    fit["r_by_condition"][cond] = float(stats.linregress(xs, ys).rvalue)

        run = _RunOutputs(arr, ctxs, behaviors, mods, conditions, items, truth, fold_of_item, folds, classes)
        ri = self._same_vs_different(run)
        online = self._online(run)
        peers = self._peers(config, run, table1)
        per_unit = {m: dict(outputs[f"modality-{m}"].values) for m in mods}
        metrics = {
            "n_objects": n_classes,
            "chance": 1.0 / n_classes,
            "n_folds": len(folds),
            "modalities": {m: labels[m] for m in mods},
            "table1": table1,
            "reliability_by_context": reliability,
            "accuracy_by_n_behaviors": by_n,
            "accuracy_by_behavior_set": by_set,
            "accuracy_by_n_objects": by_objects,
            "accuracy_by_n_objects_mean": by_objects_mean,
            "ri_same_vs_different": ri,
            "disagreement_points": points,
            "disagreement_fit": fit,
            "disagreement_fit_r": fit.get("r", float("nan")),
            "active_vs_random_by_k": online,
            "modality_units": per_unit,
            "peers": peers,
        }
        pred_rows = self._prediction_rows(run, s10)
        return Summary(metrics=metrics, predictions=pred_rows)

    def _peers(
        self, config: Mapping[str, Any], run: _RunOutputs, table1: Mapping[str, Mapping[str, Any]]
    ) -> dict[str, Any]:
        """Table I rows of each peer, and ours, on the same folds and with the same fusion."""
        arr, ctxs, behaviors, conditions, items = run.arr, run.ctxs, run.behaviors, run.conditions, run.items
        truth, fold_of_item, folds, n_classes = run.truth, run.fold_of_item, run.folds, run.n_classes
        if not config["peers"]:
            return {}
        out: dict[str, Any] = {"ours": {b: dict(table1[b]) for b in behaviors}}
        for peer in config["peers"]:
            scores: dict[tuple[str, str], ContextScores] = {}
            for b, m in ctxs:
                a = arr[m]
                codes, trials = a[f"{b}.codes"], a[f"{b}.trials"]
                if peer == "dtw-knn":
                    nb = FoldNeighbours(a[f"{b}.{peer}.folds"], a[f"{b}.{peer}.test"], a[f"{b}.{peer}.inner"])
                    w = reliabilities(nb, codes, n_classes)
                    scores[(b, m)] = context_scores(items, codes, trials, nb.test, nb.folds, w, n_classes)
                else:
                    proba, pf, rel = a[f"{b}.{peer}.proba"], a[f"{b}.{peer}.folds"], a[f"{b}.{peer}.rel"]
                    idx = np.array([items[(c, t)] for c, t in zip(codes.tolist(), trials.tolist(), strict=True)])
                    full = np.zeros((len(items), n_classes))
                    full[idx] = proba
                    weight = np.zeros(len(items))
                    wf = rel[pf]
                    weight[idx] = np.where(np.isfinite(wf), wf, 1.0)
                    present = np.zeros(len(items), dtype=bool)
                    present[idx] = True
                    scores[(b, m)] = ContextScores(full, np.full(len(items), -1, dtype=np.int64), weight, present)
            rows: dict[str, dict[str, Any]] = {}
            for b in behaviors:
                rows[b] = {}
                for cond, ms in conditions.items():
                    parts = [scores[(b, m)] for m in ms if (b, m) in scores]
                    if not parts:
                        continue
                    rows[b][cond] = _fold_spread(parts, truth, fold_of_item, folds)
            out[peer] = rows
        return out

    def _same_vs_different(self, run: _RunOutputs) -> dict[str, Any]:
        """Fig. 12: RI of one behaviour twice vs two different behaviours (pair_folds CV)."""
        arr, ctxs, behaviors, conditions, items = run.arr, run.ctxs, run.behaviors, run.conditions, run.items
        truth, n_classes = run.truth, run.n_classes
        if not all(f"{b}.p5.folds" in arr[m] for b, m in ctxs):
            return {}
        # Weighted per-item scores of each context under the pair protocol.
        score: dict[tuple[str, str], np.ndarray] = {}
        present: dict[tuple[str, str], np.ndarray] = {}
        fold_of = np.full(len(items), -1, dtype=np.int64)
        for b, m in ctxs:
            a = arr[m]
            nb = FoldNeighbours(a[f"{b}.p5.folds"], a[f"{b}.p5.test"], a[f"{b}.p5.inner"])
            w = reliabilities(nb, a[f"{b}.codes"], n_classes)
            cs = context_scores(items, a[f"{b}.codes"], a[f"{b}.trials"], nb.test, nb.folds, w, n_classes)
            score[(b, m)] = tie_broken_score(cs)
            present[(b, m)] = cs.present
            for r, (c, t) in enumerate(zip(a[f"{b}.codes"].tolist(), a[f"{b}.trials"].tolist(), strict=True)):
                fold_of[items[(c, t)]] = nb.folds[r]
        # Pairs of items of the same object in the same test fold.
        pairs_same: list[tuple[int, int]] = []
        pairs_diff: list[tuple[int, int]] = []
        by_obj_fold: dict[tuple[int, int], list[int]] = {}
        for i in range(len(items)):
            if fold_of[i] >= 0:
                by_obj_fold.setdefault((int(truth[i]), int(fold_of[i])), []).append(i)
        for group in by_obj_fold.values():
            pairs_same += list(itertools.combinations(sorted(group), 2))
            pairs_diff += [(i, j) for i in group for j in group]
        out: dict[str, Any] = {"by_condition": {}}
        for cond, ms in conditions.items():
            cs_b = {}
            for b in behaviors:
                parts = [(score[(b, m)], present[(b, m)]) for m in ms if (b, m) in score]
                if parts:
                    cs_b[b] = (sum(p for p, _ in parts), np.logical_or.reduce([q for _, q in parts]))
            single = {}
            for b, (s, p) in cs_b.items():
                single[b] = float(np.mean(np.argmax(s[p], axis=1) == truth[p]))

            def pair_acc(
                bi: str, bj: str, pairs: list[tuple[int, int]], cs: dict[str, tuple[np.ndarray, np.ndarray]] = cs_b
            ) -> float:
                si, pi = cs[bi]
                sj, pj = cs[bj]
                ok = [(i, j) for i, j in pairs if pi[i] and pj[j]]
                if not ok:
                    return float("nan")
                ii, jj = np.array(ok).T
                return float(np.mean(np.argmax(si[ii] + sj[jj], axis=1) == truth[ii]))

            same = {b: pair_acc(b, b, pairs_same) - single[b] for b in cs_b}
            diff = {
                f"{bi}+{bj}": pair_acc(bi, bj, pairs_diff) - (single[bi] + single[bj]) / 2
                for bi, bj in itertools.combinations(cs_b, 2)
            }
            out["by_condition"][cond] = {
                "single": single,
                "same": Spread.of(v for v in same.values() if np.isfinite(v)),
                "different": Spread.of(v for v in diff.values() if np.isfinite(v)),
                "same_by_behavior": same,
                "different_by_pair": diff,
            }
        main = "combined" if "combined" in out["by_condition"] else next(iter(out["by_condition"]))
        out["condition"] = main
        out["same"] = out["by_condition"][main]["same"]
        out["different"] = out["by_condition"][main]["different"]
        return out

    def _online(self, run: _RunOutputs) -> dict[str, Any]:
        """Online recogniser (10-fold): chosen order vs random order vs best fixed order."""
        arr, ctxs, behaviors, items, truth = run.arr, run.ctxs, run.behaviors, run.items, run.truth
        fold_of_item, folds, n_classes = run.fold_of_item, run.folds, run.n_classes
        results = []
        n_items = len(items)
        # Per context, once: its neighbours, every fold's reliability and its rows' item indices.
        per_ctx = {}
        for b, m in ctxs:
            a = arr[m]
            nb = FoldNeighbours(a[f"{b}.p10.folds"], a[f"{b}.p10.test"], a[f"{b}.p10.inner"])
            idx = np.array(
                [items[(c, t)] for c, t in zip(a[f"{b}.codes"].tolist(), a[f"{b}.trials"].tolist(), strict=True)]
            )
            per_ctx[(b, m)] = (nb, reliabilities(nb, a[f"{b}.codes"], n_classes), idx)
        for f in folds:
            test_c = {b: np.zeros((n_items, n_classes)) for b in behaviors}
            train_c = {b: np.zeros((n_items, n_classes)) for b in behaviors}
            for b, m in ctxs:
                nb, rel, idx = per_ctx[(b, m)]
                w = 1.0 if not np.isfinite(rel[f]) else float(rel[f])
                test_rows = np.flatnonzero(nb.folds == f)
                test_c[b][idx[test_rows]] += w * neighbour_shares(nb.test[test_rows], n_classes)
                train_rows = np.flatnonzero((nb.folds != f) & (nb.inner[f][:, 0] >= 0))
                train_c[b][idx[train_rows]] += w * neighbour_shares(nb.inner[f][train_rows], n_classes)
            is_test = fold_of_item == f
            is_train = (fold_of_item >= 0) & ~is_test
            results.append(
                evaluate_orders(
                    {b: c[is_test] for b, c in test_c.items()},
                    truth[is_test],
                    {b: c[is_train] for b, c in train_c.items()},
                    truth[is_train],
                )
            )
        mean = {key: np.mean([r[key] for r in results], axis=0).tolist() for key in ("active", "random", "best_fixed")}
        first: dict[str, int] = dict.fromkeys(behaviors, 0)
        for r in results:
            for b, c in r["active_first"].items():  # type: ignore[union-attr]
                first[b] += int(c)
        return {
            "k": list(range(1, len(behaviors) + 1)),
            **mean,
            "best_fixed_orders": [r["best_fixed_order"] for r in results],
            "active_first": first,
        }

    def _prediction_rows(self, run: _RunOutputs, s10: Mapping[tuple[str, str], ContextScores]) -> dict[str, np.ndarray]:
        ctxs, behaviors, mods, items, truth = run.ctxs, run.behaviors, run.mods, run.items, run.truth
        fold_of_item, classes = run.fold_of_item, run.classes
        cols: dict[str, list[Any]] = {k: [] for k in ("group", "fold", "object", "trial", "truth", "predicted")}
        keys = list(items)
        groups = [(f"{b}/{m}", [s10[(b, m)]]) for b, m in ctxs]
        groups += [(f"{b}/combined", [s10[(b, m)] for m in mods if (b, m) in s10]) for b in behaviors]
        groups.append(("all", [s10[c] for c in ctxs]))
        for name, parts in groups:
            pred, present = fuse_scores(parts)
            for i in np.flatnonzero(present):
                c, t = keys[i]
                for col, v in zip(
                    cols,
                    (
                        name,
                        int(fold_of_item[i]),
                        str(classes[c]),
                        int(t),
                        str(classes[truth[i]]),
                        str(classes[pred[i]]),
                    ),
                    strict=True,
                ):
                    cols[col].append(v)
        return {k: np.asarray(v, dtype=object) for k, v in cols.items()}

    def reference(self, config: Mapping[str, Any]) -> dict[str, Any]:
        return {
            "source": "Sinapov et al. (2011), real WAM arm, 50 objects, 10 trials (percent)",
            "table1": {b: {"audio": a, "proprioception": p, "combined": c} for b, (a, p, c) in PAPER_TABLE1.items()},
            "accuracy_by_n_behaviors": {"5": PAPER_ALL_FIVE},
            "ri_same_vs_different": "improvement larger for two different behaviours than for the same one twice",
            "disagreement_fit_r": "linear relation between disagreement and improvement (r not reported)",
            "chance": 2.0,
        }

    def deviations(self, config: Mapping[str, Any]) -> list[str]:
        out = [
            "The SOM of each modality is trained on a random fifth of the vectors of every interaction (labels "
            "unused), once per run, as the paper describes it, rather than once per fold (docs/deviations.md).",
            "Reliability weights: leave-one-trial-out k-NN accuracy inside the training folds, from the same "
            "distance matrix (the paper: 'cross-validation on the training set').",
            f"Gap cost {'= mean off-diagonal substitution cost' if config['gap'] is None else config['gap']} and raw "
            "alignment cost as the distance (the paper gives neither).",
        ]
        if config["costs"] != "grid":
            out.append("Substitution costs from SOM prototype distances, not grid distances (the paper's choice).")
        if config["max_objects"]:
            out.append(f"Only the first {config['max_objects']} objects (quick run).")
        return out


__all__ = ["PAPER_ALL_FIVE", "PAPER_TABLE1", "Sinapov2011Experiment"]
