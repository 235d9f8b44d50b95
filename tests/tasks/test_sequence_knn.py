import numpy as np
import pytest

from sensorimotor.errors import SensorimotorError
from sensorimotor.tasks.sequence_knn import (
    ContextScores,
    SequenceOptions,
    fold_neighbours,
    fuse_scores,
    object_subsets,
    reliabilities,
    stream_vectors,
)


def test_stream_vectors_spectrogram_for_sound_filtered_samples_otherwise() -> None:
    rng = np.random.default_rng(0)
    audio = rng.normal(size=(8000, 1))
    v = stream_vectors(audio, rate=8000.0)
    assert v.shape[1] == 33 and 90 <= v.shape[0] <= 101
    torque = rng.normal(size=(200, 7))
    t = stream_vectors(torque, rate=500.0)
    assert t.shape == (200, 7) and t.std() < torque.std()  # smoothed
    raw = stream_vectors(torque, rate=500.0, options=SequenceOptions(spike_width=1, smooth_width=1))
    assert np.array_equal(raw, torque)


def _toy() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """3 objects x 4 trials; distances small within an object, except object 2's trial 4."""
    codes = np.repeat(np.arange(3), 4)
    trials = np.tile(np.arange(1, 5), 3)
    rng = np.random.default_rng(0)
    pos = codes * 10.0 + rng.normal(0, 0.1, codes.size)
    pos[11] = 0.0  # looks like object 0
    return np.abs(pos[:, None] - pos[None, :]), codes, trials


def test_fold_neighbours_never_use_the_test_fold_or_the_same_trial() -> None:
    D, codes, trials = _toy()
    nb = fold_neighbours(D, codes, trials, n_folds=None, k=2)
    assert nb.n_folds == 4 and nb.folds.tolist() == (trials - 1).tolist()
    assert nb.test[4].tolist() == [1, 1] and nb.test[11].tolist()[0] == 0
    for f in range(4):
        assert (nb.inner[f][nb.folds == f] == -1).all()
        assert (nb.inner[f][nb.folds != f] >= 0).all()
    rel = reliabilities(nb, codes, 3)
    assert rel.shape == (4,) and rel[3] == 1.0 and rel[0] < 1.0  # trial 4 of object 2 hurts when in training


def test_fold_neighbours_on_a_subset_of_rows() -> None:
    D, codes, trials = _toy()
    rows = codes != 0
    nb = fold_neighbours(D, codes, trials, n_folds=2, k=1, rows=rows)
    assert (nb.test[~rows] == -1).all() and set(nb.test[rows].ravel().tolist()) <= {1, 2}


def test_fuse_scores_weights_and_tie_break() -> None:
    a = ContextScores(np.array([[0.5, 0.5]]), np.array([1]), np.array([1.0]), np.array([True]))
    pred, present = fuse_scores([a])
    assert pred.tolist() == [1] and present.tolist() == [True]
    b = ContextScores(np.array([[1.0, 0.0]]), np.array([0]), np.array([0.1]), np.array([True]))
    c = ContextScores(np.array([[0.0, 1.0]]), np.array([1]), np.array([0.9]), np.array([True]))
    assert fuse_scores([b, c])[0].tolist() == [1]
    assert fuse_scores([b, c], weighted=False)[0].tolist() == [0]  # a complete tie: the first class
    with pytest.raises(SensorimotorError):
        fuse_scores([])


def test_object_subsets_are_seeded() -> None:
    a = object_subsets(10, [2, 5, 10], 3, seed=1)
    b = object_subsets(10, [2, 5, 10], 3, seed=1)
    assert [n for n, _ in a] == [2, 2, 2, 5, 5, 5, 10]
    assert all(np.array_equal(x, y) for (_, x), (_, y) in zip(a, b, strict=True))
    with pytest.raises(SensorimotorError, match=r"2\.\.10"):
        object_subsets(10, [11], 3, seed=0)
