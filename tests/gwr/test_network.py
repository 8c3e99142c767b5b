"""Each rule of the Grow-When-Required network on small 2-D data."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from gwr_reference import ReferenceGWR
from scipy.spatial.distance import cdist

from gwr.config import GWRConfig
from gwr.network import GWRNetwork, NetworkState, merge_networks, pairwise_distances


def make(
    weights: list[list[float]],
    habituation: list[float],
    edges: list[tuple[int, int]],
    ages: list[int] | None = None,
    **config: Any,
) -> GWRNetwork:
    state = NetworkState(
        weights=np.array(weights, dtype=np.float32),
        habituation=np.array(habituation, dtype=np.float32),
        edges=np.array(edges, dtype=np.int32).reshape(-1, 2),
        ages=np.array(ages if ages is not None else [0] * len(edges), dtype=np.int32),
        samples=0,
        novelty_count=0,
        novelty_sum=0.0,
        novelty_sq_sum=0.0,
    )
    return GWRNetwork.from_state(state, GWRConfig(**config))


def edge_set(net: GWRNetwork) -> set[tuple[int, int]]:
    return {(int(a), int(b)) for a, b in net.edges}


def test_initialised_with_the_first_two_samples_and_no_edge() -> None:
    net = GWRNetwork(2)
    net.learn(np.array([[0.0, 0.0], [1.0, 2.0]]))
    assert net.n_nodes == 2
    np.testing.assert_array_equal(net.weights, [[0.0, 0.0], [1.0, 2.0]])
    np.testing.assert_array_equal(net.habituation, [1.0, 1.0])
    assert net.n_edges == 0


def test_the_two_best_nodes_get_connected_and_the_edge_aged_once() -> None:
    net = GWRNetwork(2, GWRConfig(activity_threshold=0.01))
    net.learn(np.array([[0.0, 0.0], [1.0, 0.0], [0.1, 0.0]]))
    assert edge_set(net) == {(0, 1)}
    np.testing.assert_array_equal(net.ages, [1])  # created with age 0, then aged as the winner's edge


def test_no_insertion_while_the_winner_is_untrained_even_if_activity_is_low() -> None:
    net = make([[0, 0], [1, 0]], [1.0, 1.0], [(0, 1)], activity_threshold=0.5)
    stats = net.learn(np.array([[0.0, 5.0]]))  # a = exp(-5) << a_T but h_b = 1 >= h_T
    assert stats.inserted == 0 and net.n_nodes == 2


def test_no_insertion_when_activity_is_high_even_if_the_winner_is_trained() -> None:
    net = make([[0, 0], [1, 0]], [0.01, 0.01], [(0, 1)], activity_threshold=0.5)
    stats = net.learn(np.array([[0.0, 0.1]]))  # a = exp(-0.1) = 0.90 > a_T
    assert stats.inserted == 0 and net.n_nodes == 2


def test_insertion_at_the_midpoint_rewires_the_edges() -> None:
    net = make([[0, 0], [1, 0]], [0.01, 0.01], [(0, 1)], activity_threshold=0.5)
    stats = net.learn(np.array([[0.0, 5.0]]))
    assert stats.inserted == 1 and net.n_nodes == 3
    np.testing.assert_allclose(net.weights[2], [0.0, 2.5])
    assert edge_set(net) == {(0, 2), (1, 2)}  # r-b and r-s, the old b-s removed
    # The new node starts at h = 1 and, as the winner's neighbour, habituates once with tau_n.
    assert net.habituation[2] == pytest.approx(1.0 - 0.1)
    np.testing.assert_allclose(net.weights[:2], [[0, 0], [1, 0]])  # nothing moved


def test_max_nodes_stops_insertion() -> None:
    net = make([[0, 0], [1, 0]], [0.01, 0.01], [(0, 1)], activity_threshold=0.5, max_nodes=2)
    assert net.learn(np.array([[0.0, 5.0]])).inserted == 0


def test_winner_and_neighbours_move_by_their_rates_times_their_counters() -> None:
    net = make([[0, 0], [4, 0], [9, 9]], [0.5, 0.8, 1.0], [(0, 1)], activity_threshold=0.01)
    x = np.array([0.0, 1.0])
    net.learn(x[None, :])
    np.testing.assert_allclose(net.weights[0], [0, 0] + 0.1 * 0.5 * (x - [0, 0]), rtol=1e-6)
    np.testing.assert_allclose(net.weights[1], [4, 0] + 0.01 * 0.8 * (x - [4, 0]), rtol=1e-6)
    np.testing.assert_allclose(net.weights[2], [9, 9])  # not a neighbour: untouched


@pytest.mark.parametrize("tau_b, tau_n", [(0.3, 0.1), (0.5, 0.2)])
def test_habituation_follows_marsland_curve(tau_b: float, tau_n: float) -> None:
    kappa = 1.05
    net = make([[0, 0], [100, 0]], [1.0, 1.0], [], tau_b=tau_b, tau_n=tau_n, kappa=kappa)
    floor = 1.0 - 1.0 / kappa
    previous = 1.0
    for n in range(1, 40):
        net.learn(np.array([[0.0, 0.0]]))  # node 0 wins every time with activity 1: no insertion
        h = net.habituation
        assert h[0] == pytest.approx(floor + (1 - floor) * (1 - tau_b * kappa) ** n, rel=1e-5)
        assert h[1] == pytest.approx(floor + (1 - floor) * (1 - tau_n * kappa) ** n, rel=1e-5)
        assert floor - 1e-6 < h[0] <= previous
        previous = h[0]
    assert net.habituation[0] == pytest.approx(floor, abs=1e-5)


def test_edges_of_the_winner_age_and_old_ones_are_pruned_with_their_isolated_node() -> None:
    # A wins every sample, C is second: A-C is refreshed, A-B ages; B-D is not the winner's edge.
    net = make(
        [[0, 0], [10, 0], [0, 9], [20, 0]],
        [1.0] * 4,
        [(0, 1), (0, 2), (1, 3)],
        activity_threshold=0.5,
        max_age=5,
    )
    for step in range(1, 6):
        net.learn(np.array([[0.0, 0.1]]))
        ages = {edge: int(age) for edge, age in zip(map(tuple, net.edges.tolist()), net.ages, strict=True)}
        assert ages[(0, 1)] == step and ages[(0, 2)] == 1 and ages[(1, 3)] == 0
    stats = net.learn(np.array([[0.0, 0.1]]))  # A-B reaches age 6 > 5: removed
    assert stats.removed_edges == 1 and stats.removed_nodes == 0  # B still has B-D
    assert net.n_nodes == 4 and net.n_edges == 2


def test_a_node_left_without_edges_is_removed() -> None:
    net = make(
        [[0, 0], [10, 0], [0, 9]], [1.0] * 3, [(0, 1), (0, 2)], [5, 0], activity_threshold=0.5, max_age=5
    )
    stats = net.learn(np.array([[0.0, 0.1]]))
    assert stats.removed_edges == 1 and stats.removed_nodes == 1
    assert net.n_nodes == 2
    # C (moved once as a neighbour) now sits in B's old row.
    np.testing.assert_allclose(net.weights[1], [0, 9 + 0.01 * (0.1 - 9)], rtol=1e-6)
    assert edge_set(net) == {(0, 1)}


def test_growth_on_a_stream_is_deterministic_and_keeps_a_valid_graph() -> None:
    rng = np.random.default_rng(3)
    data = rng.uniform(0, 4, size=(1500, 2))
    config = GWRConfig(activity_threshold=0.7, max_age=50, initial_capacity=2)
    first, second = GWRNetwork(2, config), GWRNetwork(2, config)
    stats = first.learn(data)
    second.learn(data)
    assert stats.inserted > 10
    np.testing.assert_array_equal(first.weights, second.weights)
    np.testing.assert_array_equal(first.habituation, second.habituation)
    np.testing.assert_array_equal(first.edges, second.edges)
    edges = first.edges
    assert edges.min() >= 0 and edges.max() < first.n_nodes and np.all(edges[:, 0] < edges[:, 1])
    assert len({tuple(e) for e in edges.tolist()}) == first.n_edges
    # The grown network quantises the square: every point has a node within the insertion radius-ish.
    assert cdist(data, first.weights).min(axis=1).mean() < 0.5


def test_matches_the_per_node_reference_loop() -> None:
    rng = np.random.default_rng(5)
    data = rng.normal(size=(400, 2)) * [1.0, 2.0]
    net = GWRNetwork(2, GWRConfig(activity_threshold=0.6, max_age=30))
    net.learn(data)
    reference = ReferenceGWR(a_t=0.6, max_age=30)
    reference.train(data)
    assert net.n_nodes == reference.num_nodes
    ours = net.weights[np.lexsort(net.weights.T)]
    theirs = reference.weights[np.lexsort(reference.weights.T)]
    np.testing.assert_allclose(ours, theirs, atol=1e-4)


def test_distances_match_scipy_for_both_metrics() -> None:
    rng = np.random.default_rng(1)
    w = rng.normal(size=(50, 8)).astype(np.float32)
    q = rng.normal(size=(7, 8)).astype(np.float32)
    sq = np.einsum("ij,ij->i", w, w)
    np.testing.assert_allclose(pairwise_distances(q, w, sq, "euclidean"), cdist(q, w), rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(pairwise_distances(q, w, sq, "cosine"), cdist(q, w, "cosine"), atol=1e-5)


def test_cosine_metric_uses_cosine_activity() -> None:
    net = make([[1, 0], [0, 1]], [0.01, 0.01], [(0, 1)], activity_threshold=0.9, metric="cosine")
    net.learn(np.array([[10.0, 0.5]]))  # cosine distance 0.0012: a = 0.999 > a_T, no insertion
    assert net.n_nodes == 2
    net.learn(np.array([[1.0, 1.2]]))  # cosine distance to [1,0]-ish ~0.36: a = 0.70 < a_T
    assert net.n_nodes == 3


def test_novelty_scale_records_pre_update_winner_distances() -> None:
    net = GWRNetwork(2)
    net.learn(np.array([[0.0, 0.0], [3.0, 4.0], [0.0, 1.0]]))
    count, rms = net.novelty_scale
    assert count == 2 and rms == pytest.approx(math.sqrt((25.0 + 1.0) / 2))


def test_state_round_trip_and_merge() -> None:
    rng = np.random.default_rng(2)
    net = GWRNetwork(2, GWRConfig(activity_threshold=0.7))
    net.learn(rng.uniform(size=(300, 2)) * 3)
    copy = GWRNetwork.from_state(net.state(), net.config)
    x = rng.uniform(size=(20, 2))
    net.learn(x)
    copy.learn(x)
    np.testing.assert_array_equal(net.weights, copy.weights)
    merged = merge_networks(net, copy)
    assert merged.n_nodes == 2 * net.n_nodes and merged.n_edges == 2 * net.n_edges
    assert merged.samples == 2 * net.samples


@pytest.mark.parametrize(
    "edges, message",
    [([(0, 5)], "existing"), ([(1, 1)], "distinct")],
)
def test_inconsistent_state_is_rejected(edges: list[tuple[int, int]], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        make([[0, 0], [1, 0]], [1.0, 1.0], edges)


def test_bad_samples_are_rejected() -> None:
    net = GWRNetwork(3)
    with pytest.raises(ValueError, match="shape"):
        net.learn(np.zeros((2, 4)))
    with pytest.raises(ValueError, match="finite"):
        net.learn(np.array([[0.0, np.nan, 1.0]]))
    assert net.n_nodes == 0


@pytest.mark.parametrize("field, value", [("activity_threshold", 1.5), ("kappa", 1.0), ("max_age", 0)])
def test_config_rejects_invalid_values(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        GWRConfig(**{field: value})  # type: ignore[arg-type]
