"""``koonce``: detecting a fit in peg-in-hole insertion from joint torque correlations.

Koonce, Dutell, Farrington, Sukhoy, Griffith & Stoytchev, "Learning to Solve Insertion Tasks
Using Exploratory Behaviors"; methods.md section 5. Each trial's 7 joint torques are cut
into 10 s segments overlapping by 50 %, labelled fit (the segment starts after the block
entered its hole) or no fit (it ends before, or the block never entered); a segment that
contains the entry is left out by default (``label_rule``). Each segment becomes its 7 x 7
Pearson correlation matrix; the Frobenius distances between all matrices are embedded by
Isomap in 1..10 dimensions:

* Fig. 7: residual variance ``1 - r^2`` between the geodesic and the embedding's distances
  (``residual_variance``);
* Fig. 6: the 3-D embedding coloured by label, and how well the labels separate in it
  (``embedding_separation``: silhouette, centroid distance, nearest-neighbour purity).

Past the paper:

* a fit detector with trial-held-out CV (whole trials per fold, stratified so fits spread
  over the folds) on the 21 correlations or on an Isomap embedding fitted on the training
  folds only (``detector``; headline ``detector_auc``, ``detector_accuracy``), per block
  shape (``detector_by_block``);
* unsupervised clustering of the segments scored against the labels (``clustering``);
* a streaming detector: trained per fold on the training trials' segments, it slides a
  window (``stream_windows``, step ``stream_hop``) along each held-out trial and raises an
  alarm after ``stream_consecutive`` scores above a threshold; delay from the true entry to
  the first alarm after it and false alarms per minute of non-fit exploration
  (``streaming``; headline ``streaming_delay_s``, ``false_alarms_per_min``);
* a new shape: trained on two block shapes, tested on the third (``held_out_shape_auc``);
* today's peers (``peers``, off by default): MiniRocket with a ridge classifier and a small
  1-D CNN on each segment's raw torques resampled to ``peer_length`` samples, on the same
  folds and segments as the detectors (``peers``: the same records as ``detector``), with
  every detector's and peer's wall time (``detector_seconds``); both keys only with peers.

Units: ``embedding`` (distances, Isomap, clustering), one ``detector-<features>-<model>`` per
detector (``detector-raw-<peer>`` per peer), one ``streaming-w<window>`` per window and
``held-out-shape``; each computes the segments from the dataset (cheap) so units are
independent.
"""

from __future__ import annotations

import importlib.util
import itertools
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from sensorimotor.data.dataset import Dataset
from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.experiments.base import Experiment, Summary, Unit, UnitOutput, register
from sensorimotor.experiments.config import ExperimentConfig, option
from sensorimotor.experiments.metrics.common import ShapeCheck
from sensorimotor.experiments.metrics.koonce import (
    DetectorSeconds,
    KoonceMetrics,
    PairCounts,
    StreamingResultJSON,
    StreamTrace,
)
from sensorimotor.experiments.options import integer, names, number, number_list, one_of, text
from sensorimotor.experiments.requirements import Condition, ContextsHold, InteractionMetadata, Requirement
from sensorimotor.features.correlation import frobenius_distances
from sensorimotor.optional import missing_extra, require
from sensorimotor.seeding import derive_seed
from sensorimotor.tasks.fit_detection import (
    CLUSTERING_METHODS,
    DETECTOR_FEATURES,
    DETECTOR_MODELS,
    FIT,
    LABEL_RULES,
    PEER_MODELS,
    RAW_FEATURES,
    RAW_LENGTH,
    DetectorResult,
    StreamingResult,
    build_segments,
    cluster_segments,
    cross_validate_detector,
    evaluate_streaming,
    held_out_shape,
    isomap_embedding,
    load_trials,
    residual_variance,
    trial_fold_indices,
)

#: The paper's numbers: 2020 segments from 180 trials; Fig. 7 shows residual variance
#: falling with dimension (too high in 2-D, useful in 3-D); no value is given in the text.
PAPER_SEGMENTS = 2020
PAPER_TRIALS = 180


def _fold_seed(config: KoonceConfig) -> int:
    # Every detector and the streaming evaluation share the folds: derived from the run's seed only.
    return derive_seed(config.seed, "koonce/folds")


@dataclass(frozen=True)
class KoonceConfig(ExperimentConfig):
    """Options of :class:`KoonceExperiment`."""

    # The context: the exploration's joint torques.
    behavior: str = option("explore", "behaviour of the exploration", text())
    modality: str = option("torque", "modality of the joint torques", text())
    segment_length: float = option(10.0, "segment length (s)", number(0, closed="neither"))
    overlap: float = option(0.5, "overlap of consecutive segments (fraction)", number(0, 1, closed="left"))
    label_rule: str = option(
        "exclude", 'a segment containing the entry: "exclude" (left out) or "majority"', one_of(LABEL_RULES)
    )
    n_neighbors: int = option(10, "neighbours of the Isomap graph (the paper gives none)", integer(1))
    max_dimension: int = option(10, "largest Isomap dimension (Fig. 7: 10)", integer(1))
    detector_models: list[str] = option(
        list(DETECTOR_MODELS), "fit detector models", names(DETECTOR_MODELS, empty=False), quick=["logistic"]
    )
    detector_features: list[str] = option(
        list(DETECTOR_FEATURES), "fit detector features", names(DETECTOR_FEATURES, empty=False)
    )
    headline_model: str = option("logistic", "model of the headline detector", one_of(DETECTOR_MODELS))
    headline_features: str = option("correlation", "features of the headline detector", one_of(DETECTOR_FEATURES))
    isomap_dimensions: int = option(3, "dimensions of the detectors' Isomap features", integer(1))
    n_folds: int = option(5, "trial-held-out folds", integer(2), quick=3)
    clustering: list[str] = option(
        list(CLUSTERING_METHODS), "unsupervised clustering methods (2 clusters)", names(CLUSTERING_METHODS)
    )
    stream_windows: list[float] = option(
        [10.0, 5.0],
        "streaming: window lengths (s; the first is the headline)",
        number_list(0, closed="neither", empty=False),
        quick=[10.0],
    )
    stream_hop: float = option(0.5, "streaming: step between windows (s)", number(0, closed="neither"), quick=1.0)
    stream_thresholds: list[float] = option(
        [0.2, 0.3, 0.5, 0.7, 0.8, 0.9, 0.95],
        "streaming: alarm thresholds of the detector's score",
        number_list(0, 1, empty=False),
        quick=[0.5],
    )
    stream_threshold: float = option(0.5, "streaming: the headline threshold (one of stream_thresholds)", number(0, 1))
    stream_consecutive: int = option(
        3, "streaming: scores above the threshold in a row that raise the alarm", integer(1)
    )
    stream_model: str = option("logistic", "streaming: the detector's model", one_of(DETECTOR_MODELS))
    held_out_model: str = option(
        "logistic", "new shape: the model trained on two block shapes, tested on the third", one_of(DETECTOR_MODELS)
    )
    # Issue 19's peers: what a researcher would try today, on the same folds (off: nothing changes).
    peers: list[str] = option(
        [], "peers on each segment's raw torques, the detectors' folds: minirocket, cnn1d (torch)", names(PEER_MODELS)
    )
    peer_length: int = option(RAW_LENGTH, "peers: samples each segment is resampled to (bin means)", integer(2))
    minirocket_kernels: int = option(10_000, "peers: MiniRocket's kernels (features; 84 per dilation)", integer(84))
    cnn_epochs: int = option(60, "peers: training epochs of the 1-D CNN", integer(1))


@register
class KoonceExperiment(Experiment[KoonceConfig, KoonceMetrics]):
    """Torque correlations, Isomap, fit detection (static, streaming, new shape); see the module docstring."""

    name = "koonce"
    summary = (
        "fit detection in insertion: 10 s torque correlation matrices, Isomap (Figs 6-7), trial-held-out fit "
        "detector, clustering, streaming detector, held-out block shape"
    )
    paper = (
        "Koonce, Dutell, Farrington, Sukhoy, Griffith, Stoytchev, Learning to Solve Insertion Tasks Using "
        "Exploratory Behaviors"
    )

    def requirements(self) -> tuple[Requirement, ...]:
        return (
            ContextsHold(
                lambda ds, c: [(c.behavior, c.modality)],
                holding="streams",
                fix="--set behavior=B --set modality=M, the exploration's joint torques",
            ),
            Condition("rate", "a sample rate of the torque modality", self._rate_problem),
            InteractionMetadata(
                "entry_time",
                lambda ds, c: [r for r in ds.records if r.behavior == c.behavior],
                because="koonce needs trials that record when the block entered its hole (seconds, null when it "
                "never did), as the shape-sorter preset does (sensorimotor simulate shape-sorter)",
            ),
            Condition("entries", "at least n_folds trials with an entry", self._entries_problem),
            Condition(
                "held-out shape",
                "for every block shape, trials with an entry on the other shapes (the held-out shape detector)",
                self._shapes_problem,
            ),
        )

    @staticmethod
    def _entry_times_missing(dataset: Dataset, config: KoonceConfig) -> bool:
        """Whether a trial has no entry time at all (InteractionMetadata says so; nothing else is counted)."""
        return any("entry_time" not in r.metadata for r in dataset.records if r.behavior == config.behavior)

    @staticmethod
    def _entries(dataset: Dataset, config: KoonceConfig) -> list[Any]:
        """The behaviour's records that have an entry time (not null)."""
        return [
            r for r in dataset.records if r.behavior == config.behavior and r.metadata.get("entry_time") is not None
        ]

    def _rate_problem(self, dataset: Dataset, config: KoonceConfig) -> str | None:
        spec = dataset.modality_specs.get(config.modality)
        if spec is None or not spec.has_stream or (spec.rate or 0) > 0:
            return None
        return f"modality {config.modality!r} has no sample rate: the segments are {config.segment_length:g} s long"

    def _entries_problem(self, dataset: Dataset, config: KoonceConfig) -> str | None:
        n_entries = len(self._entries(dataset, config))
        if self._entry_times_missing(dataset, config) or n_entries >= config.n_folds:
            return None
        if not any(r.behavior == config.behavior for r in dataset.records):
            return None  # ContextsHold says so
        return (
            f"{n_entries} trial(s) with an entry: n_folds={config.n_folds} needs at least that many "
            "(--set n_folds=N, at least 2)"
        )

    def _shapes_problem(self, dataset: Dataset, config: KoonceConfig) -> str | None:
        """Each block shape's detector trains on the other shapes' segments, fits among them."""

        def block(obj: str) -> str:
            return str(dataset.objects[obj].properties.get("block", dataset.objects[obj].category))

        if self._entry_times_missing(dataset, config):
            return None
        shapes = sorted({block(r.object) for r in dataset.records if r.behavior == config.behavior})
        entered = {block(r.object) for r in self._entries(dataset, config)}
        for b in shapes:
            if not entered - {b}:
                return (
                    f"block shape {b!r}: no other shape has a trial with an entry to train its held-out-shape "
                    f"detector on (shapes: {', '.join(shapes)}; the block is the object's 'block' property, else "
                    "its category)"
                )
        return None

    def check_config(self, dataset: Dataset, config: KoonceConfig) -> None:
        if config.headline_model not in config.detector_models:
            raise InvalidOptionError("headline_model", config.headline_model, config.detector_models)
        if config.headline_features not in config.detector_features:
            raise InvalidOptionError("headline_features", config.headline_features, config.detector_features)
        # A peer's package is checked before any work, not in the first fold.
        if "minirocket" in config.peers and importlib.util.find_spec("sktime") is None:
            raise missing_extra("peers")  # MiniRocket's transform is sktime's (models.timeseries)
        if "cnn1d" in config.peers:
            require("torch")
        if float(config.stream_threshold) not in [float(t) for t in config.stream_thresholds]:
            raise SensorimotorError(
                f"stream_threshold={config.stream_threshold} must be one of stream_thresholds "
                f"{config.stream_thresholds}"
            )

    def units(self, dataset: Dataset, config: KoonceConfig) -> list[Unit]:
        out = [Unit("embedding")]
        for f in config.detector_features:
            for m in config.detector_models:
                out.append(Unit(f"detector-{f}-{m}", {"features": f, "model": m}))
        for p in config.peers:
            out.append(Unit(f"detector-{RAW_FEATURES}-{p}", {"features": RAW_FEATURES, "model": p}))
        for w in config.stream_windows:
            out.append(Unit(f"streaming-w{float(w):g}", {"window": float(w)}))
        out.append(Unit("held-out-shape"))
        return out

    # -- one unit ---------------------------------------------------------------------------
    def _trials(self, dataset: Dataset, config: KoonceConfig) -> list[Any]:
        return load_trials(dataset, behavior=config.behavior, modality=config.modality)

    def _segments(
        self, trials: list[Any], config: KoonceConfig, length: float | None = None, *, raw: bool = False
    ) -> Any:
        return build_segments(
            trials,
            length=float(config.segment_length if length is None else length),
            overlap=float(config.overlap),
            rule=config.label_rule,
            raw_length=config.peer_length if raw else None,
        )

    def run_unit(
        self, dataset: Dataset, config: KoonceConfig, unit: Unit, seed: int, inputs: Mapping[str, UnitOutput]
    ) -> UnitOutput:
        t0 = time.perf_counter()
        trials = self._trials(dataset, config)
        if unit.key == "embedding":
            out = self._embedding_unit(trials, config, seed)
        elif unit.key.startswith("detector-"):
            out = self._detector_unit(trials, config, str(unit.params["features"]), str(unit.params["model"]))
        elif unit.key.startswith("streaming-"):
            out = self._streaming_unit(trials, config, float(unit.params["window"]))
        elif unit.key == "held-out-shape":
            segs = self._segments(trials, config)
            out = UnitOutput(values={"result": held_out_shape(segs, model=config.held_out_model, seed=seed)})
        else:
            raise SensorimotorError(f"unknown unit {unit.key!r}")
        return UnitOutput(values={**out.values, "seconds": time.perf_counter() - t0}, arrays=out.arrays)

    def _detector_unit(self, trials: list[Any], config: KoonceConfig, features: str, model: str) -> UnitOutput:
        """One detector's trial-held-out CV; ``cv_seconds`` times the folds alone (fits and scores)."""
        segs = self._segments(trials, config, raw=features == RAW_FEATURES)
        t0 = time.perf_counter()
        result, scores = cross_validate_detector(
            segs,
            model=model,
            features=features,
            n_folds=config.n_folds,
            seed=_fold_seed(config),
            n_components=config.isomap_dimensions,
            n_neighbors=config.n_neighbors,
            peer_options={"num_kernels": config.minirocket_kernels, "epochs": config.cnn_epochs},
        )
        cv_seconds = time.perf_counter() - t0
        return UnitOutput(values={"result": result.to_json(), "cv_seconds": cv_seconds}, arrays={"scores": scores})

    def _embedding_unit(self, trials: list[Any], config: KoonceConfig, seed: int) -> UnitOutput:
        segs = self._segments(trials, config)
        D = frobenius_distances(segs.matrices)
        dmax = config.max_dimension
        emb, geo = isomap_embedding(D, n_components=dmax, n_neighbors=config.n_neighbors)
        rv = residual_variance(geo, emb, range(1, dmax + 1))
        clusters = [cluster_segments(segs, method=m, seed=seed, distances=D, embedding=emb) for m in config.clustering]
        return UnitOutput(
            values={
                "residual_variance": {str(k): v for k, v in rv.items()},
                "separation": _separation(emb[:, :3], segs.labels, segs.trial),
                "mean_abs_correlation": {
                    name: float(np.mean(np.abs(segs.features[mask]))) if np.any(mask) else math.nan
                    for name, mask in (("fit", segs.labels == FIT), ("no_fit", segs.labels != FIT))
                },
                "clustering": clusters,
                "n_mixed": segs.n_mixed,
            },
            arrays={
                "embedding": emb[:, :3],
                "labels": segs.labels,
                "trial": segs.trial,
                "starts": segs.starts,
                "mean_matrix_fit": segs.matrices[segs.labels == FIT].mean(axis=0)
                if np.any(segs.labels == FIT)
                else np.full(segs.matrices.shape[1:], np.nan),
                "mean_matrix_no_fit": segs.matrices[segs.labels != FIT].mean(axis=0),
            },
        )

    def _streaming_unit(self, trials: list[Any], config: KoonceConfig, window: float) -> UnitOutput:
        folds = trial_fold_indices(trials, config.n_folds, seed=_fold_seed(config))
        every = np.arange(len(trials))
        thresholds = [float(t) for t in config.stream_thresholds]
        results, traces = evaluate_streaming(
            trials,
            [np.setdiff1d(every, f) for f in folds],
            folds,
            model=config.stream_model,
            window=window,
            hop=float(config.stream_hop),
            overlap=float(config.overlap),
            rule=config.label_rule,
            thresholds=thresholds,
            consecutive=config.stream_consecutive,
            seed=_fold_seed(config),
        )
        lengths = np.array([len(t) for t in traces["times"]], dtype=np.int64)
        flat_t: np.ndarray | list[float] = (
            np.concatenate([np.asarray(t, dtype=np.float64) for t in traces["times"]]) if len(lengths) else []
        )
        flat_s: np.ndarray | list[float] = (
            np.concatenate([np.asarray(s, dtype=np.float64) for s in traces["scores"]]) if len(lengths) else []
        )
        return UnitOutput(
            values={
                "results": [r.to_json() for r in results],
                "trials": list(traces["trial"]),
                "entry_times": list(traces["entry_time"]),
            },
            arrays={"lengths": lengths, "times": np.asarray(flat_t), "scores": np.asarray(flat_s)},
        )

    # -- summary -------------------------------------------------------------------------------
    def summarize(
        self, dataset: Dataset, config: KoonceConfig, outputs: Mapping[str, UnitOutput]
    ) -> Summary[KoonceMetrics]:
        trials = self._trials(dataset, config)
        segs = self._segments(trials, config)
        emb_out = outputs["embedding"]
        rv = {int(k): float(v) for k, v in emb_out.values["residual_variance"].items()}

        detectors = {}
        for f in config.detector_features:
            for m in config.detector_models:
                detectors[f"{f}/{m}"] = DetectorResult.from_json(outputs[f"detector-{f}-{m}"].values["result"])
        head_key = f"{config.headline_features}/{config.headline_model}"
        head = detectors[head_key]

        streaming: dict[str, list[StreamingResultJSON]] = {}
        head_stream: StreamingResult | None = None
        for i, w in enumerate(config.stream_windows):
            res = [StreamingResult.from_json(r) for r in outputs[f"streaming-w{float(w):g}"].values["results"]]
            streaming[f"{float(w):g}"] = [r.to_json() for r in res]
            if i == 0:
                head_stream = next(r for r in res if math.isclose(r.threshold, float(config.stream_threshold)))
        assert head_stream is not None

        held = outputs["held-out-shape"].values["result"]
        by_pair: dict[str, PairCounts] = {}
        for t in trials:
            d = by_pair.setdefault(t.object, {"block": t.block, "hole": t.hole, "trials": 0, "entries": 0})
            d["trials"] += 1
            d["entries"] += int(t.entry_time is not None)
        entry_times = [t.entry_time for t in trials if t.entry_time is not None]
        mismatched_entries = sum(d["entries"] for d in by_pair.values() if d["block"] != d["hole"])

        first = f"{float(config.stream_windows[0]):g}"
        metrics: KoonceMetrics = {
            "n_trials": len(trials),
            "n_trials_with_entry": len(entry_times),
            "entries_by_pair": by_pair,
            "mismatched_entries": int(mismatched_entries),
            "entry_time_s": {
                "median": float(np.median(entry_times)) if entry_times else math.nan,
                "min": float(np.min(entry_times)) if entry_times else math.nan,
                "max": float(np.max(entry_times)) if entry_times else math.nan,
            },
            "trial_seconds": {
                "mean": float(np.mean([t.duration for t in trials])),
                "total": float(np.sum([t.duration for t in trials])),
            },
            "n_segments": len(segs),
            "n_fit": int((segs.labels == FIT).sum()),
            "n_no_fit": int((segs.labels != FIT).sum()),
            "n_mixed_dropped": int(segs.n_mixed),
            "residual_variance": {str(k): v for k, v in sorted(rv.items())},
            "embedding_separation": emb_out.values["separation"],
            "mean_correlation": emb_out.values["mean_abs_correlation"],
            "mean_matrices": {
                "fit": np.round(emb_out.arrays["mean_matrix_fit"], 6).tolist(),
                "no_fit": np.round(emb_out.arrays["mean_matrix_no_fit"], 6).tolist(),
            },
            "detector": {k: r.to_json() for k, r in detectors.items()},
            "detector_headline": head_key,
            "detector_auc": head.auc,
            "detector_accuracy": head.accuracy,
            "detector_balanced_accuracy": head.balanced_accuracy,
            "detector_by_block": head.by_block,
            "clustering": emb_out.values["clustering"],
            "streaming": streaming,
            "streaming_delay_s": head_stream.median_delay,
            "streaming_detection_rate": head_stream.detection_rate,
            "false_alarms_per_min": head_stream.false_alarms_per_min,
            "held_out_shape": held,
            "held_out_shape_auc": {b: float(v["auc"]) for b, v in held.items()},
            "unit_seconds": {k: float(o.values["seconds"]) for k, o in outputs.items()},
            "shape_checks": [],
            "stream_traces": _example_traces(outputs[f"streaming-w{first}"], n=4),
        }
        if config.peers:
            # Only with peers: a run without them keeps exactly the metrics (and keys) it had.
            metrics["detector_seconds"] = _detector_seconds(config, outputs)
            metrics["peers"] = {
                f"{RAW_FEATURES}/{p}": DetectorResult.from_json(
                    outputs[f"detector-{RAW_FEATURES}-{p}"].values["result"]
                ).to_json()
                for p in config.peers
            }
        metrics["shape_checks"] = _shape_checks(metrics)

        emb = emb_out.arrays["embedding"]
        head_scores = outputs[f"detector-{config.headline_features}-{config.headline_model}"].arrays["scores"]
        predictions = {
            "trial": segs.trial_ids.astype(object),
            "block": segs.blocks.astype(object),
            "hole": segs.holes.astype(object),
            "start": segs.starts,
            "label": segs.labels,
            "x": emb[:, 0],
            "y": emb[:, 1] if emb.shape[1] > 1 else np.zeros(len(segs)),
            "z": emb[:, 2] if emb.shape[1] > 2 else np.zeros(len(segs)),
            "score": head_scores,
        }
        return Summary(metrics=metrics, predictions=predictions)

    def reference(self, config: KoonceConfig) -> dict[str, Any]:
        return {
            "source": (
                "Koonce et al., Barrett WAM, 3 blocks x 3 holes x 20 trials, 10 s segments with 50% overlap; "
                "the paper gives figures, not values"
            ),
            "n_trials": PAPER_TRIALS,
            "n_segments": PAPER_SEGMENTS,
            "residual_variance": "falls with dimension; the 2-D embedding's too high to be useful (Fig. 7)",
            "embedding": "fit segments clearly separated from the mass of no-fit segments in 3-D (Fig. 6)",
            "detector": "none (the paper stops at the embedding; a detector, clustering and real-time detection "
            "are its future work)",
        }

    def deviations(self, config: KoonceConfig) -> list[str]:
        out = [
            "Simulated data (the shape-sorter preset): a 7-DOF torque-controlled arm in MuJoCo holding the block "
            "rigidly, not a Barrett WAM with a BarrettHand; the entry time is the simulation's geometric fact "
            "(block bottom below the plate's top inside the hole), not an experimenter's key press.",
            "Segments containing the entry are "
            + ("left out" if config.label_rule == "exclude" else "labelled by their larger part")
            + " (the paper labels every segment by the experimenter's log and does not say how).",
            f"Isomap with {config.n_neighbors} neighbours (the paper gives none); residual variance from the full "
            "geodesic and embedding distance matrices.",
            f"Detectors ({', '.join(config.detector_models)}; on the 21 correlations or a "
            f"{config.isomap_dimensions}-D Isomap fitted on the training folds only), clustering, the streaming "
            "detector and the held-out shape are additions: the paper has none of them.",
            f"Trial-held-out CV: {config.n_folds} folds of whole trials (stratified by fit), the same folds for "
            "every detector and the streaming evaluation.",
        ]
        if config.peers:
            out.append(
                f"Peers ({', '.join(config.peers)}) are additions from issue 19, not the paper's: each segment's raw "
                f"torques resampled to {config.peer_length} samples (bin means), on the detectors' folds; MiniRocket "
                f"with {config.minirocket_kernels} kernels, the 1-D CNN trained for {config.cnn_epochs} epochs on CPU."
            )
        return out


def _detector_seconds(config: KoonceConfig, outputs: Mapping[str, UnitOutput]) -> dict[str, DetectorSeconds]:
    """Every detector's and peer's wall time: ``cv_seconds`` (the folds' fits and scores) and ``unit_seconds``.

    ``unit_seconds`` adds loading the trials and cutting the segments (with their correlation
    matrices, and the peers' resampled torques). A unit checkpointed before ``cv_seconds``
    was recorded gives NaN there.
    """
    keys = [(f, m) for f in config.detector_features for m in config.detector_models]
    keys += [(RAW_FEATURES, p) for p in config.peers]
    out: dict[str, DetectorSeconds] = {}
    for f, m in keys:
        values = outputs[f"detector-{f}-{m}"].values
        out[f"{f}/{m}"] = {
            "cv_seconds": float(values.get("cv_seconds", math.nan)),
            "unit_seconds": float(values["seconds"]),
        }
    return out


def _separation(
    emb: np.ndarray, labels: np.ndarray, trial: np.ndarray, k: int = 10
) -> dict[str, float | list[float]]:
    """How far apart fits and no-fits lie in the 3-D embedding (descriptive: the embedding saw every segment).

    ``silhouette`` of the two labels; ``centroid_distance``: distance between the classes'
    centroids over the no-fit segments' RMS distance to their centroid; ``fit_knn_purity``:
    mean share of fits among each fit segment's ``k`` nearest segments of other trials (chance:
    the share of fits); ``axis_auc``: ROC AUC of each coordinate alone (0.5: no separation,
    either direction counts).
    """
    from sklearn.metrics import roc_auc_score, silhouette_score

    y = np.asarray(labels)
    if len(np.unique(y)) < 2:
        return {
            "silhouette": math.nan,
            "centroid_distance": math.nan,
            "fit_knn_purity": math.nan,
            "fit_share": 0.0,
            "axis_auc": [],
        }
    mu_f, mu_n = emb[y == FIT].mean(0), emb[y != FIT].mean(0)
    spread = math.sqrt(float(((emb[y != FIT] - mu_n) ** 2).sum(1).mean()))
    d = np.sqrt(((emb[:, None, :] - emb[None, :, :]) ** 2).sum(-1))
    d[trial[:, None] == trial[None, :]] = np.inf
    fits = np.flatnonzero(y == FIT)
    nn = np.argsort(d[fits], axis=1)[:, :k]
    return {
        "silhouette": float(silhouette_score(emb, y)),
        "centroid_distance": float(np.linalg.norm(mu_f - mu_n) / spread) if spread > 0 else math.nan,
        "fit_knn_purity": float(np.mean(y[nn] == FIT)),
        "fit_share": float(np.mean(y == FIT)),
        "axis_auc": [float(max(a, 1.0 - a)) for a in (roc_auc_score(y == FIT, emb[:, i]) for i in range(emb.shape[1]))],
    }


def _example_traces(out: UnitOutput, n: int) -> list[StreamTrace]:
    """A few streamed trials with an entry (the first ``n`` in trial order), for the report's figure."""
    lengths = out.arrays["lengths"]
    ends = np.cumsum(lengths)
    starts = ends - lengths
    picked: list[StreamTrace] = []
    for i, (tid, entry) in enumerate(zip(out.values["trials"], out.values["entry_times"], strict=True)):
        if entry is None and len([p for p in picked if p["entry_time"] is None]) >= 1:
            continue
        if entry is not None and len([p for p in picked if p["entry_time"] is not None]) >= n - 1:
            continue
        picked.append(
            {
                "trial": tid,
                "entry_time": entry,
                "times": out.arrays["times"][starts[i] : ends[i]].tolist(),
                "scores": out.arrays["scores"][starts[i] : ends[i]].tolist(),
            }
        )
        if len(picked) >= n:
            break
    return picked


def _shape_checks(m: KoonceMetrics) -> list[ShapeCheck]:
    """The paper's qualitative findings next to ours."""
    dims = sorted(m["residual_variance"], key=int)
    rv = [m["residual_variance"][k] for k in dims]
    falling = all(b <= a + 1e-9 for a, b in itertools.pairwise(rv))
    sep = m["embedding_separation"]
    out: list[ShapeCheck] = [
        {
            "fact": "residual variance falls with the embedding's dimension (Fig. 7)",
            "paper": "falls; 2-D too high, 3-D useful",
            "ours": ", ".join(f"{k}: {m['residual_variance'][k]:.3f}" for k in dims[:4]) + " ...",
            "holds": falling,
        },
        {
            "fact": "fit segments lie apart from the no-fit mass in the 3-D embedding (Fig. 6); holds: fits' nearest "
            "neighbours (other trials) are mostly fits",
            "paper": "clearly separated",
            "ours": f"silhouette {sep['silhouette']:.2f}, centroid distance {sep['centroid_distance']:.2f} x spread, "
            f"fit k-NN purity {sep['fit_knn_purity']:.2f} (fit share {sep['fit_share']:.2f})",
            "holds": bool(sep["fit_knn_purity"] > 0.5),
        },
        {
            "fact": "torques in fit segments are more correlated (Figs. 4-5)",
            "paper": "more correlated",
            "ours": f"mean |r| fit {m['mean_correlation']['fit']:.3f}, no fit {m['mean_correlation']['no_fit']:.3f}",
            "holds": bool(m["mean_correlation"]["fit"] > m["mean_correlation"]["no_fit"]),
        },
        {
            "fact": "mismatched blocks never fit",
            "paper": "each block fits only one hole",
            "ours": f"{m['mismatched_entries']} entries in mismatched pairs",
            "holds": m["mismatched_entries"] == 0,
        },
    ]
    return out


__all__ = ["KoonceExperiment"]
