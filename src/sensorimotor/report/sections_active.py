"""Report sections of ``active``: accuracy against cost per policy, and what each spends to decide."""

from __future__ import annotations

from typing import TYPE_CHECKING

from sensorimotor.report.figures import lines, reliability_diagram
from sensorimotor.report.formatting import MISSING
from sensorimotor.report.registry import register_headline, register_report
from sensorimotor.report.types import Figure, ReportInput, Section, SectionSpec, Table, build_sections
from sensorimotor.tasks.active import cost_unit

if TYPE_CHECKING:
    from sensorimotor.experiments.metrics.active import ActiveMetrics, StopRuleJSON


def _unit(run: ReportInput[ActiveMetrics]) -> str:
    return "s" if cost_unit(run.metrics["cost_source"]) == "s" else "cost units"


def summary_paragraphs(run: ReportInput[ActiveMetrics]) -> list[str]:
    """The query, the protocol, the costs and the stopping rule."""
    m = run.metrics
    rule = m["stop_rule"]
    budget = f", a budget of {rule['budget']:g}" if rule["budget"] else ""
    costs = ", ".join(f"{b} {c:.2f}" for b, c in m["costs"].items())
    loop = m.get("closed_loop")
    mode = (
        f" In closed loop: the robot of preset {loop['scene']!r} performed {loop['live_interactions']} new "
        f"interactions ({loop['live_trials']} trial(s) per object and behaviour, from trial "
        f"{loop['first_live_trial']}, seeds never used in training); the recorded trials trained."
        if loop
        else ""
    )
    return [
        f"Query {m['query']!r} on {run.data.get('name')}: {len(m['classes'])} answers (chance "
        f"{100 * m['chance']:.1f}%), {m['n_items']} held-out items in {m['n_folds']} folds, each explored with "
        f"{len(m['behaviors'])} behaviours.{mode}",
        f"Costs ({m['cost_source']}): {costs}. A policy stops once its top answer reaches "
        f"{100 * rule['confidence']:.0f}%, the next behaviour's expected gain per cost is below "
        f"{rule['min_gain_per_cost']:g} bits{_accuracy_gain_clause(rule)}{budget}; 'all' performs every behaviour.",
    ]


def _accuracy_gain_clause(rule: StopRuleJSON) -> str:
    """The accuracy-gain stop in words ('' when off)."""
    gain = rule["min_accuracy_gain"]
    if gain <= 0:
        return ""
    return (f", or no behaviour left is expected to raise the chance of a right answer by {100 * gain:g} points "
            "per mean behaviour's cost")  # fmt: skip


def policy_table(run: ReportInput[ActiveMetrics]) -> Table:
    """Accuracy at the stop, cost and behaviours to the decision, and cost to a fixed accuracy."""
    m = run.metrics
    target = m["cost_at_accuracy"]["accuracy"]
    # The target is a number (the all-behaviours accuracy less 2 points); only the policies' budgets may be None.
    assert target is not None
    rows = []
    for p, acc in m["accuracy_at_stop"].items():
        reach = m["cost_at_accuracy"].get(p)
        rows.append(
            [
                p,
                f"{100 * acc:.1f}",
                f"{m['cost_to_decision'][p]:.2f}",
                f"{m['behaviors_to_decision'][p]:.2f}",
                MISSING if reach is None else f"{reach:.2f}",
            ]
        )
    unit = _unit(run)
    return Table(
        f"Each policy at its stop: accuracy (%), mean cost ({unit}) and behaviours spent; the smallest budget "
        f"({unit}) of the report's budget grid at which it reaches {100 * target:.1f}% (the all-behaviours accuracy "
        "less 2 points; a grid point, so it can exceed the cost the policy spends to its stop)",
        ["policy", "accuracy", "cost", "behaviours", f"budget to {100 * target:.1f}%"],
        rows,
    )


def first_behavior_table(run: ReportInput[ActiveMetrics]) -> Table:
    """How often each policy performed each behaviour first (%)."""
    m = run.metrics
    behaviors = m["behaviors"]
    rows = [[p, *(f"{100 * shares.get(b, 0.0):.0f}" for b in behaviors)] for p, shares in m["first_behavior"].items()]
    return Table("The behaviour performed first (% of sessions)", ["policy", *behaviors], rows)


def cost_figure(run: ReportInput[ActiveMetrics]) -> Figure:
    """Accuracy against the cost spent, one line per policy."""
    m = run.metrics
    curves = m["accuracy_by_cost"]
    budgets = [b for b, _ in next(iter(curves.values()))]
    series = {p: ([100 * a for _, a in c], None) for p, c in curves.items()}
    return Figure(
        "accuracy_by_cost",
        "Accuracy against the cost spent: each session answers with the behaviours that fit the budget",
        lines(
            budgets,
            series,
            xlabel=f"budget ({_unit(run)})",
            chance=100 * m["chance"],
            title=f"query {m['query']}",
        ),
    )


def within_budget_figure(run: ReportInput[ActiveMetrics]) -> Figure | None:
    """Accuracy of each policy told its budget (a run per budget); None without a policy's curve."""
    m = run.metrics
    curves = m["accuracy_within_budget"]
    if not curves:
        return None
    budgets = [row[0] for row in next(iter(curves.values()))]
    series = {p: ([100 * row[1] for row in c], None) for p, c in curves.items()}
    return Figure(
        "accuracy_within_budget",
        "Accuracy within a budget the policy is told: it chooses among the behaviours that still fit and stops "
        "when none does (or when confident); a run per budget",
        lines(budgets, series, xlabel=f"budget ({_unit(run)})", chance=100 * m["chance"], title=f"query {m['query']}"),
    )


def calibration_paragraphs(run: ReportInput[ActiveMetrics]) -> list[str]:
    """How the belief the policies and the stopping rule read was calibrated."""
    m = run.metrics
    if m["calibration"] != "temperature":
        return ["The belief is the reliability-weighted product as fused (calibration none)."]
    temps = ", ".join(f"{t:.2f}" for t in m["temperatures"][1:])
    return [
        "The belief is calibrated inside each fold's training part: each behaviour's log-probabilities are divided "
        "by its own temperature, and the belief after n behaviours by a temperature for n, both fitted on the "
        "training items' out-of-fold outputs (the temperatures for n at random orders of the behaviours). The "
        "policies choose, and the rule stops, on the calibrated belief.",
        f"Mean temperatures after 1, 2, ... behaviours: {temps}.",
    ]


def calibration_table(run: ReportInput[ActiveMetrics]) -> Table:
    """Per policy: accuracy, mean confidence and ECE of its answers at the stop."""
    m = run.metrics
    rows = []
    for p, ece in m["ece_at_stop"].items():
        bins = m["calibration_at_stop"][p]
        n = sum(bins["count"])
        conf = sum(c * k for c, k in zip(bins["confidence"], bins["count"], strict=True) if c is not None) / max(n, 1)
        rows.append([p, f"{100 * m['accuracy_at_stop'][p]:.1f}", f"{100 * conf:.1f}", f"{100 * ece:.1f}"])
    return Table(
        "Calibration of each policy's answer at its stop (%): the expected calibration error over 15 bins",
        ["policy", "accuracy", "mean confidence", "ECE"],
        rows,
    )


def calibration_figure(run: ReportInput[ActiveMetrics]) -> Figure:
    """Reliability diagram of each policy's answers at its stop."""
    m = run.metrics
    return Figure(
        "reliability_at_stop",
        "Reliability diagram: fraction right against the confidence of each policy's answer at its stop",
        reliability_diagram(m["calibration_at_stop"], title=f"query {m['query']}"),
    )


SECTIONS = (
    SectionSpec(
        "Summary",
        paragraphs=[summary_paragraphs],
        tables=[policy_table],
        figures=[cost_figure, within_budget_figure],
    ),
    SectionSpec(
        "Calibration",
        paragraphs=[calibration_paragraphs],
        tables=[calibration_table],
        figures=[calibration_figure],
        optional=True,
    ),
    SectionSpec("First behaviour", tables=[first_behavior_table]),
)


def active_sections(run: ReportInput[ActiveMetrics]) -> list[Section]:
    """The report of an ``active`` run."""
    return build_sections(SECTIONS, run)


def headline(run: ReportInput[ActiveMetrics]) -> list[Table]:
    """Each policy's accuracy and cost at its stop."""
    return [policy_table(run)]


register_headline("active", headline)

register_report("active", active_sections)
