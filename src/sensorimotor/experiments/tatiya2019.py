"""``tatiya2019``: cross-behaviour knowledge transfer with encoder-decoder projections.

Per repetition, 5 categories are source-only (drawn at random, seeded by ``draw_seed`` and
the repetition) and the others shared. For each projection source context -> target context
(4 modality mappings x 72 behaviour pairs = 288 on CY101) an encoder-decoder learns to map
the shared objects' source features to their target features (every source trial paired
with every target trial of the object); the source-only categories' projected features train
an SVM (and a 3-NN), tested on real target features by object-fold CV; the ideal baseline
trains on the real target features. Accuracy delta = truth - projected.

One unit per (repetition, source context): its projections to every target are trained
together in one batched step (:func:`sensorimotor.models.encoder_decoder.fit_many`); one
unit ``pca`` needs the first repetition's unit of ``sweep_projection`` and fits Fig. 5's PCA
on the features it kept. The ``shared-sweep`` mode varies the number of shared categories
for one projection (Fig. 6).
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from sensorimotor.data.dataset import Dataset
from sensorimotor.errors import SensorimotorError
from sensorimotor.evaluation.results import Spread
from sensorimotor.evaluation.splits import CategorySplitter
from sensorimotor.experiments.base import Experiment, Summary, Unit, UnitOutput, register
from sensorimotor.experiments.config import ExperimentConfig, option
from sensorimotor.experiments.metrics.tatiya2019 import ConcatenatedRow, PcaPoints, Tatiya2019Metrics, TransferEntry
from sensorimotor.experiments.options import flag, integer, names, number, number_list, one_of, text
from sensorimotor.experiments.requirements import (
    Condition,
    ContextsHold,
    EnoughCategories,
    KnownNames,
    Requirement,
    contexts_holding,
)
from sensorimotor.optional import require
from sensorimotor.seeding import derive_seed
from sensorimotor.tasks.transfer import PAIRINGS, TRANSFER_CLASSIFIERS, ContextTable, Projector, run_transfer

#: The authors' minimum-delta projections, read off their result images (methods.md §2):
#: projection -> (truth, projected), SVM accuracy in percent.
AUTHORS_TOP5 = {
    "shake-haptic->hold-haptic": (57.4, 58.0),
    "lift_slow-haptic->shake-haptic": (52.2, 52.4),
    "lift_slow-haptic->hold-haptic": (56.3, 55.0),
    "hold-haptic->shake-haptic": (51.0, 48.9),
    "low_drop-haptic->lift_slow-haptic": (54.7, 50.9),
}
MODES = ("projections", "shared-sweep")
#: Source name of the projections from all the other behaviours' contexts concatenated.
CONCATENATED = "concatenated"
BASELINES = ("kernel-ridge",)
#: Key of the unit that fits Fig. 5's PCA on the features kept by the first repetition.
PCA_UNIT = "pca"


def context_name(behavior: str, modality: str) -> str:
    return f"{behavior}-{modality}"


def parse_projection(text: str) -> tuple[tuple[str, str], tuple[str, str]]:
    """``"shake-haptic->hold-haptic"`` -> (("shake", "haptic"), ("hold", "haptic"))."""
    try:
        src, tgt = text.split("->")
        sb, sm = src.rsplit("-", 1)
        tb, tm = tgt.rsplit("-", 1)
    except ValueError:
        raise SensorimotorError(
            f"projection {text!r}: expected SOURCEBEHAVIOR-MODALITY->TARGETBEHAVIOR-MODALITY"
        ) from None
    return (sb, sm), (tb, tm)


#: (source, target, "method/classifier", n_shared): one projection's accuracies (n_shared None
#: outside the shared-category sweep).
AccuracyKey = tuple[str, str, str, int | None]
#: Makes the metrics entry of one :data:`AccuracyKey`.
EntryMaker = Callable[[str, str, str, int | None], TransferEntry]


def _accuracies(
    units: Sequence[Unit], outputs: Mapping[str, UnitOutput], classifiers: Sequence[str]
) -> dict[AccuracyKey, dict[str, list[float]]]:
    """(source, target, "method/classifier", n_shared) -> truth, projected, delta and rmse, one per repetition."""
    acc: dict[AccuracyKey, dict[str, list[float]]] = {}
    for u in units:
        out = outputs[u.key].values
        src = CONCATENATED if u.params["source"] is None else context_name(*u.params["source"])
        for t in u.params["targets"]:
            tgt = context_name(*t)
            for method, v in out[tgt].items():
                for clf in classifiers:
                    key = (src, tgt, f"{method}/{clf}", u.params["n_shared"])
                    d = acc.setdefault(key, {"truth": [], "projected": [], "delta": [], "rmse": []})
                    d["truth"].append(v["truth"][clf])
                    d["projected"].append(v["projected"][clf])
                    d["delta"].append(v["truth"][clf] - v["projected"][clf])
                    d["rmse"].append(v["rmse"])
    return acc


def _pca_points(arrays: Mapping[str, np.ndarray], projection: str) -> PcaPoints:
    """Fig. 5: real and projected features of the source-only categories in the real features' 2-D PCA."""
    from sklearn.decomposition import PCA

    pca = PCA(n_components=2).fit(arrays["pca.real"])
    return {
        "projection": projection,
        "real": pca.transform(arrays["pca.real"]).tolist(),
        "real_labels": [str(c) for c in arrays["pca.real_labels"]],
        "projected": pca.transform(arrays["pca.projected"]).tolist(),
        "projected_labels": [str(c) for c in arrays["pca.projected_labels"]],
        "explained_variance": pca.explained_variance_ratio_.tolist(),
    }


def _training_objects(members: Sequence[str], category_of: Mapping[str, str]) -> list[list[str]] | str:
    """The training objects of each object fold of ``members`` (sorted by name), or why there is none."""
    by_cat: dict[str, list[str]] = {}
    for o in members:
        by_cat.setdefault(category_of[o], []).append(o)
    if not by_cat:
        return "no source-only category has an object in the target"
    n = min(len(v) for v in by_cat.values())
    return [[o for v in by_cat.values() for i, o in enumerate(v) if i != k] for k in range(n)]


def _fold_problem(
    config: Tatiya2019Config,
    rows: Mapping[tuple[tuple[str, str], str], int],
    folds: list[list[str]] | str,
    category_of: Mapping[str, str],
    source: tuple[str, str],
    target: tuple[str, str],
) -> str | None:
    """Why one projection's object folds cannot be fitted (``rows``: feature rows per context and object)."""
    if isinstance(folds, str):
        return folds
    for k, train in enumerate(folds):
        classes = {category_of[o] for o in train}
        if "svm" in config.classifiers and len(classes) < 2:
            return (
                f"object fold {k} of the source-only categories trains on {len(classes)} categories; the svm needs "
                "two (a category with one object leaves only the others to train on): import more objects per "
                "category"
            )
        n_target = sum(rows.get((target, o), 0) for o in train)
        n_source = sum(rows.get((source, o), 0) for o in train)
        if min(n_target, n_source) < (3 if "knn" in config.classifiers else 1):  # 3 neighbours
            return (
                f"object fold {k} of the source-only categories trains on {n_target} target and {n_source} source "
                "rows: import more objects per category"
            )
    return None


@dataclass(frozen=True)
class Tatiya2019Config(ExperimentConfig):
    """Options of :class:`Tatiya2019Experiment`; the network's defaults are the paper's."""

    mode: str = option(
        "projections", '"projections": every selected projection; "shared-sweep": Fig. 6 for one', one_of(MODES)
    )
    modalities: list[str] = option(["audio", "haptic"], "modalities mapped", names(empty=False))
    behaviors: list[str] | None = option(None, "behaviours mapped (None: all)", names(none=True, empty=False))
    projections: list[str] | None = option(
        None,
        "projections to run, like shake-haptic->hold-haptic (None: all between the selected contexts of different "
        "behaviours)",
        names(none=True),
        quick=["shake-haptic->hold-haptic", "shake-haptic->tap-audio"],
    )
    repetitions: int = option(10, "repetitions (draws of the source-only categories)", integer(1), quick=2)
    n_held_out: int = option(5, "source-only categories per draw", integer(1))
    draw_seed: int = option(0, "seed of the category draws", integer(0))
    shared_counts: list[int] = option(
        list(range(1, 16)),
        "Fig. 6: the numbers of shared categories swept",
        number_list(1, integral=True, empty=False),
        quick=[1, 7, 15],
    )
    sweep_projection: str = option(
        "shake-haptic->hold-haptic", "Fig. 6: the projection swept (Fig. 5: the one whose PCA is shown)", text()
    )
    hidden: list[int] = option([1000, 500, 250], "sizes of the encoder's hidden layers", number_list(1, integral=True))
    code_size: int = option(125, "size of the code between encoder and decoder", integer(1))
    learning_rate: float = option(1e-4, "Adam learning rate", number(0, closed="neither"))
    epochs: int = option(1000, "full-batch training epochs", integer(1), quick=20)
    checkpoints: list[int] = option(
        [],
        'epochs (< epochs) at which the same networks are evaluated too, as methods "encoder-decoder@<epoch>" '
        "(an accuracy-vs-training-length curve from one run)",
        number_list(1, integral=True),
    )
    pairing: str = option(
        "all-pairs",
        'training rows: "all-pairs" (the authors\': every source trial with every target trial of the object) or '
        '"mean-target" (each source trial with the object\'s mean target)',
        one_of(PAIRINGS),
    )
    early_stopping: bool = option(
        False, "early stopping on held-out shared objects (False: the paper's fixed epochs)", flag()
    )
    # Checked against models.encoder_decoder in check_config (importing it imports torch).
    device: str = option("auto", "torch device: auto, cpu or cuda", text())
    precision: str = option(
        "float32", '"float32" (the paper\'s) or "bfloat16" matrix products (mixed precision)', text()
    )
    threads: int | None = option(
        1,
        "torch threads per unit (units run in parallel, one per worker, like the runner's BLAS; None: torch's default)",
        integer(1, none=True),
    )
    concatenated_sources: bool = option(
        True,
        "beyond the paper: per target, one more network from all the other behaviours' contexts concatenated, "
        "compared with the best single source for that target",
        flag(),
    )
    classifiers: list[str] = option(
        list(TRANSFER_CLASSIFIERS),
        "classifiers on the projected features (the first, svm, is the reported one)",
        names(TRANSFER_CLASSIFIERS, empty=False),
    )
    baselines: list[str] = option(list(BASELINES), "closed-form baselines in the same sweep", names(BASELINES))


@register
class Tatiya2019Experiment(Experiment[Tatiya2019Config, Tatiya2019Metrics]):
    """Encoder-decoder projections between contexts; see the module docstring."""

    name = "tatiya2019"
    summary = "cross-behaviour knowledge transfer: encoder-decoder projections, accuracy delta over 288 projections"
    paper = "Tatiya, Hosseini, Hughes, Sinapov (2019), Sensorimotor cross-behavior knowledge transfer"

    def _contexts(self, dataset: Dataset, config: Tatiya2019Config) -> list[tuple[str, str]]:
        behaviors = list(config.behaviors or dataset.behaviors)
        have = set(dataset.contexts())
        return [(b, m) for b in behaviors for m in config.modalities if (b, m) in have]

    def _projections(self, dataset: Dataset, config: Tatiya2019Config) -> list[tuple[tuple[str, str], tuple[str, str]]]:
        if config.mode == "shared-sweep":
            return [parse_projection(config.sweep_projection)]
        if config.projections:
            return [parse_projection(p) for p in config.projections]
        ctxs = self._contexts(dataset, config)
        return [(s, t) for s in ctxs for t in ctxs if s[0] != t[0]]

    def requirements(self) -> tuple[Requirement, ...]:
        return (
            KnownNames("behaviors", "behavior"),
            Condition("projections", "at least one projection between selected contexts", self._no_projection),
            ContextsHold(
                self._projected_contexts,
                holding="features",
                fix="tatiya2019 maps feature vectors: --set projections or modalities to feature contexts",
            ),
            EnoughCategories(
                lambda c: c.n_held_out + max(int(n) for n in c.shared_counts),
                because=lambda c: (
                    f"n_held_out={c.n_held_out} source-only ones plus up to {max(c.shared_counts)} shared ones, "
                    "shared_counts"
                ),
                fix="--set n_held_out=N --set 'shared_counts=[...]', with N plus the largest shared count at most "
                "the categories",
            ),
            Condition(
                "source-only folds",
                "in every draw, object folds of the source-only categories with training sets the classifiers fit",
                self._held_out_problem,
            ),
            Condition(
                "concatenated_sources",
                "with concatenated_sources, every target has contexts of other behaviours that share trials",
                self._concatenation_problem,
            ),
        )

    def _no_projection(self, dataset: Dataset, config: Tatiya2019Config) -> str | None:
        if self._projections(dataset, config):
            return None
        feature = sorted({m for _, m in contexts_holding(dataset, "features")})
        return (
            f"no projections selected: no two behaviours have feature contexts of modalities {config.modalities} "
            f"(feature modalities of the dataset: {', '.join(feature) or 'none'}); --set modalities or projections"
        )

    def _held_out_problem(self, dataset: Dataset, config: Tatiya2019Config) -> str | None:
        """A draw whose object folds inside its source-only categories leave a classifier nothing to fit.

        As :func:`~sensorimotor.tasks.transfer.object_folds`: fold k tests the k-th object (by name)
        of every source-only category in the target, as many folds as the smallest such category
        has objects; each fold trains on the other objects, in the target and in the source.
        """
        if not 0 < config.n_held_out < len(dataset.categories):
            return None  # EnoughCategories says so
        rows: Counter[tuple[tuple[str, str], str]] = Counter()
        for r in dataset.records:
            for m in r.feature_modalities:
                rows[((r.behavior, m), r.object)] += 1
        with_features = {c for c, _ in rows}
        category_of = {o: dataset.objects[o].category for o in sorted(dataset.object_names)}
        draws = CategorySplitter(config.n_held_out, n_repeats=config.repetitions, random_state=config.draw_seed)
        folds: dict[tuple[tuple[str, str], tuple[str, ...]], list[list[str]] | str] = {}
        for rep, draw in enumerate(draws.draws(sorted(dataset.categories))):
            for source, target in dict.fromkeys(self._projections(dataset, config)):
                if not {source, target} <= with_features:
                    continue  # ContextsHold says so
                key = (target, draw.held_out)
                if key not in folds:
                    members = [o for o, c in category_of.items() if c in draw.held_out and rows[(target, o)]]
                    folds[key] = _training_objects(members, category_of)
                problem = _fold_problem(config, rows, folds[key], category_of, source, target)
                if problem is not None:
                    return f"repetition {rep}, {context_name(*source)}->{context_name(*target)}: {problem}"
        return None

    def _projected_contexts(self, dataset: Dataset, config: Tatiya2019Config) -> list[tuple[str, str]]:
        """Every context a projection reads or writes."""
        return list(dict.fromkeys(c for p in self._projections(dataset, config) for c in p))

    def _concatenation_problem(self, dataset: Dataset, config: Tatiya2019Config) -> str | None:
        """A target with no other behaviour's contexts, or whose sources share no (object, trial)."""
        if not config.concatenated_sources or config.mode != "projections":
            return None
        rows: dict[tuple[str, str], set[tuple[str, int]]] = {}
        for r in dataset.records:
            for m in r.modalities:  # a context without features is ContextsHold's problem
                rows.setdefault((r.behavior, m), set()).add((r.object, r.trial))
        for t in sorted({t for _, t in self._projections(dataset, config)}):
            sources = self._concatenated_sources(dataset, config, t)
            if not sources:
                return (
                    f"concatenated_sources: target {context_name(*t)} has no selected context of another "
                    "behaviour to concatenate; --set concatenated_sources=false, or select more behaviours"
                )
            if not set.intersection(*(rows.get(c, set()) for c in sources)):
                return (
                    f"concatenated_sources: the contexts of other behaviours than {context_name(*t)}'s share no "
                    "(object, trial); --set concatenated_sources=false"
                )
        return None

    def check_config(self, dataset: Dataset, config: Tatiya2019Config) -> None:
        torch = require("torch")  # the networks: fail before any work, naming the extra
        from sensorimotor.models.encoder_decoder import DEVICES, PRECISIONS

        one_of(DEVICES)("device", config.device)
        one_of(PRECISIONS)("precision", config.precision)
        if config.device == "cuda" and not torch.cuda.is_available():
            raise SensorimotorError("device='cuda': torch finds no CUDA device here; use 'auto' or 'cpu'")
        if any(not 1 <= int(e) < config.epochs for e in config.checkpoints):
            raise SensorimotorError(f"checkpoints: expected epochs in 1..{config.epochs - 1}")
        if config.checkpoints and config.early_stopping:
            raise SensorimotorError("checkpoints and early_stopping cannot be combined")
        if config.n_held_out < 2 and "svm" in config.classifiers:
            # An SVC cannot be fitted on one class (the source-only categories are its classes).
            raise SensorimotorError("n_held_out=1: the svm classifier needs at least 2 source-only categories")

    def units(self, dataset: Dataset, config: Tatiya2019Config) -> list[Unit]:
        projections = self._projections(dataset, config)
        by_source: dict[tuple[str, str], list[tuple[str, str]]] = {}
        for s, t in projections:
            by_source.setdefault(s, []).append(t)
        out = []
        for r in range(config.repetitions):
            if config.mode == "shared-sweep":
                out += self._sweep_units(config, r, *projections[0])
            else:
                out += self._projection_units(dataset, config, r, by_source)
        pca = self._pca_unit(config, by_source)
        return out if pca is None else [*out, pca]

    @staticmethod
    def _sweep_units(
        config: Tatiya2019Config, rep: int, source: tuple[str, str], target: tuple[str, str]
    ) -> list[Unit]:
        """Fig. 6: the one projection with each number of shared categories, in repetition ``rep``."""
        return [
            Unit(
                f"rep{rep}-shared{n}",
                {"rep": rep, "source": list(source), "targets": [list(target)], "n_shared": int(n)},
            )
            for n in config.shared_counts
        ]

    def _projection_units(
        self,
        dataset: Dataset,
        config: Tatiya2019Config,
        rep: int,
        by_source: Mapping[tuple[str, str], Sequence[tuple[str, str]]],
    ) -> list[Unit]:
        """Repetition ``rep``: one unit per source context (all its targets), then the concatenated sources."""
        out = [
            Unit(
                f"rep{rep}-{context_name(*s)}",
                {"rep": rep, "source": list(s), "targets": [list(t) for t in ts], "n_shared": None},
            )
            for s, ts in by_source.items()
        ]
        if config.concatenated_sources:
            for t in sorted({t for ts in by_source.values() for t in ts}):
                out.append(
                    Unit(
                        f"rep{rep}-concatenated-{context_name(*t)}",
                        {
                            "rep": rep,
                            "source": None,
                            "sources": [list(c) for c in self._concatenated_sources(dataset, config, t)],
                            "targets": [list(t)],
                            "n_shared": None,
                        },
                    )
                )
        return out

    @staticmethod
    def _pca_unit(
        config: Tatiya2019Config, by_source: Mapping[tuple[str, str], Sequence[tuple[str, str]]]
    ) -> Unit | None:
        """Fig. 5's PCA, fitted on what the first repetition kept of ``sweep_projection`` (if it is run)."""
        if config.mode != "projections":
            return None
        for s, ts in by_source.items():
            if any(f"{context_name(*s)}->{context_name(*t)}" == config.sweep_projection for t in ts):
                return Unit(PCA_UNIT, {"projection": config.sweep_projection}, needs=(f"rep0-{context_name(*s)}",))
        return None

    def _concatenated_sources(
        self, dataset: Dataset, config: Tatiya2019Config, target: tuple[str, str]
    ) -> list[tuple[str, str]]:
        """Every selected context of another behaviour than the target's (what a robot that
        never performed the target behaviour on the new object would have)."""
        return [c for c in self._contexts(dataset, config) if c[0] != target[0]]

    def _draw(self, dataset: Dataset, config: Tatiya2019Config, rep: int) -> tuple[list[str], list[str]]:
        """(shared categories in a seeded random order, source-only categories) of repetition ``rep``."""
        cats = sorted(dataset.categories)
        splitter = CategorySplitter(config.n_held_out, n_repeats=rep + 1, random_state=config.draw_seed)
        draw = splitter.draws(cats)[rep]
        order = np.random.default_rng(derive_seed(config.draw_seed, f"{rep}/order")).permutation(len(draw.shared))
        return [draw.shared[i] for i in order], list(draw.held_out)

    def run_unit(
        self, dataset: Dataset, config: Tatiya2019Config, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        if unit.key == PCA_UNIT:
            (kept,) = inputs.values()
            return UnitOutput(values=_pca_points(kept.arrays, str(unit.params["projection"])))
        return self._transfer_unit(dataset, config, unit, seed)

    def _transfer_unit(self, dataset: Dataset, config: Tatiya2019Config, unit: Unit, seed: int) -> UnitOutput:
        """The projections of one source (or the concatenated sources) to its targets, in one repetition."""
        from sensorimotor.models.encoder_decoder import fit_many

        rep = int(unit.params["rep"])
        shared_cats, held_cats = self._draw(dataset, config, rep)
        if unit.params["n_shared"] is not None:
            shared_cats = shared_cats[: int(unit.params["n_shared"])]
        objects = dataset.objects
        shared = sorted(o for o, info in objects.items() if info.category in shared_cats)
        held = sorted(o for o, info in objects.items() if info.category in held_cats)
        concatenated = unit.params["source"] is None
        if concatenated:
            source = ContextTable.concatenate([ContextTable.of(dataset, *c) for c in unit.params["sources"]])
            src_name = CONCATENATED
        else:
            source = ContextTable.of(dataset, *unit.params["source"])
            src_name = context_name(*unit.params["source"])
        targets = [ContextTable.of(dataset, *t) for t in unit.params["targets"]]
        names = [context_name(*t) for t in unit.params["targets"]]
        t0 = time.perf_counter()

        def trainer(X: np.ndarray, Ys: Sequence[np.ndarray], seeds: Sequence[int]) -> Sequence[Projector]:
            return fit_many(
                [X] * len(Ys),
                list(Ys),
                seeds=list(seeds),
                hidden=tuple(int(h) for h in config.hidden),
                code_size=config.code_size,
                learning_rate=float(config.learning_rate),
                n_epochs=config.epochs,
                early_stopping=config.early_stopping,
                checkpoints=[int(e) for e in config.checkpoints],
                device=config.device,
                precision=config.precision,
                n_threads=config.threads,
            )

        outcomes = run_transfer(
            source,
            targets,
            shared,
            held,
            trainer=trainer,
            seeds=[derive_seed(seed, f"{CONCATENATED}->{n}" if concatenated else n) for n in names],
            classifiers=config.classifiers,
            baselines=config.baselines,
            seed=seed,
            keep_features=rep == 0 and config.mode == "projections" and not concatenated,
            pairing=config.pairing,
            checkpoints=[int(e) for e in config.checkpoints],
        )
        values: dict[str, Any] = {
            "seconds": time.perf_counter() - t0,
            "shared_categories": shared_cats,
            "held_out": held_cats,
        }
        arrays: dict[str, np.ndarray] = {}
        for name, res in zip(names, outcomes, strict=True):
            values[name] = {
                m: {"truth": dict(o.accuracy_truth), "projected": dict(o.accuracy_projected), "rmse": o.rmse}
                for m, o in res.items()
            }
            o = res["encoder-decoder"]
            if f"{src_name}->{name}" == config.sweep_projection and o.projected is not None:
                # keep_features sets the four arrays together (tasks.transfer).
                assert o.real is not None and o.projected_labels is not None and o.real_labels is not None
                arrays.update(
                    {
                        "pca.projected": o.projected,
                        "pca.real": o.real,
                        "pca.projected_labels": o.projected_labels,
                        "pca.real_labels": o.real_labels,
                    }
                )
        return UnitOutput(values=values, arrays=arrays)

    def summarize(
        self, dataset: Dataset, config: Tatiya2019Config, outputs: Mapping[str, UnitOutput]
    ) -> Summary[Tatiya2019Metrics]:
        units = [u for u in self.units(dataset, config) if u.key != PCA_UNIT]
        main_clf = config.classifiers[0]
        acc = _accuracies(units, outputs, config.classifiers)

        def entry(src: str, tgt: str, method: str, n_shared: int | None) -> TransferEntry:
            d = acc[(src, tgt, method, n_shared)]
            return {
                "source": src,
                "target": tgt,
                "accuracy_truth": Spread.json_of(d["truth"]),
                "accuracy_projected": Spread.json_of(d["projected"]),
                "accuracy_delta": Spread.json_of(d["delta"]),
                "rmse": Spread.json_of(d["rmse"]),
            }

        seconds = [float(outputs[u.key].values["seconds"]) for u in units]
        metrics: Tatiya2019Metrics = {
            "mode": config.mode,
            "classifier": main_clf,
            "chance": 1.0 / config.n_held_out,
            "unit_seconds": Spread.json_of(seconds),
        }
        keys = sorted({(s, t, n) for s, t, _, n in acc})
        if config.mode == "projections":
            single = [(s, t, n) for s, t, n in keys if s != CONCATENATED]
            metrics["projections"] = [entry(s, t, f"encoder-decoder/{main_clf}", n) for s, t, n in single]
            metrics["by_method"] = {
                method: [entry(s, t, method, n) for s, t, n in single if (s, t, method, n) in acc]
                for method in sorted({m for _, _, m, _ in acc})
            }
            if config.concatenated_sources:
                metrics["concatenated"] = self._concatenated_summary(units, keys, entry, main_clf)
            if PCA_UNIT in outputs:
                # The pca unit's values are what _pca_points made (UnitOutput.values is untyped).
                metrics["pca"] = cast(PcaPoints, dict(outputs[PCA_UNIT].values))
        else:
            swept = [(s, t, n) for s, t, n in keys if n is not None]  # every unit of the sweep has its n_shared
            metrics["shared_sweep"] = {
                str(n): entry(s, t, f"encoder-decoder/{main_clf}", n) for s, t, n in sorted(swept, key=lambda k: k[2])
            }
        return Summary(metrics=metrics)

    @staticmethod
    def _concatenated_summary(
        units: Sequence[Unit], keys: Sequence[tuple[str, str, int | None]], entry: EntryMaker, main_clf: str
    ) -> list[ConcatenatedRow]:
        """Per target: the concatenated-source projection next to the best single source.

        The best single source is the one with the smallest mean delta over the same
        repetitions, picked after the fact, so the comparison favours the single source.
        """
        method = f"encoder-decoder/{main_clf}"
        sources = {
            context_name(*u.params["targets"][0]): u.params["sources"] for u in units if u.params["source"] is None
        }
        rows: list[ConcatenatedRow] = []
        for tgt in sorted(sources):
            singles = [entry(s, t, method, n) for s, t, n in keys if t == tgt and s != CONCATENATED]
            best = min(singles, key=lambda e: e["accuracy_delta"]["mean"]) if singles else None
            rows.append(
                {
                    "target": tgt,
                    "sources": [context_name(*c) for c in sources[tgt]],
                    "concatenated": entry(CONCATENATED, tgt, method, None),
                    "best_single": best,
                    "n_single_sources": len(singles),
                }
            )
        return rows

    def reference(self, config: Tatiya2019Config) -> dict[str, Any]:
        return {
            "source": "Tatiya et al. (2019) result images, SVM, percent (methods.md §2)",
            "top5": {k: {"truth": a, "projected": b} for k, (a, b) in AUTHORS_TOP5.items()},
            "shake-haptic->hold-haptic": {"truth": 57.36, "projected": 58.0},
            "shared_sweep": "saturates near 7 shared categories",
        }

    def deviations(self, config: Tatiya2019Config) -> list[str]:
        out = ["PyTorch instead of TensorFlow 1.12; see docs/deviations.md for initialisation and standardisation."]
        if config.early_stopping:
            out.append("Early stopping on held-out shared objects instead of a fixed 1000 epochs.")
        if config.pairing != "all-pairs":
            out.append("Each source trial trained against its object's mean target trial instead of all 5x5 pairs.")
        if config.epochs != 1000:
            out.append(f"{config.epochs} training epochs instead of the paper's 1000.")
        return out
