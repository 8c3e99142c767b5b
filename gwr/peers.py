"""The update rules of two public Python GWRs, re-implemented as the peers of ``apprentice bench gwr``
(bridge/benchmarks/gwr.py): ``peers`` compares learning with them, and :class:`ParisiGWR` is the
per-node loop baseline of ``speedup_vs_loop``. (The test oracle that applies *our* rules per node is
tests/gwr/gwr_reference.py; these are the peers' rules, not ours.)

Read, not copied (nothing is fetched at run time): the structure each peer pays for per input is
what is reproduced, with the project's parameters so that all three learn the same thing.

* :class:`ParisiGWR` follows giparisi/gwr-tb ``agwr.py`` (the code Part et al. build on): float64
  weights, a dense connectivity and a dense age matrix, one ``np.linalg.norm`` per node to find the
  two best, a Python scan for best/second-best, the whole age matrix incremented every step, the
  winner's neighbours updated in a loop; old edges pruned after each pass, isolated nodes removed at
  the end of training. (Its label histograms are left out: our networks are per class.)
* :class:`TsoyGWR` follows yurytsoy/gwr ``gwr.py``: nodes as objects with an id, connections in a
  ``{(id, id): age}`` dict, the firing counters stepped through precomputed habituation curves, only
  the second-best node moved with the winner, dangling nodes and old edges removed every step. Its
  activity divides the distance by ``sqrt(dim)``; here it is ``exp(-d)`` as in the others, so that the
  same ``a_T`` means the same network.
"""

from __future__ import annotations

import math

import numpy as np


class ParisiGWR:
    """gwr-tb's AssociativeGWR update rules (see the module docstring)."""

    def __init__(
        self, a_t: float = 0.85, h_t: float = 0.1, eps_b: float = 0.1, eps_n: float = 0.01, max_age: int = 600
    ) -> None:
        self.a_t, self.h_t, self.eps_b, self.eps_n, self.max_age = a_t, h_t, eps_b, eps_n, max_age
        self.tau_b, self.tau_n = 0.3, 0.1
        self.weights = np.zeros((0, 0))
        self.habn = np.zeros(0)
        self.edges = np.zeros((0, 0))
        self.ages = np.zeros((0, 0))

    @property
    def num_nodes(self) -> int:
        return int(self.weights.shape[0])

    def set_state(self, weights: np.ndarray, habn: np.ndarray, edges: np.ndarray) -> None:
        """Start from a given network (``edges``: pairs of node indices), all edges of age 0."""
        n = weights.shape[0]
        self.weights = weights.astype(np.float64)
        self.habn = habn.astype(np.float64)
        self.edges = np.zeros((n, n))
        self.ages = np.zeros((n, n))
        for i, j in edges.tolist():
            self.edges[i, j] = self.edges[j, i] = 1

    def recognize(self, x: np.ndarray) -> int:
        """The index of the best-matching node, found as gwr-tb does (one norm per node, a scan)."""
        x64 = np.asarray(x, dtype=np.float64)
        distances = np.zeros(self.num_nodes)
        for i in range(self.num_nodes):
            distances[i] = np.linalg.norm(self.weights[i] - x64)
        return self._best_two(distances)[0]

    def step(self, x: np.ndarray) -> None:
        """One learning step on one sample (a network of at least two nodes)."""
        self._step(np.asarray(x, dtype=np.float64))

    def train(self, data: np.ndarray) -> None:
        """One pass over ``data`` (a showing), then its end-of-pass and end-of-training pruning."""
        x64 = np.asarray(data, dtype=np.float64)
        start = 0
        if self.num_nodes == 0:
            self.weights = x64[:2].copy()
            self.habn = np.ones(2)
            self.edges = np.ones((2, 2))
            self.ages = np.zeros((2, 2))
            start = 2
        for x in x64[start:]:
            self._step(x)
        self._remove_old_edges()
        self._remove_isolated()

    def _step(self, x: np.ndarray) -> None:
        distances = np.zeros(self.num_nodes)
        for i in range(self.num_nodes):
            distances[i] = np.linalg.norm(self.weights[i] - x)
        b, s = self._best_two(distances)
        if math.exp(-distances[b]) < self.a_t and self.habn[b] < self.h_t:
            r = self.num_nodes
            self.weights = np.concatenate((self.weights, ((self.weights[b] + x) * 0.5)[None, :]))
            self.habn = np.append(self.habn, 1.0)
            self.ages += 1
            self.edges = np.pad(self.edges, ((0, 1), (0, 1)))
            self.ages = np.pad(self.ages, ((0, 1), (0, 1)))
            self.edges[b, s] = self.edges[s, b] = 0
            self.edges[b, r] = self.edges[r, b] = 1
            self.edges[r, s] = self.edges[s, r] = 1
            return
        self.habn[b] += self.tau_b * 1.05 * (1.0 - self.habn[b]) - self.tau_b
        self.weights[b] = self.weights[b] + (x - self.weights[b]) * self.eps_b * self.habn[b]
        self.ages += 1
        self.edges[b, s] = self.edges[s, b] = 1
        self.ages[b, s] = self.ages[s, b] = 0
        for n in np.nonzero(self.edges[b])[0]:
            self.weights[n] = self.weights[n] + (x - self.weights[n]) * self.eps_n * self.habn[n]
            self.habn[n] += self.tau_n * 1.05 * (1.0 - self.habn[n]) - self.tau_n

    @staticmethod
    def _best_two(dis: np.ndarray) -> tuple[int, int]:
        b, s = (0, 1) if dis[0] < dis[1] else (1, 0)
        for i in range(2, len(dis)):
            if dis[i] < dis[s]:
                if dis[i] < dis[b]:
                    s, b = b, i
                else:
                    s = i
        return b, s

    def _remove_old_edges(self) -> None:
        for i in range(self.num_nodes):
            for j in np.nonzero(self.edges[i])[0]:
                if self.ages[i, j] > self.max_age:
                    self.edges[i, j] = self.edges[j, i] = 0
                    self.ages[i, j] = self.ages[j, i] = 0

    def _remove_isolated(self) -> None:
        i = 0
        while i < self.num_nodes:
            if not np.any(self.edges[i]):
                self.weights = np.delete(self.weights, i, axis=0)
                self.habn = np.delete(self.habn, i)
                self.edges = np.delete(np.delete(self.edges, i, axis=0), i, axis=1)
                self.ages = np.delete(np.delete(self.ages, i, axis=0), i, axis=1)
            else:
                i += 1


class _Node:
    def __init__(self, node_id: int, weight: np.ndarray) -> None:
        self.id, self.w, self.firing_counter = node_id, weight, 1.0


class TsoyGWR:
    """yurytsoy/gwr's GWR update rules (see the module docstring)."""

    def __init__(
        self, a_t: float = 0.85, h_t: float = 0.1, eps_b: float = 0.1, eps_n: float = 0.01, max_age: int = 600
    ) -> None:
        self.a_t, self.h_t, self.eps_b, self.eps_n, self.max_age = a_t, h_t, eps_b, eps_n, max_age
        self.nodes: list[_Node] = []
        self.conns: dict[tuple[int, int], int] = {}
        # Marsland's closed-form habituation curve, sampled per step, for the winner and a neighbour
        steps = np.arange(100)
        self.winner_curve = 1.0 - (1.0 - np.exp(-1.05 * steps / 3.33)) / 1.05
        self.neighbour_curve = 1.0 - (1.0 - np.exp(-1.05 * steps / 14.3)) / 1.05

    @property
    def num_nodes(self) -> int:
        return len(self.nodes)

    def train(self, data: np.ndarray) -> None:
        xs = np.asarray(data, dtype=np.float64)
        start = 0
        if not self.nodes:
            self.nodes = [_Node(0, xs[0].copy()), _Node(1, xs[1].copy())]
            start = 2
        for x in xs[start:]:
            self._step(x)

    @staticmethod
    def _next(curve: np.ndarray, value: float) -> float:
        if value > curve[-1]:
            return float(curve[curve < value][0])
        return float(curve[-1])

    def _step(self, x: np.ndarray) -> None:
        first, second = self._best_two(x)
        key = (min(first.id, second.id), max(first.id, second.id))
        self.conns[key] = 0
        activity = math.exp(-float(np.linalg.norm(x - first.w)))
        if activity < self.a_t and first.firing_counter < self.h_t and second.firing_counter < self.h_t:
            new = _Node(1 + max(n.id for n in self.nodes), 0.5 * (first.w + x))
            self.nodes.append(new)
            self.conns[(first.id, new.id)] = 0
            self.conns[(second.id, new.id)] = 0
            del self.conns[key]
        else:
            first.w = first.w + self.eps_b * first.firing_counter * (x - first.w)
            second.w = second.w + self.eps_n * second.firing_counter * (x - second.w)
        first.firing_counter = self._next(self.winner_curve, first.firing_counter)
        for conn in self.conns:
            if first.id not in conn:
                continue
            self.conns[conn] += 1
            other = conn[0] if conn[1] == first.id else conn[1]
            for node in self.nodes:
                if node.id == other:
                    node.firing_counter = self._next(self.neighbour_curve, node.firing_counter)
                    break
        linked = {i for conn in self.conns for i in conn}
        self.nodes = [n for n in self.nodes if n.id in linked]
        self.conns = {c: age for c, age in self.conns.items() if age <= self.max_age}

    def _best_two(self, x: np.ndarray) -> tuple[_Node, _Node]:
        best = second = None
        d1 = d2 = math.inf
        for node in self.nodes:
            d = float(np.linalg.norm(x - node.w))
            if d < d1:
                second, d2, best, d1 = best, d1, node, d
            elif d < d2:
                second, d2 = node, d
        assert best is not None and second is not None
        return best, second
