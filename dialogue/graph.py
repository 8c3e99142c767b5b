"""Draws the dialogue state machine from the same table the manager runs (transitions' diagram extension)."""

from __future__ import annotations

from pathlib import Path

from dialogue.machine import IDLE, STATES, TRANSITIONS

# Drawn once in the title instead of an arrow from every state.
EVERYWHERE = "everywhere: help, greet, list_known, out_of_scope answered in place; cancel, goodbye -> idle"


class _Drawing:
    """A bare model: callbacks are only named in a drawing, never called."""


def draw(path: str | Path, *, show_conditions: bool = True) -> Path:
    """Write the state diagram to ``path``; the format follows the suffix (png, svg, pdf, dot)."""
    from transitions.extensions import GraphMachine

    out = Path(path)
    machine = GraphMachine(
        model=_Drawing(),
        states=STATES,
        transitions=[t for t in TRANSITIONS if not _everywhere(t)],
        initial=IDLE,
        auto_transitions=False,
        show_conditions=show_conditions,
        graph_engine="graphviz",
        title=f"apprentice dialogue manager ({EVERYWHERE})",
    )
    machine.machine_attributes = {**machine.machine_attributes, "rankdir": "TB"}  # tall beats wide here
    graph = machine.get_combined_graph(force_new=True)
    fmt = out.suffix.lstrip(".") or "png"
    graph.draw(str(out), format=fmt, prog="dot")
    return out


def _everywhere(transition: dict[str, object]) -> bool:
    return transition["source"] == "*" or transition["trigger"] == "cancel"
