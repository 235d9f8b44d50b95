"""``higy2016``: haptic object recognition by combining modalities and exploratory procedures.

Higy, Ciliberto, Rosasco & Natale (2016), methods.md section 3. Each session of an object is
one run of every procedure (behaviour) on it; its modalities become fixed-length vectors, the
*snapshot* (every channel's last value) and the *Fourier* features (lowest DFT coefficients of
every channel, real and imaginary parts; :mod:`sensorimotor.features.haptic`), or a
modality's stored feature vectors as they are. A *context* is a (modality, feature) pair of a
procedure. Every classifier is GURLS' RLS (:class:`~sensorimotor.models.rls.RLSClassifier`,
RBF kernel, lambda and sigma by leave-one-out); modalities are combined by the strategies of
:mod:`sensorimotor.fusion.strategies`.

Protocol: per repetition, every object's sessions are split at random (seeded by the run's
seed and the repetition, the same for every procedure) into ``n_test_sessions`` test sessions
and the rest for training. Results:

* Fig. 3: accuracy of each context of ``procedure`` alone (``accuracy_by_modality``);
* Figs. 4-5: per object pair, the best accuracy of a context's binary RLS on the pair's test
  sessions and which contexts reach it (``pair_table``, ``pair_best_share``);
* Fig. 6: the strategies over the contexts of ``procedure`` (``accuracy_by_strategy``; the
  best single context, chosen after the fact, as the baseline);
* Fig. 7: ``procedure_strategy`` over the contexts of each procedure, of each feature alone,
  and of every procedure together (``accuracy_by_procedure``, key ``"all"``);
* Figs. 8-9: the class scores of k = 1..n_test_sessions test sessions of the same object
  summed before the argmax, over random sets of sessions (``accuracy_by_n_sessions``).

Units, in two stages. One unit per (repetition, procedure) fits that procedure's first layers
(a multiclass RLS and the one-vs-one binary RLS of every context) and its strategies, and keeps
the first-layer scores. The second stage needs them: one unit per (repetition, procedure)
scores that procedure (its contexts, strategies, object pairs, summed sessions and
predictions), and one per (repetition, score strategy) fuses every procedure's contexts
together from the first-layer scores (a second layer only, so no first layer is fitted twice).
The summary only gathers their numbers. The second layer is trained on the first layer's exact
leave-one-out scores of the training sessions (``train_scores="loo"``; see
:mod:`sensorimotor.fusion.strategies`).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from sklearn.base import clone

from sensorimotor.data.dataset import Dataset
from sensorimotor.errors import SensorimotorError
from sensorimotor.evaluation.results import Spread
from sensorimotor.experiments._streams import fill_missing_samples
from sensorimotor.experiments.base import Experiment, Summary, Unit, UnitOutput, register
from sensorimotor.experiments.config import ExperimentConfig, option
from sensorimotor.experiments.metrics.common import ShapeCheck, SpreadJSON
from sensorimotor.experiments.metrics.higy2016 import Higy2016Metrics, PairRow, PairSummary
from sensorimotor.experiments.options import integer, names, one_of, text
from sensorimotor.experiments.requirements import (
    Condition,
    EnoughObjects,
    KnownNames,
    Requirement,
    SessionsPerObject,
)
from sensorimotor.features.haptic import fourier, snapshot
from sensorimotor.fusion.coupling import COUPLING_METHODS, one_vs_one_pairs
from sensorimotor.fusion.strategies import (
    SCORE_STRATEGIES,
    STRATEGIES,
    TRAIN_SCORES,
    ModalityFusionClassifier,
    ModalityScorer,
    scorer_kind,
)
from sensorimotor.models.rls import KERNELS
from sensorimotor.seeding import derive_seed

#: Values of the ``features`` option: what stream modalities become.
FEATURES = ("snapshot", "fourier", "both")
#: Name of the feature of a modality whose stored vectors are used as they are.
STORED = "features"
#: The paper's numbers (percent), from its text (the figures give no values).
PAPER_ALL_PROCEDURES = 81.0
PAPER_GRASP_FUSED = 76.0  # "around 5% improvement over using Grasp information alone"
PAPER_IMPROVEMENT = 30.0  # hierarchical binary over the best single modality
PAPER_SINGLE_MAX = 50.0  # "the highest accuracy slightly less than 50%"
PAPER_PERFECT_SESSIONS = 7  # all EPs, summed sessions: 100% with 7 or more
PAPER_OBJECTS = 11

_SHORT = {"multiclass": "multi", "pairwise": "pair"}


@dataclass(frozen=True)
class _Context:
    """A (modality, feature) of one procedure."""

    procedure: str
    modality: str
    feature: str  # "snapshot", "fourier" or STORED

    @property
    def name(self) -> str:
        return f"{self.modality}/{self.feature}"

    @property
    def full_name(self) -> str:
        return f"{self.procedure}/{self.modality}/{self.feature}"


def session_draws(n_sessions: int, k: int, n_draws: int, rng: np.random.Generator) -> np.ndarray:
    """Sets of ``k`` of an object's ``n_sessions`` test sessions whose scores are summed.

    Parameters
    ----------
    n_sessions, k : int
        ``1 <= k <= n_sessions``.
    n_draws : int
        Most sets: every combination when there are at most this many, else this many
        random ones (without replacement inside a set).
    rng : numpy.random.Generator

    Returns
    -------
    ndarray of int, shape (n_sets, k)
        Indices into the object's test sessions.
    """
    if math.comb(n_sessions, k) <= n_draws:
        return np.array(list(itertools.combinations(range(n_sessions), k)), dtype=np.int64).reshape(-1, k)
    return np.array([np.sort(rng.choice(n_sessions, size=k, replace=False)) for _ in range(n_draws)], dtype=np.int64)


def summed_session_accuracy(scores: np.ndarray, truth: np.ndarray, draws: Mapping[int, np.ndarray]) -> float:
    """Accuracy when the class scores of several test sessions of one object are summed.

    Parameters
    ----------
    scores : ndarray of shape (n_test, n_classes)
        Class scores of every test session.
    truth : ndarray of int, shape (n_test,)
        Object (class index) of every test session.
    draws : mapping of int to ndarray of int, shape (n_sets, k)
        Per object, the sets of its test sessions (indices among its own rows, in row
        order) to combine (:func:`session_draws`).

    Returns
    -------
    float
        Share of (object, set) whose summed scores peak at the object.
    """
    hits: list[np.ndarray] = []
    for c, sets in draws.items():
        rows = np.flatnonzero(truth == c)
        summed = scores[rows[sets]].sum(axis=1)  # (n_sets, n_classes)
        hits.append(np.argmax(summed, axis=1) == c)
    return float(np.mean(np.concatenate(hits))) if hits else float("nan")


@dataclass(frozen=True)
class Higy2016Config(ExperimentConfig):
    """Options of ``higy2016`` (``--set KEY=VALUE``); see the module docstring."""

    procedure: str = option("grasp", "the procedure studied alone (Figs. 3-6, 8)", text())
    procedures: list[str] | None = option(
        None,
        "procedures combined in Figs. 7 and 9 (null: every behaviour of the dataset); procedure is always among them",
        names(none=True, empty=False),
    )
    modalities: list[str] | None = option(
        None,
        "modalities (null: all the procedures have): streams become features, stored vectors are used as they are",
        names(none=True, empty=False),
    )
    features: str = option("both", "what a stream becomes: snapshot, fourier or both (two contexts)", one_of(FEATURES))
    snapshot_procedures: list[str] | None = option(
        None,
        "procedures whose streams give a snapshot (null: all; the paper takes it for grasp only)",
        names(none=True),
    )
    snapshot_window: int = option(1, "snapshot: samples averaged at the end of the stream (1: the last)", integer(1))
    n_fourier: int = option(10, "Fourier: lowest DFT coefficients kept per channel (the paper gives none)", integer(1))
    n_test_sessions: int = option(9, "per object, this many random sessions test and the rest train", integer(1))
    repetitions: int = option(10, "random splits, each a repetition of the whole protocol", integer(1), quick=1)
    strategies: list[str] = option(list(STRATEGIES), "Fig. 6 strategies", names(STRATEGIES, empty=False))
    procedure_strategy: str = option(
        "binary-sign", "the strategy of Figs. 7 and 9 (the paper's: hierarchical binary-sign)", one_of(SCORE_STRATEGIES)
    )
    kernel: str = option("rbf", "first-layer RLS kernel", one_of(KERNELS))
    second_kernel: str = option("linear", "second-layer RLS kernel", one_of(KERNELS))
    n_lambdas: int = option(20, "RLS lambdas on the grid (GURLS: 20)", integer(1), quick=10)
    n_sigmas: int = option(26, "RLS RBF sigmas on the grid (GURLS: 26)", integer(1), quick=8)
    train_scores: str = option(
        "loo",
        "second-layer training inputs: loo (exact leave-one-out), cv (inner k-fold) or fitted",
        one_of(TRAIN_SCORES),
    )
    n_inner_folds: int = option(5, "inner folds of train_scores=cv", integer(2))
    coupling: str = option("hastie-tibshirani", "coupling method of pairwise-coupling", one_of(COUPLING_METHODS))
    n_session_draws: int = option(
        50, "Figs. 8-9: most session sets per (object, k) (every combination when fewer)", integer(1), quick=10
    )


def _accuracy(scores: np.ndarray, truth: np.ndarray) -> float:
    """Share of rows whose highest score is their class."""
    return float(np.mean(np.argmax(scores, axis=1) == truth))


def _session_curve(scores: np.ndarray, truth: np.ndarray, draws: Mapping[int, Mapping[int, np.ndarray]]) -> list[float]:
    """Summed-session accuracy for each k of ``draws`` (k = 1, 2, ...), in that order."""
    return [summed_session_accuracy(scores, truth, sets) for sets in draws.values()]


@dataclass
class _Tally:
    """Every repetition's numbers, gathered from the second-stage units for the summary."""

    by_ctx: dict[str, dict[str, list[float]]]
    by_strategy: dict[str, dict[str, list[float]]]
    by_procedure: dict[str, list[float]] = field(default_factory=dict)
    by_subset: dict[str, dict[str, list[float]]] = field(default_factory=dict)
    curves: dict[str, dict[str, dict[int, list[float]]]] = field(
        default_factory=lambda: {"modality": {}, "procedure": {}}
    )
    pair_sum: np.ndarray | None = None

    def curve(self, kind: str, name: str, values: Sequence[float]) -> None:
        """One repetition's summed-session accuracies (k = 1, 2, ...) of one curve."""
        d = self.curves[kind].setdefault(name, {})
        for k, v in enumerate(values, start=1):
            d.setdefault(k, []).append(v)

    def add_procedure(self, p: str, out: UnitOutput) -> None:
        """One repetition's evaluation of procedure ``p`` (a ``rep{r}-evaluate-{p}`` unit)."""
        v = out.values
        for name, a in zip(v["contexts"], v["context_accuracy"], strict=True):
            self.by_ctx[p][name].append(a)
        for s, a in v["strategy_accuracy"].items():
            self.by_strategy[p].setdefault(s, []).append(a)
        self.by_procedure.setdefault(p, []).append(v["procedure_accuracy"])
        self.curve("procedure", p, v["procedure_sessions"])
        for f, a in v["feature_accuracy"].items():
            self.by_subset.setdefault(p, {}).setdefault(f, []).append(a)
        for name, c in zip(v["contexts"], v.get("context_sessions", []), strict=False):
            self.curve("modality", name, c)
        if "pair_accuracy" in out.arrays:
            # Summed repetition by repetition from zero, as the accuracies always were.
            base = np.zeros_like(out.arrays["pair_accuracy"]) if self.pair_sum is None else self.pair_sum
            self.pair_sum = base + out.arrays["pair_accuracy"]

    def add_fusion(self, strategy: str, out: UnitOutput, *, main: bool) -> None:
        """One repetition's fusion of every procedure by ``strategy`` (a ``rep{r}-fuse-all-{s}`` unit)."""
        self.by_strategy["all"].setdefault(strategy, []).append(out.values["accuracy"])
        if main:
            self.by_procedure.setdefault("all", []).append(out.values["accuracy"])
            self.curve("procedure", "all", out.values["sessions"])


@register
class Higy2016Experiment(Experiment[Higy2016Config, Higy2016Metrics]):
    """Modalities, procedures and sessions combined over RLS; see the module docstring."""

    name = "higy2016"
    summary = (
        "haptic recognition: RLS per modality, concatenation / averaging / hierarchical / pairwise coupling, "
        "procedures and sessions combined (Figs 3-9)"
    )
    paper = (
        "Higy, Ciliberto, Rosasco, Natale (2016), Combining sensory modalities and exploratory procedures "
        "to improve haptic object recognition in robotics"
    )

    # -- what the run is made of -----------------------------------------------------------

    def _procedures(self, dataset: Dataset, config: Higy2016Config) -> list[str]:
        chosen = list(config.procedures or dataset.behaviors)
        main = config.procedure
        return [main, *[p for p in chosen if p != main]] if main in dataset.behaviors else chosen

    def _modality_source(self, dataset: Dataset, modality: str) -> str:
        return "streams" if dataset.modality_specs[modality].has_stream else "features"

    def _contexts(self, dataset: Dataset, config: Higy2016Config, procedure: str) -> list[_Context]:
        have = {m for b, m in dataset.contexts() if b == procedure}
        mods = [m for m in (config.modalities or sorted(have)) if m in have]
        snap_ok = config.snapshot_procedures is None or procedure in config.snapshot_procedures
        feats = {"snapshot": ["snapshot"], "fourier": ["fourier"], "both": ["snapshot", "fourier"]}[config.features]
        feats = [f for f in feats if f != "snapshot" or snap_ok]
        out = []
        for m in mods:
            if self._modality_source(dataset, m) == "streams":
                out += [_Context(procedure, m, f) for f in feats]
            else:
                out.append(_Context(procedure, m, STORED))
        return out

    def _classes(self, dataset: Dataset) -> list[str]:
        return sorted(dataset.object_names)

    def _sessions(self, dataset: Dataset, config: Higy2016Config) -> tuple[list[tuple[str, int]], int]:
        """(object, trial) of every session that every selected context has, and how many were dropped."""
        sets = []
        for p in self._procedures(dataset, config):
            for m in sorted({c.modality for c in self._contexts(dataset, config, p)}):
                kind = "signal_modalities" if self._modality_source(dataset, m) == "streams" else "feature_modalities"
                sets.append({(r.object, r.trial) for r in dataset.records if r.behavior == p and m in getattr(r, kind)})
        if not sets:
            return [], 0
        common = set.intersection(*sets)
        return sorted(common), len(set.union(*sets) - common)

    def _labels(self, dataset: Dataset, config: Higy2016Config) -> tuple[list[tuple[str, int]], np.ndarray]:
        """The sessions (:meth:`_sessions`) and the class index of each."""
        sessions, _ = self._sessions(dataset, config)
        code = {c: i for i, c in enumerate(self._classes(dataset))}
        return sessions, np.array([code[o] for o, _ in sessions], dtype=np.int64)

    def _split(
        self, sessions: Sequence[tuple[str, int]], classes: Sequence[str], config: Higy2016Config, rep: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Indices (into ``sessions``) of the training and test sessions of repetition ``rep``."""
        rng = np.random.default_rng(derive_seed(config.seed, f"higy2016/split/rep{rep}"))
        objects = np.array([o for o, _ in sessions], dtype=object)
        test = []
        for c in classes:
            idx = np.flatnonzero(objects == c)
            test.append(rng.choice(idx, size=config.n_test_sessions, replace=False))
        test_idx = np.sort(np.concatenate(test))
        train_idx = np.setdiff1d(np.arange(len(sessions)), test_idx)
        return train_idx, test_idx

    def _session_draws(self, config: Higy2016Config, rep: int, n_classes: int) -> dict[int, dict[int, np.ndarray]]:
        """Per k = 1..n_test_sessions and object, the sets of its test sessions summed in repetition ``rep``.

        One generator per repetition, drawn in (k, object) order: every unit of the repetition
        that needs the sets draws the same ones.
        """
        rng = np.random.default_rng(derive_seed(config.seed, f"higy2016/sessions/rep{rep}"))
        K = config.n_test_sessions
        return {
            k: {c: session_draws(K, k, config.n_session_draws, rng) for c in range(n_classes)} for k in range(1, K + 1)
        }

    def _fusion_strategies(self, dataset: Dataset, config: Higy2016Config) -> list[str]:
        """The strategies that fuse every procedure together (none with one procedure)."""
        if len(self._procedures(dataset, config)) < 2:
            return []
        ps = config.procedure_strategy
        return list(dict.fromkeys([*[s for s in config.strategies if s in SCORE_STRATEGIES], ps]))

    def requirements(self) -> tuple[Requirement, ...]:
        return (
            KnownNames("procedure", "behavior"),
            KnownNames("procedures", "behavior"),
            KnownNames("snapshot_procedures", "behavior"),
            KnownNames("modalities", "modality"),
            Condition(
                "procedure contexts",
                "every procedure has a selected modality with streams or feature vectors",
                self._procedure_problem,
            ),
            EnoughObjects(2, because="higy2016 recognises objects", fix="import more objects"),
            SessionsPerObject(
                lambda c: c.n_test_sessions + 2,
                sessions=lambda ds, c: self._sessions(ds, c)[0],
                because=lambda c: (
                    f"n_test_sessions={c.n_test_sessions} needs at least {c.n_test_sessions + 2} "
                    "(2 left for training)"
                ),
                fix="lower n_test_sessions (--set n_test_sessions=N), or record more trials",
            ),
        )

    def _procedure_problem(self, dataset: Dataset, config: Higy2016Config) -> str | None:
        for p in self._procedures(dataset, config):
            if p in dataset.behaviors and not self._contexts(dataset, config, p):
                return (
                    f"procedure {p!r} has no selected modality with streams or feature vectors "
                    f"(modalities={config.modalities!r}); --set modalities or procedures"
                )
        return None

    def units(self, dataset: Dataset, config: Higy2016Config) -> list[Unit]:
        """First layers per (repetition, procedure); then their evaluations and the fusions of every procedure.

        A first-layer unit's key (``rep{r}-{p}``) seeds its models, as it always did. Each
        evaluation needs its first-layer unit; each fusion of every procedure (one per score
        strategy) needs all the first-layer units of its repetition.
        """
        procedures = self._procedures(dataset, config)
        reps = range(config.repetitions)
        first = [
            Unit(f"rep{r}-{p}", {"step": "first-layer", "rep": r, "procedure": p}) for r in reps for p in procedures
        ]
        second: list[Unit] = []
        for r in reps:
            second += [
                Unit(f"rep{r}-evaluate-{p}", {"step": "evaluate", "rep": r, "procedure": p}, needs=(f"rep{r}-{p}",))
                for p in procedures
            ]
            second += [
                Unit(
                    f"rep{r}-fuse-all-{s}",
                    {"step": "fuse-all", "rep": r, "strategy": s},
                    needs=tuple(f"rep{r}-{p}" for p in procedures),
                )
                for s in self._fusion_strategies(dataset, config)
            ]
        return first + second

    # -- one unit ----------------------------------------------------------------------------

    def _features(
        self,
        dataset: Dataset,
        config: Higy2016Config,
        contexts: Sequence[_Context],
        sessions: Sequence[tuple[str, int]],
    ) -> list[np.ndarray]:
        """One (n_sessions, d) matrix per context, rows in ``sessions`` order."""
        by_modality: dict[str, dict[str, np.ndarray]] = {}
        for m in dict.fromkeys(c.modality for c in contexts):
            procedure = contexts[0].procedure
            wanted = [c.feature for c in contexts if c.modality == m]
            if wanted == [STORED]:
                data = dataset.context(procedure, m, kind="features")
                assert data.X is not None
                table = {STORED: np.asarray(data.X, dtype=np.float64)}
            else:
                data = dataset.context(procedure, m, kind="streams")
                assert data.streams is not None
                streams = [fill_missing_samples(s) for s in data.streams]
                table = {}
                if "snapshot" in wanted:
                    w = config.snapshot_window
                    table["snapshot"] = np.stack([snapshot(s, window=w) for s in streams])
                if "fourier" in wanted:
                    n = config.n_fourier
                    table["fourier"] = np.stack([fourier(s, n_coefficients=n) for s in streams])
            row: dict[tuple[str, int], int] = {}
            for i, key in enumerate(zip(data.objects.tolist(), data.trials.tolist(), strict=True)):
                row.setdefault(key, i)
            order = np.array([row[s] for s in sessions], dtype=np.int64)
            by_modality[m] = {f: np.where(np.isfinite(X), X, 0.0)[order] for f, X in table.items()}
        return [by_modality[c.modality][c.feature] for c in contexts]

    def _fusion(self, config: Higy2016Config, strategy: str, seed: int) -> ModalityFusionClassifier:
        return ModalityFusionClassifier(
            strategy,
            kernel=config.kernel,
            second_kernel=config.second_kernel,
            n_lambdas=config.n_lambdas,
            n_sigmas=config.n_sigmas,
            train_scores=config.train_scores,
            n_inner_folds=config.n_inner_folds,
            coupling=config.coupling,
            random_state=seed,
        )

    def run_unit(
        self, dataset: Dataset, config: Higy2016Config, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        step = unit.params["step"]
        if step == "first-layer":
            return self._first_layer(dataset, config, unit, seed)
        if step == "evaluate":
            return self._evaluate_procedure(dataset, config, unit, inputs)
        if step == "fuse-all":
            return self._fuse_procedures(dataset, config, unit, inputs)
        raise SensorimotorError(f"higy2016: unit {unit.key!r} has an unknown step {step!r}")

    def _first_layer(self, dataset: Dataset, config: Higy2016Config, unit: Unit, seed: int) -> UnitOutput:
        """A procedure's first layers (multiclass and one-vs-one RLS per context) and its strategies."""
        t0 = time.perf_counter()
        rep, procedure = int(unit.params["rep"]), str(unit.params["procedure"])
        classes = self._classes(dataset)
        sessions, labels = self._labels(dataset, config)
        train, test = self._split(sessions, classes, config, rep)
        contexts = self._contexts(dataset, config, procedure)
        mats = self._features(dataset, config, contexts, sessions)
        ytr = labels[train]
        Xtr, Xte = [X[train] for X in mats], [X[test] for X in mats]
        t_features = time.perf_counter() - t0

        scorers: dict[str, list[ModalityScorer]] = {}
        arrays: dict[str, np.ndarray] = {"train": train, "test": test}
        for kind in ("multiclass", "pairwise"):
            template = self._fusion(config, "averaging" if kind == "multiclass" else "binary-sign", seed).make_scorer()
            assert template is not None
            scorers[kind] = []
            for ci, (Xa, Xb) in enumerate(zip(Xtr, Xte, strict=True)):
                fitted = clone(template).set_params(random_state=derive_seed(seed, f"{kind}/{ci}")).fit(Xa, ytr)
                scorers[kind].append(fitted)
                arrays[f"{ci}.{_SHORT[kind]}_train"] = fitted.train_scores_
                arrays[f"{ci}.{_SHORT[kind]}_test"] = fitted.decision_function(Xb)
        t_first = time.perf_counter() - t0 - t_features

        def fused(strategy: str, idx: Sequence[int]) -> np.ndarray:
            clf = self._fusion(config, strategy, seed)
            kind = scorer_kind(strategy)
            shared = None if kind is None else [scorers[kind][i] for i in idx]
            clf.fit([Xtr[i] for i in idx], ytr, scorers=shared)
            return clf.decision_function([Xte[i] for i in idx])

        every = list(range(len(contexts)))
        ps = config.procedure_strategy
        for strategy in dict.fromkeys([*config.strategies, ps]):
            arrays[f"strategy.{strategy}"] = fused(strategy, every)
        # Fig. 7: the procedure's fusion from one kind of feature only (stored vectors go with both).
        feats = {c.feature for c in contexts} - {STORED}
        if len(feats) > 1:
            for f in sorted(feats):
                idx = [i for i, c in enumerate(contexts) if c.feature in (f, STORED)]
                arrays[f"subset.{f}"] = fused(ps, idx)
        values = {
            "contexts": [c.name for c in contexts],
            "dimensions": [int(X.shape[1]) for X in mats],
            "seconds": time.perf_counter() - t0,
            "seconds_features": t_features,
            "seconds_first_layer": t_first,
            "sigmas": [s.models_[0].sigma_ for s in scorers["multiclass"]],
            "lambdas": [s.models_[0].lambda_ for s in scorers["multiclass"]],
        }
        return UnitOutput(values=values, arrays=arrays)

    def _evaluate_procedure(
        self, dataset: Dataset, config: Higy2016Config, unit: Unit, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        """One repetition of one procedure scored: its contexts, strategies, object pairs and summed sessions.

        Values: accuracies per context, strategy, feature subset and of ``procedure_strategy``
        (``procedure_accuracy``), and its summed-session curve; for ``procedure``, each
        context's curve too. Arrays: ``predicted`` (one row of class indices per group of
        ``values["groups"]``) and, for ``procedure``, ``pair_accuracy`` (context x object pair).
        """
        t0 = time.perf_counter()
        rep, p = int(unit.params["rep"]), str(unit.params["procedure"])
        a = inputs[f"rep{rep}-{p}"].arrays
        _, labels = self._labels(dataset, config)
        yte = labels[a["test"]]
        T = len(self._classes(dataset))
        contexts = self._contexts(dataset, config, p)
        main = p == config.procedure
        ps = config.procedure_strategy
        draws = self._session_draws(config, rep, T)
        values: dict[str, Any] = {
            "contexts": [c.name for c in contexts],
            "context_accuracy": [_accuracy(a[f"{ci}.multi_test"], yte) for ci in range(len(contexts))],
            "strategy_accuracy": {s: _accuracy(a[f"strategy.{s}"], yte) for s in config.strategies},
            "procedure_accuracy": _accuracy(a[f"strategy.{ps}"], yte),
            "procedure_sessions": _session_curve(a[f"strategy.{ps}"], yte, draws),
        }
        subsets = {k.removeprefix("subset."): _accuracy(a[k], yte) for k in a if k.startswith("subset.")}
        values["feature_accuracy"] = (subsets | {"both": values["procedure_accuracy"]}) if subsets else {}
        groups: list[tuple[str, np.ndarray]] = []
        arrays: dict[str, np.ndarray] = {}
        if main:
            values["context_sessions"] = [
                _session_curve(a[f"{ci}.multi_test"], yte, draws) for ci in range(len(contexts))
            ]
            arrays["pair_accuracy"] = self._pair_accuracy([a[f"{ci}.pair_test"] for ci in range(len(contexts))], yte, T)
            groups += [(f"{p}/{c.name}", a[f"{ci}.multi_test"]) for ci, c in enumerate(contexts)]
            groups += [(f"{p}/strategy/{s}", a[f"strategy.{s}"]) for s in config.strategies]
        if len(self._procedures(dataset, config)) > 1 or not main:
            groups.append((f"{p}/fused", a[f"strategy.{ps}"]))
        values["groups"] = [g for g, _ in groups]
        arrays["predicted"] = np.array([np.argmax(S, axis=1) for _, S in groups], dtype=np.int64).reshape(
            len(groups), len(yte)
        )
        values["seconds"] = time.perf_counter() - t0
        return UnitOutput(values=values, arrays=arrays)

    @staticmethod
    def _pair_accuracy(pair_scores: Sequence[np.ndarray], truth: np.ndarray, n_classes: int) -> np.ndarray:
        """Accuracy of each context's binary RLS on each object pair's test sessions, (n_contexts, n_pairs)."""
        pairs = one_vs_one_pairs(n_classes)
        out = np.zeros((len(pair_scores), len(pairs)))
        for ci, P in enumerate(pair_scores):
            for pi, (i, j) in enumerate(pairs):
                rows = (truth == i) | (truth == j)
                out[ci, pi] = np.mean((P[rows, pi] > 0) == (truth[rows] == i))
        return out

    def _fuse_procedures(
        self, dataset: Dataset, config: Higy2016Config, unit: Unit, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        """One repetition's fusion of every procedure's contexts by one strategy, from their first-layer scores.

        A second layer only (no first layer is fitted again), seeded by the repetition as it
        always was. Values: its accuracy and, for ``procedure_strategy``, its summed-session
        curve; arrays: its ``scores`` and ``predicted`` classes.
        """
        t0 = time.perf_counter()
        rep, s = int(unit.params["rep"]), str(unit.params["strategy"])
        procedures = self._procedures(dataset, config)
        _, labels = self._labels(dataset, config)
        first = inputs[f"rep{rep}-{config.procedure}"].arrays
        ytr, yte = labels[first["train"]], labels[first["test"]]
        short = _SHORT[str(scorer_kind(s))]
        n_contexts = {p: len(self._contexts(dataset, config, p)) for p in procedures}
        parts = [(inputs[f"rep{rep}-{p}"].arrays, ci) for p in procedures for ci in range(n_contexts[p])]
        clf = self._fusion(config, s, derive_seed(config.seed, f"all/{rep}"))
        clf.fit_from_scores([a[f"{ci}.{short}_train"] for a, ci in parts], ytr)
        S = clf.decision_function_from_scores([a[f"{ci}.{short}_test"] for a, ci in parts])
        values: dict[str, Any] = {"accuracy": _accuracy(S, yte)}
        if s == config.procedure_strategy:
            values["sessions"] = _session_curve(S, yte, self._session_draws(config, rep, len(self._classes(dataset))))
        values["seconds"] = time.perf_counter() - t0
        return UnitOutput(values=values, arrays={"scores": S, "predicted": np.argmax(S, axis=1).astype(np.int64)})

    # -- summary -------------------------------------------------------------------------------

    def summarize(
        self, dataset: Dataset, config: Higy2016Config, outputs: Mapping[str, UnitOutput]
    ) -> Summary[Higy2016Metrics]:
        """The figures' metrics, gathered from the second-stage units (no fitting or scoring here)."""
        classes = self._classes(dataset)
        T = len(classes)
        sessions, dropped = self._sessions(dataset, config)
        procedures = self._procedures(dataset, config)
        main = config.procedure
        ctxs = {p: self._contexts(dataset, config, p) for p in procedures}
        reps = config.repetitions
        K = config.n_test_sessions
        fusions = self._fusion_strategies(dataset, config)

        tally = _Tally(
            by_ctx={p: {c.name: [] for c in ctxs[p]} for p in procedures},
            by_strategy={p: {} for p in [*procedures, "all"]},
        )
        for r in range(reps):
            for p in procedures:
                tally.add_procedure(p, outputs[f"rep{r}-evaluate-{p}"])
            for s in fusions:
                tally.add_fusion(s, outputs[f"rep{r}-fuse-all-{s}"], main=s == config.procedure_strategy)
        by_ctx = tally.by_ctx

        main_names = [c.name for c in ctxs[main]]
        best_single = max(main_names, key=lambda n: float(np.mean(by_ctx[main][n])))
        accuracy_by_strategy = {"best-single": Spread.json_of(by_ctx[main][best_single])}
        accuracy_by_strategy.update({s: Spread.json_of(v) for s, v in tally.by_strategy[main].items()})
        pair_metrics = self._pair_metrics(tally.pair_sum, reps, classes, main_names)
        # By kind (the tally's two: "modality", "procedure"), each put under its key of the contract below.
        curves: dict[str, dict[str, dict[str, SpreadJSON]]] = {
            kind: {name: {str(k): Spread.json_of(v) for k, v in d.items()} for name, d in groups.items()}
            for kind, groups in tally.curves.items()
        }

        metrics: Higy2016Metrics = {
            "n_objects": T,
            "chance": 1.0 / T,
            "procedure": main,
            "procedures": procedures,
            "contexts": {p: [c.name for c in ctxs[p]] for p in procedures},
            "n_sessions": len(sessions),
            "n_sessions_dropped": dropped,
            "n_train": int(len(sessions) - T * K),
            "n_test": int(T * K),
            "accuracy_by_modality": {n: Spread.json_of(by_ctx[main][n]) for n in main_names},
            "accuracy_by_context": {p: {n: Spread.json_of(v) for n, v in d.items()} for p, d in by_ctx.items()},
            "best_single": best_single,
            "pair_table": pair_metrics["pair_table"],
            "pair_best_share": pair_metrics["pair_best_share"],
            "pair_best_mean": pair_metrics["pair_best_mean"],
            "accuracy_by_strategy": accuracy_by_strategy,
            "accuracy_by_strategy_by_procedure": {
                p: {s: Spread.json_of(v) for s, v in d.items()} for p, d in tally.by_strategy.items() if d
            },
            "accuracy_by_procedure": {p: Spread.json_of(v) for p, v in tally.by_procedure.items()},
            "accuracy_by_procedure_feature": {
                p: {f: Spread.json_of(v) for f, v in d.items()} for p, d in tally.by_subset.items()
            },
            "accuracy_by_n_sessions": {"modality": curves["modality"], "procedure": curves["procedure"]},
            # The first layers' units, as before the evaluations and fusions became units of their own.
            "unit_seconds": Spread.json_of(
                float(outputs[f"rep{r}-{p}"].values["seconds"]) for r in range(reps) for p in procedures
            ),
            "shape_checks": [],
        }
        metrics["shape_checks"] = self._shape_checks(metrics, config)
        return Summary(metrics=metrics, predictions=self._predictions(dataset, config, outputs))

    @staticmethod
    def _pair_metrics(
        pair_sum: np.ndarray | None, reps: int, classes: Sequence[str], main_names: Sequence[str]
    ) -> PairSummary:
        """Figs. 4-5: per object pair, the best context accuracy (mean over repetitions) and who reaches it."""
        pairs = one_vs_one_pairs(len(classes))
        pair_sum = np.zeros((len(main_names), len(pairs))) if pair_sum is None else pair_sum
        # Accuracies are multiples of 1 / (2 n_test): a rounded mean keeps exact ties and exact 100%.
        pair_acc = np.round(pair_sum / reps, 12)
        best = pair_acc.max(axis=0) if pair_acc.size else np.zeros(len(pairs))
        winners = [
            [main_names[int(ci)] for ci in np.flatnonzero(pair_acc[:, pi] >= best[pi] - 1e-9)]
            for pi in range(len(pairs))
        ]
        pair_table: list[PairRow] = [
            {
                "pair": [classes[i], classes[j]],
                "best_accuracy": float(best[pi]),
                "best_modalities": winners[pi],
                "accuracy_by_modality": {n: float(pair_acc[ci, pi]) for ci, n in enumerate(main_names)},
            }
            for pi, (i, j) in enumerate(pairs)
        ]
        return {
            "pair_table": pair_table,
            "pair_best_share": {n: float(np.mean([n in w for w in winners])) for n in main_names},
            "pair_best_mean": float(best.mean()) if best.size else float("nan"),
        }

    def _predictions(
        self, dataset: Dataset, config: Higy2016Config, outputs: Mapping[str, UnitOutput]
    ) -> dict[str, np.ndarray]:
        """One row per (repetition, group, test session): its object, trial, truth and predicted class."""
        classes = self._classes(dataset)
        sessions, labels = self._labels(dataset, config)
        fusions = self._fusion_strategies(dataset, config)
        cols: dict[str, list[Any]] = {k: [] for k in ("repetition", "group", "object", "trial", "truth", "predicted")}

        def record(r: int, group: str, predicted: np.ndarray, test: np.ndarray) -> None:
            cols["repetition"] += [r] * len(test)
            cols["group"] += [group] * len(test)
            cols["object"] += [sessions[row][0] for row in test]
            cols["trial"] += [int(sessions[row][1]) for row in test]
            cols["truth"] += [classes[labels[row]] for row in test]
            cols["predicted"] += [classes[q] for q in predicted]

        for r in range(config.repetitions):
            test = outputs[f"rep{r}-{config.procedure}"].arrays["test"]
            for p in self._procedures(dataset, config):
                out = outputs[f"rep{r}-evaluate-{p}"]
                for group, predicted in zip(out.values["groups"], out.arrays["predicted"], strict=True):
                    record(r, group, predicted, test)
            if config.procedure_strategy in fusions:
                record(
                    r, "all/fused", outputs[f"rep{r}-fuse-all-{config.procedure_strategy}"].arrays["predicted"], test
                )
        return {k: np.asarray(v, dtype=object) for k, v in cols.items()}

    @staticmethod
    def _shape_checks(metrics: Higy2016Metrics, config: Higy2016Config) -> list[ShapeCheck]:
        """The paper's qualitative findings next to ours (percent)."""

        def mean(spread: SpreadJSON) -> float:
            return 100 * float(spread["mean"])

        singles = {n: mean(s) for n, s in metrics["accuracy_by_modality"].items()}
        strategies = {s: mean(v) for s, v in metrics["accuracy_by_strategy"].items() if s != "best-single"}
        single = max(singles.values())
        out: list[ShapeCheck] = [
            {
                "fact": f"every single context of {metrics['procedure']} below 50%",
                "paper": f"< {PAPER_SINGLE_MAX:.0f} (best: joint positions, snapshot)",
                "ours": f"{single:.1f} ({metrics['best_single']})",
                "holds": single < PAPER_SINGLE_MAX,
            }
        ]
        if strategies:
            high = max(strategies.values())
            top = [s for s, v in strategies.items() if v >= high - 1e-9]
            out.append(
                {
                    "fact": "hierarchical binary (scores or signs) is the best strategy (ties count)",
                    "paper": "hierarchical-binary / binary-sign",
                    "ours": f"{', '.join(top)} ({high:.1f})",
                    "holds": bool({"hierarchical-binary", "binary-sign"} & set(top)),
                }
            )
            hb = [strategies[s] for s in ("hierarchical-binary", "binary-sign") if s in strategies]
            if hb:
                gain = max(hb) - single
                out.append(
                    {
                        "fact": "hierarchical binary ~30 points over the best single context (holds: >= 15)",
                        "paper": f"+{PAPER_IMPROVEMENT:.0f}",
                        "ours": f"{gain:+.1f}",
                        "holds": gain >= PAPER_IMPROVEMENT / 2,
                    }
                )
            if "averaging" in strategies:
                out.append(
                    {
                        "fact": "averaging below the best single context",
                        "paper": "averaging < joint positions alone",
                        "ours": f"{strategies['averaging']:.1f} vs {single:.1f}",
                        "holds": strategies["averaging"] < single,
                    }
                )
        by_p = metrics["accuracy_by_procedure"]
        if "all" in by_p:
            allp, mainp = mean(by_p["all"]), mean(by_p[metrics["procedure"]])
            out.append(
                {
                    "fact": f"all procedures together above {metrics['procedure']} alone (paper: 81%, ~+5)",
                    "paper": f"{PAPER_ALL_PROCEDURES:.0f} (grasp ~{PAPER_GRASP_FUSED:.0f})",
                    "ours": f"{allp:.1f} ({metrics['procedure']} {mainp:.1f})",
                    "holds": allp > mainp,
                }
            )
        curves = metrics["accuracy_by_n_sessions"]["procedure"]
        name = "all" if "all" in curves else metrics["procedure"]
        if name in curves:
            ks = sorted(int(k) for k in curves[name])
            perfect = [k for k in ks if mean(curves[name][str(k)]) >= 100 - 1e-9]
            out.append(
                {
                    "fact": f"summed sessions ({name}) reach 100% with 7 or more",
                    "paper": f"100 from k = {PAPER_PERFECT_SESSIONS}",
                    "ours": (
                        f"100 from k = {perfect[0]}"
                        if perfect
                        else f"{mean(curves[name][str(ks[-1])]):.1f} at k = {ks[-1]}"
                    ),
                    "holds": bool(perfect) and perfect[0] <= PAPER_PERFECT_SESSIONS,
                }
            )
        return out

    def reference(self, config: Higy2016Config) -> dict[str, Any]:
        return {
            "source": (
                "Higy et al. (2016), iCub, 11 objects, 29-32 sessions each, 9 per object tested (233 train / 99 test); "
                "numbers from the text, percent"
            ),
            "chance": 100.0 / PAPER_OBJECTS,
            "accuracy_by_modality": {"max": PAPER_SINGLE_MAX, "best": "joint positions, snapshot (Fig. 3)"},
            "pair_table": "most pairs reach 100% with some single modality (Fig. 4)",
            "accuracy_by_strategy": {
                "best": ["hierarchical-binary", "binary-sign"],
                "improvement_over_single": PAPER_IMPROVEMENT,
                "order": (
                    "averaging < best single < hierarchical-multiclass < pairwise-coupling < concatenation "
                    "< hierarchical-binary (Fig. 6)"
                ),
            },
            "accuracy_by_procedure": {"all": PAPER_ALL_PROCEDURES, "grasp": PAPER_GRASP_FUSED},
            "accuracy_by_n_sessions": {
                "all": f"100 with >= {PAPER_PERFECT_SESSIONS} sessions (Fig. 9)",
                "joint positions": "+10 points with a second grasp, +25 with 9 (Fig. 8)",
                "per procedure": "+5-10 points with a second session, +20-25 with 9 (Fig. 9)",
                "F/T": "no gain from more sessions (Fig. 8)",
            },
        }

    def deviations(self, config: Higy2016Config) -> list[str]:
        out = [
            "The second layer of the hierarchical strategies (and Platt's sigmoids of pairwise coupling) is trained on "
            f"the first layer's {'exact leave-one-out' if config.train_scores == 'loo' else config.train_scores} "
            "scores of the training sessions; the paper does not say how its second layer was trained.",
            f"First-layer RLS kernel {config.kernel}, second layer {config.second_kernel}, lambda (and sigma) by "
            "leave-one-out macro recall on one grid for all classes (GURLS picks lambda per class); the paper names "
            "GURLS' automatic selection only.",
            f"Fourier features: the lowest {config.n_fourier} coefficients of each channel's length-normalised DFT; "
            f"snapshot: the mean of the last {config.snapshot_window} sample(s). The paper gives neither detail.",
            "Pairwise coupling (Sinapov et al. 2014): binary RLS instead of SVMs, Platt's sigmoid fitted on their "
            f"leave-one-out scores, {config.coupling} coupling per context, probabilities averaged over contexts.",
            f"{config.repetitions} random splits averaged (the paper reports one split); the best single context "
            "(Fig. 6 baseline) is the one with the best mean accuracy, chosen after the fact.",
            "Figs. 8-9: class scores summed over random sets of k test sessions of the same object "
            f"(at most {config.n_session_draws} sets per object and k, every combination when fewer).",
            "Fig. 4: each context's pair accuracy is averaged over the repetitions before the best context is taken.",
        ]
        if config.n_test_sessions != 9:
            out.append(f"{config.n_test_sessions} test sessions per object instead of the paper's 9.")
        if config.snapshot_procedures is None and config.features != "fourier":
            out.append("Snapshot features for every procedure (the paper: grasp only; set snapshot_procedures).")
        if config.procedure_strategy != "binary-sign":
            out.append(f"Figs. 7 and 9 use {config.procedure_strategy} instead of hierarchical binary-sign.")
        return out


__all__ = ["FEATURES", "Higy2016Config", "Higy2016Experiment", "session_draws", "summed_session_accuracy"]
