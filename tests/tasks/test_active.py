"""Cost-aware active exploration: gains, policies, stopping, accuracy by cost."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sensorimotor.errors import InvalidOptionError
from sensorimotor.tasks.active import (
    BehaviorModel,
    StopRule,
    accuracy_by_cost,
    accuracy_gain_per_cost,
    accuracy_within_budgets,
    best_fixed_order,
    evaluate_policies,
    expected_accuracy_gain,
    expected_gain,
    explore,
    log_posterior,
    policy_chooser,
    run_session,
)
from sensorimotor.tasks.behavior_choice import entropy

K = 4


def _outputs(rng: np.random.Generator, codes: np.ndarray, sharpness: float) -> np.ndarray:
    """Log-probabilities of a behaviour whose models see the class with the given sharpness."""
    logits = rng.normal(size=(codes.shape[0], K)) + sharpness * np.eye(K)[codes]
    return logits - np.log(np.exp(logits).sum(axis=1, keepdims=True))


def _world(seed: int = 0) -> tuple[dict[str, BehaviorModel], dict[str, np.ndarray], np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    train = np.repeat(np.arange(K), 30)
    test = np.repeat(np.arange(K), 10)
    spec = {"cheap": (1.0, 2.0), "pricey": (10.0, 6.0), "noise": (1.0, 0.0)}  # cost, sharpness
    models = {b: BehaviorModel(c, _outputs(rng, train, s), train) for b, (c, s) in spec.items()}
    tests = {b: _outputs(rng, test, s) for b, (_, s) in spec.items()}
    return models, tests, test, np.log(np.full(K, 1.0 / K))


def test_entropy_and_posterior() -> None:
    assert entropy(np.full(4, 0.25)) == pytest.approx(2.0)
    assert entropy(np.array([1.0, 0.0])) == 0.0
    post = np.exp(log_posterior(np.log(np.full(2, 0.5)), [np.log([0.9, 0.1]), np.log([0.9, 0.1])]))
    assert post == pytest.approx([0.81 / 0.82, 0.01 / 0.82])


def test_an_uninformative_behaviour_gains_nothing() -> None:
    models, _, _, prior = _world()
    gains = {b: expected_gain(prior, m) for b, m in models.items()}
    assert gains["noise"] < 0.1 < gains["cheap"] < gains["pricey"] <= 2.0
    # Once the belief is certain, nothing is left to gain.
    certain = np.log(np.array([1 - 3e-12, 1e-12, 1e-12, 1e-12]))
    assert expected_gain(certain, models["pricey"]) < 1e-6


def test_cost_aware_and_greedy_choose_differently() -> None:
    models, tests, truth, prior = _world()
    never = StopRule(confidence=2.0)
    runs = evaluate_policies(tests, truth, models, prior, never, fixed_order=list(models), seed=0, random_repeats=2)
    assert set(runs["info-gain-per-cost"].first) == {"cheap"}
    assert set(runs["greedy-entropy"].first) == {"pricey"}
    # Without a stop every policy ends having done everything, with the same answer.
    for r in runs.values():
        assert (r.stop == 3).all() and np.allclose(r.cumulative_cost[:, -1], 12.0)
    assert runs["random"].correct.shape == (2 * truth.shape[0], 4)
    assert runs["all"].accuracy_at_stop == runs["greedy-entropy"].accuracy_at_stop


def test_the_stop_rule() -> None:
    models, tests, _, prior = _world()
    item = {b: v[0] for b, v in tests.items()}
    confident = run_session(lambda lp, u: u[0], item, models, prior, StopRule(confidence=0.5))
    assert confident.stop >= 1 and confident.confidence[confident.stop] >= 0.5
    assert (confident.confidence[1 : confident.stop] < 0.5).all()
    # A budget of 1 admits one cheap behaviour and not the next.
    budget = run_session(lambda lp, u: u[0], item, models, prior, StopRule(confidence=2.0, budget=1.0))
    assert budget.order[0] == "cheap" and budget.stop == 1
    # A gain threshold stops before a behaviour that is expected to show nothing.
    gain = run_session(lambda lp, u: u[-1], item, models, prior, StopRule(confidence=2.0, min_gain_per_cost=0.05))
    assert gain.order[0] == "noise" and gain.stop == 0
    assert StopRule().stops(0.95, 0, 1.0, 0.0, 1.0) is False  # no decision before any behaviour


def test_expected_accuracy_gain_is_the_value_of_the_outcome() -> None:
    # A behaviour that names the class exactly lifts a uniform belief over K classes from 1/K to 1.
    exact = BehaviorModel(1.0, np.log(np.eye(K) * (1 - 1e-9) + 1e-9 / K), np.arange(K), confusion=np.eye(K))
    uniform = np.log(np.full(K, 1.0 / K))
    assert expected_accuracy_gain(uniform, exact) == pytest.approx(1 - 1 / K)
    # One that answers alike whatever the class can change no answer.
    blind = BehaviorModel(1.0, np.zeros((K, K)), np.arange(K), confusion=np.full((K, K), 1.0 / K))
    assert expected_accuracy_gain(uniform, blind) == 0.0
    # A belief sure of one class cannot be flipped by a weak behaviour: the outcome is worth nothing.
    weak = BehaviorModel(1.0, np.zeros((K, K)), np.arange(K), confusion=0.7 * np.full((K, K), 1 / K) + 0.3 * np.eye(K))
    sure = np.log(np.array([0.97, 0.01, 0.01, 0.01]))
    assert expected_accuracy_gain(sure, weak) == pytest.approx(0.0, abs=1e-12)
    assert expected_accuracy_gain(uniform, weak) > 0.2
    # Per mean behaviour's cost: the same gain at twice the mean cost counts half, whatever the unit.
    models = {"exact": exact, "pricey": BehaviorModel(3.0, exact.train_loglik, exact.train_codes, confusion=np.eye(K))}
    assert accuracy_gain_per_cost(uniform, ["pricey"], models) == pytest.approx((1 - 1 / K) * 2.0 / 3.0)
    scaled = {b: BehaviorModel(60 * m.cost, m.train_loglik, m.train_codes, confusion=m.confusion)
              for b, m in models.items()}  # fmt: skip
    minutes = accuracy_gain_per_cost(uniform, ["pricey"], scaled)
    assert minutes == pytest.approx(accuracy_gain_per_cost(uniform, ["pricey"], models))
    assert accuracy_gain_per_cost(uniform, [], models) == 0.0


def test_the_accuracy_gain_rule_stops_when_nothing_left_is_worth_its_cost() -> None:
    models, tests, truth, prior = _world()
    rule = StopRule(confidence=2.0, min_accuracy_gain=0.05)
    assert rule.reason(0.5, 1, 1.0, 0.0, 1.0, accuracy_gain=0.01) == "accuracy-gain"
    assert rule.reason(0.5, 0, 1.0, 0.0, 1.0, accuracy_gain=0.01) is None  # never before the first behaviour
    assert rule.reason(0.5, 1, 1.0, 0.0, 1.0) is None  # not computed: no stop
    never = evaluate_policies(tests, truth, models, prior, StopRule(confidence=2.0), fixed_order=list(models), seed=0)
    runs = evaluate_policies(tests, truth, models, prior, rule, fixed_order=list(models), seed=0)
    for p in ("info-gain-per-cost", "greedy-entropy"):
        # It stops some sessions early (the noise behaviour is never worth it) and never before one behaviour.
        assert (runs[p].stop >= 1).all() and (runs[p].stop < 3).any()
        assert runs[p].cost_at_stop < never[p].cost_at_stop
    # Live, the same rule stops with its reason and performs nothing after it.
    item = {b: v[0] for b, v in tests.items()}
    e = explore(policy_chooser("info-gain-per-cost", models, fixed_order=list(models), seed=0), item.__getitem__,
                models, prior, StopRule(confidence=2.0, min_accuracy_gain=0.9))  # fmt: skip
    assert e.stopped == "accuracy-gain" and len(e.steps) == 1


def test_random_orders_are_seeded() -> None:
    models, tests, truth, prior = _world()
    rule = StopRule(confidence=0.8)
    a = evaluate_policies(tests, truth, models, prior, rule, fixed_order=list(models), seed=3, policies=("random",))
    b = evaluate_policies(tests, truth, models, prior, rule, fixed_order=list(models), seed=3, policies=("random",))
    c = evaluate_policies(tests, truth, models, prior, rule, fixed_order=list(models), seed=4, policies=("random",))
    assert np.array_equal(a["random"].first, b["random"].first)
    assert not np.array_equal(a["random"].first, c["random"].first)


def test_best_fixed_order_starts_with_the_most_accurate() -> None:
    models, _, _, prior = _world()
    logliks = {b: m.train_loglik for b, m in models.items()}
    order = best_fixed_order(logliks, models["cheap"].train_codes, prior, {b: m.cost for b, m in models.items()})
    assert order[0] == "pricey" and set(order) == set(models)


def test_accuracy_by_cost() -> None:
    cum = np.array([[0.0, 1.0, 3.0], [0.0, 2.0, 3.0]])
    correct = np.array([[False, True, True], [False, False, True]])
    got = accuracy_by_cost(cum, correct, np.array([0.0, 1.0, 2.0, 3.0, math.inf]))
    assert got.tolist() == [0.0, 0.5, 0.5, 1.0, 1.0]


def test_unknown_policy() -> None:
    models, tests, truth, prior = _world()
    with pytest.raises(Exception, match="policies"):
        evaluate_policies(tests, truth, models, prior, StopRule(), fixed_order=list(models), seed=0, policies=("x",))


def test_explore_performs_only_what_the_policy_asks_for() -> None:
    models, tests, _, prior = _world()
    asked: list[str] = []

    def observe(b: str) -> np.ndarray:
        asked.append(b)
        return tests[b][0]

    seen = []
    choose = policy_chooser("info-gain-per-cost", models, fixed_order=list(models), seed=0)
    result = explore(choose, observe, models, prior, StopRule(confidence=0.6), on_step=seen.append)
    # It stopped for confidence before the end, and performed nothing after the stop.
    assert result.stopped == "confidence" and 0 < len(result.steps) < 3
    assert asked == [s.behavior for s in result.steps] == [s.behavior for s in seen]
    assert result.steps[-1].posterior.max() >= 0.6 and result.answer == int(np.argmax(result.steps[-1].posterior))
    assert result.steps[-1].spent == pytest.approx(sum(models[b].cost for b in asked))
    # The same item played by run_session takes the same steps up to its stop.
    session = run_session(choose, {b: v[0] for b, v in tests.items()}, models, prior, StopRule(confidence=0.6))
    assert session.stop == len(result.steps) and list(session.order[: session.stop]) == asked
    # Without a rule every behaviour is performed.
    everything = explore(choose, observe, models, prior, None)
    assert everything.stopped == "exhausted" and len(everything.steps) == 3


def test_a_budget_makes_a_policy_choose_among_what_fits() -> None:
    models, tests, _, prior = _world()
    item = {b: v[0] for b, v in tests.items()}
    greedy = policy_chooser("greedy-entropy", models, fixed_order=list(models), seed=0)
    # Unbudgeted, greedy entropy starts with the pricey behaviour (cost 10)...
    assert run_session(greedy, item, models, prior, StopRule(confidence=2.0)).order[0] == "pricey"
    # ...within a budget of 5 it cannot, so it does what fits, and stops when nothing does.
    s = run_session(greedy, item, models, prior, StopRule(confidence=2.0, budget=5.0))
    assert s.order[: s.stop] == ("cheap", "noise") and s.cumulative_cost[s.stop] == pytest.approx(2.0)
    assert StopRule(budget=5.0).reason(0.1, 1, 1.0, 4.5, 1.0) == "budget"
    assert StopRule(confidence=0.5).reason(0.6, 1, 1.0, 0.0, 1.0) == "confidence"
    assert StopRule(min_gain_per_cost=0.5).reason(0.1, 0, 0.1, 0.0, 1.0) == "gain"


def test_accuracy_within_budgets() -> None:
    models, tests, truth, prior = _world()
    budgets = np.array([0.0, 1.0, 2.0, 12.0])
    within = accuracy_within_budgets(
        tests, truth, models, prior, StopRule(confidence=2.0), budgets, fixed_order=list(models), seed=0,
        random_repeats=2,
    )  # fmt: skip
    correct = {p: c for p, (c, _) in within.items()}
    spent = {p: c for p, (_, c) in within.items()}
    assert correct["random"].shape == (4, 2 * truth.shape[0]) and correct["all"].shape == (4, truth.shape[0])
    # Nothing fits a budget of 0: the prior's answer. A budget of everything: every behaviour.
    first = int(np.argmax(prior))
    for p, v in correct.items():
        assert v[0].mean() == pytest.approx(np.mean(truth == first)), p
        assert (spent[p] <= budgets[:, None] + 1e-9).all(), p
    full = evaluate_policies(tests, truth, models, prior, StopRule(confidence=2.0), fixed_order=list(models), seed=0)
    assert correct["info-gain-per-cost"][-1].mean() == pytest.approx(full["all"].accuracy_at_stop)
    # Told a budget of 1, the cost-aware policy does the cheap telling behaviour, never the blind one.
    assert correct["info-gain-per-cost"][1].mean() > correct["random"][1].mean()


def test_policy_choosers() -> None:
    models, _, _, prior = _world()
    untried = list(models)
    a = policy_chooser("random", models, fixed_order=untried, seed=3)
    b = policy_chooser("random", models, fixed_order=untried, seed=3)
    assert [a(prior, untried[i:]) for i in range(3)] == [b(prior, untried[i:]) for i in range(3)]
    fixed = policy_chooser("best-fixed", models, fixed_order=["noise", "cheap", "pricey"], seed=0)
    assert fixed(prior, untried) == "noise"
    with pytest.raises(InvalidOptionError, match="policy"):
        policy_chooser("psychic", models, fixed_order=untried, seed=0)


def test_step_temperatures_calibrate_the_belief_without_changing_answers() -> None:
    from sensorimotor.fusion.calibration import expected_calibration_error
    from sensorimotor.tasks.active import BeliefCalibration, calibrated, step_temperatures

    models, tests, truth, prior = _world()
    train = {b: m.train_loglik * 8.0 for b, m in models.items()}  # far too sure
    codes = next(iter(models.values())).train_codes
    temps = step_temperatures(train, codes, prior, seed=0)
    assert temps.shape == (4,) and temps[0] == 1.0 and temps[1] > 1.5 and (temps > 0.1).all()
    assert np.array_equal(temps, step_temperatures(train, codes, prior, seed=0))
    fitted = BeliefCalibration.fit(train, codes, prior, seed=0)
    # Sharper outputs get a higher temperature; a behaviour that sees nothing is tempered hardest.
    once = BeliefCalibration.fit({b: m.train_loglik for b, m in models.items()}, codes, prior, seed=0)
    assert all(fitted.behavior[b] > once.behavior[b] for b in models)
    assert fitted.behavior["noise"] > 3 * max(fitted.behavior["cheap"], fitted.behavior["pricey"])
    sure = {b: BehaviorModel(m.cost, v, codes) for (b, m), v in zip(models.items(), fitted.scaled(train).values(),
                                                                     strict=True)}  # fmt: skip
    test3 = fitted.scaled({b: v * 8.0 for b, v in tests.items()})
    temps = np.asarray(fitted.steps)
    rule = StopRule(confidence=math.inf)
    raw3 = {b: v * 8.0 for b, v in tests.items()}
    raw = evaluate_policies(raw3, truth, {b: BehaviorModel(m.cost, train[b], codes) for b, m in models.items()},
                            prior, rule, fixed_order=list(sure), seed=0, policies=["all"])["all"]  # fmt: skip
    cal = evaluate_policies(test3, truth, sure, prior, rule, fixed_order=list(sure), seed=0, policies=["all"],
                            temperatures=temps)["all"]  # fmt: skip
    assert np.array_equal(raw.correct, cal.correct)
    assert raw.confidence is not None and cal.confidence is not None
    # Pooled over the steps after 1, 2 and 3 behaviours (40 test items each).
    ece = [expected_calibration_error(r.confidence[:, 1:].ravel(), r.correct[:, 1:].ravel()) for r in (raw, cal)]
    assert ece[1] < ece[0] and ece[1] < 0.1
    lp = log_posterior(prior, [test3["cheap"][0]])
    assert np.array_equal(calibrated(lp, None, 1), lp) and np.argmax(calibrated(lp, temps, 1)) == np.argmax(lp)
