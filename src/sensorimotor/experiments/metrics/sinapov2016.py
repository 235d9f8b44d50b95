"""The metrics contract of ``sinapov2016`` (:class:`~sensorimotor.experiments.sinapov2016.Sinapov2016Experiment`).

Mappings are keyed by data: a concept (``"weight"``), a context (``"lift/torque"``), a
discovery method (``"structural"``), a classifier (``"tree"``) or a series length (``"4"``).
"""

from __future__ import annotations

from typing import TypedDict

from sensorimotor.experiments.metrics.common import ShapeCheck, SpreadJSON


class TreeContexts(TypedDict):
    """Which contexts the main method's decision trees of one concept split on (Table 1's runs)."""

    #: Share of the runs whose tree splits on the context at its root, most frequent first.
    root: dict[str, float]
    #: Share of the series decided at the root, over the runs whose tree has one (null: none has).
    root_decision_share: float
    #: The five contexts of largest mean importance over the runs (those above 0), largest first.
    importance: dict[str, float]


class SweepRow(TypedDict):
    """Fig. 5 at one threshold: the decision tree's accuracy over the sweep's runs."""

    factor: float
    #: In the data's unit.
    threshold: float
    #: How many positive series exist at this threshold (a count, held as a float).
    positive_series: float
    #: Empty (null mean) when no positive series exists.
    accuracy: SpreadJSON


class WithinOneByMode(TypedDict):
    """Insertion's share of tasks with |error| <= 1 by concept, the concept not given and given."""

    any: dict[str, float]
    given: dict[str, float]


class ClusterMeans(TypedDict):
    """A context's main-method order: each cluster's size and property means, in path order (Fig. 4)."""

    sizes: list[int]
    #: By concept, one mean per cluster (null: no object of the cluster has the property).
    means: dict[str, list[float]]


class ExampleOrder(TypedDict):
    """Fig. 4: the context whose main-method order best follows a concept, with its clusters."""

    context: str
    #: Spearman's rho of the order with the concept (signed).
    rho: float
    #: The objects of each cluster, in path order.
    clusters: list[list[str]]
    #: The concept's mean in each cluster.
    means: list[float]


class Sinapov2016Metrics(TypedDict):
    """What ``sinapov2016`` writes to ``results.json``."""

    n_objects: int
    #: The contexts as "behaviour/modality", in the order of the order units.
    contexts: list[str]
    concepts: list[str]
    #: Each concept's threshold, in its unit.
    thresholds: dict[str, float]
    units: dict[str, str]
    main_method: str
    #: How many positive series of series_length exist per concept (a count, held as a float).
    positive_series_available: dict[str, float]
    #: Whether every Table 1 run drew distinct series, per concept.
    series_distinct: dict[str, bool]
    #: Table 1 with the main method's orders: concept -> classifier -> mean accuracy over the runs.
    order_recognition: dict[str, dict[str, float]]
    order_recognition_std: dict[str, dict[str, float]]
    #: Method -> concept -> classifier -> accuracy over the runs.
    order_recognition_by_method: dict[str, dict[str, dict[str, SpreadJSON]]]
    tree_contexts: dict[str, TreeContexts]
    #: Fig. 5: per concept, one row per sweep factor.
    threshold_sweep: dict[str, list[SweepRow]]
    #: Fig. 6 with the main method's orders: per concept, tasks by |error| (0 .. series_length - 1).
    insertion_error_histogram: dict[str, list[int]]
    insertion_within_one: dict[str, float]
    insertion_error_histogram_given_concept: dict[str, list[int]]
    insertion_within_one_given_concept: dict[str, float]
    insertion_within_one_by_method: dict[str, WithinOneByMode]
    #: Concept -> series length ("3") -> the decision tree's accuracy, the distance per object pair.
    recognition_by_length: dict[str, dict[str, SpreadJSON]]
    #: As recognition_by_length, with the paper's distance scaled as the training length's.
    recognition_by_length_raw: dict[str, dict[str, SpreadJSON]]
    #: Method -> context -> concept -> Spearman's rho (null: not defined).
    spearman_by_context: dict[str, dict[str, dict[str, float]]]
    #: Method -> concept -> the largest |rho| of any context (null: no context has one).
    spearman_best: dict[str, dict[str, float | None]]
    #: Method -> context -> clusters of its order.
    n_clusters: dict[str, dict[str, int]]
    #: By context, the main method's clusters.
    cluster_means: dict[str, ClusterMeans]
    #: By concept, for the concepts with a finite rho in some context.
    example_orders: dict[str, ExampleOrder]
    #: Each method's discovery time over the contexts (s).
    discovery_seconds: dict[str, SpreadJSON]
    #: The order units' times (s).
    unit_seconds: SpreadJSON
    summary_seconds: float
    shape_checks: list[ShapeCheck]


__all__ = [
    "ClusterMeans",
    "ExampleOrder",
    "ShapeCheck",
    "Sinapov2016Metrics",
    "SpreadJSON",
    "SweepRow",
    "TreeContexts",
    "WithinOneByMode",
]
