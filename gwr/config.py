"""Typed parameters of the Grow-When-Required networks and of the per-class recogniser.

The defaults follow the published values where there are any:

* Marsland, Shapiro & Nehmzow (2002), "A self-organising network that grows when required":
  habituation ``tau * dh/dt = kappa * (h0 - h) - S`` with ``h0 = S = 1``, ``kappa = 1.05``, and
  the learning rates ``eps_b = 0.1``, ``eps_n = 0.01`` (their experiments use 0.1 / 0.01 too).
* Parisi's public gwr-tb, which the paper's authors build on: ``h_T = 0.1``, ``tau_b = 0.3``,
  ``tau_n = 0.1`` (these are ``1/tau`` of Marsland's equation, i.e. the Euler step size),
  ``max_age = 600``, the new node at the midpoint of winner and input.

**Feature scale.** The activity ``a = exp(-||x - w_b||)`` depends on the scale of the features, so a
fixed insertion threshold ``a_T`` would mean something different for every backbone (a 2048-d ResNet
vector has a norm in the tens, a colour histogram one near 1). The learner therefore L2-normalises every
feature vector before it reaches a network (``normalization = "l2"``). On unit vectors
``||x - w||^2 = 2 - 2 cos(x, w)`` whatever the dimension, so ``a_T = 0.85`` always means "insert when the
input is further than ``-ln 0.85 = 0.163`` from the winner", i.e. a cosine similarity below ~0.987.
Backbones whose features all point one way (mean pairwise cosine near 1) should be standardised by the
feature extractor before normalisation, otherwise every input is "near" every node.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

Metric = Literal["euclidean", "cosine"]
Normalization = Literal["l2", "none"]
Fusion = Literal["median", "vote"]


@dataclass(frozen=True)
class GWRConfig:
    """Parameters of one GWR network (Marsland et al. 2002; defaults from gwr-tb where it has them)."""

    activity_threshold: float = 0.85
    """``a_T``: insert a node when the winner's activity is below this (and the winner is well trained)."""
    firing_threshold: float = 0.1
    """``h_T``: the winner counts as well trained once its firing counter has habituated below this."""
    eps_b: float = 0.1
    """Learning rate of the winner (scaled by its firing counter)."""
    eps_n: float = 0.01
    """Learning rate of the winner's topological neighbours."""
    tau_b: float = 0.3
    """Habituation step of the winner (``1/tau`` of Marsland's equation)."""
    tau_n: float = 0.1
    """Habituation step of the neighbours."""
    kappa: float = 1.05
    """Marsland's ``alpha``: the counter habituates towards ``1 - 1/kappa`` (0.048)."""
    max_age: int = 600
    """Edges older than this are removed, and nodes left without edges with them."""
    max_nodes: int | None = None
    """Stop inserting nodes beyond this size (``None``: no limit); nodes still adapt."""
    metric: Metric = "euclidean"
    """Distance between input and node weights: Euclidean (the paper) or cosine."""
    initial_capacity: int = 16
    """Preallocated rows; the arrays double whenever they fill up."""

    def __post_init__(self) -> None:
        if not 0.0 < self.activity_threshold < 1.0:
            raise ValueError(f"activity_threshold must lie in (0, 1), got {self.activity_threshold}")
        if not 0.0 < self.firing_threshold <= 1.0:
            raise ValueError(f"firing_threshold must lie in (0, 1], got {self.firing_threshold}")
        for name in ("eps_b", "eps_n", "tau_b", "tau_n"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must lie in [0, 1], got {value}")
        if self.kappa <= 1.0:
            raise ValueError(f"kappa must exceed 1 so that the counter stays positive, got {self.kappa}")
        if self.max_age < 1:
            raise ValueError(f"max_age must be at least 1, got {self.max_age}")
        if self.max_nodes is not None and self.max_nodes < 2:
            raise ValueError(f"max_nodes must be at least 2, got {self.max_nodes}")
        if self.metric not in ("euclidean", "cosine"):
            raise ValueError(f"metric must be 'euclidean' or 'cosine', got {self.metric!r}")
        if self.initial_capacity < 2:
            raise ValueError(f"initial_capacity must be at least 2, got {self.initial_capacity}")

    @property
    def insertion_distance(self) -> float:
        """The winner distance above which a well-trained winner triggers an insertion."""
        return -math.log(self.activity_threshold)


@dataclass(frozen=True)
class LearnerConfig:
    """Parameters of the per-class learner: the networks, the normalisation and the open-set rule."""

    gwr: GWRConfig = field(default_factory=GWRConfig)
    normalization: Normalization = "l2"
    """``l2`` makes ``a_T`` independent of the backbone's feature scale (see the module docstring)."""
    epochs: int = 1
    """Passes over each learning episode's views (1 = the online stream of the paper)."""
    unknown_threshold: float = 1.05
    """Open set: answer *unknown* when the fused distance to the nearest class exceeds this multiple of
    that class's open-set scale (see ``Learner``). Calibrated on the open-set protocol's trade-off
    curve for the default features (docs/FEATURES.md, "The open set"): 1.05 keeps COIL-100's known
    queries >= 0.95 accepted and right while >= 0.90 of never-taught ones are rejected, and the
    renders' simulated-teacher APA >= 0.90 (at 1.0 it falls below; at 1.1 COIL rejects < 0.90)."""
    prior_scale: float = 0.84
    """Open-set scale of a class while no class has a measured showing distance (normalised units), so
    ``unknown_threshold * prior_scale`` is the fused-distance cut-off of a class taught once. Calibrated
    with ``apprentice eval oneshot`` (``gwr.evaluation.one_showing``): each showing learned alone, every
    other showing recognised; the cut-off is the one that balances the worst of the four rates (same
    category accepted, other categories rejected) on real photographs (COIL-100) and on the renders
    together (docs/FEATURES.md has the curves). It is a property of the features' distance
    distribution: other features need their own (``apprentice eval oneshot --features NAME`` prints
    the equal-error cut-off)."""
    prior_weight: float = 1.0
    """How many showings the cross-class prior is worth when shrinking a young class's scale."""
    fit_floor: float = 1.0
    """A class's open-set scale is at least this times the mean pre-update distance of its learned
    views (``GWRNetwork.novelty_mean``): what keeps an object known on the scene it was taught on."""
    fusion: Fusion = "median"
    """Multi-view fusion: median per-class distance over the views (robust to a few occluded or
    mis-segmented views), or majority vote of the views that pass the open-set rule."""

    def __post_init__(self) -> None:
        if self.normalization not in ("l2", "none"):
            raise ValueError(f"normalization must be 'l2' or 'none', got {self.normalization!r}")
        if self.epochs < 1:
            raise ValueError(f"epochs must be at least 1, got {self.epochs}")
        if self.unknown_threshold <= 0.0:
            raise ValueError(f"unknown_threshold must be positive, got {self.unknown_threshold}")
        if self.prior_scale <= 0.0 or self.prior_weight < 0.0:
            raise ValueError("prior_scale must be positive and prior_weight non-negative")
        if self.fit_floor < 0.0:
            raise ValueError(f"fit_floor must be non-negative, got {self.fit_floor}")
        if self.fusion not in ("median", "vote"):
            raise ValueError(f"fusion must be 'median' or 'vote', got {self.fusion!r}")
