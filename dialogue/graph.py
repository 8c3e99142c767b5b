"""Draws the dialogue state machine from the same table the manager runs, laid out to be read on a screen.

Why not transitions' own diagram: it draws one arrow per row (87 of them, many with the same label into
``idle``), 9056 px wide. Here the rows are grouped: one arrow per (source, destination, kind of event) with
one label listing its triggers; what every state does alike (help, cancel, an unanswered question, a failed
vision) is said once in the legend instead of drawn from every state; answers given in place are listed in
the state's box.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

from dialogue.ports import Intent
from dialogue.states import (
    ABORT,
    ANSWER_TIMEOUT,
    ANSWERING,
    COLLECTING,
    IDLE,
    NAME,
    STATES,
    VIEWS_FAILED,
)
from dialogue.table import TRANSITIONS

DONE = "back_to_idle"  # drawn at the bottom: every way back to idle ends there, not on the idle box on top
KIND_COLOURS = {"user": "#1f5fbf", "perception": "#2e8b3a", "timer": "#c46a00"}
KIND_WORDS = {
    "user": "the user said (intent)",
    "perception": "perception reported (views, scene)",
    "timer": "a time-out fired",
}
LEGEND_RULES = [
    "↩ idle: back to the idle state on top (drawn apart so the arrows flow downwards)",
    "anywhere: help, greet, thanks, list_known, out_of_scope are answered in place",
    "anywhere: cancel, goodbye → idle (a collection is stopped, nothing half-learned is kept)",
    "a question (dashed box): answer_timeout → idle",
    "collecting (bold box): views_failed → idle",
    "an intent a state has no arrow for gets a polite answer; a stale view result is ignored",
]


def draw(path: str | Path, *, show_conditions: bool = False) -> Path:
    """Write the state diagram to ``path``; the format follows the suffix (png, svg, pdf, dot)."""
    import graphviz

    out = Path(path)
    fmt = out.suffix.lstrip(".") or "png"
    graph = graphviz.Digraph("dialogue", format=fmt)
    graph.attr(rankdir="TB", nodesep="0.5", ranksep="0.7", fontname="Helvetica", dpi="96", newrank="true")
    graph.attr(label="apprentice dialogue manager", labelloc="t", fontsize="22")
    graph.attr("node", fontname="Helvetica", fontsize="13", shape="box", style="rounded")
    graph.attr("edge", fontname="Helvetica", fontsize="11")
    for state in STATES:
        graph.node(state, _node_label(state), **_node_style(state))
    graph.node(DONE, "↩ idle", shape="ellipse", style="filled", fillcolor="#dde8f7", fontsize="15")
    with graph.subgraph() as bottom:
        bottom.attr(rank="sink")
        bottom.node(DONE)
    for (source, dest, kind), rows in _edges().items():
        graph.edge(source, dest, label=_edge_label(rows, show_conditions), color=KIND_COLOURS[kind],
                   fontcolor=KIND_COLOURS[kind])  # fmt: skip
    graph.subgraph(_legend(graphviz))
    if fmt == "dot":
        out.write_text(graph.source, encoding="utf-8")
        return out
    rendered = graph.render(outfile=str(out), cleanup=True)
    return Path(rendered)


def kind_of(trigger: str) -> str:
    if trigger in {str(i) for i in Intent} or trigger == NAME:
        return "user"
    return "timer" if trigger.endswith("timeout") else "perception"


def _drawn(row: dict[str, Any]) -> bool:
    """Rows said once in the legend are not drawn from every state."""
    return row["source"] != "*" and row["trigger"] not in (ABORT, Intent.CANCEL, VIEWS_FAILED)


def _sources(row: dict[str, Any]) -> list[str]:
    source = row["source"]
    return [source] if isinstance(source, str) else list(source)


def _edges() -> dict[tuple[str, str, str], list[dict[str, Any]]]:
    edges: dict[tuple[str, str, str], list[dict[str, Any]]] = defaultdict(list)
    for row in TRANSITIONS:
        if not _drawn(row) or row["dest"] is None:
            continue
        for source in _sources(row):
            if row["trigger"] == ANSWER_TIMEOUT and row["dest"] == IDLE and source in ANSWERING:
                continue  # in the legend: every question times out to idle
            dest = DONE if row["dest"] == IDLE and source != IDLE else row["dest"]
            edges[(source, dest, kind_of(row["trigger"]))].append(row)
    return edges


def _edge_label(rows: list[dict[str, Any]], show_conditions: bool) -> str:
    lines: list[str] = []
    for row in rows:
        condition = _condition(row) if show_conditions else ""
        line = row["trigger"] + (f" [{condition}]" if condition else "")
        if line not in lines:
            lines.append(line)
    return "\n".join(lines)


def _condition(row: dict[str, Any]) -> str:
    parts = [*_names(row.get("conditions")), *(f"not {n}" for n in _names(row.get("unless")))]
    return ", ".join(parts)


def _names(value: Any) -> list[str]:
    if value is None:
        return []
    return [value] if isinstance(value, str) else list(value)


def _node_label(state: str) -> str:
    """The state's name and what it answers in place (rows that stay in the state)."""
    rows = [row for row in TRANSITIONS if row["dest"] is None and _drawn(row)]
    in_place = sorted({row["trigger"] for row in rows if state in _sources(row)})
    if not in_place:
        return state
    return f"{state}\n\nin place: {', '.join(in_place)}"


def _node_style(state: str) -> dict[str, str]:
    style = {"style": "rounded,filled", "fillcolor": "#f4f4f4"}
    if state == IDLE:
        style.update(fillcolor="#dde8f7", penwidth="2")
    if state in ANSWERING:
        style["style"] = "rounded,filled,dashed"
    if state in COLLECTING:
        style.update(penwidth="3", fillcolor="#e6f2e6")
    return style


def _legend(graphviz: Any) -> Any:
    legend = graphviz.Digraph("cluster_legend")
    legend.attr(label="legend", fontsize="14", style="rounded", color="#999999")
    rows = "".join(
        f'<tr><td><font color="{KIND_COLOURS[k]}">━━▶</font></td><td align="left">{w}</td></tr>'
        for k, w in KIND_WORDS.items()
    )
    rules = "".join(f'<tr><td>•</td><td align="left">{_escape(r)}</td></tr>' for r in LEGEND_RULES)
    legend.node("legend", f'<<table border="0" cellspacing="2">{rows}{rules}</table>>', shape="plaintext")
    return legend


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
