"""``tatiya2019``: cross-behaviour knowledge transfer with encoder-decoder projections.

Per repetition, 5 categories are source-only (drawn at random, seeded by ``draw_seed`` and
the repetition) and the others shared. For each projection source context -> target context
(4 modality mappings x 72 behaviour pairs = 288 on CY101) an encoder-decoder learns to map
the shared objects' source features to their target features (every source trial paired
with every target trial of the object); the source-only categories' projected features train
an SVM (and a 3-NN), tested on real target features by object-fold CV; the ideal baseline
trains on the real target features. Accuracy delta = truth - projected.

One unit per (repetition, source context): its projections to every target are trained
together in one batched step (:func:`sensorimotor.models.encoder_decoder.fit_many`). The
``shared-sweep`` mode varies the number of shared categories for one projection (Fig. 6).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np

from sensorimotor.data.dataset import Dataset
from sensorimotor.data.splits import CategorySplitter
from sensorimotor.errors import SensorimotorError
from sensorimotor.evaluation.results import Spread
from sensorimotor.experiments.base import Experiment, Summary, Unit, UnitOutput, register, unit_seed
from sensorimotor.experiments.options import Check, check_known, flag, integer, names, number, number_list, one_of, text
from sensorimotor.optional import require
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


def _pca_points(arrays: Mapping[str, np.ndarray], projection: str) -> dict[str, Any]:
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


@register
class Tatiya2019Experiment(Experiment):
    """Encoder-decoder projections between contexts; see the module docstring."""

    name = "tatiya2019"
    summary = "cross-behaviour knowledge transfer: encoder-decoder projections, accuracy delta over 288 projections"
    paper = "Tatiya, Hosseini, Hughes, Sinapov (2019), Sensorimotor cross-behavior knowledge transfer"

    options: ClassVar[Mapping[str, Check]] = {
        "mode": one_of(MODES),
        "modalities": names(empty=False),
        "behaviors": names(none=True, empty=False),
        "projections": names(none=True),
        "repetitions": integer(1),
        "n_held_out": integer(1),
        "draw_seed": integer(0),
        "shared_counts": number_list(1, integral=True, empty=False),
        "sweep_projection": text(),
        "hidden": number_list(1, integral=True),
        "code_size": integer(1),
        "learning_rate": number(0, closed="neither"),
        "epochs": integer(1),
        "checkpoints": number_list(1, integral=True),
        "pairing": one_of(PAIRINGS),
        "early_stopping": flag(),
        # Checked against models.encoder_decoder in check_config (importing it imports torch).
        "device": text(),
        "precision": text(),
        "threads": integer(1, none=True),
        "concatenated_sources": flag(),
        "classifiers": names(TRANSFER_CLASSIFIERS, empty=False),
        "baselines": names(BASELINES),
    }

    def default_config(self, *, quick: bool) -> dict[str, Any]:
        return {
            # "projections": every selected projection; "shared-sweep": Fig. 6 for one projection.
            "mode": "projections",
            # Modalities and behaviours mapped (None: all behaviours).
            "modalities": ["audio", "haptic"],
            "behaviors": None,
            # Projections to run (None: all between the selected contexts, different behaviours).
            "projections": ["shake-haptic->hold-haptic", "shake-haptic->tap-audio"] if quick else None,
            # Repetitions (category draws) and source-only categories per draw.
            "repetitions": 2 if quick else 10,
            "n_held_out": 5,
            "draw_seed": 0,
            # Fig. 6: shared-category counts and the projection swept.
            "shared_counts": [1, 7, 15] if quick else list(range(1, 16)),
            "sweep_projection": "shake-haptic->hold-haptic",
            # Network (the paper's): hidden layers, code, Adam learning rate, full-batch epochs.
            "hidden": [1000, 500, 250],
            "code_size": 125,
            "learning_rate": 1e-4,
            "epochs": 20 if quick else 1000,
            # Epochs (< epochs) at which the same networks are evaluated too, as methods
            # "encoder-decoder@<epoch>": an accuracy-vs-training-length curve from one run.
            "checkpoints": [],
            # Training rows: "all-pairs" (the authors': every source trial with every target trial
            # of the object) or "mean-target" (each source trial with the object's mean target).
            "pairing": "all-pairs",
            # Early stopping on held-out shared objects (False: the paper's fixed epochs).
            "early_stopping": False,
            "device": "auto",
            # "float32" (the paper's) or "bfloat16" matrix products (mixed precision).
            "precision": "float32",
            # torch threads per unit (units run in parallel, one per worker, like the runner's BLAS).
            "threads": 1,
            # Beyond the paper: per target, one more network from all the other behaviours'
            # contexts concatenated, compared with the best single source for that target.
            "concatenated_sources": True,
            # Classifiers (svm is the reported one) and closed-form baselines in the same sweep.
            "classifiers": list(TRANSFER_CLASSIFIERS),
            "baselines": list(BASELINES),
        }

    def _contexts(self, dataset: Dataset, config: Mapping[str, Any]) -> list[tuple[str, str]]:
        behaviors = list(config["behaviors"] or dataset.behaviors)
        have = set(dataset.contexts())
        return [(b, m) for b in behaviors for m in config["modalities"] if (b, m) in have]

    def _projections(
        self, dataset: Dataset, config: Mapping[str, Any]
    ) -> list[tuple[tuple[str, str], tuple[str, str]]]:
        if config["mode"] == "shared-sweep":
            return [parse_projection(config["sweep_projection"])]
        if config["projections"]:
            return [parse_projection(p) for p in config["projections"]]
        ctxs = self._contexts(dataset, config)
        return [(s, t) for s in ctxs for t in ctxs if s[0] != t[0]]

    def check_config(self, dataset: Dataset, config: Mapping[str, Any]) -> None:
        super().check_config(dataset, config)
        torch = require("torch")  # the networks: fail before any work, naming the extra
        from sensorimotor.models.encoder_decoder import DEVICES, PRECISIONS

        one_of(DEVICES)("device", config["device"])
        one_of(PRECISIONS)("precision", config["precision"])
        if config["device"] == "cuda" and not torch.cuda.is_available():
            raise SensorimotorError("device='cuda': torch finds no CUDA device here; use 'auto' or 'cpu'")
        check_known("behaviors", config["behaviors"], dataset.behaviors)
        if any(not 1 <= int(e) < int(config["epochs"]) for e in config["checkpoints"]):
            raise SensorimotorError(f"checkpoints: expected epochs in 1..{int(config['epochs']) - 1}")
        if config["checkpoints"] and config["early_stopping"]:
            raise SensorimotorError("checkpoints and early_stopping cannot be combined")
        have = set(dataset.contexts())
        projections = self._projections(dataset, config)
        if not projections:
            raise SensorimotorError("no projections selected")
        for s, t in projections:
            for c in (s, t):
                if c not in have:
                    raise SensorimotorError(f"context {context_name(*c)} is not in the dataset")
                if not dataset.modality_specs[c[1]].has_features:
                    raise SensorimotorError(f"context {context_name(*c)} has no feature vectors")
        n_cat = len(dataset.categories)
        if not 0 < int(config["n_held_out"]) < n_cat:
            raise SensorimotorError(f"n_held_out={config['n_held_out']}: expected 1..{n_cat - 1}")
        if any(not 1 <= int(n) <= n_cat - int(config["n_held_out"]) for n in config["shared_counts"]):
            raise SensorimotorError(f"shared_counts: expected values in 1..{n_cat - int(config['n_held_out'])}")

    def units(self, dataset: Dataset, config: Mapping[str, Any]) -> list[Unit]:
        by_source: dict[tuple[str, str], list[tuple[str, str]]] = {}
        for s, t in self._projections(dataset, config):
            by_source.setdefault(s, []).append(t)
        out = []
        for r in range(int(config["repetitions"])):
            if config["mode"] == "shared-sweep":
                (s, t) = self._projections(dataset, config)[0]
                for n in config["shared_counts"]:
                    out.append(
                        Unit(
                            f"rep{r}-shared{n}", {"rep": r, "source": list(s), "targets": [list(t)], "n_shared": int(n)}
                        )
                    )
            else:
                for s, ts in by_source.items():
                    out.append(
                        Unit(
                            f"rep{r}-{context_name(*s)}",
                            {"rep": r, "source": list(s), "targets": [list(t) for t in ts], "n_shared": None},
                        )
                    )
                if config["concatenated_sources"]:
                    for t in sorted({t for ts in by_source.values() for t in ts}):
                        out.append(
                            Unit(
                                f"rep{r}-concatenated-{context_name(*t)}",
                                {
                                    "rep": r,
                                    "source": None,
                                    "sources": [list(c) for c in self._concatenated_sources(dataset, config, t)],
                                    "targets": [list(t)],
                                    "n_shared": None,
                                },
                            )
                        )
        return out

    def _concatenated_sources(
        self, dataset: Dataset, config: Mapping[str, Any], target: tuple[str, str]
    ) -> list[tuple[str, str]]:
        """Every selected context of another behaviour than the target's (what a robot that
        never performed the target behaviour on the new object would have)."""
        return [c for c in self._contexts(dataset, config) if c[0] != target[0]]

    def _draw(self, dataset: Dataset, config: Mapping[str, Any], rep: int) -> tuple[list[str], list[str]]:
        """(shared categories in a seeded random order, source-only categories) of repetition ``rep``."""
        cats = sorted(dataset.categories)
        splitter = CategorySplitter(int(config["n_held_out"]), n_repeats=rep + 1, random_state=int(config["draw_seed"]))
        draw = splitter.draws(cats)[rep]
        order = np.random.default_rng(unit_seed(int(config["draw_seed"]), f"{rep}/order")).permutation(len(draw.shared))
        return [draw.shared[i] for i in order], list(draw.held_out)

    def run_unit(
        self, dataset: Dataset, config: Any, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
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
                hidden=tuple(int(h) for h in config["hidden"]),
                code_size=int(config["code_size"]),
                learning_rate=float(config["learning_rate"]),
                n_epochs=int(config["epochs"]),
                early_stopping=bool(config["early_stopping"]),
                checkpoints=[int(e) for e in config["checkpoints"]],
                device=str(config["device"]),
                precision=str(config["precision"]),
                n_threads=None if config["threads"] is None else int(config["threads"]),
            )

        outcomes = run_transfer(
            source,
            targets,
            shared,
            held,
            trainer=trainer,
            seeds=[unit_seed(seed, f"{CONCATENATED}->{n}" if concatenated else n) for n in names],
            classifiers=config["classifiers"],
            baselines=config["baselines"],
            seed=seed,
            keep_features=rep == 0 and config["mode"] == "projections" and not concatenated,
            pairing=str(config["pairing"]),
            checkpoints=[int(e) for e in config["checkpoints"]],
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
            if f"{src_name}->{name}" == config["sweep_projection"] and o.projected is not None:
                arrays.update(
                    {
                        "pca.projected": o.projected,
                        "pca.real": o.real,
                        "pca.projected_labels": o.projected_labels,
                        "pca.real_labels": o.real_labels,
                    }
                )
        return UnitOutput(values=values, arrays=arrays)

    def summarize(self, dataset: Dataset, config: Mapping[str, Any], outputs: Mapping[str, UnitOutput]) -> Summary:
        units = self.units(dataset, config)
        main_clf = config["classifiers"][0]
        # (source, target, method, n_shared) -> list over repetitions of (truth, projected, rmse) for main_clf
        acc: dict[tuple[str, str, str, Any], dict[str, list[float]]] = {}
        for u in units:
            out = outputs[u.key].values
            src = CONCATENATED if u.params["source"] is None else context_name(*u.params["source"])
            for t in u.params["targets"]:
                tgt = context_name(*t)
                for method, v in out[tgt].items():
                    for clf in config["classifiers"]:
                        key = (src, tgt, f"{method}/{clf}", u.params["n_shared"])
                        d = acc.setdefault(key, {"truth": [], "projected": [], "delta": [], "rmse": []})
                        d["truth"].append(v["truth"][clf])
                        d["projected"].append(v["projected"][clf])
                        d["delta"].append(v["truth"][clf] - v["projected"][clf])
                        d["rmse"].append(v["rmse"])

        def entry(src: str, tgt: str, method: str, n_shared: Any) -> dict[str, Any]:
            d = acc[(src, tgt, method, n_shared)]
            return {
                "source": src,
                "target": tgt,
                "accuracy_truth": Spread.of(d["truth"]),
                "accuracy_projected": Spread.of(d["projected"]),
                "accuracy_delta": Spread.of(d["delta"]),
                "rmse": Spread.of(d["rmse"]),
            }

        metrics: dict[str, Any] = {
            "mode": config["mode"],
            "classifier": main_clf,
            "chance": 1.0 / int(config["n_held_out"]),
        }
        seconds = [float(o.values["seconds"]) for o in outputs.values()]
        metrics["unit_seconds"] = Spread.of(seconds)
        keys = sorted({(s, t, n) for s, t, _, n in acc})
        if config["mode"] == "projections":
            single = [(s, t, n) for s, t, n in keys if s != CONCATENATED]
            metrics["projections"] = [entry(s, t, f"encoder-decoder/{main_clf}", n) for s, t, n in single]
            metrics["by_method"] = {
                method: [entry(s, t, method, n) for s, t, n in single if (s, t, method, n) in acc]
                for method in sorted({m for _, _, m, _ in acc})
            }
            if config["concatenated_sources"]:
                metrics["concatenated"] = self._concatenated_summary(units, keys, entry, main_clf)
            for o in outputs.values():
                if "pca.real" in o.arrays:
                    metrics["pca"] = _pca_points(o.arrays, config["sweep_projection"])
        else:
            metrics["shared_sweep"] = {
                str(n): entry(s, t, f"encoder-decoder/{main_clf}", n) for s, t, n in sorted(keys, key=lambda k: k[2])
            }
        return Summary(metrics=metrics)

    @staticmethod
    def _concatenated_summary(
        units: Sequence[Unit], keys: Sequence[tuple[str, str, Any]], entry: Any, main_clf: str
    ) -> list[dict[str, Any]]:
        """Per target: the concatenated-source projection next to the best single source.

        The best single source is the one with the smallest mean delta over the same
        repetitions, picked after the fact, so the comparison favours the single source.
        """
        method = f"encoder-decoder/{main_clf}"
        sources = {
            context_name(*u.params["targets"][0]): u.params["sources"] for u in units if u.params["source"] is None
        }
        rows = []
        for tgt in sorted(sources):
            singles = [entry(s, t, method, n) for s, t, n in keys if t == tgt and s != CONCATENATED]
            best = min(singles, key=lambda e: e["accuracy_delta"].mean) if singles else None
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

    def reference(self, config: Mapping[str, Any]) -> dict[str, Any]:
        return {
            "source": "Tatiya et al. (2019) result images, SVM, percent (methods.md §2)",
            "top5": {k: {"truth": a, "projected": b} for k, (a, b) in AUTHORS_TOP5.items()},
            "shake-haptic->hold-haptic": {"truth": 57.36, "projected": 58.0},
            "shared_sweep": "saturates near 7 shared categories",
        }

    def deviations(self, config: Mapping[str, Any]) -> list[str]:
        out = ["PyTorch instead of TensorFlow 1.12; see docs/deviations.md for initialisation and standardisation."]
        if config["early_stopping"]:
            out.append("Early stopping on held-out shared objects instead of a fixed 1000 epochs.")
        if config["pairing"] != "all-pairs":
            out.append("Each source trial trained against its object's mean target trial instead of all 5x5 pairs.")
        if int(config["epochs"]) != 1000:
            out.append(f"{config['epochs']} training epochs instead of the paper's 1000.")
        return out
