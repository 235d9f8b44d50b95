"""A trained interactive recogniser: feed it interactions as the robot performs them.

:class:`InteractiveRecognizer` holds, per modality, a SOM and, per (behaviour, modality)
context, the training token sequences, their objects and the context's reliability
weight; per behaviour it also keeps the out-of-fold contributions of its training
interactions, which is what the choice of the next behaviour is based on
(:mod:`sensorimotor.tasks.behavior_choice`). A session accumulates the weighted neighbour shares of
every interaction seen so far.

A model is saved as a directory with ``model.json`` (everything that is not an array)
and ``arrays.npz`` (arrays only, read with ``allow_pickle=False``); loading checks both
against the schema and names the key that does not match, with the stream preprocessing it
asks for within :data:`OPTION_LIMITS`.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from sensorimotor.align import alignment_distances, default_gap
from sensorimotor.data.dataset import Dataset
from sensorimotor.errors import DataFormatError, InvalidOptionError, SensorimotorError, check_positive_integer
from sensorimotor.features.som import SOMQuantizer
from sensorimotor.models.alignment_knn import nearest_codes, neighbour_shares, vote
from sensorimotor.models.classifiers import AUTO, FALLBACK_PARAMS, SELECTION_GRIDS
from sensorimotor.models.saved import (
    MAX_RATE,
    SavedArrays,
    check_limit,
    check_number,
    expect_count,
    expect_field,
    expect_items,
    read_model_json,
    write_model_dir,
)
from sensorimotor.seeding import derive_seed
from sensorimotor.tasks.behavior_choice import choose_next, normalise
from sensorimotor.tasks.sequence_knn import SequenceOptions, modality_vectors, stream_vectors, tokenize

MODEL_KIND = "sensorimotor.interactive-recognizer"
SCHEMA_VERSION = 1
#: Most neighbours a saved model's k-NN may ask for: each live query holds k codes per row.
MAX_NEIGHBOURS = 100_000
#: What a saved model's stream preprocessing (the fields of
#: :class:`~sensorimotor.tasks.sequence_knn.SequenceOptions`) may ask of every live interaction:
#: ``(lowest, highest, why)``; integer bounds want an integer. The bounds are about ten times
#: the paper's settings, so a damaged or hostile model is refused in one line when it is loaded
#: instead of filtering for hours or asking for gigabytes.
OPTION_LIMITS: MappingProxyType[str, tuple[float, float, str]] = MappingProxyType(
    {
        "spike_width": (0, 200, "samples of the spike filter's window, whose median costs width^2 a sample"),
        "spike_std": (0.0, 1000.0, "standard deviations from the window's median"),
        "smooth_width": (0, 100_000, "samples of the moving average"),
        "n_bins": (1, 4096, "frequency bins of a spectrogram column"),
        "window_s": (1e-4, 0.1, "seconds of a spectrogram frame: the frames hold window_s / hop_s copies of the sound"),
        "hop_s": (1e-3, 0.1, "seconds between two spectrogram frames"),
    }
)


class InteractiveRecognizer:
    """SOM tokens + alignment k-NN per context, fused online (see the module docstring).

    Build one with :meth:`fit` or :meth:`load`; start a :meth:`session` per test object.
    """

    def __init__(
        self,
        *,
        classes: np.ndarray,
        soms: Mapping[str, SOMQuantizer],
        rates: Mapping[str, float | None],
        contexts: Mapping[tuple[str, str], dict[str, Any]],
        oof: Mapping[str, tuple[np.ndarray, np.ndarray]],
        k: int,
        gap: Mapping[str, float],
        options: SequenceOptions,
    ) -> None:
        self.classes = np.asarray(classes, dtype=object)
        self.soms = dict(soms)
        self.rates = dict(rates)
        self.contexts = dict(contexts)
        self.oof = dict(oof)
        self.k = int(k)
        self.gap = dict(gap)
        self.options = options

    @property
    def behaviors(self) -> list[str]:
        return list(dict.fromkeys(b for b, _ in self.contexts))

    @property
    def modalities(self) -> list[str]:
        return list(self.soms)

    @classmethod
    def fit(
        cls,
        dataset: Dataset,
        *,
        behaviors: Sequence[str] | None = None,
        modalities: Sequence[str] | None = None,
        k: int | str = "auto",
        som_shape: tuple[int, int] = (6, 6),
        som_epochs: int = 5,
        options: SequenceOptions | None = None,
        seed: int = 0,
        precision: str = "auto",
    ) -> InteractiveRecognizer:
        """Train on every interaction of ``dataset`` (reliabilities by leave-one-trial-out).

        Parameters
        ----------
        dataset : Dataset
            Stream modalities of the behaviours to learn.
        behaviors, modalities : sequence of str, optional
            Subsets to use (default: all stream modalities and their behaviours).
        k : int or "auto"
            Neighbours of the k-NN; ``"auto"``: chosen per context by the leave-one-trial-out
            folds inside the training data that also give its reliability (the most accurate
            of :data:`~sensorimotor.models.classifiers.SELECTION_GRIDS` ``["knn"]``, ties to the
            smaller k); the model's ``k`` is then the fallback's.
        som_shape : (int, int)
            SOM grid.
        som_epochs : int
            SOM training cycles.
        options : SequenceOptions, optional
            Stream preprocessing (default: the paper's).
        seed : int
            Seed of the SOMs (one per modality, keyed by its name).
        precision : str
            Alignment kernel precision.
        """
        options = options or SequenceOptions()
        auto = k == AUTO
        k_fixed = int(FALLBACK_PARAMS["knn"]["k"]) if auto else k
        counts = {"k": k_fixed, "som_epochs": som_epochs, "som_rows": som_shape[0], "som_cols": som_shape[1]}
        _check_fit_options(dataset, behaviors, modalities, counts)
        mods = list(modalities or [m for m, s in dataset.modality_specs.items() if not s.has_features])
        behs = list(behaviors or dataset.behaviors)
        classes = np.array(sorted(dataset.object_names), dtype=object)
        n_classes = len(classes)
        soms: dict[str, SOMQuantizer] = {}
        gaps: dict[str, float] = {}
        contexts: dict[tuple[str, str], dict[str, Any]] = {}
        contrib: dict[str, dict[tuple[int, int], np.ndarray]] = {}
        for m in mods:
            by_b = modality_vectors(dataset, m, behs, options=options)
            if not by_b:
                continue
            som_seed = derive_seed(seed, "som", m)
            som = SOMQuantizer(n_rows=som_shape[0], n_cols=som_shape[1], n_epochs=som_epochs, random_state=som_seed)
            som.fit([v for _, vecs in by_b.values() for v in vecs])
            soms[m] = som
            costs = som.node_distances()
            gaps[m] = default_gap(costs)
            for b, ctx in tokenize(by_b, som, classes).items():
                D = alignment_distances(ctx.tokens, costs=costs, gap=gaps[m], precision=precision)
                trials = np.asarray(ctx.trials)
                grid = [int(v) for v in SELECTION_GRIDS["knn"]["k"]] if auto else [int(k_fixed)]
                nb_all = nearest_codes(D, ctx.codes, max(grid), mask=trials[:, None] != trials[None, :])
                valid = nb_all[:, 0] >= 0
                # A stable sort: the first k of the nearest max(k) are the k nearest.
                scored = [(_vote_accuracy(nb_all[:, :kk], ctx.codes, valid, n_classes), kk) for kk in grid]
                weight, k_ctx = max(scored, key=lambda s: (s[0], -s[1]))
                nb = nb_all[:, :k_ctx]
                shares = neighbour_shares(nb, n_classes)
                contexts[(b, m)] = {"tokens": ctx.tokens, "codes": ctx.codes, "weight": weight, "k": k_ctx}
                per_item = contrib.setdefault(b, {})
                for r in np.flatnonzero(valid):
                    key = (int(ctx.codes[r]), int(trials[r]))
                    per_item[key] = per_item.get(key, np.zeros(n_classes)) + weight * shares[r]
        if not contexts:
            raise SensorimotorError("no (behaviour, modality) context with streams to train on")
        oof = {}
        for b, per_item in contrib.items():
            keys = sorted(per_item)
            oof[b] = (np.stack([per_item[kk] for kk in keys]), np.array([kk[0] for kk in keys], dtype=np.int64))
        rates = {m: dataset.modality_specs[m].rate for m in soms}
        return cls(classes=classes, soms=soms, rates=rates, contexts=contexts, oof=oof, k=int(k_fixed), gap=gaps,
                   options=options)  # fmt: skip

    # -- online use ------------------------------------------------------------------------

    def contribution(self, behavior: str, streams: Mapping[str, np.ndarray]) -> np.ndarray:
        """Weighted neighbour shares of one interaction, summed over its modalities, shape (n_classes,)."""
        total = np.zeros(len(self.classes))
        used = 0
        for m, stream in streams.items():
            ctx = self.contexts.get((behavior, m))
            if ctx is None:
                continue
            vecs = stream_vectors(stream, rate=self.rates[m], options=self.options)
            tokens = np.asarray(self.soms[m].transform(vecs), dtype=np.int64)
            D = alignment_distances([tokens], ctx["tokens"], costs=self.soms[m].node_distances(), gap=self.gap[m])
            nb = nearest_codes(D, ctx["codes"], int(ctx.get("k", self.k)))
            total += ctx["weight"] * neighbour_shares(nb, len(self.classes))[0]
            used += 1
        if not used:
            known = sorted({f"{b}/{m}" for b, m in self.contexts})
            given = ", ".join(f"{behavior}/{m}" for m in streams) or "nothing"
            raise SensorimotorError(f"no trained context for {given}; the model knows {', '.join(known)}")
        return total

    def session(self) -> RecognitionSession:
        """A fresh online session (uniform posterior, nothing tried)."""
        return RecognitionSession(self)

    # -- persistence -----------------------------------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write ``model.json`` and ``arrays.npz`` into directory ``path`` (each atomically)."""
        out = Path(path)
        arrays: dict[str, np.ndarray] = {}
        meta_soms = {}
        for m, som in self.soms.items():
            arr, meta = som.to_arrays()
            for key, a in arr.items():
                arrays[f"som/{m}/{key}"] = a
            meta_soms[m] = meta
        ctx_meta = []
        for (b, m), ctx in self.contexts.items():
            lengths = np.array([t.shape[0] for t in ctx["tokens"]], dtype=np.int64)
            arrays[f"ctx/{b}/{m}/tokens"] = (
                np.concatenate(ctx["tokens"]).astype(np.int16) if lengths.sum() else np.zeros(0, np.int16)
            )
            arrays[f"ctx/{b}/{m}/lengths"] = lengths
            arrays[f"ctx/{b}/{m}/codes"] = np.asarray(ctx["codes"], dtype=np.int64)
            k = int(ctx.get("k", self.k))
            ctx_meta.append({"behavior": b, "modality": m, "weight": float(ctx["weight"]), "k": k})
        for b, (c, y) in self.oof.items():
            arrays[f"oof/{b}/contributions"] = c
            arrays[f"oof/{b}/codes"] = y
        meta = {
            "kind": MODEL_KIND,
            "schema_version": SCHEMA_VERSION,
            "classes": [str(c) for c in self.classes],
            "k": self.k,
            "modalities": {m: {"rate": self.rates[m], "gap": self.gap[m], "som": meta_soms[m]} for m in self.soms},
            "contexts": ctx_meta,
            "oof_behaviors": list(self.oof),
            "options": asdict(self.options),
        }
        return write_model_dir(out, meta, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> InteractiveRecognizer:
        """Read a model written by :meth:`save`; a file that does not match the schema is refused."""
        mfile, afile, meta = read_model_json(Path(path), "a saved interactive recogniser")
        expect_field(mfile, meta, "kind", str, equals=MODEL_KIND)
        expect_field(mfile, meta, "schema_version", int, equals=SCHEMA_VERSION)
        classes = expect_items(mfile, meta, "classes", list, str)
        if not classes or len(set(classes)) != len(classes):
            raise DataFormatError(mfile, "classes", f"distinct object names, found {classes!r}")
        k = expect_count(mfile, meta, "k", MAX_NEIGHBOURS)
        mods = expect_field(mfile, meta, "modalities", dict)
        ctx_meta = expect_field(mfile, meta, "contexts", list)
        oof_b = expect_items(mfile, meta, "oof_behaviors", list, str)
        options = _load_options(mfile, expect_field(mfile, meta, "options", dict))
        arrays = SavedArrays.read(afile)
        n_classes = len(classes)
        soms, rates, gaps = _load_soms(mfile, mods, arrays)
        contexts = _load_contexts(mfile, ctx_meta, arrays, soms, n_classes)
        oof = _load_oof(oof_b, arrays, n_classes)
        return cls(
            classes=np.array(classes, dtype=object),
            soms=soms,
            rates=rates,
            contexts=contexts,
            oof=oof,
            k=k,
            gap=gaps,
            options=options,
        )


def _load_options(mfile: Path, opts: dict[str, Any]) -> SequenceOptions:
    """The saved stream preprocessing: fields of :class:`SequenceOptions` (the missing ones its defaults), in range."""
    known = [f.name for f in fields(SequenceOptions)]
    unknown = sorted(set(opts) - set(known))
    if unknown:
        expected = f"the fields of SequenceOptions ({', '.join(known)})"
        raise DataFormatError(mfile, "options", f"{expected}, found {', '.join(unknown)}")
    for key, value in opts.items():
        check_limit(mfile, f"options.{key}", value, OPTION_LIMITS[key])
    return SequenceOptions(**opts)


def _load_soms(
    mfile: Path, mods: dict[str, Any], arrays: SavedArrays
) -> tuple[dict[str, SOMQuantizer], dict[str, Any], dict[str, float]]:
    """Each modality's SOM, sample rate and gap cost, from ``model.json["modalities"]`` and its arrays."""
    soms, rates, gaps = {}, {}, {}
    for m in mods:
        info = expect_field(mfile, mods, m, dict, where="modalities")
        som_meta = expect_field(mfile, info, "som", dict, where=f"modalities.{m}")
        som_keys = [key.split("/", 2)[2] for key in arrays.arrays if key.startswith(f"som/{m}/")]
        try:
            soms[m] = SOMQuantizer.from_arrays({key: arrays.arrays[f"som/{m}/{key}"] for key in som_keys}, som_meta)
        except (ValueError, KeyError, TypeError, OverflowError) as e:
            raise DataFormatError(arrays.file, f"som/{m}", f"a SOM matching model.json ({e})") from None
        rate = info.get("rate")  # None: a modality without a sampling rate
        if rate is not None:
            rate = check_number(mfile, f"modalities.{m}.rate", rate, 0.0, MAX_RATE, above=True)
        rates[m] = rate
        gaps[m] = check_number(mfile, f"modalities.{m}.gap", expect_field(mfile, info, "gap", float | int), 0.0)
    return soms, rates, gaps


def _load_contexts(
    mfile: Path,
    ctx_meta: list[Any],
    arrays: SavedArrays,
    soms: Mapping[str, SOMQuantizer],
    n_classes: int,
) -> dict[tuple[str, str], dict[str, Any]]:
    """Each context's training token sequences, object codes and weight, checked against its SOM and the classes."""
    afile = arrays.file
    contexts = {}
    for i, c in enumerate(ctx_meta):
        b = expect_field(mfile, c, "behavior", str, where=f"contexts[{i}]")
        m = expect_field(mfile, c, "modality", str, where=f"contexts[{i}]")
        if m not in soms:
            raise DataFormatError(mfile, f"contexts[{i}].modality", f"one of {sorted(soms)}, found {m!r}")
        flat = arrays.get(f"ctx/{b}/{m}/tokens", 1).astype(np.int64)
        lengths = arrays.get(f"ctx/{b}/{m}/lengths", 1)
        codes = arrays.get(f"ctx/{b}/{m}/codes", 1)
        n_nodes = soms[m].weights_.shape[0]
        if lengths.sum() != flat.shape[0] or codes.shape != lengths.shape:
            raise DataFormatError(afile, f"ctx/{b}/{m}", "tokens, lengths and codes of matching sizes")
        if flat.size and (flat.min() < 0 or flat.max() >= n_nodes):
            raise DataFormatError(afile, f"ctx/{b}/{m}/tokens", f"tokens in [0, {n_nodes})")
        if codes.size and (codes.min() < 0 or codes.max() >= n_classes):
            raise DataFormatError(afile, f"ctx/{b}/{m}/codes", f"object codes in [0, {n_classes})")
        tokens = np.split(flat, np.cumsum(lengths)[:-1]) if lengths.size else []
        k = c.get("k")  # a model saved before per-context k uses the model's
        if k is not None and (isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= MAX_NEIGHBOURS):
            expected = f"null or an integer in [1, {MAX_NEIGHBOURS}], found {k!r}"
            raise DataFormatError(mfile, f"contexts[{i}].k", expected)
        weight = check_number(mfile, f"contexts[{i}].weight", c.get("weight", 1.0), 0.0)
        contexts[(b, m)] = {"tokens": tokens, "codes": codes, "weight": weight}
        if k is not None:
            contexts[(b, m)]["k"] = k
    return contexts


def _vote_accuracy(neighbours: np.ndarray, codes: np.ndarray, valid: np.ndarray, n_classes: int) -> float:
    """Accuracy of the k-NN vote of ``neighbours`` over the rows that have one (1.0 when none has)."""
    if not valid.any():
        return 1.0
    predicted = vote(neighbours, n_classes)
    return float(np.mean(predicted[valid] == codes[valid]))


def _load_oof(oof_b: list[Any], arrays: SavedArrays, n_classes: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each behaviour's out-of-fold contributions (n, n_classes) and object codes (n,)."""
    oof = {}
    for b in oof_b:
        c = arrays.get(f"oof/{b}/contributions", 2)
        y = arrays.get(f"oof/{b}/codes", 1, finite=True)
        if c.shape[1] != n_classes or c.shape[0] != y.shape[0]:
            raise DataFormatError(arrays.file, f"oof/{b}", f"(n, {n_classes}) contributions and n codes")
        if y.size and (y.min() < 0 or y.max() >= n_classes):
            raise DataFormatError(arrays.file, f"oof/{b}/codes", f"object codes in [0, {n_classes})")
        oof[b] = (c, y.astype(np.int64))
    return oof


def _check_fit_options(
    dataset: Dataset, behaviors: Sequence[str] | None, modalities: Sequence[str] | None, counts: Mapping[str, Any]
) -> None:
    """Names that the dataset has, and counts >= 1, before any training."""
    streams = sorted(m for m, s in dataset.modality_specs.items() if not s.has_features)
    # A name that is not in the dataset would be silently ignored (behaviours) or a KeyError (modalities).
    choices = (("behaviors", behaviors, sorted(dataset.behaviors)), ("modalities", modalities, streams))
    for name, given, known in choices:
        for v in given or []:
            if v not in known:
                raise InvalidOptionError(name, v, known)
    for name, value in counts.items():
        check_positive_integer(name, value)


class RecognitionSession:
    """One test object: interactions in, posterior and next-behaviour advice out."""

    def __init__(self, model: InteractiveRecognizer) -> None:
        self.model = model
        self.score = np.zeros(len(model.classes))
        self.tried: list[str] = []

    @property
    def posterior(self) -> np.ndarray:
        """Normalised fused score over ``model.classes``, shape (n_classes,)."""
        return normalise(self.score)

    def top(self, n: int = 3) -> list[tuple[str, float]]:
        """The ``n`` most probable objects and their posterior."""
        p = self.posterior
        order = np.argsort(-p, kind="stable")[:n]
        return [(str(self.model.classes[i]), float(p[i])) for i in order]

    def observe(self, behavior: str, streams: Mapping[str, np.ndarray]) -> np.ndarray:
        """Add one interaction (its streams by modality); returns the new posterior."""
        self.score = self.score + self.model.contribution(behavior, streams)
        self.tried.append(behavior)
        return self.posterior

    def suggest(self) -> tuple[str, dict[str, float]]:
        """The untried behaviour with the lowest expected posterior entropy, and every candidate's."""
        left = {b: self.model.oof[b] for b in self.model.behaviors if b not in self.tried and b in self.model.oof}
        return choose_next(self.score, left)


@dataclass(frozen=True)
class RecognitionStep:
    """One behaviour that :func:`recognize_object` fed to the session, and the belief after it."""

    #: 1 for the first behaviour fed, 2 for the second, ...
    number: int
    #: The behaviour performed.
    behavior: str
    #: Why it was chosen: the expected posterior entropy of each untried behaviour the object has
    #: (the model's choice; in the model's order), or None where it came from the given order.
    expected: Mapping[str, float] | None
    #: The three most probable classes and their posterior after it, most probable first.
    top: tuple[tuple[str, float], ...]


def trial_interactions(dataset: Dataset, obj: str, trial: int) -> dict[str, str]:
    """The interactions of one object's trial: behaviour -> interaction id (empty when there are none).

    Parameters
    ----------
    dataset : Dataset
        Where to look.
    obj : str
        The object's name.
    trial : int
        The trial number.

    Returns
    -------
    dict of str to str
        One entry per behaviour the dataset has for that object and trial.
    """
    return {r.behavior: r.id for r in dataset.records if r.object == obj and r.trial == trial}


def recognize_object(
    model: InteractiveRecognizer,
    streams: Callable[[str], Mapping[str, np.ndarray]],
    available: Collection[str],
    *,
    order: Sequence[str] | None = None,
    on_step: Callable[[RecognitionStep], None] | None = None,
) -> RecognitionSession:
    """Recognise one object, one behaviour at a time, until no behaviour is left to try.

    With ``order`` None the model picks each next behaviour (the lowest expected posterior
    entropy, :meth:`RecognitionSession.suggest`; among the ``available`` ones when its pick is
    not); otherwise the behaviours of ``order`` are fed in that order, those the model or the
    object lacks skipped.

    Parameters
    ----------
    model : InteractiveRecognizer
        The trained recogniser.
    streams : callable
        ``behaviour -> mapping of modality to ndarray of shape (n_samples, n_channels)``: the
        object's interaction with that behaviour, called only once it is chosen.
    available : collection of str
        The behaviours the object has interactions of.
    order : sequence of str, optional
        A fixed order of behaviours; None: the model chooses.
    on_step : callable, optional
        Called with each :class:`RecognitionStep` as it is done.

    Returns
    -------
    RecognitionSession
        The session after the last behaviour (``tried`` empty when none could be fed).
    """
    session = model.session()
    step = 0
    while True:
        left = [b for b in model.behaviors if b not in session.tried and b in available]
        if not left:
            break
        expected: dict[str, float] | None
        if order is None:
            pick, candidates = session.suggest()
            if pick not in available:
                pick = min(left, key=lambda b: candidates.get(b, float("inf")))
            expected = {b: candidates[b] for b in left if b in candidates}
        else:
            todo = [b for b in order if b in left]
            if not todo:
                break
            pick, expected = todo[0], None
        session.observe(pick, streams(pick))
        step += 1
        if on_step is not None:
            on_step(RecognitionStep(step, pick, expected, tuple(session.top(3))))
    return session
