"""Fusion of per-context class probabilities.

sinapov2011 and Sinapov et al. 2014 combine the models of several contexts by a weighted
sum of their class probabilities, each model weighted by its reliability: its accuracy
estimated by cross-validation inside the training data only. The product rule (a
weighted sum of log probabilities) is offered too: it treats contexts as independent
experts and lets a confident context veto.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from sensorimotor.errors import InvalidOptionError, SensorimotorError

#: Fusion rules: name -> description.
FUSION_RULES: Mapping[str, str] = {
    "sum": "sum of probabilities, equal weights",
    "weighted": "sum of probabilities weighted by each context's inner-CV accuracy (sinapov2011)",
    "product": "sum of log probabilities, equal weights",
    "weighted-product": "sum of log probabilities weighted by each context's inner-CV accuracy",
}

_EPS = 1e-6


def _check(probas: Sequence[np.ndarray]) -> np.ndarray:
    if not probas:
        raise SensorimotorError("nothing to fuse: no probability matrices given")
    stack = np.stack([np.asarray(p, dtype=np.float64) for p in probas])
    if stack.ndim != 3:
        raise SensorimotorError(f"expected probability matrices (n_samples, n_classes), got shape {stack.shape[1:]}")
    return stack


def fuse_probabilities(
    probas: Sequence[np.ndarray], *, weights: Sequence[float] | np.ndarray | None = None, rule: str = "sum"
) -> np.ndarray:
    """Combine class probabilities of several models.

    Parameters
    ----------
    probas : sequence of ndarray of shape (n_samples, n_classes)
        One matrix per model, columns in the same class order.
    weights : array-like of shape (n_models,), optional
        Model weights (equal when omitted).
    rule : {"sum", "product"}
        Weighted sum of probabilities, or of log probabilities.

    Returns
    -------
    ndarray of shape (n_samples, n_classes)
        Normalised fused probabilities (rows sum to one).
    """
    stack = _check(probas)
    w = np.ones(stack.shape[0]) if weights is None else np.asarray(weights, dtype=np.float64)
    if w.shape != (stack.shape[0],) or not np.isfinite(w).all() or (w < 0).any():
        raise SensorimotorError(f"expected {stack.shape[0]} finite non-negative weights, got {w.tolist()}")
    if not w.any():
        w = np.ones_like(w)
    if rule == "sum":
        fused = np.tensordot(w, stack, axes=1)
        total = fused.sum(axis=1, keepdims=True)
        return fused / np.where(total > 0, total, 1.0)
    if rule == "product":
        score = np.tensordot(w, np.log(np.clip(stack, _EPS, 1.0)), axes=1)
        score -= score.max(axis=1, keepdims=True)
        p = np.exp(score)
        return p / p.sum(axis=1, keepdims=True)
    raise InvalidOptionError("rule", rule, ("sum", "product"))


def split_rule(rule: str) -> tuple[bool, str]:
    """``(weighted, base)`` of a :data:`FUSION_RULES` name: ``"weighted-product"`` -> ``(True, "product")``."""
    if rule not in FUSION_RULES:
        raise InvalidOptionError("fusion rule", rule, sorted(FUSION_RULES))
    return rule.startswith("weighted"), "product" if rule.endswith("product") else "sum"


class ReliabilityWeightedFusion:
    """Weights each model by its accuracy on held-out training data, then fuses.

    Parameters
    ----------
    rule : {"sum", "weighted", "product", "weighted-product"}
        See :data:`FUSION_RULES`. The unweighted rules ignore the reliabilities.

    Attributes
    ----------
    weights_ : ndarray of shape (n_models,)
        Reliability of each model (its inner cross-validation accuracy).
    """

    def __init__(self, rule: str = "weighted") -> None:
        self.rule = rule

    def fit(self, oof_probas: Sequence[np.ndarray], y: np.ndarray, classes: np.ndarray) -> ReliabilityWeightedFusion:
        """Estimate reliabilities from out-of-fold probabilities of the training rows.

        Parameters
        ----------
        oof_probas : sequence of ndarray of shape (n_train, n_classes)
            Each model's probabilities for training rows it was not trained on.
        y : ndarray of shape (n_train,)
            True labels of those rows.
        classes : ndarray of shape (n_classes,)
            The label of each probability column.
        """
        split_rule(self.rule)
        stack = _check(oof_probas)
        classes = np.asarray(classes)
        y = np.asarray(y)
        self.classes_ = classes
        self.weights_ = np.array([np.mean(classes[p.argmax(axis=1)] == y) for p in stack])
        return self

    def predict_proba(self, probas: Sequence[np.ndarray]) -> np.ndarray:
        """Fused probabilities, ``(n_samples, n_classes)``."""
        weighted, base = split_rule(self.rule)
        return fuse_probabilities(probas, weights=self.weights_ if weighted else None, rule=base)

    def predict(self, probas: Sequence[np.ndarray]) -> np.ndarray:
        return self.classes_[self.predict_proba(probas).argmax(axis=1)]
