"""The metrics contract of ``active`` (:class:`~sensorimotor.experiments.active.ActiveExperiment`).

Accuracies are fractions in [0, 1] over every test item of every fold; a policy is named as
:data:`~sensorimotor.tasks.active.POLICIES` names it (``info-gain-per-cost``, ``all``, ...), a
behaviour by its dataset name, and a cost is in the unit of ``cost_source`` (seconds of
recorded duration, a costs CSV's, or one per behaviour).
"""

from __future__ import annotations

from typing import Literal, NotRequired, TypedDict

from sensorimotor.fusion.calibration import ReliabilityRecord


class StopRuleJSON(TypedDict):
    """The stopping rule every policy but ``all`` plays by, as configured."""

    confidence: float
    min_gain_per_cost: float
    min_accuracy_gain: float
    #: The budget, None without one.
    budget: float | None


class ClosedLoop(TypedDict):
    """The live trials of a closed-loop run (``--scene``)."""

    scene: str
    first_live_trial: int
    live_trials: int
    live_interactions: int
    #: By behaviour, the mean duration of its live interactions (s; NaN, so null, without durations).
    live_durations: dict[str, float]


class ActiveMetrics(TypedDict):
    """What ``active`` writes to ``results.json``."""

    query: str
    classes: list[str]
    chance: float
    n_folds: int
    n_items: int
    behaviors: list[str]
    #: By behaviour, its cost (the mean over the folds).
    costs: dict[str, float]
    cost_source: str
    stop_rule: StopRuleJSON
    #: By policy.
    accuracy_at_stop: dict[str, float]
    #: ``"temperature"`` or ``"none"``.
    calibration: str
    #: By policy, the expected calibration error of its answers at the stop.
    ece_at_stop: dict[str, float]
    #: By policy, the reliability bins of its answers at the stop.
    calibration_at_stop: dict[str, ReliabilityRecord]
    #: The belief's temperature after 0, 1, 2, ... behaviours (the mean over the folds; all 1 uncalibrated).
    temperatures: list[float]
    #: By behaviour, its own temperature (the mean over the folds).
    behavior_temperatures: dict[str, float]
    #: The hyperparameters chosen inside the training folds, by context, fold (``"fold0"``) and name
    #: (``C``, or knn's ``k``, an int); empty when none was ``"auto"``.
    selected_params: dict[str, dict[str, dict[str, float]]]
    #: By policy, the mean cost spent to its stop.
    cost_to_decision: dict[str, float]
    #: By policy, the mean number of behaviours performed to its stop.
    behaviors_to_decision: dict[str, float]
    #: By policy, ``[budget, accuracy]`` over a grid of budgets (each pair a JSON list).
    accuracy_by_cost: dict[str, list[list[float]]]
    #: ``"accuracy"``: the target (the all-behaviours accuracy less 2 points); by policy, the smallest
    #: budget of the grid at which it reaches the target, None where it never does.
    cost_at_accuracy: dict[str, float | None]
    #: By policy, ``[budget, accuracy, mean cost spent]`` of the runs told their budget (each a JSON list).
    accuracy_within_budget: dict[str, list[list[float]]]
    #: By policy, the share of sessions that performed each behaviour first.
    first_behavior: dict[str, dict[str, float]]
    #: Each fold's best fixed order of the behaviours.
    best_fixed_orders: list[list[str]]
    mode: Literal["recorded", "closed loop"]
    #: Only in closed loop (``--scene``).
    closed_loop: NotRequired[ClosedLoop]


__all__ = ["ActiveMetrics", "ClosedLoop", "ReliabilityRecord", "StopRuleJSON"]
