"""Combining per-context models: summed and reliability-weighted probabilities."""

from sensorimotor.fusion.weighted import FUSION_RULES, ReliabilityWeightedFusion, fuse_probabilities, split_rule

__all__ = ["FUSION_RULES", "ReliabilityWeightedFusion", "fuse_probabilities", "split_rule"]
