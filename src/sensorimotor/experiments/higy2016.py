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

One unit per (repetition, procedure) fits that procedure's first layers (a multiclass RLS and
the one-vs-one binary RLS of every context) and its strategies, and keeps the first-layer
scores; the summary fuses every procedure's contexts together from those scores (a second
layer only), so no first layer is fitted twice. The second layer is trained on the first
layer's exact leave-one-out scores of the training sessions (``train_scores="loo"``; see
:mod:`sensorimotor.fusion.strategies`).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from sklearn.base import clone

from sensorimotor.data.dataset import Dataset
from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.evaluation.results import Spread
from sensorimotor.experiments.base import Experiment, Summary, Unit, UnitOutput, register, unit_seed
from sensorimotor.experiments.options import Check, check_known, integer, names, one_of, text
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


def _clean(stream: np.ndarray) -> np.ndarray:
    """A stream with NaN samples replaced by their channel's mean (0 for an all-NaN channel)."""
    x = np.asarray(stream, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    bad = ~np.isfinite(x)
    if bad.any():
        with np.errstate(all="ignore"):
            fill = np.nanmean(np.where(bad, np.nan, x), axis=0)
        x = np.where(bad, np.nan_to_num(fill, nan=0.0)[None, :], x)
    return x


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


@register
class Higy2016Experiment(Experiment):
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

    options: ClassVar[Mapping[str, Check]] = {
        "procedure": text(),
        "procedures": names(none=True, empty=False),
        "modalities": names(none=True, empty=False),
        "features": one_of(FEATURES),
        "snapshot_procedures": names(none=True),
        "snapshot_window": integer(1),
        "n_fourier": integer(1),
        "n_test_sessions": integer(1),
        "repetitions": integer(1),
        "strategies": names(STRATEGIES, empty=False),
        "procedure_strategy": one_of(SCORE_STRATEGIES),
        "kernel": one_of(KERNELS),
        "second_kernel": one_of(KERNELS),
        "n_lambdas": integer(1),
        "n_sigmas": integer(1),
        "train_scores": one_of(TRAIN_SCORES),
        "n_inner_folds": integer(2),
        "coupling": one_of(COUPLING_METHODS),
        "n_session_draws": integer(1),
    }

    def default_config(self, *, quick: bool) -> dict[str, Any]:
        return {
            # The procedure studied alone (Figs. 3-6, 8).
            "procedure": "grasp",
            # Procedures combined in Figs. 7 and 9 (None: every behaviour of the dataset); "procedure"
            # is always among them.
            "procedures": None,
            # Modalities (None: every one the procedures have): streams become features,
            # stored feature vectors are used as they are.
            "modalities": None,
            # What a stream becomes: "snapshot", "fourier" or "both" (two contexts).
            "features": "both",
            # Procedures whose streams give a snapshot (None: all). The paper takes it for grasp
            # only ("for the Weigh and Rotate EPs ... we did not find any significant point in time").
            "snapshot_procedures": None,
            # Snapshot: samples averaged at the end of the stream (1: the last sample).
            "snapshot_window": 1,
            # Fourier: lowest DFT coefficients kept per channel (the paper gives no number).
            "n_fourier": 10,
            # Split: per object, this many random sessions test and the rest train; repeated.
            "n_test_sessions": 9,
            "repetitions": 1 if quick else 10,
            # Fig. 6 strategies; the one of Figs. 7 and 9 (the paper's: hierarchical binary-sign).
            "strategies": list(STRATEGIES),
            "procedure_strategy": "binary-sign",
            # RLS: first-layer kernel, second-layer kernel, grid sizes (GURLS: 20 lambdas, 26 sigmas).
            "kernel": "rbf",
            "second_kernel": "linear",
            "n_lambdas": 10 if quick else 20,
            "n_sigmas": 8 if quick else 26,
            # Second-layer training inputs: "loo" (exact leave-one-out), "cv" (inner k-fold), "fitted".
            "train_scores": "loo",
            "n_inner_folds": 5,
            # Pairwise coupling method of "pairwise-coupling".
            "coupling": "hastie-tibshirani",
            # Figs. 8-9: most session sets per (object, k) (every combination when fewer).
            "n_session_draws": 10 if quick else 50,
        }

    # -- what the run is made of -----------------------------------------------------------

    def _procedures(self, dataset: Dataset, config: Mapping[str, Any]) -> list[str]:
        chosen = list(config["procedures"] or dataset.behaviors)
        main = config["procedure"]
        return [main, *[p for p in chosen if p != main]] if main in dataset.behaviors else chosen

    def _modality_source(self, dataset: Dataset, modality: str) -> str:
        return "streams" if dataset.modality_specs[modality].has_stream else "features"

    def _contexts(self, dataset: Dataset, config: Mapping[str, Any], procedure: str) -> list[_Context]:
        have = {m for b, m in dataset.contexts() if b == procedure}
        mods = [m for m in (config["modalities"] or sorted(have)) if m in have]
        snap_ok = config["snapshot_procedures"] is None or procedure in config["snapshot_procedures"]
        feats = {"snapshot": ["snapshot"], "fourier": ["fourier"], "both": ["snapshot", "fourier"]}[config["features"]]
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

    def _sessions(self, dataset: Dataset, config: Mapping[str, Any]) -> tuple[list[tuple[str, int]], int]:
        """(object, trial) of every session that every selected context has, and how many were dropped."""
        sets = []
        for p in self._procedures(dataset, config):
            for m in sorted({c.modality for c in self._contexts(dataset, config, p)}):
                rows = [
                    (r.object, r.trial)
                    for r in dataset.records
                    if r.behavior == p
                    and m
                    in (r.signal_modalities if self._modality_source(dataset, m) == "streams" else r.feature_modalities)
                ]
                sets.append(set(rows))
        if not sets:
            return [], 0
        common = set.intersection(*sets)
        return sorted(common), len(set.union(*sets) - common)

    def _split(
        self, sessions: Sequence[tuple[str, int]], classes: Sequence[str], config: Mapping[str, Any], rep: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Indices (into ``sessions``) of the training and test sessions of repetition ``rep``."""
        rng = np.random.default_rng(unit_seed(int(config.get("seed", 0)), f"higy2016/split/rep{rep}"))
        objects = np.array([o for o, _ in sessions], dtype=object)
        test = []
        for c in classes:
            idx = np.flatnonzero(objects == c)
            test.append(rng.choice(idx, size=int(config["n_test_sessions"]), replace=False))
        test_idx = np.sort(np.concatenate(test))
        train_idx = np.setdiff1d(np.arange(len(sessions)), test_idx)
        return train_idx, test_idx

    def check_config(self, dataset: Dataset, config: Mapping[str, Any]) -> None:
        super().check_config(dataset, config)
        if config["procedure"] not in dataset.behaviors:
            raise InvalidOptionError("procedure", config["procedure"], dataset.behaviors)
        check_known("procedures", config["procedures"], dataset.behaviors)
        check_known("snapshot_procedures", config["snapshot_procedures"], dataset.behaviors)
        check_known("modalities", config["modalities"], sorted(dataset.modality_specs))
        for p in self._procedures(dataset, config):
            if not self._contexts(dataset, config, p):
                raise SensorimotorError(f"procedure {p!r} has no selected modality with streams or feature vectors")
        classes = self._classes(dataset)
        if len(classes) < 2:
            raise SensorimotorError("higy2016 needs at least 2 objects")
        sessions, _ = self._sessions(dataset, config)
        counts = {c: 0 for c in classes}
        for o, _ in sessions:
            counts[o] += 1
        fewest = min(counts, key=lambda c: counts[c])
        need = int(config["n_test_sessions"]) + 2
        if counts[fewest] < need:
            raise SensorimotorError(
                f"object {fewest!r} has {counts[fewest]} sessions in every selected context: n_test_sessions="
                f"{config['n_test_sessions']} needs at least {need} (2 left for training); lower n_test_sessions"
            )

    def units(self, dataset: Dataset, config: Mapping[str, Any]) -> list[Unit]:
        return [
            Unit(f"rep{r}-{p}", {"rep": r, "procedure": p})
            for r in range(int(config["repetitions"]))
            for p in self._procedures(dataset, config)
        ]

    # -- one unit ----------------------------------------------------------------------------

    def _features(
        self,
        dataset: Dataset,
        config: Mapping[str, Any],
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
                streams = [_clean(s) for s in data.streams]
                table = {}
                if "snapshot" in wanted:
                    w = int(config["snapshot_window"])
                    table["snapshot"] = np.stack([snapshot(s, window=w) for s in streams])
                if "fourier" in wanted:
                    n = int(config["n_fourier"])
                    table["fourier"] = np.stack([fourier(s, n_coefficients=n) for s in streams])
            row: dict[tuple[str, int], int] = {}
            for i, key in enumerate(zip(data.objects.tolist(), data.trials.tolist(), strict=True)):
                row.setdefault(key, i)
            order = np.array([row[s] for s in sessions], dtype=np.int64)
            by_modality[m] = {f: np.where(np.isfinite(X), X, 0.0)[order] for f, X in table.items()}
        return [by_modality[c.modality][c.feature] for c in contexts]

    def _fusion(self, config: Mapping[str, Any], strategy: str, seed: int) -> ModalityFusionClassifier:
        return ModalityFusionClassifier(
            strategy,
            kernel=str(config["kernel"]),
            second_kernel=str(config["second_kernel"]),
            n_lambdas=int(config["n_lambdas"]),
            n_sigmas=int(config["n_sigmas"]),
            train_scores=str(config["train_scores"]),
            n_inner_folds=int(config["n_inner_folds"]),
            coupling=str(config["coupling"]),
            random_state=seed,
        )

    def run_unit(
        self, dataset: Dataset, config: Any, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        t0 = time.perf_counter()
        rep, procedure = int(unit.params["rep"]), str(unit.params["procedure"])
        classes = self._classes(dataset)
        sessions, _ = self._sessions(dataset, config)
        code = {c: i for i, c in enumerate(classes)}
        labels = np.array([code[o] for o, _ in sessions], dtype=np.int64)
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
                fitted = clone(template).set_params(random_state=unit_seed(seed, f"{kind}/{ci}")).fit(Xa, ytr)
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
        ps = str(config["procedure_strategy"])
        for strategy in dict.fromkeys([*config["strategies"], ps]):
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

    # -- summary -------------------------------------------------------------------------------

    def summarize(self, dataset: Dataset, config: Mapping[str, Any], outputs: Mapping[str, UnitOutput]) -> Summary:
        classes = self._classes(dataset)
        T = len(classes)
        pairs = one_vs_one_pairs(T)
        sessions, dropped = self._sessions(dataset, config)
        code = {c: i for i, c in enumerate(classes)}
        labels = np.array([code[o] for o, _ in sessions], dtype=np.int64)
        procedures = self._procedures(dataset, config)
        main = str(config["procedure"])
        ctxs = {p: self._contexts(dataset, config, p) for p in procedures}
        ps = str(config["procedure_strategy"])
        reps = int(config["repetitions"])
        K = int(config["n_test_sessions"])
        multi = len(procedures) > 1

        def acc(scores: np.ndarray, truth: np.ndarray) -> float:
            return float(np.mean(np.argmax(scores, axis=1) == truth))

        by_ctx: dict[str, dict[str, list[float]]] = {p: {c.name: [] for c in ctxs[p]} for p in procedures}
        by_strategy: dict[str, dict[str, list[float]]] = {p: {} for p in [*procedures, "all"]}
        by_procedure: dict[str, list[float]] = {}
        by_subset: dict[str, dict[str, list[float]]] = {}
        pair_acc = np.zeros((len(ctxs[main]), len(pairs)))
        curves: dict[str, dict[str, dict[int, list[float]]]] = {"modality": {}, "procedure": {}}
        pred_cols: dict[str, list[Any]] = {
            k: [] for k in ("repetition", "group", "object", "trial", "truth", "predicted")
        }

        def record(r: int, group: str, scores: np.ndarray, test: np.ndarray) -> None:
            pred = np.argmax(scores, axis=1)
            for i, row in enumerate(test):
                o, t = sessions[row]
                for col, v in zip(
                    pred_cols, (r, group, o, int(t), classes[labels[row]], classes[pred[i]]), strict=True
                ):
                    pred_cols[col].append(v)

        for r in range(reps):
            outs = {p: outputs[f"rep{r}-{p}"] for p in procedures}
            train, test = outs[main].arrays["train"], outs[main].arrays["test"]
            ytr, yte = labels[train], labels[test]
            rng = np.random.default_rng(unit_seed(int(config.get("seed", 0)), f"higy2016/sessions/rep{r}"))
            draws = {
                k: {c: session_draws(K, k, int(config["n_session_draws"]), rng) for c in range(T)}
                for k in range(1, K + 1)
            }

            def curve(
                kind: str,
                name: str,
                scores: np.ndarray,
                draws: Mapping[int, Mapping[int, np.ndarray]] = draws,
                yte: np.ndarray = yte,
            ) -> None:
                d = curves[kind].setdefault(name, {})
                for k, sets in draws.items():
                    d.setdefault(k, []).append(summed_session_accuracy(scores, yte, sets))

            for p in procedures:
                a = outs[p].arrays
                for ci, c in enumerate(ctxs[p]):
                    S = a[f"{ci}.multi_test"]
                    by_ctx[p][c.name].append(acc(S, yte))
                    if p == main:
                        record(r, f"{p}/{c.name}", S, test)
                        curve("modality", c.name, S)
                        P = a[f"{ci}.pair_test"]
                        for pi, (i, j) in enumerate(pairs):
                            rows = (yte == i) | (yte == j)
                            pair_acc[ci, pi] += np.mean((P[rows, pi] > 0) == (yte[rows] == i))
                for s in config["strategies"]:
                    by_strategy[p].setdefault(s, []).append(acc(a[f"strategy.{s}"], yte))
                    if p == main:
                        record(r, f"{p}/strategy/{s}", a[f"strategy.{s}"], test)
                by_procedure.setdefault(p, []).append(acc(a[f"strategy.{ps}"], yte))
                curve("procedure", p, a[f"strategy.{ps}"])
                if multi or p != main:
                    record(r, f"{p}/fused", a[f"strategy.{ps}"], test)
                for key in a:
                    if key.startswith("subset."):
                        by_subset.setdefault(p, {}).setdefault(key.removeprefix("subset."), []).append(acc(a[key], yte))
                if any(k.startswith("subset.") for k in a):
                    by_subset[p].setdefault("both", []).append(acc(a[f"strategy.{ps}"], yte))
            if multi:
                for s in dict.fromkeys([*[s for s in config["strategies"] if s in SCORE_STRATEGIES], ps]):
                    short = _SHORT[str(scorer_kind(s))]
                    parts = [(outs[p].arrays, ci) for p in procedures for ci in range(len(ctxs[p]))]
                    clf = self._fusion(config, s, unit_seed(int(config.get("seed", 0)), f"all/{r}"))
                    clf.fit_from_scores([a[f"{ci}.{short}_train"] for a, ci in parts], ytr)
                    S = clf.decision_function_from_scores([a[f"{ci}.{short}_test"] for a, ci in parts])
                    by_strategy["all"].setdefault(s, []).append(acc(S, yte))
                    if s == ps:
                        by_procedure.setdefault("all", []).append(acc(S, yte))
                        curve("procedure", "all", S)
                        record(r, "all/fused", S, test)

        main_names = [c.name for c in ctxs[main]]
        best_single = max(main_names, key=lambda n: float(np.mean(by_ctx[main][n])))
        accuracy_by_strategy = {"best-single": Spread.of(by_ctx[main][best_single])}
        accuracy_by_strategy.update({s: Spread.of(v) for s, v in by_strategy[main].items()})

        # Accuracies are multiples of 1 / (2 n_test): a rounded mean keeps exact ties and exact 100%.
        pair_acc = np.round(pair_acc / reps, 12)
        best = pair_acc.max(axis=0) if pair_acc.size else np.zeros(len(pairs))
        winners = [
            [main_names[ci] for ci in np.flatnonzero(pair_acc[:, pi] >= best[pi] - 1e-9)] for pi in range(len(pairs))
        ]
        pair_table = [
            {
                "pair": [classes[i], classes[j]],
                "best_accuracy": float(best[pi]),
                "best_modalities": winners[pi],
                "accuracy_by_modality": {n: float(pair_acc[ci, pi]) for ci, n in enumerate(main_names)},
            }
            for pi, (i, j) in enumerate(pairs)
        ]
        pair_best_share = {n: float(np.mean([n in w for w in winners])) for n in main_names}

        metrics: dict[str, Any] = {
            "n_objects": T,
            "chance": 1.0 / T,
            "procedure": main,
            "procedures": procedures,
            "contexts": {p: [c.name for c in ctxs[p]] for p in procedures},
            "n_sessions": len(sessions),
            "n_sessions_dropped": dropped,
            "n_train": int(len(sessions) - T * K),
            "n_test": int(T * K),
            "accuracy_by_modality": {n: Spread.of(by_ctx[main][n]) for n in main_names},
            "accuracy_by_context": {p: {n: Spread.of(v) for n, v in d.items()} for p, d in by_ctx.items()},
            "best_single": best_single,
            "pair_table": pair_table,
            "pair_best_share": pair_best_share,
            "pair_best_mean": float(best.mean()) if best.size else float("nan"),
            "accuracy_by_strategy": accuracy_by_strategy,
            "accuracy_by_strategy_by_procedure": {
                p: {s: Spread.of(v) for s, v in d.items()} for p, d in by_strategy.items() if d
            },
            "accuracy_by_procedure": {p: Spread.of(v) for p, v in by_procedure.items()},
            "accuracy_by_procedure_feature": {p: {f: Spread.of(v) for f, v in d.items()} for p, d in by_subset.items()},
            "accuracy_by_n_sessions": {
                kind: {name: {str(k): Spread.of(v) for k, v in d.items()} for name, d in groups.items()}
                for kind, groups in curves.items()
            },
            "unit_seconds": Spread.of(float(o.values["seconds"]) for o in outputs.values()),
        }
        metrics["shape_checks"] = self._shape_checks(metrics, config)
        predictions = {k: np.asarray(v, dtype=object) for k, v in pred_cols.items()}
        return Summary(metrics=metrics, predictions=predictions)

    @staticmethod
    def _shape_checks(metrics: Mapping[str, Any], config: Mapping[str, Any]) -> list[dict[str, Any]]:
        """The paper's qualitative findings next to ours (percent)."""

        def mean(spread: Any) -> float:
            return 100 * float(spread.mean if isinstance(spread, Spread) else spread["mean"])

        singles = {n: mean(s) for n, s in metrics["accuracy_by_modality"].items()}
        strategies = {s: mean(v) for s, v in metrics["accuracy_by_strategy"].items() if s != "best-single"}
        single = max(singles.values())
        out: list[dict[str, Any]] = [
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

    def reference(self, config: Mapping[str, Any]) -> dict[str, Any]:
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

    def deviations(self, config: Mapping[str, Any]) -> list[str]:
        out = [
            "The second layer of the hierarchical strategies (and Platt's sigmoids of pairwise coupling) is trained on "
            f"the first layer's {'exact leave-one-out' if config['train_scores'] == 'loo' else config['train_scores']} "
            "scores of the training sessions; the paper does not say how its second layer was trained.",
            f"First-layer RLS kernel {config['kernel']}, second layer {config['second_kernel']}, lambda (and sigma) by "
            "leave-one-out macro recall on one grid for all classes (GURLS picks lambda per class); the paper names "
            "GURLS' automatic selection only.",
            f"Fourier features: the lowest {config['n_fourier']} coefficients of each channel's length-normalised DFT; "
            f"snapshot: the mean of the last {config['snapshot_window']} sample(s). The paper gives neither detail.",
            "Pairwise coupling (Sinapov et al. 2014): binary RLS instead of SVMs, Platt's sigmoid fitted on their "
            f"leave-one-out scores, {config['coupling']} coupling per context, probabilities averaged over contexts.",
            f"{config['repetitions']} random splits averaged (the paper reports one split); the best single context "
            "(Fig. 6 baseline) is the one with the best mean accuracy, chosen after the fact.",
            "Figs. 8-9: class scores summed over random sets of k test sessions of the same object "
            f"(at most {config['n_session_draws']} sets per object and k, every combination when fewer).",
            "Fig. 4: each context's pair accuracy is averaged over the repetitions before the best context is taken.",
        ]
        if int(config["n_test_sessions"]) != 9:
            out.append(f"{config['n_test_sessions']} test sessions per object instead of the paper's 9.")
        if config["snapshot_procedures"] is None and config["features"] != "fourier":
            out.append("Snapshot features for every procedure (the paper: grasp only; set snapshot_procedures).")
        if config["procedure_strategy"] != "binary-sign":
            out.append(f"Figs. 7 and 9 use {config['procedure_strategy']} instead of hierarchical binary-sign.")
        return out


__all__ = ["FEATURES", "Higy2016Experiment", "session_draws", "summed_session_accuracy"]
