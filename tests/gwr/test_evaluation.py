"""The evaluation protocols on synthetic Gaussian features: well-separated classes score high, noise scores
at chance, and every protocol follows its published rules (splits, stopping, metrics)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gwr import Learner, LearnerConfig, RankedLabel, Recognition
from gwr.evaluation import (
    EvaluationError,
    FeatureSet,
    ForgettingConfig,
    IncrementalConfig,
    OneShowingConfig,
    OpenSetConfig,
    TeacherConfig,
    _incremental_split,
    forgetting,
    incremental_accuracy,
    one_showing,
    open_set,
    simulated_teacher,
)


def gaussian_set(
    classes: int = 6,
    instances: int = 3,
    sessions: int = 4,
    views: int = 8,
    spread: float = 0.15,
    seed: int = 0,
) -> FeatureSet:
    """Class centres far apart on a 32-d sphere; instances and sessions shift them by ``spread``."""
    rng = np.random.default_rng(seed)
    d = 32
    centres = rng.normal(size=(classes, d)) * 3.0
    rows, labels, insts, sess = [], [], [], []
    for c in range(classes):
        for i in range(instances):
            inst = centres[c] + rng.normal(size=d) * spread * 3.0
            for s in range(sessions):
                shift = rng.normal(size=d) * spread
                rows.append(inst + shift + rng.normal(size=(views, d)) * spread)
                labels += [f"class{c}"] * views
                insts += [f"{c}-{i}"] * views
                sess += [f"s{s}"] * views
    return FeatureSet.build(np.concatenate(rows), labels, insts, sess)


def learner() -> Learner:
    return Learner(LearnerConfig())


class NearestMean:
    """A tiny nearest-class-mean learner with the same API, to show the protocols are learner-agnostic."""

    def __init__(self) -> None:
        self.sums: dict[str, np.ndarray] = {}
        self.counts: dict[str, int] = {}

    def learn(self, label: str, features: np.ndarray) -> None:
        self.sums[label] = self.sums.get(label, 0) + features.sum(axis=0)
        self.counts[label] = self.counts.get(label, 0) + len(features)

    def recognize(self, features: np.ndarray) -> Recognition:

        if not self.sums:
            return Recognition(None, False, np.inf, np.inf, 0.0, 0.0, (), ())
        labels = list(self.sums)
        means = np.stack([self.sums[k] / self.counts[k] for k in labels])
        dist = np.linalg.norm(features.mean(axis=0)[None] - means, axis=1)
        order = np.argsort(dist)
        ranking = tuple(RankedLabel(labels[i], float(dist[i]), float(dist[i]), 0) for i in order)
        best = order[0]
        return Recognition(labels[best], True, float(dist[best]), float(dist[best]), 1.0, 0.0, ranking, ())


def test_split_follows_part_et_al() -> None:
    data = gaussian_set()
    showings = data.showings()
    sessions = sorted({s.session for s in showings})
    train, evaluation, boundaries, eval_session = _incremental_split(
        showings, sessions, "sequential", np.random.default_rng(3)
    )
    # the whole evaluation session, plus one instance per class from each of the 3 training sessions
    assert sum(s.session == eval_session for s in evaluation) == 6 * 3
    assert len(evaluation) == 6 * 3 + 3 * 6
    assert len(train) == 3 * 6 * 2
    assert not {id(s) for s in train} & {id(s) for s in evaluation}
    assert all(s.session != eval_session for s in train)
    # sequential: one block per training session, in order
    assert boundaries == [12, 24]
    blocks = [train[:12], train[12:24], train[24:]]
    assert all(len({s.session for s in b}) == 1 for b in blocks)


def test_single_instance_class_trains_and_evaluates() -> None:
    data = gaussian_set(instances=1)
    showings = data.showings()
    train, evaluation, _, _ = _incremental_split(
        showings, ["s0", "s1", "s2", "s3"], "shuffled", np.random.default_rng(0)
    )
    assert len(train) == 3 * 6
    assert {id(s) for s in train} < {id(s) for s in evaluation}


@pytest.mark.parametrize("order", ["sequential", "shuffled"])
def test_incremental_separable_classes_reach_high_accuracy(order: str) -> None:
    data = gaussian_set()
    result = incremental_accuracy(data, learner, order, IncrementalConfig(runs=3, seed=1))  # type: ignore[arg-type]
    points = result["points"]
    assert [p["instances"] for p in points] == [4, 8, 12, 16, 20, 24, 28, 32, 36]
    assert result["final_mean"] > 0.95
    # early on, most classes are still unknown, so accuracy grows as instances are learned
    assert points[0]["mean"] < result["final_mean"]
    assert len(result["runs"]) == 3


def test_incremental_noise_is_at_chance() -> None:
    rng = np.random.default_rng(0)
    real = gaussian_set()
    noise = FeatureSet.build(rng.normal(size=real.features.shape), real.labels, real.instances, real.sessions)
    result = incremental_accuracy(noise, NearestMean, "shuffled", IncrementalConfig(runs=3, unit="view"))
    assert result["final_mean"] < 0.4  # chance is 1/6


def test_incremental_is_deterministic_for_a_seed() -> None:
    data = gaussian_set(spread=0.6)
    a = incremental_accuracy(data, learner, "shuffled", IncrementalConfig(runs=2, seed=5))
    b = incremental_accuracy(data, learner, "shuffled", IncrementalConfig(runs=2, seed=5))
    assert a["points"] == b["points"]


def test_teacher_learns_every_separable_category() -> None:
    data = gaussian_set(classes=8)
    result = simulated_teacher(data, learner, TeacherConfig(runs=3, seed=0))
    assert set(result) >= {"TLC", "QCI", "AIC", "GCA", "APA", "runs", "per_run"}
    assert result["runs"] == 3
    assert result["TLC"] == 8
    assert result["GCA"] > 0.8 and result["APA"] > 0.67
    for run in result["per_run"]:
        assert run["stop"] == "all categories learned"
        assert len(run["introductions"]) == 8
        assert run["QCI"] == len(run["protocol_accuracy"])
        assert run["AIC"] >= 3


def test_teacher_gives_up_on_noise() -> None:
    rng = np.random.default_rng(1)
    real = gaussian_set(classes=8, views=20)
    noise = FeatureSet.build(rng.normal(size=real.features.shape), real.labels, real.instances, real.sessions)
    result = simulated_teacher(noise, NearestMean, TeacherConfig(runs=2, seed=0, patience=40))
    for run in result["per_run"]:
        assert run["stop"] == "no progress in 40 answers"
        # the category that never reached τ is not counted as learned
        assert run["TLC"] == len(run["introductions"]) - 1
    assert result["TLC"] < 8


def test_teacher_stops_when_data_runs_out() -> None:
    data = gaussian_set(classes=3, instances=1, sessions=1, views=5)
    result = simulated_teacher(data, NearestMean, TeacherConfig(runs=1, seed=0, teach_views=3))
    run = result["per_run"][0]
    # 5 views per class: 3 taught, at most 2 asked, so every class runs dry early
    assert run["QCI"] <= 3 * 2
    assert run["stop"] in {"data ran out", "all categories learned"}


def test_open_set_separates_unknown_categories() -> None:
    data = gaussian_set(classes=9)
    result = open_set(data, learner, OpenSetConfig(runs=2, seed=0))
    assert result["auroc_mean"] > 0.9
    tradeoff = result["runs"][0]["tradeoff"]
    assert tradeoff[0]["unknown_rejected"] >= tradeoff[-1]["unknown_rejected"]
    assert tradeoff[-1]["unknown_rejected"] == 0.0  # accepting everything rejects nothing
    assert len(result["runs"][0]["unknown"]) == 3


def test_one_showing_separates_other_categories_from_a_class_taught_once() -> None:
    """Each showing learned alone: other showings of its class land nearer than other classes'."""
    data = gaussian_set(classes=4, instances=2, sessions=2)
    result = one_showing(data, learner)
    showings = 4 * 2 * 2
    assert result["pairs_same"] == showings * 3 and result["pairs_other"] == showings * 12
    assert result["auroc"] > 0.95 and result["equal_error_rate"] < 0.1
    curve = result["tradeoff"]
    assert curve[0]["same_accepted"] <= curve[-1]["same_accepted"] == 1.0
    assert curve[-1]["other_rejected"] == 0.0 <= curve[0]["other_rejected"]
    assert set(result["operating_point"]) == {"same_accepted", "other_rejected"}
    # a learner that accepts everything rejects no other category
    lenient = one_showing(data, lambda: Learner(LearnerConfig(unknown_threshold=1e6)))
    assert lenient["operating_point"] == {"same_accepted": 1.0, "other_rejected": 0.0}
    sampled = one_showing(data, learner, OneShowingConfig(max_queries=5))
    assert sampled["pairs_same"] + sampled["pairs_other"] == showings * 5


def test_forgetting_per_class_networks_do_not_forget_separable_classes() -> None:
    data = gaussian_set(classes=6)
    result = forgetting(data, learner, ForgettingConfig(runs=2, seed=0))
    assert result["first_categories"] == 3
    assert result["before_mean"] > 0.95
    assert abs(result["drop_mean"]) < 0.05


def test_bad_data_is_a_clear_error() -> None:
    with pytest.raises(EvaluationError, match="one label"):
        FeatureSet.build(np.zeros((3, 2)), ["a"], ["i"], ["s"])
    with pytest.raises(EvaluationError, match="NaN"):
        FeatureSet.build(np.full((1, 2), np.nan), ["a"], ["i"], ["s"])
    one_session = gaussian_set(sessions=1)
    with pytest.raises(EvaluationError, match="2 sessions"):
        incremental_accuracy(one_session, learner, "sequential")


@pytest.fixture(scope="module")
def tiny_corpus(tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    """CLI arguments selecting a tiny rendered subset and a tiny random backbone (seconds on CPU)."""
    root = tmp_path_factory.mktemp("corpus")
    return [
        "--categories", "apple,banana,mug", "--instances", "1", "--sessions", "1,2", "--frames", "3",
        "--resolution", "160x120", "--features", "random", "--architecture", "resnet10", "--input-size", "32",
        "--standardize", "self", "--views-dir", str(root / "views"), "--cache-dir", str(root / "cache"),
        "--runs", "2",
    ]  # fmt: skip


@pytest.mark.parametrize("protocol", ["incremental", "teacher", "openset", "forgetting"])
def test_eval_cli_end_to_end(
    protocol: str, tiny_corpus: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Render -> crops -> features (cached) -> protocol -> JSON and PNG, through ``apprentice eval``."""
    from bridge.cli import main

    assert main(["eval", protocol, "--json", "--out", str(tmp_path), *tiny_corpus]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["corpus"]["categories"] == 3 and result["corpus"]["showings"] == 6
    assert result["features"]["architecture"] == "resnet10" and result["features"]["standardized"]
    assert (tmp_path / f"{protocol}.json").is_file()
    assert all(Path(p).stat().st_size > 1000 for p in result["plots"])
    if protocol == "teacher":
        assert {"TLC", "QCI", "AIC", "GCA", "APA", "runs"} <= set(result) and result["runs"] == 2
        assert len(result["per_run"]) == 2
    if protocol == "incremental":
        assert 0.0 <= result["shuffled"]["final_mean"] <= 1.0 and result["sequential"]["points"]
    # a second run reads every feature from the cache
    assert main(["eval", protocol, "--json", "--no-plots", "--out", str(tmp_path), *tiny_corpus]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["features"]["cache_misses"] == 0


def test_eval_cli_bad_input_is_a_polite_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from bridge.cli import main

    code = main(["eval", "teacher", "--categories", "no_such_thing", "--views-dir", str(tmp_path), "--out",
                 str(tmp_path)])  # fmt: skip
    assert code == 2
    assert "no_such_thing" in capsys.readouterr().err
