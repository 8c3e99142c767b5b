"""PNG plots of the evaluation protocols' results (the dicts gwr.evaluation returns).

Kept apart from the protocols so that evaluations run (and are tested) without a plotting backend;
matplotlib is imported here only, with the non-interactive Agg backend.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_incremental(results: Mapping[str, Mapping[str, Any]], path: Path, title: str = "") -> Path:
    """Accuracy vs learned instances, mean ± std over runs, one panel per order (as Figs. 6 and 7)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(results), figsize=(6 * len(results), 4), squeeze=False)
    for ax, (order, result) in zip(axes[0], results.items(), strict=True):
        x = np.array([p["instances"] for p in result["points"]])
        mean = np.array([p["mean"] for p in result["points"]])
        std = np.array([p["std"] for p in result["points"]])
        ax.plot(x, mean, color="C0")
        ax.fill_between(x, mean - std, mean + std, color="C0", alpha=0.25)
        for boundary in result["runs"][0]["session_boundaries"]:
            ax.axvline(boundary, color="grey", ls=":", lw=1)
        ax.set(
            xlabel="instances learned",
            ylabel="accuracy",
            ylim=(0, 1),
            title=f"{order} ({len(result['runs'])} runs)",
        )
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_teacher(result: Mapping[str, Any], path: Path, max_runs: int = 3) -> Path:
    """Protocol accuracy vs question/correction iterations, category introductions marked (RACE Fig. 8)."""
    plt = _pyplot()
    runs = result["per_run"][:max_runs]
    fig, axes = plt.subplots(len(runs), 1, figsize=(10, 2.6 * len(runs)), squeeze=False)
    for k, (ax, run) in enumerate(zip(axes[:, 0], runs, strict=True)):
        ax.plot(np.arange(1, len(run["protocol_accuracy"]) + 1), run["protocol_accuracy"], lw=1)
        ax.axhline(result["threshold"], color="red", ls="--", lw=1)
        for intro in run["introductions"][1:]:
            ax.axvline(intro["iteration"], color="grey", lw=0.6, alpha=0.6)
        ax.set(
            ylim=(0, 1.02),
            ylabel="protocol acc.",
            title=f"run {k + 1}: {run['TLC']} categories, {run['stop']}",
        )
    axes[-1, 0].set_xlabel("question / correction iterations")
    return _save(fig, path)


def plot_openset(result: Mapping[str, Any], path: Path) -> Path:
    """The accuracy/unknown trade-off of the threshold, one curve per run, the operating point marked."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5, 4.5))
    for run in result["runs"]:
        curve = run["tradeoff"]
        ax.plot(
            [p["unknown_rejected"] for p in curve],
            [p["known_accuracy"] for p in curve],
            color="C0",
            alpha=0.4,
        )
    op = result["operating_point"]
    ax.plot(op["unknown_rejected"], op["known_accuracy"], "o", color="C3", label="configured threshold")
    ax.set(
        xlabel="unknown queries rejected",
        ylabel="known queries accepted and correct",
        xlim=(0, 1),
        ylim=(0, 1),
        title=f"open set: AUROC {result['auroc_mean']:.3f}"
        if result["auroc_mean"] is not None
        else "open set",
    )
    ax.legend(loc="lower left")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_forgetting(result: Mapping[str, Any], path: Path) -> Path:
    """Accuracy on the first-learned categories before and after learning the rest, per run."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    runs = result["runs"]
    x = np.arange(len(runs))
    ax.bar(x - 0.2, [r["before"] for r in runs], 0.4, label="after learning them")
    ax.bar(x + 0.2, [r["after"] for r in runs], 0.4, label="after learning all")
    ax.set(xlabel="run", ylabel="accuracy on first categories", ylim=(0, 1), title="forgetting")
    ax.legend(loc="lower right")
    return _save(fig, path)


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _pyplot().close(fig)
    return path


@dataclass(frozen=True)
class LearnedRow:
    """One learned object of a teaching session: its name and the colour crops it was learned from."""

    label: str
    aliases: tuple[str, ...]
    views: int
    crops: Sequence[np.ndarray]  # one RGB strip of crops per showing


@dataclass(frozen=True)
class Check:
    """One "What is this?": what was shown, the true name, the answer (None: unknown) and the verdict."""

    shown: str
    truth: str
    answer: str | None
    verdict: str  # "right", "wrong" or "unknown, rightly"


VERDICT_COLOURS = {"right": "#c8ebc8", "wrong": "#f5c2c2"}


def plot_learned(rows: Sequence[LearnedRow], checks: Sequence[Check], path: Path, title: str) -> Path:
    """A page a person reads: per learned object its name, size and crops; then each recognition
    check with its verdict coloured; counts in the title."""
    plt = _pyplot()
    strips = [
        np.vstack(_same_width(row.crops)) if row.crops else np.full((64, 512, 3), 255, np.uint8)
        for row in rows
    ]
    heights = [max(1.0, s.shape[0] / 64) for s in strips] + [0.45 * (len(checks) + 1) + 0.3]
    fig = plt.figure(figsize=(11, 1.3 * sum(heights[:-1]) + heights[-1] + 0.8))
    grid = fig.add_gridspec(len(heights), 2, width_ratios=[1, 3], height_ratios=heights)
    for i, (row, strip) in enumerate(zip(rows, strips, strict=True)):
        name = fig.add_subplot(grid[i, 0])
        name.axis("off")
        also = f"\nalso: {', '.join(row.aliases)}" if row.aliases else ""
        showings = f"{len(row.crops)} showing{'s' if len(row.crops) != 1 else ''}"
        name.text(0, 0.5, f"{row.label}\n{row.views} views, {showings}{also}", va="center", fontsize=13)
        picture = fig.add_subplot(grid[i, 1])
        picture.imshow(strip)
        picture.axis("off")
    _checks_table(fig.add_subplot(grid[-1, :]), checks)
    verdicts = " · ".join(f"{sum(c.verdict == v for c in checks)} {v}" for v in _verdicts(checks))
    fig.suptitle(
        f"{title}\n{len(rows)} objects learned from {sum(r.views for r in rows)} views; "
        f"{len(checks)} questions: {verdicts or 'none'}",
        fontsize=15,
    )
    return _save(fig, path)


def _verdicts(checks: Sequence[Check]) -> list[str]:
    return list(dict.fromkeys(c.verdict for c in sorted(checks, key=lambda c: c.verdict != "right")))


def _same_width(crops: Sequence[np.ndarray]) -> list[np.ndarray]:
    width = max(c.shape[1] for c in crops)
    return [np.pad(c, ((0, 0), (0, width - c.shape[1]), (0, 0)), constant_values=255) for c in crops]


def _checks_table(ax: Any, checks: Sequence[Check]) -> None:
    ax.axis("off")
    if not checks:
        ax.text(0.5, 0.5, "no recognition was asked for", ha="center", fontsize=12)
        return
    cells = [[c.shown, c.truth, c.answer or "(doesn't know)", c.verdict] for c in checks]
    colours = [["white"] * 3 + [VERDICT_COLOURS.get(c.verdict, "#e6e6e6")] for c in checks]
    table = ax.table(
        cellText=cells,
        cellColours=colours,
        colLabels=["shown", "it is", "the robot said", "verdict"],
        colWidths=[0.42, 0.2, 0.2, 0.18],
        loc="center",
        cellLoc="left",
    )
    table.auto_set_font_size(False)
    table.set_fontsize(11)
    table.scale(1, 1.5)
