"""A trained model that answers a query live: what ``sensorimotor explore`` runs.

:class:`ActiveModel` is what the ``active`` experiment trains in each fold, trained once on a
whole dataset: per (behaviour, modality) context a logistic regression on the context's
fixed-length features (:func:`sensorimotor.tasks.context_models.stream_features`, or MiniRocket's
with ``features="minirocket"``: a featurizer fitted on the training streams), its
reliability and out-of-fold outputs (folds inside the training data, as the query's
protocol makes them), and per behaviour its cost. From those come the policies'
:class:`~sensorimotor.tasks.active.BehaviorModel` s, the class prior and the best fixed order.

A model is saved as a directory with ``model.json`` (everything that is not an array) and
``arrays.npz`` (arrays only, read with ``allow_pickle=False``): the scaler's and the linear
model's coefficients and a featurizer's MiniRocket parameters, not a pickled estimator.
Loading checks both against the schema and names the key that does not match; what a saved
model asks of the live simulator (``explore``) is bounded by :data:`LIVE_LIMITS`.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from sensorimotor.data.dataset import Dataset
from sensorimotor.errors import DataFormatError, InvalidOptionError, SensorimotorError
from sensorimotor.models.saved import (
    MAX_RATE,
    SavedArrays,
    check_limit,
    check_number,
    expect_count,
    expect_field,
    expect_items,
    finite_float,
    read_model_json,
    write_model_dir,
)
from sensorimotor.models.stream_featurizer import MiniRocketFeaturizer
from sensorimotor.progress import progress as progress_bar
from sensorimotor.seeding import derive_seed
from sensorimotor.tasks._active_inputs import cost_unit
from sensorimotor.tasks.active import (
    BehaviorModel,
    BeliefCalibration,
    Exploration,
    StopRule,
    behavior_costs,
    behavior_logliks,
    best_fixed_order,
    common_items,
    explore,
    filled,
    log_class_prior,
    policy_chooser,
    query_labels,
    query_splitter,
    relabelled,
    stacked,
    weighted_loglik,
)
from sensorimotor.tasks.context_models import (
    STREAM_FEATURES,
    context_features,
    fit_context,
    fold_features,
    stream_features,
)

MODEL_KIND = "sensorimotor.active-model"
SCHEMA_VERSION = 1
#: Most time bins of a saved model's stream features: live features are computed (n_bins per
#: channel) before their count is checked against the model's coefficients.
MAX_BINS = 10_000

#: What a saved model may ask of the live simulator that ``explore`` drives: by key of its
#: ``training.generation`` (``n_objects``) or of that generation's ``config_overrides`` (fields
#: of the scenes' configurations: :class:`~sensorimotor.sim.scenes.arm.episode.SimConfig`,
#: :class:`~sensorimotor.sim.scenes.handheld.episode.HandheldConfig`,
#: :class:`~sensorimotor.sim.scenes.shape_sorter.episode.ShapeSorterConfig`), ``(lowest, highest, why)``; integer
#: bounds want an integer, a list (``move_time``) has each item in range. The keys are those
#: that set how long an interaction is simulated and how much it holds; the bounds are about ten
#: times the presets' settings, so a damaged or hostile model is refused in one line when it
#: is loaded instead of simulating for hours or asking for gigabytes.
LIVE_LIMITS: MappingProxyType[str, tuple[float, float, str]] = MappingProxyType(
    {
        "n_objects": (1, 10_000, "objects of the catalogue the simulator builds"),
        "settle_time": (0.0, 10.0, "seconds simulated before every interaction"),
        "speed_std": (0.0, 0.3, "the speed factor 1 +- 2.5 std stays >= 0.25, so durations at most 4 times"),
        "audio_rate": (1000.0, 192_000.0, "sound samples a second, synthesised for every interaction"),
        "record_rate": (1.0, 500.0, "recorded samples a second, at most the 500 Hz control rate"),
        "pause": (0.0, 5.0, "seconds held between two shape-sorter moves, twice a behaviour"),
        "move_time": (0.0, 30.0, "the shortest and longest seconds of one shape-sorter move"),
        "max_behaviors": (1, 50, "behaviours of a shape-sorter trial whose block never enters its hole"),
        "after_entry": (0, 50, "behaviours of a shape-sorter trial after its block entered the hole"),
    }
)


@dataclass(frozen=True)
class ContextModel:
    """One context's standardised logistic regression, as arrays.

    Attributes
    ----------
    behavior, modality : str
    rate : float or None
        The modality's sampling rate (which features its streams get).
    reliability : float
        Accuracy of its out-of-fold outputs in the training data (NaN: unknown, weight 1).
    mean, scale : ndarray of shape (n_features,)
        The scaler's.
    coef : ndarray of shape (n_outputs, n_features)
        ``n_outputs`` is 1 for two classes, else the number of classes the model saw.
    intercept : ndarray of shape (n_outputs,)
    columns : ndarray of int, shape (n_seen,)
        The query class of each class the model saw (its ``classes_``), in its order.
    C : float or None
        The logistic regression's inverse regularisation (chosen by the folds inside the
        training data when fitted with ``C="auto"``); None in a model saved without it.
    featurizer : MiniRocketFeaturizer or None
        The fitted MiniRocket featurizer of the context's streams (``features="minirocket"``);
        None: the binned features of :func:`~sensorimotor.tasks.context_models.stream_features`
        (or the context's own feature vectors).
    """

    behavior: str
    modality: str
    rate: float | None
    reliability: float
    mean: np.ndarray
    scale: np.ndarray
    coef: np.ndarray
    intercept: np.ndarray
    columns: np.ndarray
    C: float | None = None
    featurizer: MiniRocketFeaturizer | None = None

    def features(self, samples: np.ndarray, n_bins: int) -> np.ndarray:
        """One stream's feature row, shape (n_features,): its featurizer's, or the binned features."""
        if self.featurizer is not None:
            return self.featurizer.transform([np.asarray(samples)])[0]
        return stream_features(np.asarray(samples), self.rate, n_bins=n_bins)

    def proba(self, features: np.ndarray, n_classes: int) -> np.ndarray:
        """Class probabilities of feature rows, shape (n_rows, n_classes) (zero for unseen classes).

        Parameters
        ----------
        features : ndarray of shape (n_rows, n_features)
        n_classes : int
        """
        X = np.atleast_2d(np.asarray(features, dtype=np.float64))
        if X.shape[1] != self.mean.shape[0]:
            raise SensorimotorError(
                f"context {self.behavior}/{self.modality}: {X.shape[1]} features, and the model was trained on "
                f"{self.mean.shape[0]}"
            )
        z = (X - self.mean) / self.scale
        logits = z @ self.coef.T + self.intercept
        if self.coef.shape[0] == 1:  # two classes: the logistic of the one decision value
            p1 = 1.0 / (1.0 + np.exp(-logits[:, 0]))
            seen = np.stack([1.0 - p1, p1], axis=1)
        else:
            e = np.exp(logits - logits.max(axis=1, keepdims=True))
            seen = e / e.sum(axis=1, keepdims=True)
        out = np.zeros((X.shape[0], n_classes))
        out[:, self.columns] = seen
        return out

    @classmethod
    def from_pipeline(
        cls,
        pipeline: Any,
        behavior: str,
        modality: str,
        rate: float | None,
        reliability: float,
        classes: np.ndarray,
        featurizer: MiniRocketFeaturizer | None = None,
    ) -> ContextModel:
        """The arrays of a fitted ``StandardScaler + LogisticRegression`` pipeline (and the featurizer before it)."""
        scaler, linear = pipeline[0], pipeline[-1]
        index = {c: i for i, c in enumerate(classes.tolist())}
        return cls(
            behavior,
            modality,
            rate,
            float(reliability),
            np.asarray(scaler.mean_, dtype=np.float64),
            np.asarray(scaler.scale_, dtype=np.float64),
            np.asarray(linear.coef_, dtype=np.float64),
            np.asarray(linear.intercept_, dtype=np.float64),
            np.array([index[c] for c in linear.classes_.tolist()], dtype=np.int64),
            float(linear.C),
            featurizer,
        )


@dataclass(frozen=True)
class ActiveModel:
    """Everything a policy needs to answer ``query`` live; build one with :meth:`fit` or :meth:`load`.

    Attributes
    ----------
    query : str
        ``object``, ``category``, ``property:NAME`` or ``word:WORD``
        (:func:`~sensorimotor.tasks.active.query_labels`).
    buckets : int
        Classes of a numeric property.
    classes : tuple of str
        The query's answers.
    answers : dict of str to str
        Each training object's answer.
    n_bins : int
        Time bins of the stream features.
    contexts : tuple of ContextModel
    costs : dict of str to float
        Each behaviour's cost, in the dataset's order.
    cost_source : str
    train_loglik : dict of str to ndarray of shape (n_train, n_classes)
        Each behaviour's out-of-fold weighted log-probabilities of the training items.
    train_codes : ndarray of int, shape (n_train,)
    fixed_order : tuple of str
        The ``best-fixed`` order, chosen on the training items.
    training : dict
        What it was trained on: the dataset's name, its trials, and (when simulated) how the
        simulator made it (``generation``: preset, seed, number of objects).
    temperatures : tuple of float
        The belief's calibration after 0, 1, ... behaviours
        (:func:`~sensorimotor.tasks.active.step_temperatures`, fitted on the training items'
        out-of-fold outputs); empty: uncalibrated.
    behavior_temperatures : dict of str to float
        Each behaviour's own temperature (:func:`~sensorimotor.tasks.active.behavior_temperatures`):
        its log-probabilities are divided by it, in training as live; empty: none.
    features : str
        How contexts of streams were featurised (:data:`~sensorimotor.tasks.context_models.STREAM_FEATURES`):
        ``"binned"``, or ``"minirocket"`` (each such context has its featurizer).
    """

    query: str
    buckets: int
    classes: tuple[str, ...]
    answers: dict[str, str]
    n_bins: int
    contexts: tuple[ContextModel, ...]
    costs: dict[str, float]
    cost_source: str
    train_loglik: dict[str, np.ndarray]
    train_codes: np.ndarray
    fixed_order: tuple[str, ...]
    training: dict[str, Any]
    temperatures: tuple[float, ...] = ()
    behavior_temperatures: dict[str, float] = field(default_factory=dict)
    features: str = "binned"

    @property
    def behaviors(self) -> list[str]:
        return list(self.costs)

    @property
    def log_prior(self) -> np.ndarray:
        """Log of the training classes' frequencies (each count plus one), shape (n_classes,)."""
        return log_class_prior(self.train_codes, len(self.classes))

    def behavior_models(self) -> dict[str, BehaviorModel]:
        """What the policies know of each behaviour (cost, out-of-fold outputs)."""
        scale = self.behavior_temperatures
        return {b: BehaviorModel(self.costs[b], self.train_loglik[b] / scale.get(b, 1.0), self.train_codes)
                for b in self.behaviors}  # fmt: skip

    @classmethod
    def fit(
        cls,
        dataset: Dataset,
        *,
        query: str = "object",
        buckets: int = 3,
        behaviors: Sequence[str] | None = None,
        modalities: Sequence[str] | None = None,
        n_bins: int = 10,
        C: float | str = "auto",
        calibration: str = "temperature",
        n_folds: int = 5,
        costs: str | os.PathLike[str] | None = None,
        seed: int = 0,
        features: str = "binned",
        progress: bool = False,
    ) -> ActiveModel:
        """Train on every interaction of ``dataset``.

        Parameters
        ----------
        dataset : Dataset
        query : str
            What to answer.
        buckets : int
            Classes of a numeric property query.
        behaviors, modalities : sequence of str, optional
            Subsets to use (default: all).
        n_bins : int
            Time bins of the stream features.
        C : float or "auto"
            Inverse regularisation of the logistic regressions; ``"auto"``: chosen per context
            by the folds inside the training data (the same folds as the reliabilities').
        calibration : {"temperature", "none"}
            ``"temperature"``: the belief after each number of behaviours is calibrated by a
            temperature fitted on the training items' out-of-fold outputs.
        n_folds : int
            Object folds (queries but ``object``) of the out-of-fold outputs.
        costs : path, optional
            A ``behavior,cost`` CSV (default: mean recorded durations, else one each).
        seed : int
            Seed of the classifiers (and of the MiniRocket featurizers).
        features : {"binned", "minirocket"}
            Features of the contexts of streams: binned (``n_bins``), or MiniRocket's, fitted on
            every training interaction (no labels) and shared by the folds inside them (the
            ``peers`` extra); contexts of feature vectors keep theirs.
        progress : bool
            Show a progress bar over the contexts.
        """
        if calibration not in ("temperature", "none"):
            raise InvalidOptionError("calibration", calibration, ("temperature", "none"))
        if features not in STREAM_FEATURES:
            raise InvalidOptionError("features", features, tuple(STREAM_FEATURES))
        labels = query_labels(dataset, query, buckets=buckets)
        classes = np.array(sorted(set(labels.values())), dtype=object)
        if classes.shape[0] < 2:
            raise SensorimotorError(f"query {query!r}: every object has the answer {classes.tolist()}")
        _check_folds(dataset, labels, query)
        target = "object" if query == "object" else "category"
        splitter = query_splitter(labels, query, n_folds=n_folds)
        keep_b, keep_m = set(behaviors or dataset.behaviors), set(modalities or dataset.modalities)
        ctxs = [(b, m) for b, m in dataset.contexts() if b in keep_b and m in keep_m]
        if not ctxs:
            raise SensorimotorError("no (behaviour, modality) context is selected")
        fitted, parts = [], []
        for b, m in progress_bar(ctxs, total=len(ctxs), desc="fitting contexts", enabled=progress):
            data = filled(relabelled(context_features(dataset, b, m, n_bins=n_bins, features=features), labels))
            rate = dataset.modality_specs[m].rate
            # MiniRocket: fitted on every training row, as an outer fold's featurizer is.
            data, featurizer = fold_features(data, rate=rate, train_rows=np.arange(len(data)), seed=seed)
            # One BLAS thread: the matrices are small, and threads cost more than they give
            # (3x slower on 2 busy cores, measured); the experiment's workers do the same.
            with threadpool_limits(1):
                res = fit_context(data, target=target, classes=classes, classifier="logreg",
                                  classifier_params={"C": C}, seed=seed, splitter=splitter)  # fmt: skip
            fitted.append(ContextModel.from_pipeline(res.model, b, m, rate, res.reliability, classes, featurizer))
            parts.append((b, res.reliability, data.objects, data.trials, res.oof_proba))
        names = list(dict.fromkeys(b for b, _ in ctxs))
        train = behavior_logliks(parts, names)
        items = common_items(train)
        if not items:
            raise SensorimotorError(
                f"query {query!r}: no training item has out-of-fold outputs of every selected behaviour; select "
                "behaviours recorded on the same trials (--behaviors)"
            )
        code = {c: i for i, c in enumerate(classes.tolist())}
        codes = np.array([code[labels[o]] for o, _ in items], dtype=np.int64)
        cost, source = behavior_costs(dataset.records, names, costs)
        loglik = {b: stacked(train[b], items) for b in names}
        log_prior = log_class_prior(codes, len(classes))
        order = best_fixed_order(loglik, codes, log_prior, cost)
        temperatures: tuple[float, ...] = ()
        behavior_temps: dict[str, float] = {}
        if calibration == "temperature":
            fitted_calibration = BeliefCalibration.fit(loglik, codes, log_prior, seed=derive_seed(seed, "calibration"))
            temperatures, behavior_temps = fitted_calibration.steps, dict(fitted_calibration.behavior)
        generation = dataset.info.extra.get("generation")
        training = {
            "dataset": dataset.info.name,
            "trials": sorted({r.trial for r in dataset.records}),
            "generation": dict(generation) if isinstance(generation, Mapping) else None,
        }
        return cls(query, buckets, tuple(str(c) for c in classes), {o: str(a) for o, a in labels.items()}, n_bins,
                   tuple(fitted), cost, source, loglik, codes, order, training, temperatures,
                   behavior_temps, features)  # fmt: skip

    # -- live use --------------------------------------------------------------------------
    def loglik(self, behavior: str, streams: Mapping[str, np.ndarray]) -> np.ndarray:
        """One interaction's weighted log-probabilities, summed over its modalities, shape (n_classes,).

        Parameters
        ----------
        behavior : str
        streams : mapping of str to ndarray of shape (n_samples, n_channels)
            The interaction's streams by modality (those the model has no context for are ignored).
        """
        total = np.zeros(len(self.classes))
        used = [c for c in self.contexts if c.behavior == behavior and c.modality in streams]
        if not used:
            known = sorted({f"{c.behavior}/{c.modality}" for c in self.contexts})
            given = ", ".join(f"{behavior}/{m}" for m in streams) or "nothing"
            raise SensorimotorError(f"no trained context for {given}; the model knows {', '.join(known)}")
        for c in used:
            x = c.features(streams[c.modality], self.n_bins)
            total += weighted_loglik(c.proba(x[None, :], len(self.classes))[0], c.reliability)
        return total / self.behavior_temperatures.get(behavior, 1.0)

    # -- persistence -----------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write ``model.json`` and ``arrays.npz`` into directory ``path`` (each atomically)."""
        out = Path(path)
        arrays: dict[str, np.ndarray] = {"train_codes": self.train_codes}
        ctx_meta: list[dict[str, Any]] = []
        for c in self.contexts:
            for key in ("mean", "scale", "coef", "intercept", "columns"):
                arrays[f"ctx/{c.behavior}/{c.modality}/{key}"] = getattr(c, key)
            ctx_meta.append({"behavior": c.behavior, "modality": c.modality, "rate": c.rate,
                             "reliability": None if not np.isfinite(c.reliability) else c.reliability,
                             "C": c.C})  # fmt: skip
            if c.featurizer is not None:
                state, state_arrays = c.featurizer.to_state()
                ctx_meta[-1]["featurizer"] = state
                arrays |= {f"ctx/{c.behavior}/{c.modality}/featurizer/{k}": a for k, a in state_arrays.items()}
        for b, v in self.train_loglik.items():
            arrays[f"oof/{b}"] = v
        meta = {
            "kind": MODEL_KIND,
            "schema_version": SCHEMA_VERSION,
            "query": self.query,
            "buckets": self.buckets,
            "classes": list(self.classes),
            "answers": self.answers,
            "n_bins": self.n_bins,
            "classifier": "logreg",
            "contexts": ctx_meta,
            "costs": self.costs,
            "cost_source": self.cost_source,
            "fixed_order": list(self.fixed_order),
            "training": self.training,
            "temperatures": list(self.temperatures),
            "behavior_temperatures": self.behavior_temperatures,
            "features": self.features,
        }
        return write_model_dir(out, meta, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ActiveModel:
        """Read a model written by :meth:`save`; a file that does not match the schema is refused."""
        mfile, afile, meta = read_model_json(Path(path), "a model written by `sensorimotor model fit-active`")
        if not isinstance(meta, dict):
            raise DataFormatError(mfile, None, "a JSON object")
        expect_field(mfile, meta, "kind", str, equals=MODEL_KIND)
        expect_field(mfile, meta, "schema_version", int, equals=SCHEMA_VERSION)
        classes = _classes(mfile, meta)
        costs = {b: check_number(mfile, f"costs.{b}", v, 0.0, above=True)
                 for b, v in expect_field(mfile, meta, "costs", dict).items()}  # fmt: skip
        training = _training(mfile, meta)
        arrays = SavedArrays.read(afile)
        n = len(classes)
        contexts = tuple(_load_context(mfile, afile, c, arrays, n) for c in expect_field(mfile, meta, "contexts", list))
        codes = arrays.get("train_codes", 1, finite=True)
        if codes.size and (codes.min() < 0 or codes.max() >= n):
            raise DataFormatError(afile, "train_codes", f"class codes in [0, {n})")
        loglik = {b: arrays.get(f"oof/{b}", shape=(codes.shape[0], n)) for b in costs}
        return cls(
            str(expect_field(mfile, meta, "query", str)),
            expect_count(mfile, meta, "buckets"),
            classes,
            dict(expect_items(mfile, meta, "answers", dict, str)),
            expect_count(mfile, meta, "n_bins", MAX_BINS),
            contexts,
            costs,
            str(expect_field(mfile, meta, "cost_source", str)),
            loglik,
            codes.astype(np.int64),
            _fixed_order(mfile, meta, costs),
            training,
            _temperatures(mfile, meta, len(costs)),
            _behavior_temperatures(mfile, meta, costs),
            _features(mfile, meta),
        )


def _positive(value: Any) -> bool:
    number = finite_float(value)
    return number is not None and number > 0


def _classes(mfile: Path, meta: Mapping[str, Any]) -> tuple[str, ...]:
    """The query's answers: at least two distinct names."""
    classes = expect_items(mfile, meta, "classes", list, str)
    if len(classes) < 2 or len(set(classes)) != len(classes):
        raise DataFormatError(mfile, "classes", f"at least two distinct names, found {classes!r}")
    return tuple(classes)


def _fixed_order(mfile: Path, meta: Mapping[str, Any], costs: Mapping[str, float]) -> tuple[str, ...]:
    """The ``best-fixed`` order: every behaviour of ``costs`` once."""
    order = expect_items(mfile, meta, "fixed_order", list, str)
    if sorted(order) != sorted(costs):
        raise DataFormatError(mfile, "fixed_order", f"each of {sorted(costs)} once, found {order!r}")
    return tuple(order)


def _training(mfile: Path, meta: Mapping[str, Any]) -> dict[str, Any]:
    """What the model was trained on: each field that is used checked, a simulation within :data:`LIVE_LIMITS`."""
    training = dict(expect_field(mfile, meta, "training", dict))
    if "dataset" in training:
        expect_field(mfile, training, "dataset", str, where="training")
    if "trials" in training:
        expect_items(mfile, training, "trials", list, int, where="training")
    if training.get("generation") is not None:
        _check_generation(mfile, expect_field(mfile, training, "generation", dict, where="training"))
    return training


def _check_generation(mfile: Path, generation: Mapping[str, Any]) -> None:
    """A simulated training set's generation: its preset, seed and size, and overrides within :data:`LIVE_LIMITS`."""
    where = "training.generation"
    expect_field(mfile, generation, "preset", str, where=where)
    expect_count(mfile, generation, "seed", low=0, where=where)
    check_limit(mfile, f"{where}.n_objects", expect_field(mfile, generation, "n_objects", int, where=where),
                LIVE_LIMITS["n_objects"])  # fmt: skip
    if generation.get("config_overrides") is None:
        return
    overrides = expect_field(mfile, generation, "config_overrides", dict, where=where)
    for key, value in overrides.items():
        name = f"{where}.config_overrides.{key}"
        items = value if isinstance(value, list) else [value]
        if not all(v is None or isinstance(v, str | int | float) for v in items):
            raise DataFormatError(mfile, name, f"a number, string, boolean or null, or a list of them, found {value!r}")
        if key in LIVE_LIMITS:
            check_limit(mfile, name, value, LIVE_LIMITS[key])


def _behavior_temperatures(mfile: Path, meta: Mapping[str, Any], costs: Mapping[str, float]) -> dict[str, float]:
    """Each behaviour's saved temperature: none (a model saved before them), or one positive number each."""
    if "behavior_temperatures" not in meta:
        return {}
    values = expect_field(mfile, meta, "behavior_temperatures", dict)
    if values and (set(values) != set(costs) or not all(_positive(v) for v in values.values())):
        raise DataFormatError(mfile, "behavior_temperatures", f"a positive number for each of {sorted(costs)}")
    return {str(b): float(v) for b, v in values.items()}


def _temperatures(mfile: Path, meta: Mapping[str, Any], n_behaviors: int) -> tuple[float, ...]:
    """The saved calibration: none (a model saved before it), or one positive number per count of behaviours."""
    if "temperatures" not in meta:
        return ()
    values = expect_field(mfile, meta, "temperatures", list)
    if not all(_positive(v) for v in values) or len(values) not in (0, n_behaviors + 1):
        raise DataFormatError(mfile, "temperatures", f"an empty list or {n_behaviors + 1} positive numbers")
    return tuple(float(v) for v in values)


def _features(mfile: Path, meta: Mapping[str, Any]) -> str:
    """How the streams were featurised: ``"binned"`` in a model saved before MiniRocket, else the saved name."""
    if "features" not in meta:
        return "binned"
    value = expect_field(mfile, meta, "features", str)
    if value not in STREAM_FEATURES:
        raise DataFormatError(mfile, "features", f"one of {', '.join(STREAM_FEATURES)}, found {value!r}")
    return str(value)


def _load_featurizer(
    mfile: Path, afile: Path, meta: Mapping[str, Any], arrays: SavedArrays, context: tuple[str, str, float | None, int]
) -> MiniRocketFeaturizer | None:
    """A context's saved featurizer (none: a model saved without one), checked against its state and the context.

    Its metadata is the context entry's ``featurizer`` in ``model.json``, its arrays
    ``ctx/<b>/<m>/featurizer/<key>`` in ``arrays.npz``; a damaged one is a one-line error
    naming the file and the key.
    """
    b, m, rate, n_features = context
    if "featurizer" not in meta:
        return None
    where, prefix = f"contexts ({b}/{m}).featurizer", f"ctx/{b}/{m}/featurizer/"
    state = {k.removeprefix(prefix): a for k, a in arrays.arrays.items() if k.startswith(prefix)}
    try:
        featurizer = MiniRocketFeaturizer.from_state(meta["featurizer"], state)
    except DataFormatError as exc:  # name the file and key as saved: meta.K in model.json, arrays.K in arrays.npz
        part, _, key = (exc.where or "").partition(".")
        if part == "arrays":
            raise DataFormatError(afile, f"{prefix}{key}" if key else prefix.rstrip("/"), exc.expected) from None
        raise DataFormatError(mfile, f"{where}.{key}" if key else where, exc.expected) from None
    if featurizer.rate != rate:
        raise DataFormatError(mfile, f"{where}.rate", f"the context's rate ({rate}), found {featurizer.rate}")
    if featurizer.n_features_out_ != n_features:
        raise DataFormatError(
            mfile, f"{where}.n_features", f"the context's {n_features} features, found {featurizer.n_features_out_}"
        )
    return featurizer


def _check_folds(dataset: Dataset, labels: Mapping[str, str], query: str) -> None:
    """The folds inside the training data need two trials per object, or two objects per answer."""
    if query == "object":
        trials = {r.trial for r in dataset.records}
        if len(trials) < 2:
            raise SensorimotorError(
                f"query 'object': the folds inside the training data need at least two trials per object, and "
                f"{dataset.info.name!r} has {len(trials)}"
            )
        return
    answers = list(labels.values())
    fewest = min(set(answers), key=answers.count)
    if answers.count(fewest) < 2:
        raise SensorimotorError(
            f"query {query!r}: the folds inside the training data need at least two objects with each answer, and "
            f"{fewest!r} has {answers.count(fewest)}"
        )


def _load_context(mfile: Path, afile: Path, meta: Any, arrays: SavedArrays, n_classes: int) -> ContextModel:
    if not isinstance(meta, dict):
        raise DataFormatError(mfile, "contexts", "a list of objects")
    b = str(expect_field(mfile, meta, "behavior", str))
    m = str(expect_field(mfile, meta, "modality", str))
    rate, rel = meta.get("rate"), meta.get("reliability")
    key = f"ctx/{b}/{m}"
    mean = arrays.get(f"{key}/mean", 1, finite=True).astype(np.float64)
    d = mean.shape[0]
    scale = arrays.get(f"{key}/scale", shape=(d,), finite=True).astype(np.float64)
    if (scale <= 0).any():
        raise DataFormatError(afile, f"{key}/scale", "positive scales (a StandardScaler's)")
    coef = arrays.get(f"{key}/coef", 2, finite=True).astype(np.float64)
    intercept = arrays.get(f"{key}/intercept", shape=(coef.shape[0],), finite=True).astype(np.float64)
    columns = arrays.get(f"{key}/columns", 1).astype(np.int64)
    outputs = 1 if columns.shape[0] == 2 else columns.shape[0]
    if coef.shape != (outputs, d) or columns.min(initial=0) < 0 or columns.max(initial=0) >= n_classes:
        raise DataFormatError(afile, f"{key}/coef", f"shape ({outputs}, {d}) and class columns in [0, {n_classes})")
    C = meta.get("C")
    if C is not None and not _positive(C):
        raise DataFormatError(mfile, f"contexts ({b}/{m}): C", "null or a positive number")
    if rate is not None and not (_positive(rate) and rate <= MAX_RATE):
        expected = f"null or a number in (0, {MAX_RATE:g}] (Hz), found {rate!r}"
        raise DataFormatError(mfile, f"contexts ({b}/{m}): rate", expected)
    if rel is not None and not (isinstance(rel, int | float) and not isinstance(rel, bool) and 0 <= rel <= 1):
        raise DataFormatError(mfile, f"contexts ({b}/{m}): reliability", f"null or a number in [0, 1], found {rel!r}")
    rate = None if rate is None else float(rate)
    featurizer = _load_featurizer(mfile, afile, meta, arrays, (b, m, rate, d))
    return ContextModel(b, m, rate, float("nan") if rel is None else float(rel),
                        mean, scale, coef, intercept, columns, None if C is None else float(C), featurizer)  # fmt: skip


# -- closed loop with the simulated robot ----------------------------------------------------
def live_simulator(model: ActiveModel, scene: str, *, seed: int) -> Any:
    """The simulated robot of preset ``scene``, with the objects the model was trained on.

    The catalogue is the one of the simulation the model was trained on (its seed and size);
    ``seed`` seeds the live interactions. Refused when the model was not trained on data
    that preset simulated.
    """
    from sensorimotor.sim.generate import LiveSimulator

    generation = model.training.get("generation") or {}
    made_by = generation.get("preset")
    if made_by != scene:
        dataset = model.training.get("dataset")
        what = f"data simulated by preset {made_by!r}" if made_by else f"{dataset!r}, not simulated"
        raise SensorimotorError(
            f"--scene {scene}: the model was trained on {what}; explore needs a model trained on a dataset the "
            f"preset {scene!r} simulated (sensorimotor simulate {scene} --out DIR, then model fit-active --data DIR)"
        )
    return LiveSimulator(
        scene,
        seed=seed,
        catalogue_seed=int(generation["seed"]),
        n_objects=int(generation["n_objects"]),
        config_overrides=generation.get("config_overrides") or {},
    )


def first_unseen_trial(model: ActiveModel, seed: int) -> int:
    """The first trial whose live interactions the model never saw.

    With the training simulation's seed, the trials after the stored ones; with another
    seed every interaction is new, and trial 1 is.
    """
    generation = model.training.get("generation") or {}
    if int(generation.get("seed", seed)) != int(seed):
        return 1
    return max([0, *map(int, model.training.get("trials") or [])]) + 1


def explore_object(
    model: ActiveModel,
    perform: Any,
    *,
    policy: str,
    rule: StopRule | None,
    seed: int,
    on_step: Any = None,
) -> Exploration:
    """Run one policy live: ``perform(behaviour) -> {modality: samples}`` is called only when it asks.

    Parameters
    ----------
    model : ActiveModel
    perform : callable
        ``behaviour -> mapping of modality to ndarray of shape (n_samples, n_channels)``.
    policy : str
        One of :data:`~sensorimotor.tasks.active.POLICIES`.
    rule : StopRule or None
        None: every behaviour.
    seed : int
        Seeds the ``random`` order.
    on_step : callable, optional
        Called with each :class:`~sensorimotor.tasks.active.Step` as it is done.
    """
    models = model.behavior_models()
    choose = policy_chooser(policy, models, fixed_order=model.fixed_order, seed=seed)
    return explore(choose, lambda b: model.loglik(b, perform(b)), models, model.log_prior, rule, on_step=on_step,
                   temperatures=model.temperatures or None)  # fmt: skip


def session_log(
    model: ActiveModel, exploration: Exploration, *, header: Mapping[str, Any], truth: str | None
) -> list[dict[str, Any]]:
    """The session as JSON Lines records: a header, one record per step, the decision.

    Parameters
    ----------
    model : ActiveModel
    exploration : Exploration
    header : mapping
        What the session was (scene, object, trial, policy, stopping rule, seeds).
    truth : str or None
        The object's true answer, when known.
    """

    def belief(p: np.ndarray) -> dict[str, float]:
        return {c: float(v) for c, v in zip(model.classes, p, strict=True)}

    records: list[dict[str, Any]] = [{"record": "session", "query": model.query, **header, "truth": truth,
                                      "prior": belief(exploration.prior)}]  # fmt: skip
    for i, s in enumerate(exploration.steps, start=1):
        top = int(np.argmax(s.posterior))
        records.append({"record": "step", "step": i, "behavior": s.behavior, "cost": s.cost, "spent": s.spent,
                        "expected_gain_per_cost": s.gain_per_cost, "posterior": belief(s.posterior),
                        "top": model.classes[top], "confidence": float(s.posterior[top])})  # fmt: skip
    answer = model.classes[exploration.answer]
    spent = exploration.steps[-1].spent if exploration.steps else 0.0
    records.append({"record": "decision", "answer": answer, "correct": None if truth is None else answer == truth,
                    "stopped": exploration.stopped, "behaviors": len(exploration.steps), "spent": spent})  # fmt: skip
    return records


def live_streams(sim: Any, obj: str, trial: int) -> Callable[[str], dict[str, np.ndarray]]:
    """``perform`` for :func:`explore_object`: the simulated robot performs a behaviour on ``obj`` as ``trial``.

    Parameters
    ----------
    sim : LiveSimulator
        The live robot (:func:`live_simulator`).
    obj : str
        One of its objects.
    trial : int
        The trial number each interaction is simulated as.

    Returns
    -------
    callable
        ``behaviour -> mapping of modality to ndarray of shape (n_samples, n_channels)``.
    """

    def perform(behavior: str) -> dict[str, np.ndarray]:
        return {m: np.asarray(sig.samples) for m, sig in sim.perform(obj, behavior, trial).signals.items()}

    return perform


def session_header(
    model: ActiveModel,
    *,
    model_dir: str,
    scene: str,
    obj: str,
    trial: int,
    seed: int,
    policy: str,
    rule: StopRule | None,
    budget: float,
) -> dict[str, Any]:
    """What a session was, for the first record of its log (:func:`session_log`'s ``header``).

    Parameters
    ----------
    model : ActiveModel
        The model explored with (its costs' unit: seconds where they are durations).
    model_dir : str
        Where it was loaded from.
    scene : str
        The simulation preset.
    obj : str
        The object explored.
    trial : int
        The trial performed.
    seed : int
        Seed of the live interactions and of the random policy.
    policy : str
        The policy's name.
    rule : StopRule or None
        The stopping rule; None: every behaviour.
    budget : float
        The budget as given, 0 for none (recorded as null).

    Returns
    -------
    dict
        JSON-ready fields: model, scene, object, trial, seed, policy, cost_unit, stop_rule.
    """
    stop_rule = None if rule is None else {
        "confidence": rule.confidence,
        "min_gain_per_cost": rule.min_gain_per_cost,
        "min_accuracy_gain": rule.min_accuracy_gain,
        "budget": budget if budget and math.isfinite(budget) else None,  # JSON has no Infinity
    }
    return {"model": model_dir, "scene": scene, "object": obj, "trial": trial, "seed": seed, "policy": policy,
            "cost_unit": cost_unit(model.cost_source), "stop_rule": stop_rule}  # fmt: skip


def session_stem(out: Path, obj: str, trial: int, policy: str) -> Path:
    """The log's and figure's path of one session in ``out``, without a suffix: ``OBJECT-trialT-POLICY``."""
    return out / f"{obj}-trial{trial}-{policy}"


def write_session_log(stem: Path, records: Sequence[Mapping[str, Any]]) -> Path:
    """Write a session's records (:func:`session_log`) as JSON Lines, atomically, to ``stem`` ``.jsonl``.

    Parameters
    ----------
    stem : Path
        The session's path without a suffix (:func:`session_stem`).
    records : sequence of mapping
        The records, one a line.

    Returns
    -------
    Path
        The file written.
    """
    from sensorimotor.data.store import atomic_write_bytes

    path = stem.with_name(stem.name + ".jsonl")  # not with_suffix: an object may be named cup.01
    atomic_write_bytes(path, "".join(json.dumps(r) + "\n" for r in records).encode())
    return path


def is_session_log(path: Path) -> bool:
    """Whether ``path`` is a session log that ``explore`` wrote (its first record is the session's)."""
    try:
        with path.open("rb") as fh:
            first = json.loads(fh.readline(1 << 20))
    except (OSError, ValueError, RecursionError):
        return False
    return isinstance(first, dict) and first.get("record") == "session"
