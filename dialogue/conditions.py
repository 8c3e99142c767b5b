"""The conditions the dialogue table names: they only read (the event, the episode, the ports' answers).

Why only read: rows of one trigger are tried in order, and a condition that changed state would make the
outcome depend on which rows were tried before; what an event brings is stored by the chosen row's ``before``.
"""

from __future__ import annotations

from transitions import EventData

from dialogue.context import Context
from dialogue.labels import canonical
from dialogue.ports import CollectPurpose, Intent
from dialogue.similarity import most_similar
from dialogue.states import CONFIRMING_LABEL

MIN_LOOK_AGAIN_S = 1.0  # less time left than this: no new collection while waiting for the object


class Conditions(Context):
    def has_entity(self, event: EventData) -> bool:
        return event.kwargs.get("label") is not None

    def names_exhausted(self, event: EventData) -> bool:
        return self._attempts(event) >= self.config.max_name_attempts

    def must_confirm(self, event: EventData) -> bool:
        return self.config.confirm_labels

    def has_similar_known(self, event: EventData) -> bool:
        return self._similar_known(self._named(event)) is not None

    def no_object(self, event: EventData) -> bool:
        return not self._look().objects

    def ambiguous(self, event: EventData) -> bool:
        return self._look().focus is None

    def knows_nothing(self, event: EventData) -> bool:
        return not self._known()

    def unknown(self, event: EventData) -> bool:
        recognition = self.episode.recognition
        return recognition is None or recognition.label is None

    def confident(self, event: EventData) -> bool:
        recognition = self.episode.recognition
        return recognition is not None and recognition.confidence >= self.config.confident_recognition

    def choosing_for_learning(self, event: EventData) -> bool:
        return self.episode.purpose == CollectPurpose.LEARN

    def has_views(self, event: EventData) -> bool:
        return self.episode.kept_count > 0

    def still_waiting(self, event: EventData) -> bool:
        """Perception saw no object yet, but the user still has time to show it."""
        deadline = self.episode.deadline
        return deadline is not None and deadline - self.clock() >= MIN_LOOK_AGAIN_S

    def enough_views(self, event: EventData) -> bool:
        return self.episode.kept_count >= max(1, self.config.min_learn_views)

    def label_unknown(self, event: EventData) -> bool:
        return canonical(self._named(event), self._known()) is None

    def looks_like_another(self, event: EventData) -> bool:
        """The object being taught is recognised, surely, as another known object (issue 12)."""
        return self._look_alike() is not None

    # --- what the conditions share ---

    def _attempts(self, event: EventData) -> int:
        """Failed naming attempts counting this event: an answer without a name, or a rejected name."""
        rejection = event.event.name == Intent.REJECT and event.state.name == CONFIRMING_LABEL
        failed = event.kwargs.get("label") is None or rejection
        return self.episode.name_attempts + int(failed)

    def _similar_known(self, label: str | None) -> str | None:
        """A known label semantically close to ``label`` (not one the user corrected); None if none."""
        known = self._known()
        if label is None or self.ports.similarity is None or canonical(label, known) is not None:
            return None
        candidates = {name: k.label for k in known for name in (k.label, *k.aliases)}
        corrected = set(self.episode.rejected)
        if self.episode.recognised not in (None, label):
            corrected.add(str(self.episode.recognised))
        for rejected in corrected:
            candidates.pop(rejected, None)
        match = most_similar(self.ports.similarity, label, candidates, self.config.alias_similarity)
        return candidates[match[0]] if match is not None else None

    def _look_alike(self) -> str | None:
        """The other known label the views being taught are surely recognised as, if any."""
        episode, recognition = self.episode, self.episode.recognition
        if recognition is None or recognition.label is None or episode.label is None:
            return None
        if recognition.confidence < self.config.doubt_recognition:
            return None
        known = self._known()
        seen = canonical(recognition.label, known)
        if seen is None or seen == canonical(episode.label, known) or seen in episode.rejected:
            return None
        return seen
