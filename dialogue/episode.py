"""What the dialogue remembers about the object at hand, from a request until the return to idle."""

from __future__ import annotations

from dataclasses import dataclass, field

from dialogue.ports import CollectPurpose, CollectResult, MemoryAnswer


@dataclass
class Episode:
    """One object being recognised, named, learned or forgotten; the manager starts a fresh one in idle.

    Why one object: every field belongs to the same conversation about one thing, so forgetting all of
    them at once is what keeps a new request from inheriting a stale name or view.
    """

    label: str | None = None  # the name being confirmed, learned or forgotten
    recognised: str | None = None  # what the robot said it sees ("It's a shampoo.")
    known_match: str | None = None  # the known label asked about ("Is a cup the same as the mug?")
    rejected: set[str] = field(default_factory=set)  # labels the user corrected: never offered back
    name_attempts: int = 0  # answers without a usable name, and rejected names, in a row
    purpose: CollectPurpose = CollectPurpose.RECOGNISE  # what choosing one of several objects leads to
    recognition: MemoryAnswer | None = None  # the learner's last answer on this object
    result: CollectResult | None = None  # the last collection that ended
    kept_views: list[object] = field(default_factory=list)  # view handles to learn from
    kept_count: int = 0
    deadline: float | None = None  # until when the user may still show the object being learned

    def take_name(self, label: str | None) -> None:
        """The user named the object; a label the robot proposed and the user corrected is never offered
        back as "the same"."""
        self.label = label
        self.reject_recognised()

    def reject_recognised(self) -> None:
        if self.recognised is not None and self.recognised != self.label:
            self.rejected.add(self.recognised)
