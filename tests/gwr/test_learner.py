"""The per-class learner: separation of classes, open set, multi-view fusion, label operations."""

from __future__ import annotations

import numpy as np
import pytest

from gwr.config import LearnerConfig
from gwr.learner import LabelConflictError, Learner, UnknownLabelError

DIM = 64


@pytest.fixture
def centers() -> np.ndarray:
    return np.random.default_rng(0).normal(size=(6, DIM))


def views(center: np.ndarray, n: int, seed: int, spread: float = 0.25) -> np.ndarray:
    return center + spread * np.random.default_rng(seed).normal(size=(n, center.shape[0]))


def trained(centers: np.ndarray, config: LearnerConfig | None = None, classes: int = 5) -> Learner:
    learner = Learner(config)
    for c in range(classes):
        for showing in range(2):
            learner.learn(f"object {c}", views(centers[c], 30, seed=100 * c + showing))
    return learner


def test_first_view_creates_a_network_per_class(centers: np.ndarray) -> None:
    learner = Learner()
    result = learner.learn("Box of  Cookies", views(centers[0], 1, seed=1))
    assert result.created and result.label == "box of cookies" and result.nodes == 1
    again = learner.learn("box of cookies", views(centers[0], 30, seed=2))
    assert not again.created and again.nodes >= 2
    info = learner.labels()[0]
    assert (info.label, info.views, info.episodes) == ("box of cookies", 31, 2)


def test_separates_well_separated_gaussian_classes(centers: np.ndarray) -> None:
    learner = trained(centers)
    correct = 0
    for c in range(5):
        for trial in range(4):
            result = learner.recognize(views(centers[c], 10, seed=1000 + 10 * c + trial))
            correct += result.label == f"object {c}"
            assert result.known
            assert result.confidence == pytest.approx(1.0)
            assert 0.0 < result.margin <= 1.0
    assert correct == 20
    single = learner.classify(np.concatenate([views(centers[c], 20, seed=7 + c) for c in range(5)]))
    expected = [f"object {c}" for c in range(5) for _ in range(20)]
    assert list(single.labels) == expected
    assert single.known.mean() > 0.9


def test_open_set_answers_unknown_for_a_far_cluster(centers: np.ndarray) -> None:
    learner = trained(centers)
    unknown = learner.recognize(views(centers[5], 10, seed=55))
    assert not unknown.known
    assert unknown.score > learner.config.unknown_threshold
    assert unknown.label is not None  # still the best guess, for "is it a ...?"
    known = learner.recognize(views(centers[2], 10, seed=56))
    assert known.known and known.score < unknown.score
    per_view = learner.classify(views(centers[5], 20, seed=57))
    assert not per_view.known.any()


def test_the_threshold_is_a_config_value(centers: np.ndarray) -> None:
    lenient = trained(centers, LearnerConfig(unknown_threshold=1000.0))
    assert lenient.recognize(views(centers[5], 10, seed=55)).known


def test_fusion_outvotes_a_minority_of_bad_views(centers: np.ndarray) -> None:
    for fusion in ("median", "vote"):
        learner = trained(centers, LearnerConfig(fusion=fusion))
        showing = np.concatenate([views(centers[1], 8, seed=3), views(centers[3], 2, seed=4)])
        result = learner.recognize(showing)
        assert result.label == "object 1" and result.known, fusion
        assert result.confidence == pytest.approx(0.8)
        assert result.view_labels.count("object 3") == 2
        assert [r.label for r in result.ranking][:1] == ["object 1"]


def test_vote_fusion_is_unknown_when_most_views_are_rejected(centers: np.ndarray) -> None:
    learner = trained(centers, LearnerConfig(fusion="vote"))
    showing = np.concatenate([views(centers[1], 3, seed=3), views(centers[5], 7, seed=4)])
    assert not learner.recognize(showing).known


def test_scale_invariance_of_the_activity_threshold(centers: np.ndarray) -> None:
    """With L2 normalisation a_T means the same whatever the feature scale of the backbone."""
    small, large = Learner(), Learner()
    data = views(centers[0], 60, seed=9)
    small.learn("a", data)
    large.learn("a", data * 1000.0)
    assert small.network("a").n_nodes == large.network("a").n_nodes
    np.testing.assert_allclose(small.network("a").weights, large.network("a").weights, rtol=1e-4, atol=1e-6)


def test_new_knowledge_invalidates_the_stacked_matrix(centers: np.ndarray) -> None:
    learner = trained(centers, classes=2)
    query = views(centers[4], 5, seed=8)
    assert learner.recognize(query).label in {"object 0", "object 1"}
    learner.learn("object 4", views(centers[4], 30, seed=9))
    assert learner.recognize(query).label == "object 4"
    learner.forget("object 4")
    assert learner.recognize(query).label != "object 4"


def test_empty_learner_knows_nothing() -> None:
    result = Learner().recognize(np.ones((3, 4)))
    assert result.label is None and not result.known and result.ranking == ()
    with pytest.raises(UnknownLabelError):
        Learner().classify(np.ones((3, 4)))


def test_alias_rename_merge_and_forget(centers: np.ndarray) -> None:
    learner = trained(centers, classes=3)
    assert learner.alias("Cookies", "object 0") == "object 0"
    learner.learn("cookies", views(centers[0], 5, seed=11))  # an alias learns into its class
    assert learner.episodes("object 0") == 3
    assert learner.rename("object 1", "mug") == "mug"
    assert "object 1" in learner and learner.resolve("object 1") == "mug"
    assert learner.recognize(views(centers[1], 5, seed=12)).label == "mug"
    nodes = learner.network("mug").n_nodes + learner.network("object 2").n_nodes
    assert learner.merge("object 2", "mug") == "mug"
    assert learner.network("mug").n_nodes == nodes
    assert learner.recognize(views(centers[2], 5, seed=13)).label == "mug"
    listing = {info.label: info for info in learner.labels()}
    assert set(listing) == {"object 0", "mug"}
    assert listing["mug"].aliases == ("object 1", "object 2")
    assert listing["object 0"].aliases == ("cookies",)
    assert learner.forget("cookies") == "object 0"
    assert "cookies" not in learner and len(learner) == 1


def test_label_errors_are_typed(centers: np.ndarray) -> None:
    learner = trained(centers, classes=2)
    with pytest.raises(UnknownLabelError):
        learner.forget("spoon")
    with pytest.raises(LabelConflictError):
        learner.alias("object 1", "object 0")
    with pytest.raises(LabelConflictError):
        learner.rename("object 0", "object 1")
    with pytest.raises(ValueError, match="non-blank"):
        learner.learn("   ", views(centers[0], 2, seed=1))


def test_bad_features_are_rejected_without_changing_knowledge(centers: np.ndarray) -> None:
    learner = trained(centers, classes=1)
    before = learner.network("object 0").n_nodes
    with pytest.raises(ValueError, match="dimensions"):
        learner.learn("object 0", np.ones((3, DIM + 1)))
    with pytest.raises(ValueError, match="finite"):
        learner.recognize(np.full((2, DIM), np.nan))
    with pytest.raises(ValueError, match="zero"):
        learner.learn("object 0", np.zeros((1, DIM)))
    assert learner.network("object 0").n_nodes == before


def test_each_new_showing_records_how_far_it_landed(centers: np.ndarray) -> None:
    learner = Learner(LearnerConfig(fit_floor=0.0))  # the shrinkage alone (the floor: below)
    first, second = views(centers[0], 30, seed=1), views(centers[0], 30, seed=2)
    learner.learn("mug", first)
    assert learner.network("mug").showing_novelty == (0, 0.0)
    expected = np.median(learner.network("mug").distances(learner.prepare(second)).min(axis=1))
    learner.learn("mug", second)
    count, mean = learner.network("mug").showing_novelty
    assert count == 1 and mean == pytest.approx(expected, rel=1e-5)
    # A young class's scale is shrunk towards the median of the measured classes (here itself).
    learner.learn("cup", views(centers[1], 30, seed=3))
    query = learner.recognize(views(centers[1], 10, seed=4))
    assert query.label == "cup" and query.score == pytest.approx(query.distance / mean, rel=1e-5)


@pytest.mark.parametrize("fit_floor, known", [(1.0, True), (0.0, False)])
def test_an_object_just_learned_stays_known_on_the_same_scene(
    centers: np.ndarray, fit_floor: float, known: bool
) -> None:
    """The banana of issue 12: with the mug known from near-identical showings (a small showing
    scale), the banana is taught once; more views of the same banana scene must not be *unknown*.
    Without the floor (``fit_floor = 0``) the banana borrows the mug's small scale and is rejected."""
    learner = Learner(LearnerConfig(fit_floor=fit_floor))
    mug = views(centers[0], 30, seed=1, spread=0.05)
    for showing in range(3):
        learner.learn("mug", mug + 0.01 * np.random.default_rng(showing).normal(size=mug.shape))
    learner.learn("banana", views(centers[1], 30, seed=2))
    for query in range(4):
        answer = learner.recognize(views(centers[1], 10, seed=10 + query))
        assert answer.label == "banana" and answer.known is known
    # the floor does not open the door to anything: a far object is still unknown
    assert not learner.recognize(views(centers[2], 10, seed=20)).known
