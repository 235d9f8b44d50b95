import numpy as np
import pytest

from sensorimotor.errors import SensorimotorError
from sensorimotor.tasks.behavior_choice import choose_next, entropy, evaluate_orders, expected_entropy, normalise


def _contributions(informative: bool, codes: np.ndarray, n_classes: int, rng: np.random.Generator) -> np.ndarray:
    """Contributions that point at the true object (informative) or anywhere (not)."""
    out = np.zeros((codes.size, n_classes))
    for i, c in enumerate(codes):
        out[i, c if informative else rng.integers(n_classes)] = 1.0
    return out


def test_normalise_and_entropy() -> None:
    assert np.allclose(normalise(np.zeros(4)), 0.25)
    assert entropy(np.array([0.25] * 4)) == pytest.approx(2.0)
    assert entropy(np.array([1.0, 0, 0])) == pytest.approx(0.0)


def test_an_informative_behaviour_is_expected_to_help_more() -> None:
    rng = np.random.default_rng(0)
    codes = np.repeat(np.arange(5), 4)
    good = _contributions(True, codes, 5, rng)
    bad = _contributions(False, codes, 5, rng)
    score = np.zeros(5)
    assert expected_entropy(score, good, codes) < expected_entropy(score, bad, codes)
    pick, expected = choose_next(score, {"bad": (bad, codes), "good": (good, codes)})
    assert pick == "good" and set(expected) == {"bad", "good"}
    with pytest.raises(SensorimotorError, match="untried"):
        choose_next(score, {})


def test_choosing_beats_a_random_order_at_first() -> None:
    rng = np.random.default_rng(1)
    train_codes = np.repeat(np.arange(6), 5)
    truth = np.arange(6)
    test = {"a": _contributions(False, truth, 6, rng), "b": _contributions(True, truth, 6, rng)}
    train = {"a": _contributions(False, train_codes, 6, rng), "b": _contributions(True, train_codes, 6, rng)}
    res = evaluate_orders(test, truth, train, train_codes)
    assert res["active"][0] == 1.0 and res["random"][0] < 1.0
    assert res["best_fixed_order"] == ["b", "a"] and res["active_first"] == {"a": 0, "b": 6}
    assert len(res["active"]) == len(res["random"]) == len(res["best_fixed"]) == 2
