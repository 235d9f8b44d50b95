"""The fusion units of ``sinapov2011``: the modality units' outputs indexed, fused, scored.

Each fusion unit takes every modality unit's arrays (neighbours of each context under each
protocol, object subsets, the peers' neighbours or probabilities), indexed once on the
items every context shares (:class:`RunOutputs`), and the unit's params; it fuses the
contexts' reliability-weighted scores into one table row, figure's points or the
predictions (:data:`FUSION_UNITS`, by kind). :func:`fit_disagreement` is Fig. 13's line,
run as its own unit once every condition's points are in.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NotRequired, TypedDict, cast

import numpy as np
from scipy import stats

from sensorimotor.errors import SensorimotorError
from sensorimotor.experiments.base import UnitOutput
from sensorimotor.models.alignment_knn import neighbour_shares
from sensorimotor.tasks.behavior_choice import evaluate_orders
from sensorimotor.tasks.peers import PEERS, PeerSpec
from sensorimotor.tasks.sequence_knn import (
    ContextScores,
    FoldNeighbours,
    context_scores,
    fuse_scores,
    reliabilities,
    tie_broken_score,
)


class DisagreementPoint(TypedDict):
    """Fig. 13: one pair of behaviours under one condition, how often they disagree and what fusing them gains."""

    condition: str
    #: The two behaviours, joined by ``+``.
    pair: str
    disagreement: float
    #: Accuracy of the pair fused less the mean of the two alone (a fraction, may be negative).
    improvement: float


class DisagreementFit(TypedDict):
    """Fig. 13's line of improvement on disagreement: every key, or none (fewer than 3 points, or one disagreement)."""

    #: All five keys, or an empty mapping where no line fits.
    slope: NotRequired[float]
    intercept: NotRequired[float]
    r: NotRequired[float]
    p: NotRequired[float]
    #: r per condition, each condition with at least 3 points of more than one disagreement.
    r_by_condition: NotRequired[dict[str, float]]


@dataclass(frozen=True)
class RunOutputs:
    """The modality units' outputs, indexed on the items every context shares (the fusion units' input)."""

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

    @classmethod
    def index(
        cls,
        arr: Mapping[str, Mapping[str, np.ndarray]],
        behaviors: list[str],
        mods: list[str],
        conditions: Mapping[str, list[str]],
        classes: np.ndarray,
    ) -> RunOutputs:
        """Index ``arr`` (modality -> arrays of its unit): contexts, shared items, their Table I folds."""
        ctxs = [(b, m) for b in behaviors for m in mods if f"{b}.codes" in arr[m]]
        items: dict[tuple[int, object], int] = {}
        for b, m in ctxs:
            for c, t in zip(arr[m][f"{b}.codes"].tolist(), arr[m][f"{b}.trials"].tolist(), strict=True):
                items.setdefault((c, t), len(items))
        truth = np.array([c for c, _ in items], dtype=np.int64)
        fold_of_item = np.full(len(items), -1, dtype=np.int64)
        for b, m in ctxs:  # a later context's fold wins, as it always has
            codes, trials = arr[m][f"{b}.codes"], arr[m][f"{b}.trials"]
            folds_b = arr[m][f"{b}.p10.folds"]
            for r, (c, t) in enumerate(zip(codes.tolist(), trials.tolist(), strict=True)):
                fold_of_item[items[(c, t)]] = folds_b[r]
        folds = sorted(set(fold_of_item[fold_of_item >= 0].tolist()))
        return cls(arr, ctxs, behaviors, mods, conditions, items, truth, fold_of_item, folds, classes)

    @property
    def n_classes(self) -> int:
        return len(self.classes)

    def neighbours(self, b: str, m: str, protocol: str) -> FoldNeighbours:
        """Context ``(b, m)``'s neighbours under ``protocol`` (``p10``, ``p5`` or a peer)."""
        a = self.arr[m]
        return FoldNeighbours(a[f"{b}.{protocol}.folds"], a[f"{b}.{protocol}.test"], a[f"{b}.{protocol}.inner"])

    def item_rows(self, b: str, m: str) -> np.ndarray:
        """The item index of each row of context ``(b, m)``."""
        a = self.arr[m]
        pairs = zip(a[f"{b}.codes"].tolist(), a[f"{b}.trials"].tolist(), strict=True)
        return np.array([self.items[(c, t)] for c, t in pairs])

    def scores(
        self, protocol: str, wanted: Sequence[tuple[str, str]] | None = None
    ) -> dict[tuple[str, str], ContextScores]:
        """Reliability-weighted scores of every context (or of those ``wanted``) under ``protocol``."""
        out = {}
        for b, m in self.ctxs:
            if wanted is not None and (b, m) not in wanted:
                continue
            nb = self.neighbours(b, m, protocol)
            codes, trials = self.arr[m][f"{b}.codes"], self.arr[m][f"{b}.trials"]
            w = reliabilities(nb, codes, self.n_classes)
            out[(b, m)] = context_scores(self.items, codes, trials, nb.test, nb.folds, w, self.n_classes)
        return out

    def subset_scores(self, b: str, m: str, s: int) -> ContextScores:
        """Context ``(b, m)``'s scores when only the objects of subset ``s`` take part (Figs. 9-10)."""
        a = self.arr[m]
        return context_scores(
            self.items,
            a[f"{b}.codes"],
            a[f"{b}.trials"],
            a[f"{b}.sub.test"][s],
            self.neighbours(b, m, "p10").folds,
            a[f"{b}.sub.rel"][s],
            self.n_classes,
        )

    def correct(self, parts: list[ContextScores]) -> tuple[np.ndarray, np.ndarray]:
        """Whether the fused parts recognise each item, and which items they saw."""
        pred, present = fuse_scores(parts)
        return pred == self.truth, present

    def fold_accuracies(self, parts: list[ContextScores]) -> list[float]:
        """Accuracy of the fused parts in each Table I fold (folds without items are skipped)."""
        pred, present = fuse_scores(parts)
        truth, fold_of_item = self.truth, self.fold_of_item
        return [
            float(np.mean(pred[present & (fold_of_item == f)] == truth[present & (fold_of_item == f)]))
            for f in self.folds
            if (present & (fold_of_item == f)).any()
        ]


# -- the fusion units: each takes the indexed modality outputs and the unit's params ----------
def _table1_unit(run: RunOutputs, params: Mapping[str, Any]) -> UnitOutput:
    """Table I row of one behaviour: each condition's accuracy per fold, each context's reliabilities."""
    b = params["behavior"]
    s10 = run.scores("p10", [(b, m) for m in run.mods])
    accuracy = {}
    for cond, ms in run.conditions.items():
        parts = [s10[(b, m)] for m in ms if (b, m) in s10]
        if parts:
            accuracy[cond] = run.fold_accuracies(parts)
    reliability = {
        m: reliabilities(run.neighbours(b, m, "p10"), run.arr[m][f"{b}.codes"], run.n_classes).tolist()
        for m in run.mods
        if (b, m) in s10
    }
    return UnitOutput({"accuracy": accuracy, "reliability": reliability})


def _behaviors_unit(run: RunOutputs, params: Mapping[str, Any]) -> UnitOutput:
    """Fig. 11: accuracy of every combination of ``n`` behaviours, all modalities fused."""
    s10 = run.scores("p10")
    sets = []
    for combo in itertools.combinations(run.behaviors, int(params["n"])):
        parts = [s10[(b, m)] for b in combo for m in run.mods if (b, m) in s10]
        ok, present = run.correct(parts)
        sets.append(["+".join(combo), float(ok[present].mean())])
    return UnitOutput({"sets": sets})


def _objects_unit(run: RunOutputs, params: Mapping[str, Any]) -> UnitOutput:
    """Figs. 9-10: one behaviour and condition's accuracy on every object subset, with its size."""
    b, ms = params["behavior"], run.conditions[params["condition"]]
    first = run.arr[run.mods[0]]
    for mm in run.mods[1:]:
        if not np.array_equal(run.arr[mm]["subset_members"], first["subset_members"]):
            raise SensorimotorError("the modality units drew different object subsets; rerun with --fresh")
    sizes = first["subset_sizes"]
    points = []
    for s in range(sizes.shape[0]):
        parts = [run.subset_scores(b, m, s) for m in ms if (b, m) in run.ctxs]
        if parts:
            ok, present = run.correct(parts)
            points.append([float(ok[present].mean()), float(sizes[s])])
    return UnitOutput({"points": points, "sizes": [int(n) for n in np.unique(sizes)]})


def _disagreement_unit(run: RunOutputs, params: Mapping[str, Any]) -> UnitOutput:
    """Fig. 13 points of one condition: disagreement vs improvement of every pair of behaviours, 10-fold."""
    cond = params["condition"]
    ms = run.conditions[cond]
    s10 = run.scores("p10", [(b, m) for b in run.behaviors for m in ms])
    single = {}
    for b in run.behaviors:
        parts = [s10[(b, m)] for m in ms if (b, m) in s10]
        if parts:
            single[b] = run.correct(parts)
    points: list[DisagreementPoint] = []
    for bi, bj in itertools.combinations(single, 2):
        (ci, pi), (cj, pj) = single[bi], single[bj]
        both = pi & pj
        dis = float(np.mean(ci[both] != cj[both]))
        parts = [s10[(b, m)] for b in (bi, bj) for m in ms if (b, m) in s10]
        cij, _ = run.correct(parts)
        ri = float(cij[both].mean() - (ci[both].mean() + cj[both].mean()) / 2)
        points.append({"condition": cond, "pair": f"{bi}+{bj}", "disagreement": dis, "improvement": ri})
    return UnitOutput({"points": points})


def fit_disagreement(points: Sequence[DisagreementPoint], conditions: Sequence[str]) -> DisagreementFit:
    """Fig. 13's line: improvement against disagreement over every point, and r per condition."""
    x = np.array([p["disagreement"] for p in points])
    y = np.array([p["improvement"] for p in points])
    if len(points) < 3 or np.ptp(x) == 0:  # no line through one x (scipy refuses it)
        return {}
    lr = stats.linregress(x, y)
    r_by_condition: dict[str, float] = {}
    for cond in conditions:
        xs = np.array([p["disagreement"] for p in points if p["condition"] == cond])
        ys = np.array([p["improvement"] for p in points if p["condition"] == cond])
        if xs.size >= 3 and np.ptp(xs) > 0:
            r_by_condition[cond] = float(stats.linregress(xs, ys).rvalue)
    return {
        "slope": float(lr.slope),
        "intercept": float(lr.intercept),
        "r": float(lr.rvalue),
        "p": float(lr.pvalue),
        "r_by_condition": r_by_condition,
    }


def _same_object_pairs(truth: np.ndarray, fold_of: np.ndarray) -> tuple[list[tuple[int, int]], list[tuple[int, int]]]:
    """Pairs of items of one object in one test fold: unordered (same behaviour twice) and ordered (two)."""
    pairs_same: list[tuple[int, int]] = []
    pairs_diff: list[tuple[int, int]] = []
    by_obj_fold: dict[tuple[int, int], list[int]] = {}
    for i in range(truth.shape[0]):
        if fold_of[i] >= 0:
            by_obj_fold.setdefault((int(truth[i]), int(fold_of[i])), []).append(i)
    for group in by_obj_fold.values():
        pairs_same += list(itertools.combinations(sorted(group), 2))
        pairs_diff += [(i, j) for i in group for j in group]
    return pairs_same, pairs_diff


def _pair_accuracy(
    first: tuple[np.ndarray, np.ndarray],
    second: tuple[np.ndarray, np.ndarray],
    pairs: list[tuple[int, int]],
    truth: np.ndarray,
) -> float:
    """Accuracy of adding ``first``'s scores of item i to ``second``'s of item j over the pairs both saw."""
    si, pi = first
    sj, pj = second
    ok = [(i, j) for i, j in pairs if pi[i] and pj[j]]
    if not ok:
        return float("nan")
    ii, jj = np.array(ok).T
    return float(np.mean(np.argmax(si[ii] + sj[jj], axis=1) == truth[ii]))


def _pairs_unit(run: RunOutputs, params: Mapping[str, Any]) -> UnitOutput:
    """Fig. 12 for one condition: RI of one behaviour twice vs two different behaviours (pair_folds CV).

    Empty values when some context has no pair protocol (too few trials).
    """
    if not all(f"{b}.p5.folds" in run.arr[m] for b, m in run.ctxs):
        return UnitOutput({})
    ms = run.conditions[params["condition"]]
    truth = run.truth
    # Weighted per-item scores of each context under the pair protocol; every context's folds
    # (a later context's fold wins for an item, as it always has).
    score: dict[tuple[str, str], np.ndarray] = {}
    present: dict[tuple[str, str], np.ndarray] = {}
    fold_of = np.full(len(run.items), -1, dtype=np.int64)
    for b, m in run.ctxs:
        a = run.arr[m]
        nb = run.neighbours(b, m, "p5")
        if m in ms:
            w = reliabilities(nb, a[f"{b}.codes"], run.n_classes)
            cs = context_scores(run.items, a[f"{b}.codes"], a[f"{b}.trials"], nb.test, nb.folds, w, run.n_classes)
            score[(b, m)] = tie_broken_score(cs)
            present[(b, m)] = cs.present
        for r, i in enumerate(run.item_rows(b, m).tolist()):
            fold_of[i] = nb.folds[r]
    pairs_same, pairs_diff = _same_object_pairs(truth, fold_of)
    cs_b: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for b in run.behaviors:
        parts = [(score[(b, m)], present[(b, m)]) for m in ms if (b, m) in score]
        if parts:
            # parts is non-empty: the sum is an array, never the start value 0.
            cs_b[b] = (cast(np.ndarray, sum(p for p, _ in parts)), np.logical_or.reduce([q for _, q in parts]))
    single = {b: float(np.mean(np.argmax(s[p], axis=1) == truth[p])) for b, (s, p) in cs_b.items()}
    same = {b: _pair_accuracy(cs_b[b], cs_b[b], pairs_same, truth) - single[b] for b in cs_b}
    diff = {
        f"{bi}+{bj}": _pair_accuracy(cs_b[bi], cs_b[bj], pairs_diff, truth) - (single[bi] + single[bj]) / 2
        for bi, bj in itertools.combinations(cs_b, 2)
    }
    return UnitOutput({"single": single, "same": same, "different": diff})


def _online_unit(run: RunOutputs, params: Mapping[str, Any]) -> UnitOutput:
    """Online recogniser in one Table I fold: chosen order vs random order vs best fixed order.

    Empty values for a fold that no item falls in.
    """
    f = int(params["fold"])
    if f not in run.folds:
        return UnitOutput({})
    n_items, n_classes = len(run.items), run.n_classes
    test_c = {b: np.zeros((n_items, n_classes)) for b in run.behaviors}
    train_c = {b: np.zeros((n_items, n_classes)) for b in run.behaviors}
    for b, m in run.ctxs:
        nb = run.neighbours(b, m, "p10")
        rel = reliabilities(nb, run.arr[m][f"{b}.codes"], n_classes)
        idx = run.item_rows(b, m)
        w = 1.0 if not np.isfinite(rel[f]) else float(rel[f])
        test_rows = np.flatnonzero(nb.folds == f)
        test_c[b][idx[test_rows]] += w * neighbour_shares(nb.test[test_rows], n_classes)
        train_rows = np.flatnonzero((nb.folds != f) & (nb.inner[f][:, 0] >= 0))
        train_c[b][idx[train_rows]] += w * neighbour_shares(nb.inner[f][train_rows], n_classes)
    is_test = run.fold_of_item == f
    is_train = (run.fold_of_item >= 0) & ~is_test
    result = evaluate_orders(
        {b: c[is_test] for b, c in test_c.items()},
        run.truth[is_test],
        {b: c[is_train] for b, c in train_c.items()},
        run.truth[is_train],
    )
    return UnitOutput(dict(result))


def _peer_scores(run: RunOutputs, peer: PeerSpec, b: str, m: str) -> ContextScores:
    """Context ``(b, m)``'s scores by ``peer``, weighted like ours."""
    a = run.arr[m]
    arrays = {name: a[f"{b}.{peer.name}.{name}"] for name in peer.arrays}
    return peer.score(arrays, a[f"{b}.codes"], a[f"{b}.trials"], run.items, run.item_rows(b, m), run.n_classes)


def _peer_unit(run: RunOutputs, params: Mapping[str, Any]) -> UnitOutput:
    """Table I rows of one peer (accuracy per fold), on the same folds and with the same fusion as ours."""
    spec = PEERS.lookup(params["peer"])
    peer = spec.name
    scores = {(b, m): _peer_scores(run, spec, b, m) for b, m in run.ctxs}
    rows: dict[str, dict[str, list[float]]] = {}
    for b in run.behaviors:
        rows[b] = {}
        for cond, ms in run.conditions.items():
            parts = [scores[(b, m)] for m in ms if (b, m) in scores]
            if parts:
                rows[b][cond] = run.fold_accuracies(parts)
    # The peer's wall time over every context (a checkpoint from before timings were kept: NaN).
    seconds = sum(float(run.arr[m].get(f"{b}.{peer}.seconds", np.nan)) for b, m in run.ctxs)
    return UnitOutput({"rows": rows, "seconds": seconds})


def _predictions_unit(run: RunOutputs, params: Mapping[str, Any]) -> UnitOutput:
    """Per-item predictions (10-fold) of every context, every behaviour's modalities fused and all fused."""
    s10 = run.scores("p10")
    groups = [(f"{b}/{m}", [s10[(b, m)]]) for b, m in run.ctxs]
    groups += [(f"{b}/combined", [s10[(b, m)] for m in run.mods if (b, m) in s10]) for b in run.behaviors]
    groups.append(("all", [s10[c] for c in run.ctxs]))
    keys = np.array(list(run.items), dtype=np.int64).reshape(-1, 2)  # (object code, trial) of each item
    cols: dict[str, list[np.ndarray]] = {k: [] for k in ("group", "item", "predicted")}
    for g, (_, parts) in enumerate(groups):
        pred, present = fuse_scores(parts)
        rows = np.flatnonzero(present)
        cols["group"].append(np.full(rows.size, g, dtype=np.int64))
        cols["item"].append(rows)
        cols["predicted"].append(pred[rows])
    arrays = {k: np.concatenate(v).astype(np.int64) for k, v in cols.items()}
    item = arrays.pop("item")
    arrays |= {
        "fold": run.fold_of_item[item],
        "object": keys[item, 0],
        "trial": keys[item, 1],
        "truth": run.truth[item],
    }
    return UnitOutput({"groups": [name for name, _ in groups], "n_folds": len(run.folds)}, arrays)


#: What each kind of fusion unit runs (``modality`` units and the line fit are run apart).
FUSION_UNITS: dict[str, Callable[[RunOutputs, Mapping[str, Any]], UnitOutput]] = {
    "table1": _table1_unit,
    "behaviors": _behaviors_unit,
    "objects": _objects_unit,
    "disagreement": _disagreement_unit,
    "pairs": _pairs_unit,
    "online": _online_unit,
    "peers": _peer_unit,
    "predictions": _predictions_unit,
}


__all__ = ["FUSION_UNITS", "DisagreementFit", "DisagreementPoint", "RunOutputs", "fit_disagreement"]
