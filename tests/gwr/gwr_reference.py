"""The test oracle of gwr.network: a GWR applying the same rules in the same order, per node, in float64.

Written the way gwr-tb is (per-node Python loops, dense edge and age matrices), so that
``GWRNetwork``'s vectorised learning can be checked against it step for step. The benchmark's
baseline is not this but the peers' own rules (gwr/peers.py).
"""

from __future__ import annotations

import heapq
import math

import numpy as np


class ReferenceGWR:
    """A GWR written the way gwr-tb is: per-node Python loops, dense edge and age matrices, float64.

    It applies the same rules in the same order as ``gwr.network.GWRNetwork``, so the two can be
    checked against each other.
    """

    def __init__(
        self,
        a_t: float = 0.85,
        h_t: float = 0.1,
        eps_b: float = 0.1,
        eps_n: float = 0.01,
        tau_b: float = 0.3,
        tau_n: float = 0.1,
        kappa: float = 1.05,
        max_age: int = 600,
    ) -> None:
        self.a_t, self.h_t, self.eps_b, self.eps_n = a_t, h_t, eps_b, eps_n
        self.tau_b, self.tau_n, self.kappa, self.max_age = tau_b, tau_n, kappa, max_age
        self.weights = np.zeros((0, 0))
        self.habn = np.zeros(0)
        self.edges = np.zeros((0, 0))
        self.ages = np.zeros((0, 0))

    @property
    def num_nodes(self) -> int:
        return int(self.weights.shape[0])

    def find_bmus(self, x: np.ndarray) -> tuple[int, float, int]:
        distances = np.zeros(self.num_nodes)
        for i in range(self.num_nodes):
            distances[i] = np.linalg.norm(self.weights[i] - x)
        best = heapq.nsmallest(2, ((d, i) for i, d in enumerate(distances)))
        return best[0][1], best[0][0], best[1][1]

    def train(self, data: np.ndarray) -> None:
        for x in np.asarray(data, dtype=np.float64):
            self.step(x)

    def step(self, x: np.ndarray) -> None:
        if self.num_nodes < 2:
            self._add_node(x)
            return
        b, d_b, s = self.find_bmus(x)
        self._set_edge(b, s, 1)
        if math.exp(-d_b) < self.a_t and self.habn[b] < self.h_t:
            r = self._add_node((self.weights[b] + x) / 2.0)
            self._set_edge(r, b, 1)
            self._set_edge(r, s, 1)
            self._set_edge(b, s, 0)
        else:
            self.weights[b] += self.eps_b * self.habn[b] * (x - self.weights[b])
            for n in np.nonzero(self.edges[b])[0].tolist():
                self.weights[n] += self.eps_n * self.habn[n] * (x - self.weights[n])
        neighbours = np.nonzero(self.edges[b])[0]
        for n in neighbours.tolist():
            self.ages[b, n] += 1
            self.ages[n, b] += 1
        self.habn[b] += self.tau_b * (self.kappa * (1.0 - self.habn[b]) - 1.0)
        for n in neighbours.tolist():
            self.habn[n] += self.tau_n * (self.kappa * (1.0 - self.habn[n]) - 1.0)
        for n in neighbours.tolist():
            if self.ages[b, n] > self.max_age:
                self._set_edge(b, n, 0)
        self._remove_isolated(neighbours)

    def _add_node(self, weight: np.ndarray) -> int:
        n = self.num_nodes
        self.weights = (
            np.concatenate([self.weights.reshape(n, -1), weight[None, :]]) if n else weight[None, :]
        )
        self.habn = np.append(self.habn, 1.0)
        self.edges = np.pad(self.edges, ((0, 1), (0, 1)))
        self.ages = np.pad(self.ages, ((0, 1), (0, 1)))
        return n

    def _set_edge(self, i: int, j: int, value: int) -> None:
        self.edges[i, j] = self.edges[j, i] = value
        self.ages[i, j] = self.ages[j, i] = 0

    def _remove_isolated(self, candidates: np.ndarray) -> None:
        for n in sorted(candidates.tolist(), reverse=True):
            if not np.any(self.edges[n]):
                self.weights = np.delete(self.weights, n, axis=0)
                self.habn = np.delete(self.habn, n)
                self.edges = np.delete(np.delete(self.edges, n, axis=0), n, axis=1)
                self.ages = np.delete(np.delete(self.ages, n, axis=0), n, axis=1)
