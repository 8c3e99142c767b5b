"""The interpreters the dialogue table names: each turns an owner's event into one trigger of the table.

Why a stage of its own: an utterance must be understood (NLU, a bare name where one was asked for, a "yes"
that names something else) and a collection's views recognised before the table can choose a row; doing it
here keeps the rows about the conversation, not about parsing.
"""

from __future__ import annotations

import logging

from transitions import EventData

from dialogue.context import Context
from dialogue.labels import clean_label, is_bare_name
from dialogue.ports import (
    CollectPurpose,
    CollectResult,
    CollectStatus,
    Intent,
    MemoryAnswer,
    Understood,
    ViewsProgress,
)
from dialogue.states import (
    ABORT,
    ANSWERING,
    ASKING_NAME,
    AWAITING_FEEDBACK,
    CONFIRMING_LABEL,
    DOUBTING_NAME,
    IDLE,
    NAME,
    STATUS_TRIGGER,
    TIMERS,
    VIEWS_FAILED,
    VIEWS_PROGRESS,
)
from dialogue.table import NAME_ANSWERS, NAMING_INTENTS, NEEDS

log = logging.getLogger("dialogue.machine")


class Interpreters(Context):
    def interpret_utterance(self, event: EventData) -> None:
        text = " ".join(str(event.kwargs["text"]).split())
        source, confidence = event.kwargs["source"], event.kwargs["confidence"]
        understood: Understood | None = event.kwargs["understood"]
        self._answer_timeout_s = self.config.answer_timeout(source)
        if self.state in ANSWERING:
            self.timers.arm("answer", self._answer_timeout_s)  # the user spoke: the answer time restarts
        unsure = source == "asr" and confidence is not None and confidence < self.config.asr_min_confidence
        if not text or unsure:
            self._say("repeat")
        elif understood is None and "nlu" in self.down:
            self._say("component_unavailable", component="nlu")
        else:
            self._understood(understood or self.ports.understanding.parse(text), text)

    def _understood(self, understood: Understood, text: str) -> None:
        intent = Intent.parse(str(understood.intent))
        label = clean_label(understood.entity)
        trigger = str(intent)
        if self.state == ASKING_NAME:
            label = label or self._bare_name(intent, understood.confidence, text)
            if label is not None or intent in NAME_ANSWERS:
                trigger = NAME  # an answer to "what is it?", counted when it holds no name
        elif intent == Intent.CONFIRM and label is not None and label != self._proposed():
            # "It's mug." is a statement of the name, not a yes to what the robot proposed.
            trigger = str(Intent.REQUEST_LEARN if self.state == IDLE else Intent.REJECT)
        if intent != Intent.OUT_OF_SCOPE:
            self._misunderstandings = 0
        missing = [c for c in NEEDS.get(intent, ()) if c in self.down]
        if missing:
            self._say("component_unavailable", component=missing[0])
        else:
            self.trigger(trigger, label=label)

    def _bare_name(self, intent: Intent, confidence: float, text: str) -> str | None:
        """A bare noun phrase ("Soda can.") answering "what is it?", unless the NLU is sure it is more."""
        if is_bare_name(text) and (intent in NAMING_INTENTS or confidence < self.config.bare_name_confidence):
            return clean_label(text)
        return None

    def _proposed(self) -> str | None:
        """The label the robot's pending question put forward ("It's a shampoo.", "Did you say soda?",
        "Is it really a banana?")."""
        episode = self.episode
        proposals = {
            AWAITING_FEEDBACK: episode.recognised,
            CONFIRMING_LABEL: episode.label,
            DOUBTING_NAME: episode.label,
        }
        return proposals.get(self.state)

    def interpret_progress(self, event: EventData) -> None:
        progress: ViewsProgress = event.kwargs["progress"]
        if self._request is not None and progress.request_id == self._request.request_id:
            self._request_progressed = True
            collected = self.episode.kept_count + max(0, progress.collected)
            self.trigger(VIEWS_PROGRESS, collected=collected, total=self.config.learn_views)

    def interpret_collected(self, event: EventData) -> None:
        result: CollectResult = event.kwargs["result"]
        if self._request is None or result.request_id != self._request.request_id:
            log.debug("ignoring stale collection result %s", result.request_id)
            return
        request, self._request = self._request, None
        self.timers.disarm("views")
        self.episode.result = result
        if result.status == CollectStatus.COMPLETE:
            self.episode.recognition = self._recognize(request.purpose, result.views)
        elif result.views is not None and request.purpose == CollectPurpose.LEARN:
            self.episode.kept_views.append(result.views)
            self.episode.kept_count += max(0, result.count)
        self.trigger(STATUS_TRIGGER.get(result.status, VIEWS_FAILED))

    def _recognize(self, purpose: CollectPurpose, views: object) -> MemoryAnswer | None:
        """What the object is: asked for ("What is this?"), or to check a name being taught (issue 12)."""
        if purpose == CollectPurpose.LEARN and not self._known():
            return None
        recognition = self.ports.memory.recognize(views)
        return MemoryAnswer(clean_label(recognition.label), recognition.confidence)

    def interpret_timer(self, event: EventData) -> None:
        name = event.kwargs["name"]
        if self.timers.armed(name):
            self.timers.disarm(name)
            self._timer_fired(name)

    def fire_due_timers(self, event: EventData) -> None:
        for name in self.timers.pop_due():
            self._timer_fired(name)

    def _timer_fired(self, name: str) -> None:
        if name == "views":
            self._cancel_collect()
        if name in TIMERS:
            self.trigger(TIMERS[name])

    def interpret_component(self, event: EventData) -> None:
        name, up = event.kwargs["name"], event.kwargs["up"]
        if up:
            if name in self.down:
                self.down.discard(name)
                self._say("component_back", component=name)
        elif name not in self.down:
            self.down.add(name)
            self._say("component_down", component=name)
            if self.state != IDLE and name in ("camera", "vision", "memory"):
                self._cancel_collect()
                self.trigger(ABORT)
