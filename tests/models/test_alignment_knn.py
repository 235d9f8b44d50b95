import numpy as np
import pytest
from sklearn.utils._param_validation import InvalidParameterError

from sensorimotor.align import alignment_distances, default_gap, grid_costs
from sensorimotor.models.alignment_knn import AlignmentKNNClassifier, nearest_codes, neighbour_shares, vote


def _sequences(seed: int = 0) -> tuple[list[np.ndarray], np.ndarray]:
    """Two classes: slow ramps over the grid vs. alternating far-apart tokens."""
    rng = np.random.default_rng(seed)
    seqs, y = [], []
    for i in range(12):
        n = int(rng.integers(15, 25))
        if i % 2 == 0:
            s = np.clip(np.round(np.linspace(0, 35, n) + rng.normal(0, 1, n)), 0, 35)
        else:
            s = np.where(np.arange(n) % 2 == 0, 0, 35) + 0 * rng.normal(size=n)
        seqs.append(s.astype(np.int64))
        y.append("ramp" if i % 2 == 0 else "zigzag")
    return seqs, np.array(y)


def test_nearest_codes_is_stable_and_respects_the_mask() -> None:
    d = np.array([[1.0, 0.5, 0.5, 2.0]])
    codes = np.array([7, 8, 9, 10])
    assert nearest_codes(d, codes, 3).tolist() == [[8, 9, 7]]  # tie 0.5/0.5 -> lower index first
    mask = np.array([[True, False, True, True]])
    assert nearest_codes(d, codes, 3, mask=mask).tolist() == [[9, 7, 10]]
    assert nearest_codes(d, codes, 3, mask=np.array([[True, False, False, False]])).tolist() == [[7, -1, -1]]


def test_shares_and_vote_break_ties_by_the_nearest_neighbour() -> None:
    nb = np.array([[2, 1, 1], [0, 1, 2], [-1, -1, -1]])
    p = neighbour_shares(nb, 3)
    assert np.allclose(p[0], [0, 2 / 3, 1 / 3]) and np.allclose(p[1], [1 / 3] * 3) and np.allclose(p[2], [1 / 3] * 3)
    assert vote(nb, 3).tolist() == [1, 0, 0]
    assert vote(np.array([[2, 0, 1]]), 3).tolist() == [2]  # a three-way tie goes to the nearest


def test_classifier_separates_two_sequence_shapes() -> None:
    seqs, y = _sequences()
    clf = AlignmentKNNClassifier(n_neighbors=3).fit(seqs[:8], y[:8])
    assert list(clf.classes_) == ["ramp", "zigzag"]
    assert clf.predict(seqs[8:]).tolist() == y[8:].tolist()
    p = clf.predict_proba(seqs[8:])
    assert p.shape == (4, 2) and np.allclose(p.sum(1), 1) and set(np.round(p.ravel() * 3).tolist()) <= {0, 1, 2, 3}


def test_precomputed_metric_matches_the_sequence_metric() -> None:
    seqs, y = _sequences(1)
    costs = grid_costs(6, 6)
    d_train = alignment_distances(seqs[:8], costs=costs, gap=default_gap(costs))
    d_test = alignment_distances(seqs[8:], seqs[:8], costs=costs, gap=default_gap(costs))
    a = AlignmentKNNClassifier(metric="precomputed").fit(d_train, y[:8]).predict_proba(d_test)
    b = AlignmentKNNClassifier().fit(seqs[:8], y[:8]).predict_proba(seqs[8:])
    assert np.allclose(a, b)


@pytest.mark.parametrize(
    ("X", "match"),
    [
        ([np.array([0, 1, 40])], r"tokens in \[0, 36\)"),
        ([np.array([[0, 1]])], "1-D token sequence"),
        ([np.array([0.5, 1.0])], "integer tokens"),
        ([], "at least one sequence"),
    ],
)
def test_bad_sequences_are_rejected(X: list[np.ndarray], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        AlignmentKNNClassifier().fit(X, ["a"] * len(X))


def test_bad_parameters_are_rejected() -> None:
    seqs, y = _sequences()
    with pytest.raises(InvalidParameterError, match="metric"):
        AlignmentKNNClassifier(metric="dtw").fit(seqs, y)
    with pytest.raises(InvalidParameterError, match="n_neighbors"):
        AlignmentKNNClassifier(n_neighbors=0).fit(seqs, y)
    with pytest.raises(ValueError, match="labels"):
        AlignmentKNNClassifier().fit(seqs, y[:3])


def test_tie_break_options() -> None:
    d_train = np.array([[0.0, 5, 5, 5], [5, 0, 5, 5], [5, 5, 0, 5], [5, 5, 5, 0]])
    y = np.array(["b", "b", "a", "c"])
    # Neighbours of the query: "c" (nearest), then "a" and "b" in order: shares a 1/3, b 1/3, c 1/3.
    d_test = np.array([[3.0, 9.0, 2.0, 1.0]])
    near = AlignmentKNNClassifier(metric="precomputed").fit(d_train, y)
    first = AlignmentKNNClassifier(metric="precomputed", tie_break="first").fit(d_train, y)
    assert np.allclose(near.predict_proba(d_test), [[1 / 3, 1 / 3, 1 / 3]])
    assert near.predict(d_test).tolist() == ["c"] and first.predict(d_test).tolist() == ["a"]
    with pytest.raises(InvalidParameterError, match="tie_break"):
        AlignmentKNNClassifier(tie_break="random").fit(d_train, y)
