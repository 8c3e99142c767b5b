"""The evaluation protocols, on plain arrays of features, labels and instance/session metadata.

1. Incremental accuracy, exactly as Part et al. Sec. IV-C: the data is split into sessions; per run
   one random session is held out for evaluation and the other three are learned incrementally, and
   from every training session one random instance (showing) per class is also held out (used for
   training *and* evaluation when the class has only one in that session). Accuracy on the full
   evaluation set is measured every ``eval_every`` learned instances; ``runs`` runs; two orders,
   *sequential* (session by session) and *shuffled* (all training instances mixed).
2. The simulated teacher of the open-ended protocol (Chauhan & Seabra Lopes; Kasaei et al., RACE
   Sec. 6.3): teach, ask, correct; protocol accuracy over a sliding window of the last 3n answers.
3. Open set: some categories are never taught; AUROC of the learner's novelty score and the
   accuracy/unknown trade-off of its threshold.
4. Forgetting: accuracy on the first-learned categories before and after all the others are learned.
5. Few-view: every category taught from a few random views (one showing), every other view
   recognised alone: how far a handful of views carries.

An *instance* in the paper's sense is one showing: one object instance seen in one session, many
views. Every protocol talks to the learner only through ``learn(label, features)`` and
``recognize(features)``, so any learner with that API (the GWR learner, a nearest-class-mean
baseline) can be measured the same way. Results are plain dicts, JSON-ready.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np
import numpy.typing as npt

from gwr.learner import normalize_label

logger = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float32]
Unit = Literal["showing", "view"]
Order = Literal["sequential", "shuffled"]


class EvaluationError(ValueError):
    """The data cannot support the requested protocol (too few sessions, classes or views)."""


class RecognitionLike(Protocol):
    """What the protocols read from a recognition (gwr.learner.Recognition has these)."""

    @property
    def label(self) -> str | None: ...

    @property
    def known(self) -> bool: ...

    @property
    def ranking(self) -> Sequence[Any]: ...


class OnlineLearner(Protocol):
    """The learner API the protocols drive."""

    def learn(self, label: str, features: FloatArray) -> Any: ...

    def recognize(self, features: FloatArray) -> Any: ...


LearnerFactory = Callable[[], OnlineLearner]
NoveltyFn = Callable[[Any], float]


@dataclass(frozen=True)
class Showing:
    """One instance of a class seen in one session: the rows of its views."""

    label: str
    instance: str
    session: str
    rows: npt.NDArray[np.intp]


@dataclass(frozen=True)
class FeatureSet:
    """Features (n, d) with one label, instance id and session id per row."""

    features: FloatArray
    labels: npt.NDArray[np.str_]
    instances: npt.NDArray[np.str_]
    sessions: npt.NDArray[np.str_]

    @classmethod
    def build(
        cls,
        features: npt.ArrayLike,
        labels: Sequence[str] | npt.NDArray[np.str_],
        instances: Sequence[object] | npt.NDArray[Any],
        sessions: Sequence[object] | npt.NDArray[Any],
    ) -> FeatureSet:
        x = np.asarray(features, dtype=np.float32)
        if x.ndim != 2 or not len(labels) == len(instances) == len(sessions) == len(x):
            raise EvaluationError(
                f"features {x.shape} need one label, instance and session per row "
                f"(got {len(labels)}, {len(instances)}, {len(sessions)})"
            )
        if not np.isfinite(x).all():
            raise EvaluationError("features contain NaN or infinity")
        as_str = lambda values: np.asarray([str(v) for v in values], dtype=np.str_)  # noqa: E731
        # the learner answers with canonical labels; the truth must be spelled the same way
        canonical = [normalize_label(label) for label in labels]
        return cls(x, as_str(canonical), as_str(instances), as_str(sessions))

    def showings(self) -> list[Showing]:
        """Showings in a stable order (label, instance, session)."""
        keys = np.char.add(np.char.add(np.char.add(self.labels, "\x00"), self.instances), "\x00")
        keys = np.char.add(keys, self.sessions)
        uniq, inverse = np.unique(keys, return_inverse=True)
        out = []
        for k in range(len(uniq)):
            rows = np.flatnonzero(inverse == k)
            r = rows[0]
            out.append(Showing(str(self.labels[r]), str(self.instances[r]), str(self.sessions[r]), rows))
        return out

    @property
    def classes(self) -> list[str]:
        return sorted(set(self.labels.tolist()))


def closed_label(recognition: Any) -> str | None:
    """The best-ranked label whether or not the open-set rule accepted it (closed-set answer)."""
    ranking = getattr(recognition, "ranking", None)
    if ranking:
        first = ranking[0]
        if isinstance(first, tuple):
            return str(first[0])
        return str(getattr(first, "label", first))
    return recognition.label


def open_label(recognition: Any) -> str | None:
    """The answer with the open-set rule applied: ``None`` means *unknown*."""
    return recognition.label if recognition.known else None


def default_novelty(recognition: Any) -> float:
    """Higher = more likely unknown: the learner's open-set score (distance / the class's novelty scale)."""
    return float(recognition.score)


# ---------------------------------------------------------------- 1. incremental accuracy (Part et al.)


@dataclass(frozen=True)
class IncrementalConfig:
    runs: int = 10
    seed: int = 0
    eval_every: int = 4
    unit: Unit = "showing"
    """Accuracy per evaluation showing (views fused, as the robot recognises) or per single view."""
    open_set: bool = False
    """Count the learner's *unknown* answers as wrong (the paper has no unknown: closed set)."""


def incremental_accuracy(
    data: FeatureSet, make_learner: LearnerFactory, order: Order, config: IncrementalConfig | None = None
) -> dict[str, Any]:
    """Part et al. Sec. IV-C: curves of accuracy vs learned instances, mean ± std over runs."""
    config = config or IncrementalConfig()
    showings = data.showings()
    sessions = sorted({s.session for s in showings})
    if len(sessions) < 2:
        raise EvaluationError(f"the incremental protocol needs at least 2 sessions, got {len(sessions)}")
    runs: list[dict[str, Any]] = []
    for run in range(config.runs):
        rng = np.random.default_rng((config.seed, run))
        train, evaluation, boundaries, eval_session = _incremental_split(showings, sessions, order, rng)
        learner = make_learner()
        curve: list[tuple[int, float]] = []
        for i, showing in enumerate(train, start=1):
            learner.learn(showing.label, data.features[showing.rows])
            if i % config.eval_every == 0 or i == len(train):
                curve.append((i, _accuracy(data, learner, evaluation, config.unit, config.open_set)))
        runs.append(
            {
                "eval_session": eval_session,
                "curve": curve,
                "session_boundaries": boundaries,
                "final": curve[-1][1],
            }
        )
    return {
        "order": order,
        "unit": config.unit,
        "eval_every": config.eval_every,
        "points": _mean_curve([r["curve"] for r in runs]),
        **_final(runs),
        "runs": runs,
    }


def _incremental_split(
    showings: list[Showing], sessions: list[str], order: Order, rng: np.random.Generator
) -> tuple[list[Showing], list[Showing], list[int], str]:
    eval_session = sessions[rng.integers(len(sessions))]
    train_sessions = [sessions[i] for i in rng.permutation(len(sessions)) if sessions[i] != eval_session]
    evaluation = [s for s in showings if s.session == eval_session]
    per_session: list[list[Showing]] = []
    for session in train_sessions:
        here = [s for s in showings if s.session == session]
        chosen: list[Showing] = []
        for label in sorted({s.label for s in here}):
            of_class = [s for s in here if s.label == label]
            held = of_class[rng.integers(len(of_class))]
            evaluation.append(held)
            # a class with one instance in this session trains on it too (the paper's footnote 8)
            chosen.extend(s for s in of_class if s is not held or len(of_class) == 1)
        per_session.append([chosen[i] for i in rng.permutation(len(chosen))])
    if order == "sequential":
        train = [s for block in per_session for s in block]
        boundaries = list(np.cumsum([len(b) for b in per_session])[:-1].tolist())
    else:
        pooled = [s for block in per_session for s in block]
        train = [pooled[i] for i in rng.permutation(len(pooled))]
        boundaries = []
    if not train:
        raise EvaluationError("no training showings left after holding out the evaluation set")
    return train, evaluation, boundaries, eval_session


def _accuracy(
    data: FeatureSet, learner: OnlineLearner, showings: list[Showing], unit: Unit, open_set: bool
) -> float:
    answer = open_label if open_set else closed_label
    if not showings:
        return 0.0
    if unit == "showing":
        hits = [answer(learner.recognize(data.features[s.rows])) == s.label for s in showings]
        return float(np.mean(hits))
    rows = np.concatenate([s.rows for s in showings])
    truth = data.labels[rows]
    classify = getattr(learner, "classify", None)
    if classify is not None and not open_set and _has_knowledge(learner):
        # one vectorised pass over every view (gwr.Learner.classify) instead of one call per view
        return float(np.mean(np.asarray(classify(data.features[rows]).labels) == truth))
    return float(
        np.mean(
            [
                answer(learner.recognize(data.features[r : r + 1])) == t
                for r, t in zip(rows, truth, strict=True)
            ]
        )
    )


def _has_knowledge(learner: OnlineLearner) -> bool:
    try:
        return len(learner) > 0  # type: ignore[arg-type]
    except TypeError:
        return True


def _mean_curve(curves: list[list[tuple[int, float]]]) -> list[dict[str, float]]:
    by_x: dict[int, list[float]] = {}
    for curve in curves:
        for x, y in curve:
            by_x.setdefault(x, []).append(y)
    return [
        {"instances": x, "mean": float(np.mean(v)), "std": float(np.std(v)), "n": len(v)}
        for x, v in sorted(by_x.items())
    ]


def _final(runs: list[dict[str, Any]]) -> dict[str, float]:
    finals = [r["final"] for r in runs]
    return {"final_mean": float(np.mean(finals)), "final_std": float(np.std(finals))}


# ---------------------------------------------------------------- 2. simulated teacher (Kasaei et al.)


@dataclass(frozen=True)
class TeacherConfig:
    runs: int = 10
    seed: int = 0
    threshold: float = 0.67
    """τ: the protocol accuracy that must be exceeded before the next category is introduced."""
    window_factor: int = 3
    """The sliding window holds the last ``window_factor * n`` answers, n = known categories."""
    teach_views: int = 3
    """Views given when a category is taught."""
    patience: int = 100
    """Stop after this many answers since the last introduction without exceeding τ."""


def simulated_teacher(
    data: FeatureSet, make_learner: LearnerFactory, config: TeacherConfig | None = None
) -> dict[str, Any]:
    """The open-ended teaching protocol over ``config.runs`` random category orders.

    Per run: TLC (categories learned: the protocol accuracy exceeded τ after their introduction),
    QCI (questions asked, a correction being part of its question), AIC (stored views per introduced
    category: taught plus corrections), GCA (correct answers / all answers; *unknown* is wrong) and
    APA (mean protocol accuracy at each category introduction and at the stop).
    """
    config = config or TeacherConfig()
    rows = [
        _teacher_run(data, make_learner, config, np.random.default_rng((config.seed, run)))
        for run in range(config.runs)
    ]
    summary = {key: float(np.mean([r[key] for r in rows])) for key in ("TLC", "QCI", "AIC", "GCA", "APA")}
    return {
        **summary,
        "runs": len(rows),
        "categories": len(data.classes),
        "threshold": config.threshold,
        "per_run": rows,
    }


def _teacher_run(
    data: FeatureSet, make_learner: LearnerFactory, config: TeacherConfig, rng: np.random.Generator
) -> dict[str, Any]:
    classes = data.classes
    order = [classes[i] for i in rng.permutation(len(classes))]
    pools = {c: list(rng.permutation(np.flatnonzero(data.labels == c))) for c in classes}
    learner = make_learner()
    known: list[str] = []
    stored: dict[str, int] = {}
    answers: list[bool] = []
    history: list[float] = []
    introductions: list[dict[str, Any]] = []
    at_events: list[float] = []
    learned = 0
    queue: list[str] = []
    tested: set[str] = set()
    since = 0
    stop = "all categories learned"

    def introduce(category: str) -> bool:
        if len(pools[category]) < config.teach_views + 1:
            return False
        views = [pools[category].pop() for _ in range(config.teach_views)]
        learner.learn(category, data.features[views])
        known.append(category)
        stored[category] = config.teach_views
        introductions.append({"iteration": len(answers), "category": category})
        return True

    if not order or not introduce(order.pop(0)):
        raise EvaluationError(f"the first category needs more than {config.teach_views} views")
    while True:
        if not queue:
            queue = [known[i] for i in rng.permutation(len(known))]
        category = queue.pop()
        if not pools[category]:
            stop = "data ran out"
            at_events.append(history[-1] if history else 0.0)
            break
        row = pools[category].pop()
        correct = open_label(learner.recognize(data.features[row : row + 1])) == category
        if not correct:
            learner.learn(category, data.features[row : row + 1])
            stored[category] += 1
        answers.append(correct)
        tested.add(category)
        since += 1
        window = answers[-config.window_factor * len(known) :]
        accuracy = float(np.mean(window))
        history.append(accuracy)
        if accuracy > config.threshold and tested >= set(known):
            learned += 1
            at_events.append(accuracy)
            if not order:
                break
            if not introduce(order.pop(0)):
                stop = "data ran out"
                break
            queue, tested, since = [], set(), 0
        elif since >= config.patience:
            stop = f"no progress in {config.patience} answers"
            at_events.append(accuracy)
            break
    return {
        "order": [i["category"] for i in introductions],
        "TLC": learned,
        "QCI": len(answers),
        "AIC": float(np.mean(list(stored.values()))),
        "GCA": float(np.mean(answers)) if answers else 0.0,
        "APA": float(np.mean(at_events)) if at_events else 0.0,
        "stop": stop,
        "protocol_accuracy": history,
        "introductions": introductions,
    }


# ---------------------------------------------------------------- 3. open set


@dataclass(frozen=True)
class OpenSetConfig:
    runs: int = 10
    seed: int = 0
    unknown_fraction: float = 0.33
    """Share of the categories never taught (at least one)."""
    unit: Unit = "showing"
    curve_points: int = 21


def open_set(
    data: FeatureSet,
    make_learner: LearnerFactory,
    config: OpenSetConfig | None = None,
    novelty: NoveltyFn = default_novelty,
) -> dict[str, Any]:
    """AUROC of known vs never-taught queries and the accuracy/unknown trade-off of the threshold.

    Known categories are taught on all sessions but one random held-out session; queries are the
    held-out showings of known categories and every showing of the unknown ones.
    """
    from sklearn.metrics import roc_auc_score

    config = config or OpenSetConfig()
    classes = data.classes
    if len(classes) < 3:
        raise EvaluationError("the open-set protocol needs at least 3 categories")
    showings = data.showings()
    sessions = sorted({s.session for s in showings})
    runs: list[dict[str, Any]] = []
    for run in range(config.runs):
        rng = np.random.default_rng((config.seed, run))
        n_unknown = min(len(classes) - 2, max(1, round(config.unknown_fraction * len(classes))))
        unknown = {classes[i] for i in rng.permutation(len(classes))[:n_unknown]}
        test_session = sessions[rng.integers(len(sessions))] if len(sessions) > 1 else None
        learner = make_learner()
        _learn_shuffled(
            learner, data, [s for s in showings if s.label not in unknown and s.session != test_session], rng
        )
        queries = [s for s in showings if s.label in unknown or s.session == test_session]
        scores, is_unknown, correct, accepted = _open_queries(
            data, learner, queries, unknown, config, novelty
        )
        auroc = float(roc_auc_score(is_unknown, scores)) if 0 < is_unknown.sum() < len(is_unknown) else None
        runs.append(
            {
                "unknown": sorted(unknown),
                "auroc": auroc,
                "tradeoff": _tradeoff(scores, is_unknown, correct, config.curve_points),
                "operating_point": {
                    "known_accuracy": float((correct & accepted)[~is_unknown].mean()),
                    "unknown_rejected": float((~accepted)[is_unknown].mean()),
                    "closed_set_accuracy": float(correct[~is_unknown].mean()),
                },
            }
        )
    aurocs = [r["auroc"] for r in runs if r["auroc"] is not None]
    ops = [r["operating_point"] for r in runs]
    return {
        "auroc_mean": float(np.mean(aurocs)) if aurocs else None,
        "auroc_std": float(np.std(aurocs)) if aurocs else None,
        "operating_point": {k: float(np.mean([o[k] for o in ops])) for k in ops[0]},
        "runs": runs,
    }


def _open_queries(
    data: FeatureSet,
    learner: OnlineLearner,
    queries: list[Showing],
    unknown: set[str],
    config: OpenSetConfig,
    novelty: NoveltyFn,
) -> tuple[np.ndarray, ...]:
    scores, is_unknown, correct, accepted = [], [], [], []
    for showing in queries:
        blocks = (
            [showing.rows]
            if config.unit == "showing"
            else [showing.rows[i : i + 1] for i in range(len(showing.rows))]
        )
        for rows in blocks:
            rec = learner.recognize(data.features[rows])
            scores.append(novelty(rec))
            is_unknown.append(showing.label in unknown)
            correct.append(closed_label(rec) == showing.label)
            accepted.append(open_label(rec) is not None)
    return np.asarray(scores), np.asarray(is_unknown), np.asarray(correct), np.asarray(accepted)


def _tradeoff(
    scores: np.ndarray, is_unknown: np.ndarray, correct: np.ndarray, points: int
) -> list[dict[str, float]]:
    """For thresholds over the score quantiles: known accuracy (accepted and right) vs unknown rejected."""
    out = []
    for t in np.quantile(scores, np.linspace(0.0, 1.0, points)):
        accept = scores <= t
        out.append(
            {
                "threshold": float(t),
                "known_accuracy": float((accept & correct)[~is_unknown].mean())
                if (~is_unknown).any()
                else 0.0,
                "unknown_rejected": float((~accept)[is_unknown].mean()) if is_unknown.any() else 0.0,
            }
        )
    return out


# ---------------------------------------------------------------- 4. forgetting


@dataclass(frozen=True)
class ForgettingConfig:
    runs: int = 10
    seed: int = 0
    first_fraction: float = 0.5
    """Share of the categories learned first (the paper's base knowledge)."""
    unit: Unit = "showing"


def forgetting(
    data: FeatureSet, make_learner: LearnerFactory, config: ForgettingConfig | None = None
) -> dict[str, Any]:
    """Accuracy on the first-learned categories right after learning them and after all the others."""
    config = config or ForgettingConfig()
    classes = data.classes
    if len(classes) < 2:
        raise EvaluationError("the forgetting protocol needs at least 2 categories")
    showings = data.showings()
    sessions = sorted({s.session for s in showings})
    if len(sessions) < 2:
        raise EvaluationError("the forgetting protocol needs at least 2 sessions (one is held out)")
    runs: list[dict[str, Any]] = []
    for run in range(config.runs):
        rng = np.random.default_rng((config.seed, run))
        perm = [classes[i] for i in rng.permutation(len(classes))]
        cut = min(len(classes) - 1, max(1, round(config.first_fraction * len(classes))))
        first = set(perm[:cut])
        test_session = sessions[rng.integers(len(sessions))]
        train = [s for s in showings if s.session != test_session]
        test_first = [s for s in showings if s.session == test_session and s.label in first]
        learner = make_learner()
        _learn_shuffled(learner, data, [s for s in train if s.label in first], rng)
        before = _accuracy(data, learner, test_first, config.unit, False)
        _learn_shuffled(learner, data, [s for s in train if s.label not in first], rng)
        after = _accuracy(data, learner, test_first, config.unit, False)
        test_all = [s for s in showings if s.session == test_session]
        runs.append(
            {
                "first": sorted(first),
                "before": before,
                "after": after,
                "drop": before - after,
                "all_accuracy": _accuracy(data, learner, test_all, config.unit, False),
            }
        )
    return {
        "first_categories": len(runs[0]["first"]),
        **{
            f"{k}_mean": float(np.mean([r[k] for r in runs]))
            for k in ("before", "after", "drop", "all_accuracy")
        },
        "drop_std": float(np.std([r["drop"] for r in runs])),
        "runs": runs,
    }


def _learn_shuffled(
    learner: OnlineLearner, data: FeatureSet, showings: list[Showing], rng: np.random.Generator
) -> None:
    for i in rng.permutation(len(showings)):
        learner.learn(showings[i].label, data.features[showings[i].rows])


# ---------------------------------------------------------------- 5. few-view recognition


@dataclass(frozen=True)
class FewViewConfig:
    runs: int = 10
    seed: int = 0
    views: int = 4
    """Views taught per category (one showing); every other view of the category is a query."""


def few_view(
    data: FeatureSet, make_learner: LearnerFactory, config: FewViewConfig | None = None
) -> dict[str, Any]:
    """Teach each category ``config.views`` random views, then recognise each remaining view alone.

    ``accuracy``: the nearest class is right (closed set); ``open_accuracy``: right *and* accepted by
    the open-set rule (an *unknown* answer counts as wrong).
    """
    config = config or FewViewConfig()
    classes = data.classes
    rows_of = {c: np.flatnonzero(data.labels == c) for c in classes}
    if any(len(r) <= config.views for r in rows_of.values()):
        raise EvaluationError(f"few-view needs more than {config.views} views of every category")
    runs: list[dict[str, float]] = []
    for run in range(config.runs):
        rng = np.random.default_rng((config.seed, run))
        learner = make_learner()
        queries = []
        for c in [classes[i] for i in rng.permutation(len(classes))]:
            picked = rng.permutation(rows_of[c])
            learner.learn(c, data.features[picked[: config.views]])
            queries.append(picked[config.views :])
        rows = np.concatenate(queries)
        recognitions = [learner.recognize(data.features[r : r + 1]) for r in rows]
        truth = data.labels[rows]
        closed = np.array([closed_label(r) for r in recognitions]) == truth
        opened = np.array([open_label(r) for r in recognitions], dtype=object) == truth
        runs.append({"accuracy": float(closed.mean()), "open_accuracy": float(opened.mean())})
    return {
        "views_taught": config.views,
        "queries_per_run": int(sum(len(r) - config.views for r in rows_of.values())),
        **{f"{k}_mean": float(np.mean([r[k] for r in runs])) for k in ("accuracy", "open_accuracy")},
        "accuracy_std": float(np.std([r["accuracy"] for r in runs])),
        "runs": runs,
    }


# ---------------------------------------------------------------- 6. a class shown once (calibration)


@dataclass(frozen=True)
class OneShowingConfig:
    curve_step: float = 0.01
    """Spacing of the trade-off curve's cut-offs, on one fixed grid from 0 to 2 (the distances of unit
    vectors), so that curves measured on different corpora line up (``balanced_cutoff``)."""
    max_queries: int = 0
    """Queries per learned showing (0: every other showing); a seeded random subset otherwise."""
    seed: int = 0


def one_showing(
    data: FeatureSet, make_learner: LearnerFactory, config: OneShowingConfig | None = None
) -> dict[str, Any]:
    """The open set of a class taught once: what calibrates the learner's ``prior_scale``.

    Every showing is learned alone by a fresh learner (one class, one showing: the robot right after
    its first lesson); every other showing is then recognised. A showing of the same category (another
    instance or session) should be accepted, a showing of any other category answered *unknown*.
    Reported: the AUROC of the fused distance, the trade-off curve over absolute distance cut-offs
    (same category accepted vs other categories rejected), the equal-error cut-off (where the two
    rates meet), and the operating point of the learner's own rule (``known``).
    """
    from sklearn.metrics import roc_auc_score

    config = config or OneShowingConfig()
    showings = data.showings()
    if len({s.label for s in showings}) < 2:
        raise EvaluationError("the one-showing protocol needs at least 2 categories")
    rng = np.random.default_rng(config.seed)
    distance, same, accepted = [], [], []
    for taught in showings:
        learner = make_learner()
        learner.learn(taught.label, data.features[taught.rows])
        others = [s for s in showings if s is not taught]
        if config.max_queries and len(others) > config.max_queries:
            others = [others[i] for i in sorted(rng.choice(len(others), config.max_queries, replace=False))]
        for query in others:
            rec = learner.recognize(data.features[query.rows])
            distance.append(float(rec.distance))
            same.append(query.label == taught.label)
            accepted.append(bool(rec.known))
    d, is_same, ok = np.asarray(distance), np.asarray(same), np.asarray(accepted)
    if is_same.all() or not is_same.any():
        raise EvaluationError("one-showing needs two showings of a category and other categories")
    curve = []
    for t in np.arange(0.0, 2.0 + config.curve_step / 2, config.curve_step):
        curve.append(
            {
                "cutoff": float(t),
                "same_accepted": float((d[is_same] <= t).mean()),
                "other_rejected": float((d[~is_same] > t).mean()),
            }
        )
    fine = np.quantile(d, np.linspace(0.0, 1.0, 2001))
    gap = [abs((d[is_same] <= t).mean() - (d[~is_same] > t).mean()) for t in fine]
    eer_cutoff = float(fine[int(np.argmin(gap))])
    return {
        "pairs_same": int(is_same.sum()),
        "pairs_other": int((~is_same).sum()),
        "auroc": float(roc_auc_score(~is_same, d)),
        "same_distance_quantiles": {q: float(np.quantile(d[is_same], q)) for q in (0.5, 0.9, 0.95)},
        "other_distance_quantiles": {q: float(np.quantile(d[~is_same], q)) for q in (0.05, 0.1, 0.5)},
        "equal_error_cutoff": eer_cutoff,
        "equal_error_rate": float((d[is_same] > eer_cutoff).mean()),
        "operating_point": {
            "same_accepted": float(ok[is_same].mean()),
            "other_rejected": float((~ok)[~is_same].mean()),
        },
        "tradeoff": curve,
    }


def balanced_cutoff(results: Sequence[dict[str, Any]]) -> dict[str, float]:
    """The cut-off of a class taught once that serves several corpora at once (``one_showing`` results).

    On the common grid of cut-offs, the worst of every corpus's two rates (same category accepted,
    other categories rejected) is maximised: no corpus and no kind of error is sacrificed for the
    others. Returns the cut-off and that worst rate (divide the cut-off by the learner's
    ``unknown_threshold`` to get its ``prior_scale``).
    """
    if not results:
        raise EvaluationError("balanced_cutoff needs at least one one-showing result")
    curves = [r["tradeoff"] for r in results]
    if len({len(c) for c in curves}) != 1:
        raise EvaluationError("the trade-off curves were measured on different cut-off grids")
    worst = [
        min(min(c[i]["same_accepted"], c[i]["other_rejected"]) for c in curves) for i in range(len(curves[0]))
    ]
    best = int(np.argmax(worst))
    return {"cutoff": float(curves[0][best]["cutoff"]), "worst_rate": float(worst[best])}
