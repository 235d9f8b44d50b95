"""Estimators: per-context classifiers and the papers' models, scikit-learn style."""

from sensorimotor.models.alignment_knn import AlignmentKNNClassifier
from sensorimotor.models.classifiers import CLASSIFIERS, make_classifier

__all__ = ["CLASSIFIERS", "AlignmentKNNClassifier", "make_classifier"]
