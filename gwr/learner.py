"""Per-class learner and recogniser: one GWR network per label, open-set, multi-view fusion.

This is the paper's learning and recognition module (Part et al., Sec. III-C 3) over plain numpy
feature arrays, independent of any backbone or storage:

* ``learn(label, features)`` feeds the views of one showing (``(n, d)``) to that label's network,
  creating it on the first labelled view (each class has its own network, so classes do not
  interfere: the paper's argument against catastrophic forgetting).
* ``recognize(features)`` measures the distance of every view to every node of every network in one
  matrix product over all nodes stacked (cached until the knowledge changes), takes each class's
  nearest node, fuses the views and decides known / unknown.

**Open set.** Before a showing is learned into an existing network, the learner records its median
distance (over the views, to the nearest node): how far a *new* showing of this class lands from what
the class already knew. Recognition fuses the same statistic for the query, so a query's *score* is
its fused distance to the nearest class divided by that class's mean showing distance: about 1 for a
new showing of a known object, above ``unknown_threshold`` for an *unknown* one. A class seen in few
showings has its scale shrunk towards the median over the classes (worth ``prior_weight`` showings),
or towards ``prior_scale`` while no class has been shown twice. **Known objects stay known**: a
class's scale is never below ``fit_floor`` times the mean distance between the views it learned (a
class shown once would otherwise borrow the scale of other, better-known classes and turn away more
views of the very scene it was just taught on).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gwr.config import LearnerConfig
from gwr.network import FloatArray, GWRNetwork, merge_networks, node_distances

logger = logging.getLogger(__name__)

_CHUNK_ELEMENTS = 1 << 24
"""Queries are processed in blocks so that one block's distance matrix stays ~64 MB."""


class UnknownLabelError(LookupError):
    """The label (or alias) is not known to the learner."""


class LabelConflictError(ValueError):
    """The requested name is already taken by another label or alias."""


@dataclass(frozen=True)
class LearnResult:
    """What one learning episode did to its label's network."""

    label: str
    created: bool
    views: int
    inserted: int
    removed_nodes: int
    nodes: int


@dataclass(frozen=True)
class RankedLabel:
    """One class in a recognition ranking: fused distance, score (distance / the class's scale), votes."""

    label: str
    distance: float
    score: float
    votes: int


@dataclass(frozen=True)
class Recognition:
    """The fused answer for one showing.

    ``label`` is the best guess (``None`` only when nothing has been learned); ``known`` says whether
    it passed the open-set rule. ``confidence`` is the fraction of views whose own nearest class is
    ``label``; ``margin`` is ``1 - d_best / d_second`` over the fused class distances (1 with one class).
    """

    label: str | None
    known: bool
    distance: float
    score: float
    confidence: float
    margin: float
    ranking: tuple[RankedLabel, ...]
    view_labels: tuple[str, ...]


@dataclass(frozen=True)
class ViewResults:
    """Per-view nearest class without fusion (for evaluations over many single views)."""

    labels: tuple[str, ...]
    distances: FloatArray
    scores: FloatArray
    known: NDArray[np.bool_]


@dataclass(frozen=True)
class LabelInfo:
    """One known class, for listings."""

    label: str
    aliases: tuple[str, ...]
    nodes: int
    edges: int
    views: int
    episodes: int


@dataclass
class _Stack:
    """All nodes of all networks in one matrix, with the row where each class starts."""

    labels: list[str]
    weights: FloatArray
    weight_sq: FloatArray
    offsets: NDArray[np.intp]
    scales: NDArray[np.float64]


def normalize_label(label: str) -> str:
    """Canonical text of a label: trimmed, inner whitespace collapsed, case-folded."""
    text = " ".join(str(label).split()).casefold()
    if not text:
        raise ValueError("a label must contain at least one non-blank character")
    return text


class Learner:
    """One GWR network per class, with open-set multi-view recognition (see the module docstring)."""

    def __init__(self, config: LearnerConfig | None = None, dim: int | None = None) -> None:
        self.config = config or LearnerConfig()
        self.dim = dim
        self._networks: dict[str, GWRNetwork] = {}
        self._aliases: dict[str, str] = {}
        self._episodes: dict[str, int] = {}
        self._stack: _Stack | None = None

    # ----------------------------------------------------------- features

    def prepare(self, features: ArrayLike) -> FloatArray:
        """Validate ``(n, d)`` features and apply the configured normalisation (float32 copy)."""
        data = np.array(features, dtype=np.float32, copy=True)
        if data.ndim == 1:
            data = data[None, :]
        if data.ndim != 2 or data.shape[0] == 0 or data.shape[1] == 0:
            raise ValueError(f"features must be a non-empty (n, d) array, got shape {np.shape(features)}")
        if self.dim is not None and data.shape[1] != self.dim:
            raise ValueError(f"features have {data.shape[1]} dimensions, this learner uses {self.dim}")
        if not np.all(np.isfinite(data)):
            raise ValueError("features must be finite (no NaN or inf)")
        if self.config.normalization == "l2":
            norms = np.linalg.norm(data, axis=1, keepdims=True)
            if np.any(norms == 0.0) or not np.all(np.isfinite(norms)):  # 3e38 overflows to inf
                raise ValueError("a zero or overflowing feature vector cannot be L2-normalised")
            data /= norms
        return data

    # ----------------------------------------------------------- learning

    def learn(self, label: str, features: ArrayLike) -> LearnResult:
        """Learn one showing (``(n, d)`` views) of ``label`` (or one of its aliases)."""
        data = self.prepare(features)
        key = self.resolve(label, missing_ok=True)
        created = key not in self._networks
        if created:
            self._networks[key] = GWRNetwork(data.shape[1], self.config.gwr)
            self._episodes[key] = 0
            self.dim = data.shape[1]
        network = self._networks[key]
        if not created:
            network.record_showing(data)
        inserted = removed = 0
        for _ in range(self.config.epochs):
            stats = network.learn(data)
            inserted += stats.inserted
            removed += stats.removed_nodes
        self._episodes[key] += 1
        self._stack = None
        return LearnResult(key, created, data.shape[0], inserted, removed, network.n_nodes)

    # -------------------------------------------------------- recognition

    def recognize(self, features: ArrayLike) -> Recognition:
        """Fuse the views of one showing into a label, a known/unknown decision and a confidence."""
        data = self.prepare(features)
        if not self._networks:
            return Recognition(None, False, math.inf, math.inf, 0.0, 0.0, (), ())
        stack = self._stacked()
        dist = self._class_distances(data, stack)
        nearest = dist.argmin(axis=1)
        view_labels = tuple(stack.labels[i] for i in nearest)
        ratios = dist / stack.scales[None, :]
        view_ok = ratios[np.arange(len(nearest)), nearest] <= self.config.unknown_threshold
        votes = np.bincount(nearest[view_ok], minlength=len(stack.labels))
        fused = np.median(dist, axis=0)
        if self.config.fusion == "vote":
            order = np.lexsort((fused, -votes))
            best = int(order[0])
            known = bool(2 * votes[best] >= len(nearest))
        else:
            order = np.argsort(fused, kind="stable")
            best = int(order[0])
            known = bool(fused[best] / stack.scales[best] <= self.config.unknown_threshold)
        ranking = tuple(
            RankedLabel(stack.labels[i], float(fused[i]), float(fused[i] / stack.scales[i]), int(votes[i]))
            for i in order
        )
        margin = 1.0 if len(order) == 1 else 1.0 - float(fused[best]) / max(float(fused[order[1]]), 1e-12)
        return Recognition(
            label=stack.labels[best],
            known=known,
            distance=float(fused[best]),
            score=float(fused[best] / stack.scales[best]),
            confidence=float(np.mean(nearest == best)),
            margin=margin,
            ranking=ranking,
            view_labels=view_labels,
        )

    def classify(self, features: ArrayLike) -> ViewResults:
        """Nearest class of every view on its own, with distance and open-set score."""
        data = self.prepare(features)
        if not self._networks:
            raise UnknownLabelError("nothing has been learned yet")
        stack = self._stacked()
        dist = self._class_distances(data, stack)
        nearest = dist.argmin(axis=1)
        best = dist[np.arange(len(nearest)), nearest].astype(np.float32)
        scores = (best / stack.scales[nearest]).astype(np.float32)
        labels = tuple(stack.labels[i] for i in nearest)
        return ViewResults(labels, best, scores, scores <= self.config.unknown_threshold)

    def _class_distances(self, data: FloatArray, stack: _Stack) -> NDArray[np.float32]:
        """``(n, classes)``: each view's distance to the nearest node of each class."""
        rows = max(1, _CHUNK_ELEMENTS // max(1, stack.weights.shape[0]))
        blocks = []
        for start in range(0, data.shape[0], rows):
            block = data[start : start + rows]
            d = node_distances(stack.weights, stack.weight_sq, block, self.config.gwr.metric)
            blocks.append(np.minimum.reduceat(d, stack.offsets, axis=0).T)
        return np.concatenate(blocks)

    def _stacked(self) -> _Stack:
        if self._stack is None:
            labels = list(self._networks)
            nets = [self._networks[k] for k in labels]
            sizes = np.array([n.n_nodes for n in nets])
            offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.intp)
            if len(nets) == 1:
                weights, weight_sq = nets[0].weights, nets[0].weight_sq
            else:
                weights = np.concatenate([n.weights for n in nets])
                weight_sq = np.concatenate([n.weight_sq for n in nets])
            scales = self._scales(nets)
            self._stack = _Stack(labels, weights, weight_sq, offsets, scales)
        return self._stack

    def _scales(self, nets: list[GWRNetwork]) -> NDArray[np.float64]:
        """Each class's open-set scale: its mean showing distance, shrunk towards the classes' median."""
        stats = [n.showing_novelty for n in nets]
        measured = [mean for count, mean in stats if count > 0]
        prior = float(np.median(measured)) if measured else self.config.prior_scale
        w0 = self.config.prior_weight
        scales = [(count * mean + w0 * prior) / max(count + w0, 1e-12) for count, mean in stats]
        # known objects stay known: never below the spread of the class's own learned views
        floors = [self.config.fit_floor * n.novelty_mean for n in nets]
        return np.maximum(np.maximum(np.array(scales, dtype=np.float64), floors), 1e-6)

    # ------------------------------------------------------------- labels

    def resolve(self, label: str, missing_ok: bool = False) -> str:
        """The canonical label that ``label`` (a label or an alias) names."""
        key = normalize_label(label)
        key = self._aliases.get(key, key)
        if not missing_ok and key not in self._networks:
            raise UnknownLabelError(f"unknown label {label!r}")
        return key

    def __contains__(self, label: object) -> bool:
        if not isinstance(label, str):
            return False
        try:
            self.resolve(label)
        except (UnknownLabelError, ValueError):
            return False
        return True

    def __len__(self) -> int:
        return len(self._networks)

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._networks))

    def labels(self) -> list[LabelInfo]:
        """Every class with its aliases and sizes, in the order they were first learned."""
        return [
            LabelInfo(
                label=key,
                aliases=tuple(sorted(a for a, k in self._aliases.items() if k == key)),
                nodes=net.n_nodes,
                edges=net.n_edges,
                views=net.samples,
                episodes=self._episodes[key],
            )
            for key, net in self._networks.items()
        ]

    def network(self, label: str) -> GWRNetwork:
        """The live network of a label (read it; learning goes through ``learn`` to keep caches right)."""
        return self._networks[self.resolve(label)]

    def episodes(self, label: str) -> int:
        return self._episodes[self.resolve(label)]

    def aliases(self) -> dict[str, str]:
        """alias -> canonical label."""
        return dict(self._aliases)

    def forget(self, label: str) -> str:
        """Drop a class and its aliases; returns the canonical label that was forgotten."""
        key = self.resolve(label)
        del self._networks[key]
        del self._episodes[key]
        self._aliases = {a: k for a, k in self._aliases.items() if k != key}
        self._stack = None
        return key

    def alias(self, alias: str, label: str) -> str:
        """Make ``alias`` another name of ``label``; returns the canonical label."""
        key = self.resolve(label)
        name = normalize_label(alias)
        if name == key or self._aliases.get(name) == key:
            return key
        if name in self._networks or name in self._aliases:
            raise LabelConflictError(f"{alias!r} already names another label (merge them instead)")
        self._aliases[name] = key
        return key

    def rename(self, label: str, new_label: str) -> str:
        """Give a class a new canonical name; the old name stays as an alias."""
        key = self.resolve(label)
        name = normalize_label(new_label)
        if name == key:
            return key
        if name in self._networks or (name in self._aliases and self._aliases[name] != key):
            raise LabelConflictError(f"{new_label!r} already names another label (merge them instead)")
        self._aliases.pop(name, None)
        self._networks = {(name if k == key else k): n for k, n in self._networks.items()}
        self._episodes = {(name if k == key else k): e for k, e in self._episodes.items()}
        self._aliases = {a: (name if k == key else k) for a, k in self._aliases.items()}
        self._aliases[key] = name
        self._stack = None
        return name

    def merge(self, source: str, target: str) -> str:
        """Fold ``source`` into ``target`` (synonyms learned apart): nodes united, source becomes an alias."""
        src, dst = self.resolve(source), self.resolve(target)
        if src == dst:
            return dst
        self._networks[dst] = merge_networks(self._networks[dst], self._networks[src])
        self._episodes[dst] += self._episodes[src]
        del self._networks[src]
        del self._episodes[src]
        self._aliases = {a: (dst if k == src else k) for a, k in self._aliases.items()}
        self._aliases[src] = dst
        self._stack = None
        return dst

    # ---------------------------------------------------- restoring state

    def absorb(self, label: str, network: GWRNetwork, episodes: int) -> str:
        """Add a network to ``label``: merged with the existing one, or as a new class (imports)."""
        key = self.resolve(label, missing_ok=True)
        if key not in self._networks:
            self.restore(key, network, episodes)
            return key
        if network.dim != self._networks[key].dim:
            raise ValueError(f"network has {network.dim} dimensions, this learner uses {self.dim}")
        self._networks[key] = merge_networks(self._networks[key], network)
        self._episodes[key] += episodes
        self._stack = None
        return key

    def restore(self, label: str, network: GWRNetwork, episodes: int, aliases: tuple[str, ...] = ()) -> None:
        """Install a stored network (used by the perceptual memory when loading)."""
        key = normalize_label(label)
        if self.dim is not None and network.dim != self.dim:
            raise ValueError(f"network has {network.dim} dimensions, this learner uses {self.dim}")
        self.dim = network.dim
        self._networks[key] = network
        self._episodes[key] = episodes
        for alias in aliases:
            self._aliases[normalize_label(alias)] = key
        self._stack = None
