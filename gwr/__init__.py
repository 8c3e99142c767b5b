"""Grow-When-Required networks, the per-class open-set learner and the SQLite perceptual memory.

A plain library (numpy and the standard library only): it never imports zenoh nor the other packages.
"""

from gwr.config import GWRConfig, LearnerConfig
from gwr.learner import (
    LabelConflictError,
    LabelInfo,
    Learner,
    LearnResult,
    RankedLabel,
    Recognition,
    UnknownLabelError,
    ViewResults,
)
from gwr.network import GWRNetwork, NetworkState, StepStats

__all__ = [
    "GWRConfig",
    "GWRNetwork",
    "LabelConflictError",
    "LabelInfo",
    "LearnResult",
    "Learner",
    "LearnerConfig",
    "NetworkState",
    "RankedLabel",
    "Recognition",
    "StepStats",
    "UnknownLabelError",
    "ViewResults",
]
