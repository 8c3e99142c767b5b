"""One Grow-When-Required network (Marsland, Shapiro & Nehmzow 2002), vectorised with numpy.

Per input ``x`` (the order of the paper's algorithm):

1. the best and second-best matching nodes ``b, s`` (one distance computation against every node);
2. connect ``b`` and ``s`` (a new edge, or the existing one's age reset to 0);
3. activity ``a = exp(-||x - w_b||)``;
4. if ``a < a_T`` and ``h_b < h_T``: insert ``r`` at ``(w_b + x) / 2`` with edges ``r-b`` and ``r-s``
   and remove ``b-s``; otherwise move ``w_b += eps_b h_b (x - w_b)`` and each neighbour
   ``w_i += eps_n h_i (x - w_i)``;
5. age the edges of ``b`` by one;
6. habituate ``b`` and its neighbours, ``h += tau (kappa (1 - h) - 1)`` (Marsland's ``h(t)``,
   Euler step as in gwr-tb);
7. delete the edges of ``b`` older than ``max_age`` and the nodes left without any edge.

The network is initialised with the first two inputs. Weights are float32 rows of a preallocated
matrix that doubles when full; squared norms are cached so that ranking the nodes is one
matrix-vector product (``||w||^2 - 2 x.w``). Edges live in one small ``{neighbour: age}`` dict per
node: a node has a handful of neighbours, and per-step work on them in plain Python costs less than
the numpy calls an edge array needs (searching, masking, fancy indexing: ~20 small calls a step were
the cost at the sizes a class reaches; ``apprentice bench gwr`` compares with the public GWRs).
``edges``/``ages`` give the ``(E, 2)`` / ``(E,)`` arrays the memory stores. Nothing is random: the
same inputs in the same order give bit-identical networks.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gwr.config import GWRConfig, Metric

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float32]
IntArray = NDArray[np.int32]

_EPS = 1e-12


def node_distances(
    weights: FloatArray, weight_sq: FloatArray, queries: FloatArray, metric: Metric
) -> FloatArray:
    """Distances ``(n, m)`` of ``n`` node weights to ``m`` queries in one matrix product.

    ``weight_sq`` holds the cached squared norms of the weights. Euclidean distances come from
    ``||x||^2 + ||w||^2 - 2 x.w`` (clipped at 0 against rounding), cosine ones from ``1 - x.w / |x||w|``.
    Nodes are the rows (``W @ X.T``, not ``X @ W.T``): OpenBLAS runs this shape about twice as fast
    for a showing's few views, and per-class minima then reduce over contiguous row blocks.
    """
    dots = weights @ queries.T
    query_sq = np.einsum("ij,ij->i", queries, queries)
    if metric == "cosine":
        denom = np.sqrt(weight_sq)[:, None] * np.sqrt(query_sq)[None, :]
        np.maximum(denom, _EPS, out=denom)
        return (1.0 - dots / denom).astype(np.float32, copy=False)
    dots *= -2.0
    dots += weight_sq[:, None]
    dots += query_sq[None, :]
    np.maximum(dots, 0.0, out=dots)
    return np.sqrt(dots, out=dots)


def pairwise_distances(
    queries: FloatArray, weights: FloatArray, weight_sq: FloatArray, metric: Metric
) -> FloatArray:
    """Distances ``(m, n)`` of ``m`` queries to ``n`` node weights (see ``node_distances``)."""
    return node_distances(weights, weight_sq, queries, metric).T


@dataclass(frozen=True)
class NetworkState:
    """A network's arrays: what the perceptual memory stores and restores.

    ``novelty_*`` summarise the distance of every learned input to its winner *before* the update;
    ``showing_*`` the median such distance over whole showings (recorded by the learner before it learns a
    showing into an existing network): how far a new showing of this class lands, the open-set scale.
    """

    weights: FloatArray
    habituation: FloatArray
    edges: IntArray
    ages: IntArray
    samples: int
    novelty_count: int
    novelty_sum: float
    novelty_sq_sum: float
    showing_count: int = 0
    showing_sum: float = 0.0


@dataclass(frozen=True)
class StepStats:
    """What one call of ``GWRNetwork.learn`` changed."""

    samples: int
    inserted: int
    removed_nodes: int
    removed_edges: int


class GWRNetwork:
    """A Grow-When-Required network over fixed-length float32 feature vectors."""

    def __init__(self, dim: int, config: GWRConfig | None = None) -> None:
        if dim < 1:
            raise ValueError(f"dim must be positive, got {dim}")
        self.config = config or GWRConfig()
        self.dim = dim
        capacity = self.config.initial_capacity
        self._w = np.zeros((capacity, dim), dtype=np.float32)
        self._sq = np.zeros(capacity, dtype=np.float32)
        self._h = np.zeros(capacity, dtype=np.float32)
        self._n = 0
        self._adj: list[dict[int, int]] = []
        self._ne = 0
        self.samples = 0
        self._nov_count = 0
        self._nov_sum = 0.0
        self._nov_sq = 0.0
        self._show_count = 0
        self._show_sum = 0.0

    # ----------------------------------------------------------------- state

    @classmethod
    def from_state(cls, state: NetworkState, config: GWRConfig | None = None) -> GWRNetwork:
        """Rebuild a network from stored arrays; ``ValueError`` when they are inconsistent."""
        weights = np.asarray(state.weights)
        if weights.ndim != 2 or weights.shape[1] < 1:
            raise ValueError(f"weights must be a non-empty (n, d) matrix, got shape {weights.shape}")
        n, dim = weights.shape
        habituation = np.asarray(state.habituation)
        edges = np.asarray(state.edges).reshape(-1, 2)
        ages = np.asarray(state.ages).reshape(-1)
        if habituation.shape != (n,):
            raise ValueError(f"habituation has shape {habituation.shape}, expected ({n},)")
        if ages.shape[0] != edges.shape[0]:
            raise ValueError(f"{edges.shape[0]} edges but {ages.shape[0]} ages")
        if not (np.all(np.isfinite(weights)) and np.all(np.isfinite(habituation))):
            raise ValueError("weights and habituation must be finite")
        if edges.size and (edges.min() < 0 or edges.max() >= n or np.any(edges[:, 0] == edges[:, 1])):
            raise ValueError("edges must join two distinct existing nodes")
        if ages.size and ages.min() < 0:
            raise ValueError("edge ages must be non-negative")
        net = cls(dim, config)
        net._reserve_nodes(n)
        net._w[:n] = weights
        net._sq[:n] = np.einsum("ij,ij->i", net._w[:n], net._w[:n])
        net._h[:n] = habituation
        net._n = n
        net._adj = [{} for _ in range(n)]
        for (a, b), age in zip(edges.tolist(), ages.tolist(), strict=True):
            net._ne += b not in net._adj[a]
            net._adj[a][b] = net._adj[b][a] = int(age)
        net.samples = int(state.samples)
        net._nov_count = int(state.novelty_count)
        net._nov_sum = float(state.novelty_sum)
        net._nov_sq = float(state.novelty_sq_sum)
        net._show_count = int(state.showing_count)
        net._show_sum = float(state.showing_sum)
        return net

    def state(self) -> NetworkState:
        """Copies of the live arrays (safe to keep while the network goes on learning)."""
        return NetworkState(
            weights=self._w[: self._n].copy(),
            habituation=self._h[: self._n].copy(),
            edges=self.edges,
            ages=self.ages,
            samples=self.samples,
            novelty_count=self._nov_count,
            novelty_sum=self._nov_sum,
            novelty_sq_sum=self._nov_sq,
            showing_count=self._show_count,
            showing_sum=self._show_sum,
        )

    @property
    def n_nodes(self) -> int:
        return self._n

    @property
    def n_edges(self) -> int:
        return self._ne

    @property
    def weights(self) -> FloatArray:
        """Read-only view of the ``(n_nodes, dim)`` node weights."""
        view = self._w[: self._n]
        view.flags.writeable = False
        return view

    @property
    def weight_sq(self) -> FloatArray:
        """Cached squared norms of the node weights."""
        return self._sq[: self._n]

    @property
    def habituation(self) -> FloatArray:
        return self._h[: self._n].copy()

    @property
    def edges(self) -> IntArray:
        """``(E, 2)`` node pairs, the smaller index first, in node order."""
        pairs = [(a, b) for a, near in enumerate(self._adj) for b in near if a < b]
        return np.array(pairs, dtype=np.int32).reshape(-1, 2)

    @property
    def ages(self) -> IntArray:
        """The ages of ``edges``, in the same order."""
        return np.array(
            [age for a, near in enumerate(self._adj) for b, age in near.items() if a < b], dtype=np.int32
        )

    @property
    def novelty_scale(self) -> tuple[int, float]:
        """(count, root-mean-square) of the pre-update winner distances of the learned inputs."""
        if self._nov_count == 0:
            return 0, 0.0
        return self._nov_count, math.sqrt(self._nov_sq / self._nov_count)

    @property
    def novelty_mean(self) -> float:
        """Mean pre-update winner distance of the learned inputs (0 before any): how far apart the
        views it learned lay, the spread a view of an already seen scene has from its nodes."""
        return self._nov_sum / self._nov_count if self._nov_count else 0.0

    @property
    def showing_novelty(self) -> tuple[int, float]:
        """(count, mean) of the recorded showing distances (see ``record_showing``)."""
        if self._show_count == 0:
            return 0, 0.0
        return self._show_count, self._show_sum / self._show_count

    def record_showing(self, samples: ArrayLike) -> float:
        """Record how far a showing lands before it is learned: median over its views of the distance to
        the nearest node (the statistic recognition fuses). Returns it; needs at least one node."""
        if self._n == 0:
            raise ValueError("an empty network has no distance to record")
        distance = float(np.median(self.distances(samples).min(axis=1)))
        self._show_count += 1
        self._show_sum += distance
        return distance

    def neighbours(self, node: int) -> IntArray:
        """Indices of the nodes joined to ``node`` by an edge."""
        return np.array(list(self._adj[node]), dtype=np.int32)

    def distances(self, queries: ArrayLike) -> FloatArray:
        """Distances ``(m, n_nodes)`` of ``m`` queries to every node."""
        queries = np.ascontiguousarray(queries, dtype=np.float32).reshape(-1, self.dim)
        return pairwise_distances(queries, self._w[: self._n], self._sq[: self._n], self.config.metric)

    # -------------------------------------------------------------- learning

    def learn(self, samples: ArrayLike) -> StepStats:
        """Feed the rows of ``samples`` (``(m, dim)``) to the network one after the other."""
        data = np.ascontiguousarray(samples, dtype=np.float32)
        if data.ndim == 1:
            data = data[None, :]
        if data.ndim != 2 or data.shape[1] != self.dim:
            raise ValueError(f"samples must have shape (m, {self.dim}), got {np.shape(samples)}")
        if not np.all(np.isfinite(data)):
            raise ValueError("samples must be finite (no NaN or inf)")
        inserted = removed_nodes = removed_edges = 0
        for x in data:
            ins, rn, re = self._step(x)
            inserted += ins
            removed_nodes += rn
            removed_edges += re
        return StepStats(len(data), inserted, removed_nodes, removed_edges)

    def _step(self, x: FloatArray) -> tuple[int, int, int]:
        self.samples += 1
        if self._n < 2:
            if self._n == 1:
                self._record_novelty(self._distance_to(0, x))
            self._add_node(x)
            return 0, 0, 0
        b, s = self._two_best(x)
        diff = x - self._w[b]
        d_b = math.sqrt(float(diff @ diff)) if self.config.metric == "euclidean" else self._distance_to(b, x)
        self._record_novelty(d_b)
        self._connect(b, s)
        cfg = self.config
        room = cfg.max_nodes is None or self._n < cfg.max_nodes
        insert = math.exp(-d_b) < cfg.activity_threshold and self._h[b] < cfg.firing_threshold and room
        if insert:
            r = self._add_node(0.5 * (self._w[b] + x))
            self._connect(r, b)
            self._connect(r, s)
            self._disconnect(b, s)
        near = self._adj[b]
        neighbours = list(near)
        if not insert:
            self._move_winner(b, diff, cfg.eps_b * float(self._h[b]))
            self._move(neighbours, x, cfg.eps_n)
        h = self._h
        hb = float(h[b])
        h[b] = hb + cfg.tau_b * (cfg.kappa * (1.0 - hb) - 1.0)
        old = []
        for k in neighbours:
            age = near[k] + 1
            near[k] = self._adj[k][b] = age
            if age > cfg.max_age:
                old.append(k)
            hk = float(h[k])
            h[k] = hk + cfg.tau_n * (cfg.kappa * (1.0 - hk) - 1.0)
        removed_nodes = self._prune(b, old) if old else 0
        return int(insert), removed_nodes, len(old)

    def _two_best(self, x: FloatArray) -> tuple[int, int]:
        """The best and second-best nodes: one matrix-vector product ranks them all."""
        n = self._n
        w = self._w[:n]
        if self.config.metric == "euclidean":
            rank = self._sq[:n] - 2.0 * (w @ x)  # ||x||^2 is the same for every node
        else:
            rank = node_distances(w, self._sq[:n], x[None, :], "cosine")[:, 0]
        first = int(rank.argmin())
        rank[first] = np.inf  # rank is a fresh array: the second best is the next minimum
        return first, int(rank.argmin())

    def _distance_to(self, node: int, x: FloatArray) -> float:
        """Exact distance to one node (the expansion used for ranking loses precision near 0)."""
        w = self._w[node]
        if self.config.metric == "cosine":
            denom = max(float(np.linalg.norm(w)) * float(np.linalg.norm(x)), _EPS)
            return 1.0 - float(np.dot(w, x)) / denom
        return float(np.linalg.norm(x - w))

    def _record_novelty(self, distance: float) -> None:
        self._nov_count += 1
        self._nov_sum += distance
        self._nov_sq += distance * distance

    def _move_winner(self, node: int, diff: FloatArray, rate: float) -> None:
        row = self._w[node]
        row += rate * diff
        self._sq[node] = float(row @ row)

    def _move(self, nodes: list[int], x: FloatArray, eps: float) -> None:
        if len(nodes) <= 4:  # row views in a loop beat fancy indexing for a few neighbours
            for k in nodes:
                self._move_winner(k, x - self._w[k], eps * float(self._h[k]))
            return
        index = np.array(nodes)
        rows = self._w[index]
        rows += (eps * self._h[index])[:, None] * (x[None, :] - rows)
        self._w[index] = rows
        self._sq[index] = np.einsum("ij,ij->i", rows, rows)

    # ------------------------------------------------------------ structure

    def _add_node(self, weight: FloatArray) -> int:
        self._reserve_nodes(self._n + 1)
        index = self._n
        self._w[index] = weight
        self._sq[index] = float(np.dot(self._w[index], self._w[index]))
        self._h[index] = 1.0
        self._adj.append({})
        self._n += 1
        return index

    def _reserve_nodes(self, needed: int) -> None:
        capacity = self._w.shape[0]
        if needed <= capacity:
            return
        while capacity < needed:
            capacity *= 2
        for name in ("_w", "_sq", "_h"):
            old = getattr(self, name)
            grown = np.zeros((capacity, *old.shape[1:]), dtype=old.dtype)
            grown[: self._n] = old[: self._n]
            setattr(self, name, grown)

    def _connect(self, a: int, b: int) -> None:
        """Create the edge a-b with age 0, or reset its age to 0 when it exists."""
        self._ne += b not in self._adj[a]
        self._adj[a][b] = self._adj[b][a] = 0

    def _disconnect(self, a: int, b: int) -> None:
        if self._adj[a].pop(b, None) is not None:
            del self._adj[b][a]
            self._ne -= 1

    def _prune(self, node: int, old: list[int]) -> int:
        """Remove the edges node-k (k in ``old``), then the nodes that no edge reaches any more."""
        for k in old:
            self._disconnect(node, k)
        isolated = sorted((v for v in {node, *old} if not self._adj[v]), reverse=True)
        for v in isolated:
            self._remove_node(v)
        if isolated:
            logger.debug("removed %d isolated node(s), %d left", len(isolated), self._n)
        return len(isolated)

    def _remove_node(self, node: int) -> None:
        """Delete an isolated node by moving the last node into its row (O(dim), not O(n dim))."""
        last = self._n - 1
        if node != last:
            self._w[node] = self._w[last]
            self._sq[node] = self._sq[last]
            self._h[node] = self._h[last]
            moved = self._adj[last]
            self._adj[node] = moved
            for k in moved:
                near = self._adj[k]
                near[node] = near.pop(last)
        self._adj.pop()
        self._n -= 1


def merge_networks(first: GWRNetwork, second: GWRNetwork) -> GWRNetwork:
    """One network holding both node sets (no edges between them): merging two labels' knowledge."""
    if first.dim != second.dim:
        raise ValueError(f"cannot merge networks of dimension {first.dim} and {second.dim}")
    a, b = first.state(), second.state()
    merged = NetworkState(
        weights=np.concatenate([a.weights, b.weights]),
        habituation=np.concatenate([a.habituation, b.habituation]),
        edges=np.concatenate([a.edges, b.edges + a.weights.shape[0]]).astype(np.int32),
        ages=np.concatenate([a.ages, b.ages]),
        samples=a.samples + b.samples,
        novelty_count=a.novelty_count + b.novelty_count,
        novelty_sum=a.novelty_sum + b.novelty_sum,
        novelty_sq_sum=a.novelty_sq_sum + b.novelty_sq_sum,
        showing_count=a.showing_count + b.showing_count,
        showing_sum=a.showing_sum + b.showing_sum,
    )
    return GWRNetwork.from_state(merged, first.config)
