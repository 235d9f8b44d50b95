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
orders.

Units, in two stages. First one unit per modality (``modality-M``): it loads that
modality once, trains its SOM and computes every context's distances and neighbours.
Then the fusion units, each needing every modality unit (the items are shared across
modalities): one per behaviour for Table I (``table1-B``), per number of behaviours for
Fig. 11 (``behaviors-N``), per (behaviour, condition) for Figs. 9-10 (``objects-B-C``),
per condition for Figs. 12 and 13 (``pairs-C``, ``disagreement-C``, the latter's line fit
in ``disagreement-fit``), per Table I fold for the online recogniser (``online-foldF``),
per peer (``peers-P``) and one for the predictions table. A condition ``C`` is the
modalities fused, joined by ``+``. The fusion units are in
:mod:`sensorimotor.experiments._sinapov2011_fusion`, the peers in
:data:`sensorimotor.tasks.peers.PEERS`; :meth:`Sinapov2011Experiment.summarize` only
aggregates their outputs.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from sensorimotor.align import PRECISIONS, alignment_distances, default_gap
from sensorimotor.data.dataset import Dataset
from sensorimotor.evaluation.results import Spread
from sensorimotor.experiments._sinapov2011_fusion import FUSION_UNITS, DisagreementFit, RunOutputs, fit_disagreement
from sensorimotor.experiments.base import Experiment, Summary, Unit, UnitOutput, register
from sensorimotor.experiments.config import ExperimentConfig, option
from sensorimotor.experiments.metrics.sinapov2011 import (
    ConditionImprovement,
    ModalityUnit,
    Online,
    SameVsDifferent,
    Sinapov2011Metrics,
    SpreadJSON,
)
from sensorimotor.experiments.options import integer, mapping, names, number, number_list, one_of, text
from sensorimotor.experiments.requirements import (
    Condition,
    KnownNames,
    ModalitiesHold,
    Requirement,
    SelectedContexts,
)
from sensorimotor.features.som import SOMQuantizer
from sensorimotor.tasks.peers import PEERS, PeerSettings
from sensorimotor.tasks.sequence_knn import (
    SequenceOptions,
    TokenContext,
    fold_neighbours,
    modality_vectors,
    object_subsets,
    reliabilities,
    tokenize,
)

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


@dataclass(frozen=True)
class Sinapov2011Config(ExperimentConfig):
    """Configuration of :class:`Sinapov2011Experiment` (``--set KEY=VALUE``)."""

    behaviors: list[str] | None = option(
        None, "behaviours (None: every one with a stream modality)", names(none=True, empty=False)
    )
    modalities: list[str] | None = option(
        None, "modalities (None: every one with streams)", names(none=True, empty=False)
    )
    labels: dict[str, str] = option(
        {"torque": "proprioception", "audio": "audio"},
        "names shown for modalities in Table I (others keep their own name)",
        mapping(text()),
    )
    k: int = option(3, "k of the k-NN", integer(1))
    som_rows: int = option(6, "rows of the SOM grid", integer(1))
    som_cols: int = option(6, "columns of the SOM grid", integer(1))
    som_learning_rate: float = option(0.7, "initial learning rate of the SOM", number(0, closed="neither"))
    som_epochs: int = option(5, "training epochs of the SOM", integer(1))
    som_sample_fraction: float = option(
        0.2, "share of every interaction's vectors the SOM is trained on", number(0, 1, closed="right")
    )
    costs: str = option(
        "grid",
        "substitution costs: grid (distance of SOM nodes on the 2-D grid, the paper) or prototype "
        "(distance of their weight vectors, rescaled to the grid's mean)",
        one_of(COSTS),
    )
    gap: float | None = option(None, "gap cost (None: the mean off-diagonal substitution cost)", number(0, none=True))
    precision: str = option("auto", "alignment kernel precision (align.alignment_distances)", one_of(PRECISIONS))
    threads: int | None = option(
        None, "threads of the alignment kernel inside a unit (None: numba's default)", integer(1, none=True)
    )
    object_counts: list[int] = option(
        [2, 5, 10, 15, 20, 25, 30, 35, 40, 45, 50],
        "Figs. 9-10: object-set sizes (sizes above the objects present are dropped)",
        number_list(2, integral=True, empty=False),
        quick=[2, 5, 10],
    )
    n_subsets: int = option(20, "Figs. 9-10: random object subsets per size", integer(1), quick=3)
    subset_seed: int = option(
        0,
        "seed of the object subsets: one draw shared by every modality's unit (a unit's own seed differs "
        "per modality, and fused modalities must see the same subsets)",
        integer(0),
    )
    pair_folds: int | None = option(
        None,
        "Fig. 12: folds of the same-vs-different protocol (None: two trials per fold, 10 trials -> 5 folds; "
        "skipped with fewer than 4 trials)",
        integer(2, none=True),
    )
    spike_width: int = option(10, "preprocessing (methods.md §1): spike filter window (samples)", integer(1))
    spike_std: float = option(
        3.0, "preprocessing: spike threshold (standard deviations from the window median)", number(0, closed="neither")
    )
    smooth_width: int = option(
        10, "preprocessing: moving-average width (samples) after the spike filter; 1 disables it", integer(1)
    )
    n_bins: int = option(33, "preprocessing: frequency bins of the sound spectrogram", integer(1))
    window_s: float = option(0.0266, "preprocessing: spectrogram window (seconds)", number(0, closed="neither"))
    hop_s: float = option(0.010, "preprocessing: spectrogram hop (seconds)", number(0, closed="neither"))
    folds: int | None = option(
        None, "Table I folds: None = one per trial (fold k = trial k); an int groups trials", integer(2, none=True)
    )
    peers: list[str] = option(
        [],
        "peers run on the same folds (tasks.peers.PEERS): dtw-knn, svm-summary, minirocket, cnn1d",
        names(sorted(PEERS)),
    )
    peer_length: int | None = option(
        128,
        "minirocket and cnn1d peers: samples every vector sequence is resampled to, by linear interpolation "
        "(None: the median length of the context's sequences)",
        integer(1, none=True),
    )
    minirocket_kernels: int = option(
        10_000, "minirocket peer: features of the transform (the paper's 10,000)", integer(84)
    )
    cnn_epochs: int = option(60, "cnn1d peer: training epochs of each network", integer(1), quick=20)
    cnn_inner_folds: int | None = option(
        2,
        "cnn1d peer: inner trial folds for its reliabilities (None: leave-one-trial-out, a network per training trial)",
        integer(2, none=True),
    )
    max_objects: int | None = option(
        None, "keep the first objects only (a method-preserving size cut)", integer(2, none=True), quick=12
    )


def _classes(dataset: Dataset) -> np.ndarray:
    """The object names in sorted order: object code ``i`` is ``classes[i]``."""
    return np.array(sorted(dataset.object_names), dtype=object)


def _condition_key(modalities: Sequence[str]) -> str:
    """A condition in unit keys: its modalities joined by ``+`` (labels are free text, names are not)."""
    return "+".join(modalities)


# -- the summary: aggregation of the units' outputs only -------------------------------------
def _table1_metrics(
    outputs: Mapping[str, UnitOutput], behaviors: list[str], conditions: Mapping[str, list[str]]
) -> tuple[dict[str, dict[str, SpreadJSON]], dict[str, float], dict[str, SpreadJSON]]:
    """Table I's behaviour rows, its average row and every context's reliabilities, from the ``table1-B`` units."""
    rows: dict[str, dict[str, SpreadJSON]] = {}
    reliability: dict[str, SpreadJSON] = {}
    for b in behaviors:
        v = outputs[f"table1-{b}"].values
        rows[b] = {cond: Spread.json_of(acc) for cond, acc in v["accuracy"].items()}
        reliability |= {f"{b}/{m}": Spread.json_of(rel) for m, rel in v["reliability"].items()}
    average = {
        cond: float(np.mean([rows[b][cond]["mean"] for b in behaviors if cond in rows[b]])) for cond in conditions
    }
    return rows, average, reliability


def _behaviors_metrics(
    outputs: Mapping[str, UnitOutput], n_behaviors: int
) -> tuple[dict[str, float], dict[str, SpreadJSON]]:
    """Fig. 11: accuracy by behaviour set, and its spread by number of behaviours."""
    by_set: dict[str, float] = {}
    by_n: dict[str, SpreadJSON] = {}
    for n in range(1, n_behaviors + 1):
        sets = outputs[f"behaviors-{n}"].values["sets"]
        by_set |= {name: acc for name, acc in sets}
        by_n[str(n)] = Spread.json_of(acc for _, acc in sets)
    return by_set, by_n


def _objects_metrics(
    outputs: Mapping[str, UnitOutput], behaviors: list[str], conditions: Mapping[str, list[str]]
) -> tuple[dict[str, dict[str, dict[str, SpreadJSON]]], dict[str, dict[str, SpreadJSON]]]:
    """Figs. 9-10: accuracy by number of objects per behaviour, and its mean over behaviours."""
    by_objects: dict[str, dict[str, dict[str, SpreadJSON]]] = {}
    by_objects_mean: dict[str, dict[str, SpreadJSON]] = {}
    for cond, ms in conditions.items():
        found = {b: outputs[f"objects-{b}-{_condition_key(ms)}"].values for b in behaviors}
        per_b = {b: v["points"] for b, v in found.items()}
        sizes = found[behaviors[0]]["sizes"]
        by_objects[cond] = {}
        for b in behaviors:
            pairs = np.array(per_b[b]).reshape(-1, 2)
            by_objects[cond][b] = {str(n): Spread.json_of(pairs[pairs[:, 1] == n, 0]) for n in sizes}
        by_objects_mean[cond] = {}
        for n in sizes:
            mat = np.array([[a for a, nn in per_b[b] if nn == n] for b in behaviors if per_b[b]])
            by_objects_mean[cond][str(n)] = Spread.json_of(mat.mean(axis=0)) if mat.size else Spread.json_of([])
    return by_objects, by_objects_mean


def _same_vs_different_metrics(
    outputs: Mapping[str, UnitOutput], conditions: Mapping[str, list[str]]
) -> SameVsDifferent:
    """Fig. 12 from the ``pairs-C`` units: empty when the pair protocol did not run."""
    found = {cond: outputs[f"pairs-{_condition_key(ms)}"].values for cond, ms in conditions.items()}
    if not all(found.values()):
        return {}
    by_condition: dict[str, ConditionImprovement] = {}
    for cond, v in found.items():
        by_condition[cond] = {
            "single": v["single"],
            "same": Spread.json_of(x for x in v["same"].values() if np.isfinite(x)),
            "different": Spread.json_of(x for x in v["different"].values() if np.isfinite(x)),
            "same_by_behavior": v["same"],
            "different_by_pair": v["different"],
        }
    main = "combined" if "combined" in by_condition else next(iter(by_condition))
    return {
        "by_condition": by_condition,
        "condition": main,
        "same": by_condition[main]["same"],
        "different": by_condition[main]["different"],
    }


def _online_metrics(results: list[Mapping[str, Any]], behaviors: list[str]) -> Online:
    """The online recogniser: accuracies after k behaviours, averaged over the folds' units."""

    def mean(key: str) -> list[float]:
        return np.mean([r[key] for r in results], axis=0).tolist()

    first: dict[str, int] = dict.fromkeys(behaviors, 0)
    for r in results:
        for b, c in r["active_first"].items():
            first[b] += int(c)
    return {
        "k": list(range(1, len(behaviors) + 1)),
        "active": mean("active"),
        "random": mean("random"),
        "best_fixed": mean("best_fixed"),
        "best_fixed_orders": [r["best_fixed_order"] for r in results],
        "active_first": first,
    }


def _prediction_columns(found: UnitOutput, classes: np.ndarray) -> dict[str, np.ndarray]:
    """The ``predictions`` unit's rows with names for groups and objects (``predictions.parquet``)."""
    a = found.arrays
    groups = found.values["groups"]
    cols: dict[str, list[Any]] = {
        "group": [groups[g] for g in a["group"].tolist()],
        "fold": a["fold"].tolist(),
        "object": [str(classes[c]) for c in a["object"].tolist()],
        "trial": a["trial"].tolist(),
        "truth": [str(classes[c]) for c in a["truth"].tolist()],
        "predicted": [str(classes[c]) for c in a["predicted"].tolist()],
    }
    return {k: np.asarray(v, dtype=object) for k, v in cols.items()}


@register
class Sinapov2011Experiment(Experiment[Sinapov2011Config, Sinapov2011Metrics]):
    """SOM token sequences, alignment k-NN, reliability-weighted fusion; see the module docstring."""

    name = "sinapov2011"
    summary = (
        "interactive object recognition: SOM sequences, Needleman-Wunsch 3-NN, weighted fusion (Table I, Figs 9-13)"
    )
    paper = (
        "Sinapov, Wiemer, Stoytchev (2011), Interactive object recognition using proprioceptive and auditory feedback"
    )

    def _options(self, config: Sinapov2011Config) -> SequenceOptions:
        """How streams become vector sequences (the preprocessing options)."""
        return SequenceOptions(
            spike_width=config.spike_width,
            spike_std=float(config.spike_std),
            smooth_width=config.smooth_width,
            n_bins=config.n_bins,
            window_s=float(config.window_s),
            hop_s=float(config.hop_s),
        )

    def _data(self, dataset: Dataset, config: Sinapov2011Config) -> Dataset:
        """The dataset, cut to the first ``max_objects`` objects where set."""
        if config.max_objects:
            keep = sorted(dataset.object_names)[: config.max_objects]
            return dataset.select(object=keep)
        return dataset

    def _modalities(self, dataset: Dataset, config: Sinapov2011Config) -> list[str]:
        """The stream modalities chosen (all by default) that some context has."""
        chosen = config.modalities or [m for m, s in dataset.modality_specs.items() if not s.has_features]
        return [m for m in chosen if any(mm == m for _, mm in dataset.contexts())]

    def _behaviors(self, dataset: Dataset, config: Sinapov2011Config) -> list[str]:
        """The behaviours chosen (all by default) that have one of the modalities."""
        mods = set(self._modalities(dataset, config))
        present = [b for b in dataset.behaviors if any((b, m) in set(dataset.contexts()) for m in mods)]
        return [b for b in (config.behaviors or present) if b in present]

    def _conditions(self, mods: list[str], config: Sinapov2011Config) -> dict[str, list[str]]:
        """Condition label -> modalities fused: each modality alone (by its label), then all of them."""
        labels = {m: str(config.labels.get(m, m)) for m in mods}
        conditions = {labels[m]: [m] for m in mods}
        if len(mods) > 1:
            conditions["combined"] = list(mods)
        return conditions

    def requirements(self) -> tuple[Requirement, ...]:
        return (
            KnownNames("behaviors", "behavior"),
            KnownNames("modalities", "modality"),
            ModalitiesHold("modalities", "streams", fix="sinapov2011 aligns raw streams: --set modalities to those"),
            SelectedContexts(
                self._stream_contexts,
                holding="streams",
                fix="sinapov2011 aligns raw streams: import the recordings themselves (csv-wav, rosbag2), "
                "not feature vectors",
            ),
            Condition("object_counts", "object-set sizes (object_counts) that the objects allow", self._counts_problem),
            Condition("trials", "at least 2 trials per context (and folds) for the trial folds", self._trials_problem),
        )

    def _stream_contexts(self, dataset: Dataset, config: Sinapov2011Config) -> list[tuple[str, str]]:
        """The contexts the run aligns: its behaviours' stream modalities (on the objects kept)."""
        data = self._data(dataset, config)
        have = set(data.contexts())
        mods = self._modalities(data, config)
        return [(b, m) for b in self._behaviors(data, config) for m in mods if (b, m) in have]

    def _counts_problem(self, dataset: Dataset, config: Sinapov2011Config) -> str | None:
        data = self._data(dataset, config)
        if self._object_counts(data, config):
            return None
        return (
            f"object_counts {config.object_counts}: expected sizes from 2 to the {len(data.object_names)} objects "
            "(--set object_counts='[2, ...]')"
        )

    def _trials_problem(self, dataset: Dataset, config: Sinapov2011Config) -> str | None:
        """Table I's trial folds: fold k = trial k, so a context needs 2 trials, and ``folds`` at most its trials."""
        data = self._data(dataset, config)
        trials: dict[tuple[str, str], set[int]] = {}
        for r in data.records:
            for m in r.signal_modalities:
                trials.setdefault((r.behavior, m), set()).add(r.trial)
        need = 2 if config.folds is None else config.folds
        for b, m in self._stream_contexts(dataset, config):
            n = len(trials.get((b, m), ()))
            if 0 < n < need:  # none: no streams there, which ModalitiesHold and SelectedContexts report
                fix = f"--set folds={n}" if config.folds is not None and n >= 2 else "record more trials"
                return f"context {b}/{m} has {n} distinct trial(s): the trial folds need {need} (folds); {fix}"
        return None

    def check_config(self, dataset: Dataset, config: Sinapov2011Config) -> None:
        # Each peer's extra before any work, not at the first fold; in the registry's order, so
        # that of two missing extras the same one is named whatever the order of --set peers.
        for name, spec in PEERS.items():
            if name in config.peers:
                spec.check()

    def _object_counts(self, data: Dataset, config: Sinapov2011Config) -> list[int]:
        """Subset sizes that fit the data (larger ones are dropped, so one config serves every dataset)."""
        n_obj = len(data.object_names)
        return sorted({int(n) for n in config.object_counts if 2 <= int(n) <= n_obj})

    def _max_folds(self, data: Dataset, config: Sinapov2011Config, behaviors: list[str]) -> int:
        """At least as many as any context's Table I folds (one per trial there, or ``folds``).

        The online units run one per fold, before the folds are known; a unit whose fold no
        item falls in returns nothing.
        """
        if config.folds is not None:
            return config.folds
        return len({r.trial for r in data.records if r.behavior in behaviors})

    def units(self, dataset: Dataset, config: Sinapov2011Config) -> list[Unit]:
        data = self._data(dataset, config)
        mods = self._modalities(data, config)
        behaviors = self._behaviors(data, config)
        conditions = self._conditions(mods, config)
        first = [Unit(f"modality-{m}", {"kind": "modality", "modality": m}) for m in mods]
        needs = tuple(u.key for u in first)

        def fusion(key: str, kind: str, **params: Any) -> Unit:
            return Unit(key, {"kind": kind, **params}, needs)

        second = [fusion(f"table1-{b}", "table1", behavior=b) for b in behaviors]
        second += [fusion(f"behaviors-{n}", "behaviors", n=n) for n in range(1, len(behaviors) + 1)]
        second += [
            fusion(f"objects-{b}-{_condition_key(ms)}", "objects", behavior=b, condition=cond)
            for cond, ms in conditions.items()
            for b in behaviors
        ]
        points = [
            fusion(f"disagreement-{_condition_key(ms)}", "disagreement", condition=c) for c, ms in conditions.items()
        ]
        fit = Unit(
            "disagreement-fit",
            {"kind": "disagreement-fit", "conditions": list(conditions)},
            tuple(u.key for u in points),
        )
        second += [*points, fit]
        second += [fusion(f"pairs-{_condition_key(ms)}", "pairs", condition=c) for c, ms in conditions.items()]
        second += [fusion(f"online-fold{f}", "online", fold=f) for f in range(self._max_folds(data, config, behaviors))]
        second += [fusion(f"peers-{p}", "peers", peer=p) for p in config.peers]
        second.append(fusion("predictions", "predictions"))
        return first + second

    def run_unit(
        self, dataset: Dataset, config: Sinapov2011Config, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        data = self._data(dataset, config)
        kind = unit.params["kind"]
        if kind == "modality":
            return self._run_modality(data, config, unit.params["modality"], seed)
        if kind == "disagreement-fit":  # in the order of its needs, the conditions' order
            points = [p for key in unit.needs for p in inputs[key].values["points"]]
            return UnitOutput({"fit": fit_disagreement(points, unit.params["conditions"])})
        mods = self._modalities(data, config)
        run = RunOutputs.index(
            {m: inputs[f"modality-{m}"].arrays for m in mods},
            self._behaviors(data, config),
            mods,
            self._conditions(mods, config),
            _classes(data),
        )
        return FUSION_UNITS[kind](run, unit.params)

    # -- the modality units ------------------------------------------------------------------

    def _run_modality(self, data: Dataset, config: Sinapov2011Config, m: str, seed: int) -> UnitOutput:
        """One modality: its SOM, every context's distances, their neighbours under each protocol."""
        behaviors = self._behaviors(data, config)
        classes = _classes(data)
        t0 = time.perf_counter()
        by_b = modality_vectors(data, m, behaviors, options=self._options(config))
        t_load = time.perf_counter() - t0
        som = SOMQuantizer(
            n_rows=config.som_rows,
            n_cols=config.som_cols,
            learning_rate=float(config.som_learning_rate),
            n_epochs=config.som_epochs,
            sample_fraction=float(config.som_sample_fraction),
            random_state=seed,
        )
        pooled = [v for _, vecs in by_b.values() for v in vecs]
        som.fit(pooled)
        t_som = time.perf_counter() - t0 - t_load
        costs = som.node_distances()
        if config.costs == "prototype":
            proto = np.linalg.norm(som.weights_[:, None, :] - som.weights_[None, :, :], axis=2)
            off = ~np.eye(costs.shape[0], dtype=bool)
            costs = proto * (costs[off].mean() / max(proto[off].mean(), 1e-12))
        gap = default_gap(costs) if config.gap is None else float(config.gap)
        tokens = tokenize(by_b, som, classes)
        subsets = object_subsets(
            len(classes), self._object_counts(data, config), config.n_subsets, seed=config.subset_seed
        )
        arrays: dict[str, np.ndarray] = {}
        t_align = 0.0
        cells = 0
        for b, ctx in tokens.items():
            t1 = time.perf_counter()
            D = alignment_distances(
                ctx.tokens, costs=costs, gap=gap, precision=config.precision, n_threads=config.threads
            )
            t_align += time.perf_counter() - t1
            lengths = np.array([t.shape[0] for t in ctx.tokens], dtype=np.int64)
            cells += int((np.outer(lengths, lengths).sum() - (lengths**2).sum()) // 2)
            arrays[f"{b}.codes"] = ctx.codes
            arrays[f"{b}.trials"] = np.asarray(ctx.trials, dtype=np.int64)
            arrays[f"{b}.lengths"] = lengths
            arrays |= self._context_arrays(config, b, ctx, D, subsets, len(classes))
            arrays |= self._peer_arrays(config, b, ctx, by_b[b][1], len(classes), seed)
        arrays["subset_sizes"] = np.array([n for n, _ in subsets], dtype=np.int64)
        arrays["subset_members"] = np.concatenate([members for _, members in subsets]).astype(np.int64)
        vec_sample = np.concatenate(pooled[:: max(1, len(pooled) // 50)])
        values: ModalityUnit = {
            "quantization_error": float(som.quantization_error(vec_sample)),
            "topographic_error": float(som.topographic_error(vec_sample)),
            "gap": gap,
            "seconds_load": t_load,
            "seconds_som": t_som,
            "seconds_align": t_align,
            "gcups": cells / t_align / 1e9 if t_align > 0 else float("nan"),
            "mean_length": float(np.mean([t.shape[0] for c in tokens.values() for t in c.tokens])),
        }
        return UnitOutput(values=values, arrays=arrays)

    def _context_arrays(
        self,
        config: Sinapov2011Config,
        b: str,
        ctx: TokenContext,
        D: np.ndarray,
        subsets: list[tuple[int, np.ndarray]],
        n_classes: int,
    ) -> dict[str, np.ndarray]:
        """Context ``b``'s neighbours: Table I folds, pair folds (Fig. 12), each object subset (Figs. 9-10)."""
        k = config.k
        arrays: dict[str, np.ndarray] = {}
        n10 = config.folds
        n_trials = len(set(np.asarray(ctx.trials).tolist()))
        n5 = n_trials // 2 if config.pair_folds is None else config.pair_folds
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
            sub_rel.append(reliabilities(nb, ctx.codes, n_classes))
        arrays[f"{b}.sub.test"] = sub_test
        arrays[f"{b}.sub.rel"] = np.array(sub_rel)
        return arrays

    @staticmethod
    def _peer_settings(config: Sinapov2011Config) -> PeerSettings:
        """What the peers read of the configuration: the Table I folds, and their own options."""
        return PeerSettings(
            n_folds=config.folds,
            k=config.k,
            length=config.peer_length,
            minirocket_kernels=config.minirocket_kernels,
            cnn_epochs=config.cnn_epochs,
            cnn_inner_folds=config.cnn_inner_folds,
        )

    def _peer_arrays(
        self, config: Sinapov2011Config, b: str, ctx: TokenContext, vecs: list[np.ndarray], n_classes: int, seed: int
    ) -> dict[str, np.ndarray]:
        """The peers' neighbours (DTW k-NN) or probabilities (the others) for context ``b``, on the Table I folds.

        Each peer's wall time on the context is ``{b}.{peer}.seconds`` (its work from the vector
        sequences on; making the sequences is shared with ours and not counted).
        """
        settings = self._peer_settings(config)
        arrays: dict[str, np.ndarray] = {}
        for peer in config.peers:
            t0 = time.perf_counter()
            found = PEERS.lookup(peer).fit(vecs, ctx.codes, ctx.trials, settings, n_classes, seed, b)
            arrays |= {f"{b}.{peer}.{k}": v for k, v in found.items()}
            arrays[f"{b}.{peer}.seconds"] = np.array(time.perf_counter() - t0)
        return arrays

    # -- summary ---------------------------------------------------------------------------

    def summarize(
        self, dataset: Dataset, config: Sinapov2011Config, outputs: Mapping[str, UnitOutput]
    ) -> Summary[Sinapov2011Metrics]:
        data = self._data(dataset, config)
        classes = _classes(data)
        n_classes = len(classes)
        mods = self._modalities(data, config)
        behaviors = self._behaviors(data, config)
        conditions = self._conditions(mods, config)
        rows, average, reliability = _table1_metrics(outputs, behaviors, conditions)
        table1: dict[str, dict[str, SpreadJSON | float]] = {b: {**row} for b, row in rows.items()}
        table1["average"] = {**average}
        by_set, by_n = _behaviors_metrics(outputs, len(behaviors))
        by_objects, by_objects_mean = _objects_metrics(outputs, behaviors, conditions)
        fit: DisagreementFit = outputs["disagreement-fit"].values["fit"]
        online = [
            outputs[u.key].values
            for u in self.units(dataset, config)
            if u.params["kind"] == "online" and outputs[u.key].values
        ]
        peers: dict[str, dict[str, dict[str, SpreadJSON]]] = {}
        peer_seconds: dict[str, float] = {}
        if config.peers:
            peers["ours"] = {b: dict(rows[b]) for b in behaviors}
            # Ours: its SOMs and alignments (making the vector sequences is shared and not counted).
            units = {m: outputs[f"modality-{m}"].values for m in mods}
            peer_seconds["ours"] = float(sum(u["seconds_som"] + u["seconds_align"] for u in units.values()))
            for p in config.peers:
                found = outputs[f"peers-{p}"].values
                peers[p] = {
                    b: {cond: Spread.json_of(acc) for cond, acc in row.items()} for b, row in found["rows"].items()
                }
                peer_seconds[p] = float(found.get("seconds", float("nan")))
        metrics: Sinapov2011Metrics = {
            "n_objects": n_classes,
            "chance": 1.0 / n_classes,
            "n_folds": outputs["predictions"].values["n_folds"],
            "modalities": {m: str(config.labels.get(m, m)) for m in mods},
            "table1": table1,
            "reliability_by_context": reliability,
            "accuracy_by_n_behaviors": by_n,
            "accuracy_by_behavior_set": by_set,
            "accuracy_by_n_objects": by_objects,
            "accuracy_by_n_objects_mean": by_objects_mean,
            "ri_same_vs_different": _same_vs_different_metrics(outputs, conditions),
            "disagreement_points": [
                p
                for cond, ms in conditions.items()
                for p in outputs[f"disagreement-{_condition_key(ms)}"].values["points"]
            ],
            "disagreement_fit": fit,
            "disagreement_fit_r": fit.get("r", float("nan")),
            "active_vs_random_by_k": _online_metrics(online, behaviors),
            # Each as _run_modality made it (a ModalityUnit; a checkpoint hands its values back untyped).
            "modality_units": {m: cast(ModalityUnit, dict(outputs[f"modality-{m}"].values)) for m in mods},
            "peers": peers,
        }
        if config.peers:  # only then: a run without peers keeps its metrics as they were
            metrics["peer_seconds"] = peer_seconds
        return Summary(metrics=metrics, predictions=_prediction_columns(outputs["predictions"], classes))

    def reference(self, config: Sinapov2011Config) -> dict[str, Any]:
        return {
            "source": "Sinapov et al. (2011), real WAM arm, 50 objects, 10 trials (percent)",
            "table1": {b: {"audio": a, "proprioception": p, "combined": c} for b, (a, p, c) in PAPER_TABLE1.items()},
            "accuracy_by_n_behaviors": {"5": PAPER_ALL_FIVE},
            "ri_same_vs_different": "improvement larger for two different behaviours than for the same one twice",
            "disagreement_fit_r": "linear relation between disagreement and improvement (r not reported)",
            "chance": 2.0,
        }

    def deviations(self, config: Sinapov2011Config) -> list[str]:
        out = [
            "The SOM of each modality is trained on a random fifth of the vectors of every interaction (labels "
            "unused), once per run, as the paper describes it, rather than once per fold (docs/deviations.md).",
            "Reliability weights: leave-one-trial-out k-NN accuracy inside the training folds, from the same "
            "distance matrix (the paper: 'cross-validation on the training set').",
            f"Gap cost {'= mean off-diagonal substitution cost' if config.gap is None else config.gap} and raw "
            "alignment cost as the distance (the paper gives neither).",
        ]
        if config.costs != "grid":
            out.append("Substitution costs from SOM prototype distances, not grid distances (the paper's choice).")
        if config.max_objects:
            out.append(f"Only the first {config.max_objects} objects (quick run).")
        return out + self._peer_deviations(config)

    def _peer_deviations(self, config: Sinapov2011Config) -> list[str]:
        """How the time-series peers were run (beside the paper, which has none)."""
        chosen = [spec for name, spec in PEERS.items() if name in config.peers]  # in the registry's order
        out = []
        if any(spec.resampled for spec in chosen):
            length = (
                "the median length of its context's sequences"
                if config.peer_length is None
                else f"{config.peer_length} samples"
            )
            out.append(
                f"minirocket and cnn1d peers: every vector sequence resampled to {length} (linear interpolation)."
            )
        settings = self._peer_settings(config)
        return out + [spec.deviation(settings) for spec in chosen if spec.deviation is not None]


__all__ = ["PAPER_ALL_FIVE", "PAPER_TABLE1", "Sinapov2011Config", "Sinapov2011Experiment"]
