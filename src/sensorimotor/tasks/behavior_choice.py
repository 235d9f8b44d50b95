"""Online recognition: fuse behaviours as they are performed, and choose the next one.

After each interaction the object posterior is the normalised sum of reliability-weighted
probabilities of the contexts seen so far (sinapov2011's rule). The next behaviour is the
untried one with the lowest *expected* entropy of the belief about the object: the
current posterior is updated, Bayes-fashion, with each possible outcome of that behaviour,
weighted by its probability under the behaviour's confusion matrix — estimated from what
its models said about the training objects in cross-validation inside the training data
(their out-of-fold contributions), never from the test object.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence

import numpy as np

from sensorimotor.errors import SensorimotorError


def normalise(score: np.ndarray) -> np.ndarray:
    """Scores (..., n_classes) to probabilities; an all-zero row becomes uniform."""
    s = np.asarray(score, dtype=np.float64)
    total = s.sum(axis=-1, keepdims=True)
    return np.where(total > 0, s / np.where(total > 0, total, 1.0), 1.0 / s.shape[-1])


def entropy(p: np.ndarray) -> np.ndarray:
    """Shannon entropy in bits along the last axis."""
    q = np.clip(np.asarray(p, dtype=np.float64), 1e-300, 1.0)
    return -(np.asarray(p) * np.log2(q)).sum(axis=-1)


def confusion(contributions: np.ndarray, codes: np.ndarray, n_classes: int, *, alpha: float = 0.1) -> np.ndarray:
    """A behaviour's soft confusion matrix from out-of-fold contributions.

    Row o is the mean normalised output of the behaviour's models for training items of
    object o, smoothed by ``alpha`` pseudo-counts per cell (rows sum to one; an object
    never seen gets a uniform row).

    Returns
    -------
    ndarray of shape (n_classes, n_classes)
        ``C[o, o'] ~ P(the models say o' | the object is o)``.
    """
    out = np.full((n_classes, n_classes), float(alpha))
    np.add.at(out, codes, normalise(contributions))
    return out / out.sum(axis=1, keepdims=True)


def expected_entropy(
    score: np.ndarray, contributions: np.ndarray, codes: np.ndarray, posterior: np.ndarray | None = None
) -> float:
    """Expected entropy of the belief about the object after one more behaviour.

    The behaviour's outcome is modelled by its confusion matrix ``C``
    (:func:`confusion`): with belief ``P(o)``, the outcome o' has probability
    ``sum_o P(o) C[o, o']`` and leaves the belief ``P(o | o') ~ P(o) C[o, o']``. A model
    that is confidently wrong has a spread-out ``C`` and so is expected to help little.

    Parameters
    ----------
    score : ndarray of shape (n_classes,)
        Current fused (unnormalised) score.
    contributions : ndarray of shape (n_train, n_classes)
        The behaviour's weighted probabilities for training items it did not train on.
    codes : ndarray of int, shape (n_train,)
        True object code of each training item.
    posterior : ndarray of shape (n_classes,), optional
        Belief over the object (default: ``normalise(score)``).

    Returns
    -------
    float
        ``sum_o' P(o') H(P(. | o'))`` in bits.
    """
    prior = normalise(score) if posterior is None else np.asarray(posterior, dtype=np.float64)
    return entropy_after(prior, confusion(contributions, codes, score.shape[0]))


def entropy_after(prior: np.ndarray, C: np.ndarray) -> float:
    """Expected entropy (bits) of the belief ``prior`` after an outcome of confusion matrix ``C``.

    Parameters
    ----------
    prior : ndarray of shape (n_classes,)
        The belief now.
    C : ndarray of shape (n_classes, n_classes)
        ``C[o, o'] ~ P(outcome o' | class o)`` (:func:`confusion`).

    Returns
    -------
    float
        ``sum_o' P(o') H(P(. | o'))``.
    """
    joint = prior[:, None] * C
    p_out = joint.sum(axis=0)
    post = joint / np.where(p_out > 0, p_out, 1.0)[None, :]
    return float((p_out * entropy(post.T)).sum())


def choose_next(
    score: np.ndarray, candidates: Mapping[str, tuple[np.ndarray, np.ndarray]]
) -> tuple[str, dict[str, float]]:
    """The candidate behaviour with the lowest expected entropy (ties: first in order).

    ``candidates`` maps a behaviour to its (training contributions, codes).
    """
    if not candidates:
        raise SensorimotorError("no untried behaviour left to choose from")
    expected = {b: expected_entropy(score, c, y) for b, (c, y) in candidates.items()}
    finite = {b: h for b, h in expected.items() if np.isfinite(h)}
    pool = finite or expected
    best = min(pool, key=lambda b: (pool[b], list(candidates).index(b)))
    return best, expected


def _accuracy_along(order_scores: Sequence[np.ndarray], truth: np.ndarray) -> np.ndarray:
    """Accuracy after 1..len(order) behaviours, each element (n_items, n_classes)."""
    cum = np.cumsum(np.stack(order_scores), axis=0)
    return (np.argmax(cum, axis=2) == truth[None, :]).mean(axis=1)


def evaluate_orders(
    test: Mapping[str, np.ndarray],
    truth: np.ndarray,
    train: Mapping[str, np.ndarray],
    train_codes: np.ndarray,
) -> dict[str, object]:
    """Accuracy after k behaviours: chosen online, in a random order, in the best fixed order.

    Parameters
    ----------
    test : mapping behaviour -> ndarray of shape (n_items, n_classes)
        Weighted contributions of each behaviour for the test items.
    truth : ndarray of int, shape (n_items,)
    train : mapping behaviour -> ndarray of shape (n_train, n_classes)
        Out-of-fold contributions for training items (inner cross-validation).
    train_codes : ndarray of int, shape (n_train,)

    Returns
    -------
    dict
        ``active``, ``random`` (the mean over every order, i.e. the expectation of a
        random order) and ``best_fixed`` accuracies for k = 1..n_behaviors, the
        ``best_fixed_order`` (chosen on the training items' out-of-fold contributions, not
        on the test items) and ``active_first`` (how often each behaviour was chosen first).
    """
    behaviors = list(test)
    n_b = len(behaviors)
    orders = list(itertools.permutations(behaviors))
    random_acc = np.mean([_accuracy_along([test[b] for b in o], truth) for o in orders], axis=0)
    train_acc = {o: _accuracy_along([train[b] for b in o], train_codes).mean() for o in orders}
    best = max(orders, key=lambda o: (train_acc[o], -orders.index(o)))
    fixed_acc = _accuracy_along([test[b] for b in best], truth)

    correct = np.zeros(n_b)
    first: dict[str, int] = dict.fromkeys(behaviors, 0)
    for i in range(truth.shape[0]):
        score = np.zeros(next(iter(test.values())).shape[1])
        left = list(behaviors)
        for step in range(n_b):
            b, _ = choose_next(score, {c: (train[c], train_codes) for c in left})
            if step == 0:
                first[b] += 1
            left.remove(b)
            score = score + test[b][i]
            correct[step] += float(np.argmax(score) == truth[i])
    return {
        "active": (correct / max(truth.shape[0], 1)).tolist(),
        "random": random_acc.tolist(),
        "best_fixed": fixed_acc.tolist(),
        "best_fixed_order": list(best),
        "active_first": first,
    }
