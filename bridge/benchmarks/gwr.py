"""``apprentice bench gwr``: learning and recognition speed of the GWR networks, memory per node.

Figures (docs/LEARNING.md explains them):

* ``sizes``: per network size (1k, 10k, 100k nodes of 4096-d by default) the samples learned per
  second (one step against a network of that size) and recognition queries per second (one view,
  and one 30-view showing) against all nodes of 10 classes stacked;
* ``speedup_vs_loop``: the vectorised recognition against a plain per-node Python loop written like
  the public gwr-tb implementation (gwr/peers.py ``ParisiGWR``: its update rules and per-node loops),
  at the loop sizes; the learning speed-up is ``speedup_vs_loop_learn``;
* ``bandwidth_ratio``: node bytes scanned per second by one-view recognition on the largest size,
  over the bytes per second of a large numpy copy (read + write) measured in the same run;
* ``showing_ms``: learning one 30-view showing into a network, features excluded;
* ``peers``: learning a 30-view showing (the 6th of one object, 1792-d like the default features,
  ~30 nodes) with the project's learner and network vs the update rules of the public Python GWRs
  (giparisi/gwr-tb ``agwr.py``, yurytsoy/gwr; gwr/peers.py), same data and
  parameters, interleaved so that all see the same load; and their one-view recognition;
* ``bytes_per_node_sqlite`` / ``bytes_per_node_ram``.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

NAME = "gwr"
HELP = "GWR learning/recognition speed vs a per-node loop, memory bandwidth use, bytes per node"

_CLASSES = 10


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--dim", type=int, default=4096, help="feature dimension (default 4096)")
    parser.add_argument(
        "--sizes", default="1000,10000,100000", help="comma-separated total node counts (default 1k,10k,100k)"
    )
    parser.add_argument("--loop-size", type=int, default=1000, help="nodes for the per-node loop baseline")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--peer-dim", type=int, default=1792, help="feature dimension of the peer comparison (default 1792)"
    )
    parser.add_argument("--peers-only", action="store_true", help="only the peer comparison (seconds)")
    parser.add_argument(
        "--calibrate",
        action="store_true",
        help="instead of speed: measure the open-set rule on synthetic objects (held-out instances vs unseen"
        " classes) and the threshold that balances accepting the one and rejecting the other",
    )
    parser.add_argument(
        "--blas-threads",
        type=int,
        default=1,
        help="BLAS threads while measuring (default 1; 0 keeps the library default). On a shared machine"
        " one thread avoids worker wake-up stalls between the small per-sample products",
    )


def run(args: argparse.Namespace) -> dict[str, Any]:
    from threadpoolctl import threadpool_info, threadpool_limits

    limits = threadpool_limits(args.blas_threads) if args.blas_threads > 0 else None
    try:
        if args.calibrate:
            result = calibrate(seeds=3)
        elif args.peers_only:
            result = {"peers": peer_comparison(np.random.default_rng(args.seed), args.peer_dim)}
        else:
            result = _run(args)
    finally:
        if limits is not None:
            limits.restore_original_limits()
    result["blas_threads"] = args.blas_threads or max(i.get("num_threads", 1) for i in threadpool_info())
    return result


def _run(args: argparse.Namespace) -> dict[str, Any]:
    from gwr import GWRConfig, GWRNetwork, NetworkState

    rng = np.random.default_rng(args.seed)
    dim = args.dim
    sizes = sorted(int(s) for s in str(args.sizes).split(",") if s.strip())
    result: dict[str, Any] = {"dim": dim, "classes": _CLASSES, "sizes": {}}
    pool = _unit_rows(rng, 4096, dim)  # big networks repeat these rows: the speed does not depend on values

    def network(nodes: int) -> GWRNetwork:
        weights = pool[np.arange(nodes) % len(pool)]
        edges = np.stack([np.arange(nodes - 1), np.arange(1, nodes)], axis=1).astype(np.int32)
        state = NetworkState(
            weights=weights,
            habituation=rng.uniform(0.05, 1.0, nodes).astype(np.float32),
            edges=edges,
            ages=np.zeros(nodes - 1, dtype=np.int32),
            samples=nodes,
            novelty_count=nodes,
            novelty_sum=0.5 * nodes,
            novelty_sq_sum=0.25 * nodes,
        )
        return GWRNetwork.from_state(state, GWRConfig(initial_capacity=nodes + 64))

    for size in sizes:
        figures, ram = _measure_size(rng, size, dim, network)
        result["sizes"][str(size)] = figures
        # The largest size's (sizes are sorted): its matrix does not fit in any cache.
        result["bandwidth_ratio"] = figures["scan_gb_s"] / figures["copy_gb_s"]
        result["copy_bandwidth_gb_s"] = figures["copy_gb_s"]
        result["bytes_per_node_ram"] = ram
    result.update(_loop_comparison(rng, args.loop_size, dim))
    result["showing_ms"] = _showing_ms(rng, dim)
    result["peers"] = peer_comparison(rng, args.peer_dim)
    result["bytes_per_node_sqlite"] = _sqlite_per_node(rng, dim)
    result["targets"] = {"speedup_vs_loop": 50, "bandwidth_ratio": 0.5, "showing_ms": 50}
    return result


def _measure_size(
    rng: np.random.Generator, size: int, dim: int, network: Callable[[int], Any]
) -> tuple[dict[str, float], float]:
    """Learning and recognition speed with ``size`` nodes, and the RAM per node."""
    t_one, t_show, t_copy, stack_bytes, ram = _measure_recognition(rng, size, dim, network)
    big = network(size)
    samples = iter(_unit_rows(rng, 12, dim))
    t_learn = _best_time(lambda: big.learn(next(samples)), budget=3.0, repeats=12)
    figures = {
        "learn_samples_per_s": 1.0 / t_learn,
        "recognize_queries_per_s": 1.0 / t_one,
        "recognize_showing_views_per_s": 30.0 / t_show,
        "scan_gb_s": stack_bytes / t_one / 1e9,
        "copy_gb_s": 2.0 * stack_bytes / t_copy / 1e9,
    }
    return figures, ram


def _measure_recognition(
    rng: np.random.Generator, size: int, dim: int, network: Callable[[int], Any]
) -> tuple[float, float, float, int, float]:
    """Seconds per one-view query, per 30-view showing over 10 classes and per copy of as many bytes
    (interleaved, so that both see the same load); bytes scanned; RAM per node."""
    from gwr import Learner, LearnerConfig

    learner = Learner(LearnerConfig(), dim)
    for c in range(_CLASSES):
        learner.restore(f"class {c}", network(max(2, size // _CLASSES)), episodes=1)
    one = _unit_rows(rng, 1, dim)
    showing = _unit_rows(rng, 30, dim)
    learner.recognize(one)  # builds the stacked matrix outside the timing
    stack = learner._stacked().weights
    block = stack[: max(1, (256 << 20) // (4 * dim))]  # 256 MB (or all) of the matrix: beyond the caches
    copy = block.copy()  # allocated and faulted in before timing
    t_one = t_show = t_copy = math.inf
    deadline = time.perf_counter() + 6.0
    for _ in range(8):
        t_copy = min(t_copy, _seconds(np.copyto, copy, block))
        t_one = min(t_one, _seconds(learner.recognize, one))
        t_show = min(t_show, _seconds(learner.recognize, showing))
        if time.perf_counter() > deadline:
            break
    return t_one, t_show, t_copy * stack.nbytes / block.nbytes, int(stack.nbytes), _ram_per_node(learner)


def _unit_rows(rng: np.random.Generator, rows: int, dim: int) -> np.ndarray:
    data = rng.standard_normal((rows, dim), dtype=np.float32)
    data /= np.linalg.norm(data, axis=1, keepdims=True)
    return data


def _seconds(action: Callable[..., object], *args: Any) -> float:
    start = time.perf_counter()
    action(*args)
    return time.perf_counter() - start


def _best_time(action: Callable[[], object], budget: float, repeats: int = 20) -> float:
    """Fastest of up to ``repeats`` runs within ``budget`` seconds (the least disturbed by others)."""
    best = math.inf
    deadline = time.perf_counter() + budget
    for _ in range(repeats):
        start = time.perf_counter()
        action()
        best = min(best, time.perf_counter() - start)
        if time.perf_counter() > deadline:
            break
    return best


def _loop_comparison(rng: np.random.Generator, nodes: int, dim: int) -> dict[str, Any]:
    from gwr import GWRConfig, GWRNetwork, Learner, LearnerConfig, NetworkState
    from gwr.peers import ParisiGWR

    weights = _unit_rows(rng, nodes, dim)
    habn = rng.uniform(0.05, 1.0, nodes).astype(np.float32)
    edges = np.stack([np.arange(nodes - 1), np.arange(1, nodes)], axis=1).astype(np.int32)
    reference = ParisiGWR()
    reference.set_state(weights, habn, edges)
    state = NetworkState(weights, habn, edges, np.zeros(nodes - 1, np.int32), nodes, nodes, 0.5 * nodes, 0.25)
    fast = GWRNetwork.from_state(state, GWRConfig())
    learner = Learner(LearnerConfig(), dim)
    learner.restore("only", GWRNetwork.from_state(state, GWRConfig()), 1)
    queries = _unit_rows(rng, 30, dim)
    samples = _unit_rows(rng, 16, dim)
    learner.recognize(queries[:1])
    loop_query = fast_showing = fast_view = loop_learn = fast_learn = math.inf
    for i in range(8):  # interleaved, so that baseline and vectorised code see the same load
        loop_query = min(loop_query, _seconds(reference.recognize, queries[0]))
        fast_showing = min(fast_showing, _seconds(learner.recognize, queries) / len(queries))
        fast_view = min(fast_view, _seconds(learner.recognize, queries[:1]))
        loop_learn = min(loop_learn, _seconds(reference.step, samples[i].astype(np.float64)))
        fast_learn = min(fast_learn, _seconds(fast.learn, samples[8 + i]))
    return {
        "loop_nodes": nodes,
        "loop_recognize_queries_per_s": 1.0 / loop_query,
        "loop_learn_samples_per_s": 1.0 / loop_learn,
        "speedup_vs_loop": loop_query / fast_showing,
        "speedup_vs_loop_single_view": loop_query / fast_view,
        "speedup_vs_loop_learn": loop_learn / fast_learn,
    }


def _showing_ms(rng: np.random.Generator, dim: int) -> float:
    """Median time to learn one 30-view showing into a class that has already seen five."""
    from gwr import Learner

    learner = Learner(dim=dim)
    center = _unit_rows(rng, 1, dim)
    times = []
    for _ in range(6):
        views = center + 0.05 * _unit_rows(rng, 30, dim)
        start = time.perf_counter()
        learner.learn("object", views)
        times.append(time.perf_counter() - start)
    return float(np.median(times[1:]) * 1e3)


def peer_comparison(rng: np.random.Generator, dim: int, repeats: int = 7) -> dict[str, Any]:
    """ms to learn the 6th 30-view showing of one object, and to recognise one view, per implementation.

    Fresh networks per repeat, each fed the same five earlier showings first; the minimum over the
    interleaved repeats is reported (the least-disturbed run on a shared machine).
    """
    from gwr import GWRNetwork, Learner
    from gwr.peers import ParisiGWR, TsoyGWR

    raw = synthetic_objects(rng, 1, instance_spread=1.0, view_spread=1.5, dim=dim)[(0, 0)]
    showings = [raw + 0.05 * rng.standard_normal(raw.shape) for _ in range(6)]
    showings = [(s / np.linalg.norm(s, axis=1, keepdims=True)).astype(np.float32) for s in showings]

    def learner() -> Any:
        out = Learner(dim=dim)
        for s in showings[:5]:
            out.learn("object", s)
        return out

    def network() -> Any:
        out = GWRNetwork(dim)
        for s in showings[:5]:
            out.learn(s)
        return out

    def peer(kind: Callable[[], Any]) -> Callable[[], Any]:
        def build() -> Any:
            out = kind()
            for s in showings[:5]:
                out.train(s)
            return out

        return build

    makers: dict[str, tuple[Callable[[], Any], Callable[[Any], object]]] = {
        "apprentice_learner": (learner, lambda m: m.learn("object", showings[5])),
        "apprentice_network": (network, lambda m: m.learn(showings[5])),
        "gwr_tb_agwr": (peer(ParisiGWR), lambda m: m.train(showings[5])),
        "yurytsoy_gwr": (peer(TsoyGWR), lambda m: m.train(showings[5])),
    }
    best = {name: math.inf for name in makers}
    nodes: dict[str, int] = {}
    for _ in range(repeats):
        for name, (make, learn) in makers.items():
            model = make()
            best[name] = min(best[name], _seconds(learn, model))
            net = model.network("object") if name == "apprentice_learner" else model
            nodes[name] = int(getattr(net, "n_nodes", getattr(net, "num_nodes", 0)))
    ours = best["apprentice_learner"]
    return {
        "dim": dim,
        "views_per_showing": len(showings[5]),
        "showing_ms": {name: round(1e3 * t, 3) for name, t in best.items()},
        "nodes_after": nodes,
        "learner_vs_fastest_peer": round(min(best["gwr_tb_agwr"], best["yurytsoy_gwr"]) / ours, 2),
    }


def _ram_per_node(learner: Any) -> float:
    nodes = sum(info.nodes for info in learner.labels())
    buffers = sum(
        sum(getattr(learner.network(label), name).nbytes for name in ("_w", "_sq", "_h"))
        + sum(sys.getsizeof(near) for near in learner.network(label)._adj)
        for label in learner
    )
    stack = learner._stacked()
    shared = len(learner) == 1
    return (buffers + (0 if shared else stack.weights.nbytes + stack.weight_sq.nbytes)) / nodes


def _sqlite_per_node(rng: np.random.Generator, dim: int, nodes: int = 1000) -> float:
    from gwr import GWRConfig, GWRNetwork, NetworkState
    from gwr.memory import PerceptualMemory

    edges = np.stack([np.arange(nodes - 1), np.arange(1, nodes)], axis=1).astype(np.int32)
    state = NetworkState(
        _unit_rows(rng, nodes, dim),
        np.ones(nodes, np.float32),
        edges,
        np.zeros(nodes - 1, np.int32),
        0,
        0,
        0,
        0,
    )
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "memory.sqlite"
        with PerceptualMemory(path, backbone="bench", dim=dim) as memory:
            memory.absorb("object", GWRNetwork.from_state(state, GWRConfig()))
        size = sum(p.stat().st_size for p in Path(folder).iterdir())
    return size / nodes


def synthetic_objects(
    rng: np.random.Generator, classes: int, instance_spread: float, view_spread: float, dim: int = 256
) -> dict[tuple[int, int], np.ndarray]:
    """30 views of 3 instances per class: class centre, instance offset, views along a smooth path
    (an object turning in the hand), so that views of one showing are closer than two instances."""
    data = {}
    for k in range(classes):
        centre = rng.standard_normal(dim)
        for i in range(3):
            instance = centre + instance_spread * rng.standard_normal(dim)
            path = np.cumsum(rng.standard_normal((30, dim)), axis=0) / math.sqrt(30)
            jitter = 0.1 * rng.standard_normal((30, dim))
            data[(k, i)] = instance + view_spread * (path + jitter)
    return data


def calibrate(seeds: int = 3, known: int = 8, unseen: int = 4) -> dict[str, Any]:
    """Open-set scores of held-out instances of known classes and of unseen classes, over a grid of
    synthetic worlds (instance spread x view spread); AUROC and the balanced-accuracy threshold."""
    from sklearn.metrics import roc_auc_score

    from gwr import Learner

    worlds = []
    showing_distances: list[float] = []
    known_scores: list[float] = []
    unseen_scores: list[float] = []
    for instance_spread in (0.7, 1.0, 1.5, 2.0):
        for view_spread in (0.2, 0.4, 0.6):
            ks: list[float] = []
            us: list[float] = []
            correct = 0
            for seed in range(seeds):
                data = synthetic_objects(
                    np.random.default_rng(seed), known + unseen, instance_spread, view_spread
                )
                learner = Learner()
                for k in range(known):
                    for i in range(2):
                        learner.learn(f"object {k}", data[(k, i)])
                showing_distances += [learner.network(label).showing_novelty[1] for label in learner]
                for k in range(known):
                    result = learner.recognize(data[(k, 2)][::3])
                    correct += result.label == f"object {k}"
                    ks.append(result.score)
                us += [
                    learner.recognize(data[(k, i)][::3]).score
                    for k in range(known, known + unseen)
                    for i in range(3)
                ]
            worlds.append(
                {
                    "instance_spread": instance_spread,
                    "view_spread": view_spread,
                    "accuracy": correct / (known * seeds),
                    "auroc": float(roc_auc_score([0] * len(ks) + [1] * len(us), ks + us)),
                    "known_score_p95": float(np.quantile(ks, 0.95)),
                    "unseen_score_p05": float(np.quantile(us, 0.05)),
                }
            )
            known_scores += ks
            unseen_scores += us
    k_arr, u_arr = np.array(known_scores), np.array(unseen_scores)
    grid = np.round(np.arange(0.5, 3.0, 0.01), 2)
    balanced = np.array([(np.mean(k_arr <= t) + np.mean(u_arr > t)) / 2 for t in grid])
    best = float(np.round(np.mean(grid[balanced >= balanced.max() - 1e-9]), 2))  # centre of the plateau
    return {
        "worlds": worlds,
        "auroc": float(roc_auc_score([0] * len(k_arr) + [1] * len(u_arr), np.concatenate([k_arr, u_arr]))),
        "best_threshold": best,
        "median_showing_distance": float(np.median(showing_distances)),
        "trade_off": [
            {
                "threshold": t,
                "known_accepted": float(np.mean(k_arr <= t)),
                "unseen_rejected": float(np.mean(u_arr > t)),
            }
            for t in (0.9, 0.95, 1.0, 1.05, 1.1, 1.2, 1.3, 1.5)
        ],
        "at_best": {
            "known_accepted": float(np.mean(k_arr <= best)),
            "unseen_rejected": float(np.mean(u_arr > best)),
        },
    }
