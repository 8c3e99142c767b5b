"""The dialogue as one table: every row is (trigger, source, dest) plus the conditions that choose it and
what the robot does and says when it is taken.

Why a table: the paper used OpenDial with hand-written rules; a declared table is the same idea, but every
path the conversation can take is visible in one place and can be drawn (``apprentice dialogue graph``).
Rows of one trigger and source are tried in order, the first whose conditions hold is taken. Conditions
only read; ``before`` callbacks store what the event brought (a name, a recognition); ``say`` names the
sentence the robot says once the row is taken (``SayingTransition``); ``after`` starts what comes next.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, cast

from transitions import EventData, Transition

from dialogue.ports import Intent
from dialogue.states import (
    ABORT,
    ANSWER_TIMEOUT,
    ASKING_NAME,
    AWAITING_FEEDBACK,
    CHOOSING_OBJECT,
    COLLECTED,
    COLLECTING,
    COMPONENT_CHANGED,
    CONFIRMING_ALIAS,
    CONFIRMING_FORGET,
    CONFIRMING_FORGET_ALL,
    CONFIRMING_LABEL,
    DOUBTING_NAME,
    HEARD,
    IDLE,
    LEARNING,
    NAME,
    NOT_IDLE,
    OBJECT_CHOSEN,
    OBJECT_LOST,
    PROGRESSED,
    RECOGNISING,
    TICKED,
    TIMER_DUE,
    USER_TRIGGERS,
    VIEWS_AMBIGUOUS,
    VIEWS_COMPLETE,
    VIEWS_FAILED,
    VIEWS_LOST,
    VIEWS_NONE,
    VIEWS_PROGRESS,
    VIEWS_TIMEOUT,
    WORLD_TRIGGERS,
)


@dataclass(frozen=True)
class Field:
    """A slot filled from the episode's field ``name`` (``say`` slots are the episode's label, known match
    and view count unless a row says otherwise)."""

    name: str


class Speaker(Protocol):
    def speak(self, key: str, slots: dict[str, Any]) -> None: ...


class SayingTransition(Transition):
    """A transition row with ``say=`` (a template name) and ``slots=``: the robot says it once the row is
    taken, after ``before`` stored what the sentence needs and before ``after`` starts what comes next.

    The model provides ``speak(key, slots)``; an empty template says nothing.
    """

    def __init__(
        self, *args: Any, say: str | None = None, slots: dict[str, Any] | None = None, **kwargs: Any
    ) -> None:
        super().__init__(*args, **kwargs)
        self.say = say
        self.slots = dict(slots or {})
        if say is not None:
            self.after.insert(0, self._speak)

    def _speak(self, event: EventData) -> None:
        assert self.say is not None
        cast(Speaker, event.model).speak(self.say, self.slots)


def _t(trigger: str, source: str | list[str], dest: str | None, **details: Any) -> dict[str, Any]:
    # Plain str: an Intent member hashes by its name, and transitions looks triggers up in a dict.
    return {"trigger": str(trigger), "source": source, "dest": dest, **details}


_TAKE = {"before": ["count_attempt", "take_name"]}


def _label_given(trigger: str, source: str | list[str]) -> list[dict[str, Any]]:
    """The user has named the object (or tried to): confirm it, ask about a similar label, or learn."""
    return [
        _t(trigger, source, IDLE, unless="has_entity", conditions="names_exhausted",
           say="name_attempts_exhausted"),
        _t(trigger, source, ASKING_NAME, unless="has_entity", say="ask_name", **_TAKE),
        _t(trigger, source, IDLE, conditions="names_exhausted", say="name_attempts_exhausted"),
        _t(trigger, source, CONFIRMING_LABEL, conditions="must_confirm", say="did_you_say", **_TAKE),
        _t(trigger, source, CONFIRMING_ALIAS, conditions="has_similar_known",
           before=[*_TAKE["before"], "take_similar"], say="same_as_known"),
        _t(trigger, source, LEARNING, after="start_learning", **_TAKE),
    ]  # fmt: skip


def _recognise_request(trigger: str, source: str | list[str]) -> list[dict[str, Any]]:
    """'What is this?': look at the table first, so an empty or crowded table is answered at once."""
    return [
        _t(trigger, source, IDLE, conditions="no_object", say="no_object"),
        _t(trigger, source, CHOOSING_OBJECT, conditions="ambiguous", before="choose_for_recognition",
           say="several_objects"),
        _t(trigger, source, ASKING_NAME, conditions="knows_nothing", say="unknown_object"),
        _t(trigger, source, RECOGNISING, say="looking", after="start_recognition"),
    ]  # fmt: skip


def _object_chosen(trigger: str) -> list[dict[str, Any]]:
    return [
        _t(trigger, CHOOSING_OBJECT, IDLE, conditions="no_object", say="no_object"),
        _t(trigger, CHOOSING_OBJECT, None, conditions="ambiguous", say="still_several"),
        _t(trigger, CHOOSING_OBJECT, LEARNING, conditions="choosing_for_learning", after="start_learning"),
        _t(trigger, CHOOSING_OBJECT, RECOGNISING, say="looking", after="start_recognition"),
    ]


def _learning_ends(trigger: str, source: str | list[str] = [LEARNING, OBJECT_LOST]) -> list[dict[str, Any]]:  # noqa: B006
    """Views stopped coming during learning: learn from what was kept if it is enough, else give up."""
    return [
        _t(trigger, source, IDLE, conditions="enough_views", before="learn_kept", say="learned_partially"),
        _t(trigger, source, IDLE, say="learning_abandoned"),
    ]


TRANSITIONS: list[dict[str, Any]] = [
    # --- anywhere: social, help, knowledge, misunderstanding, cancel ------------------------------------
    _t(Intent.HELP, "*", None, say="help", after="reprompt"),
    _t(Intent.GREET, "*", None, say="greet", after="reprompt"),
    _t(Intent.THANKS, "*", None, say="you_are_welcome", after="reprompt"),
    _t(Intent.LIST_KNOWN, "*", None, after=["tell_known", "reprompt"]),
    _t(Intent.OUT_OF_SCOPE, "*", None, after="misunderstood"),
    _t(Intent.GOODBYE, "*", IDLE, say="goodbye"),
    _t(Intent.CANCEL, IDLE, None, say="nothing_to_cancel"),
    _t(Intent.CANCEL, NOT_IDLE, IDLE, say="cancelled"),
    # --- recognition ------------------------------------------------------------------------------------
    *_recognise_request(Intent.RECOGNIZE, [IDLE, AWAITING_FEEDBACK]),
    _t(VIEWS_COMPLETE, RECOGNISING, ASKING_NAME, conditions="unknown", say="unknown_object"),
    _t(VIEWS_COMPLETE, RECOGNISING, AWAITING_FEEDBACK, conditions="confident", before="take_recognised",
       say="recognised", slots={"label": Field("recognised")}),
    _t(VIEWS_COMPLETE, RECOGNISING, AWAITING_FEEDBACK, before="take_recognised", say="recognised_unsure",
       slots={"label": Field("recognised")}),
    _t(VIEWS_LOST, RECOGNISING, IDLE, say="object_gone"),
    _t(VIEWS_NONE, RECOGNISING, IDLE, say="no_object"),
    _t(VIEWS_TIMEOUT, RECOGNISING, IDLE, say="views_timeout"),
    _t(VIEWS_AMBIGUOUS, RECOGNISING, CHOOSING_OBJECT, before="choose_for_recognition", say="several_objects"),
    _t(VIEWS_FAILED, sorted(COLLECTING), IDLE, say="component_unavailable", slots={"component": "vision"}),
    # --- feedback on a recognition ----------------------------------------------------------------------
    _t(Intent.CONFIRM, AWAITING_FEEDBACK, IDLE, say="feedback_thanks"),
    _t(Intent.REJECT, AWAITING_FEEDBACK, ASKING_NAME, unless="has_entity", before="reject_recognised",
       say="what_is_it_then"),
    *_label_given(Intent.REJECT, AWAITING_FEEDBACK),
    *_label_given(Intent.REQUEST_LEARN, [IDLE, AWAITING_FEEDBACK]),
    # --- naming -----------------------------------------------------------------------------------------
    *_label_given(NAME, ASKING_NAME),
    _t(Intent.CONFIRM, CONFIRMING_LABEL, CONFIRMING_ALIAS, conditions="has_similar_known",
       before="take_similar", say="same_as_known"),
    _t(Intent.CONFIRM, CONFIRMING_LABEL, LEARNING, after="start_learning"),
    _t(Intent.REJECT, CONFIRMING_LABEL, IDLE, unless="has_entity", conditions="names_exhausted",
       say="name_attempts_exhausted"),
    _t(Intent.REJECT, CONFIRMING_LABEL, ASKING_NAME, unless="has_entity", before="count_attempt",
       say="ask_name_again"),
    *_label_given(Intent.REJECT, CONFIRMING_LABEL),
    *_label_given(Intent.REQUEST_LEARN, CONFIRMING_LABEL),
    _t(Intent.CONFIRM, CONFIRMING_ALIAS, LEARNING, after="merge_alias"),
    _t(Intent.REJECT, CONFIRMING_ALIAS, LEARNING, before="reject_match", say="alias_declined",
       after="start_learning"),
    # --- several objects --------------------------------------------------------------------------------
    *_object_chosen(Intent.CONFIRM),
    *_object_chosen(Intent.RECOGNIZE),
    *_object_chosen(OBJECT_CHOSEN),
    _t(Intent.REJECT, CHOOSING_OBJECT, IDLE, say="cancelled"),
    _t(ANSWER_TIMEOUT, CHOOSING_OBJECT, IDLE, say="choose_timeout"),
    # --- learning ---------------------------------------------------------------------------------------
    _t(VIEWS_PROGRESS, LEARNING, None, after="publish_progress"),
    _t(VIEWS_PROGRESS, OBJECT_LOST, LEARNING, say="object_back"),
    _t(VIEWS_COMPLETE, [LEARNING, OBJECT_LOST], DOUBTING_NAME, conditions="looks_like_another",
       before=["keep_last_views", "take_look_alike"], say="name_looks_wrong"),
    _t(VIEWS_COMPLETE, [LEARNING, OBJECT_LOST], IDLE, before=["keep_last_views", "learn_kept"],
       say="finished_learning"),
    _t(VIEWS_LOST, LEARNING, OBJECT_LOST, say="object_lost", after="wait_for_lost_object"),
    *_learning_ends(VIEWS_LOST, OBJECT_LOST),  # lost again: perception already waited for it
    _t(VIEWS_AMBIGUOUS, LEARNING, CHOOSING_OBJECT, unless="has_views", before="choose_for_learning",
       say="several_objects"),
    *_learning_ends(VIEWS_AMBIGUOUS),
    _t(VIEWS_NONE, [LEARNING, OBJECT_LOST], None, conditions="still_waiting", after="look_again"),
    *_learning_ends(VIEWS_NONE),
    *_learning_ends(VIEWS_TIMEOUT),
    # --- a name that looks wrong: the robot recognises the object as something else it knows -------------
    _t(Intent.CONFIRM, DOUBTING_NAME, IDLE, before="learn_kept", say="finished_learning"),
    _t(Intent.REJECT, DOUBTING_NAME, IDLE, say="not_learned"),
    _t(ANSWER_TIMEOUT, DOUBTING_NAME, IDLE, say="doubt_timeout"),
    # --- forgetting -------------------------------------------------------------------------------------
    _t(Intent.FORGET, IDLE, None, unless="has_entity", say="forget_which"),
    _t(Intent.FORGET, IDLE, None, conditions="label_unknown", before="take_name", say="forget_unknown"),
    _t(Intent.FORGET, IDLE, CONFIRMING_FORGET, before="take_forget_label", say="confirm_forget"),
    _t(Intent.CONFIRM, CONFIRMING_FORGET, IDLE, after="forget_label"),
    _t(Intent.REJECT, CONFIRMING_FORGET, IDLE, say="kept"),
    _t(ANSWER_TIMEOUT, CONFIRMING_FORGET, IDLE, say="forget_timeout"),
    _t(Intent.FORGET_ALL, IDLE, None, conditions="knows_nothing", say="known_nothing"),
    _t(Intent.FORGET_ALL, IDLE, CONFIRMING_FORGET_ALL, say="confirm_forget_all"),
    _t(Intent.CONFIRM, CONFIRMING_FORGET_ALL, IDLE, before="forget_everything", say="forgot_all"),
    _t(Intent.REJECT, CONFIRMING_FORGET_ALL, IDLE, say="kept_all"),
    _t(ANSWER_TIMEOUT, CONFIRMING_FORGET_ALL, IDLE, say="forget_all_timeout"),
    # --- unanswered questions ("It's a mug." asked nothing: it ends without a word) ---------------------
    _t(ANSWER_TIMEOUT, AWAITING_FEEDBACK, IDLE, conditions="confident"),
    _t(ANSWER_TIMEOUT, [AWAITING_FEEDBACK, CONFIRMING_LABEL, ASKING_NAME, CONFIRMING_ALIAS], IDLE,
       say="answer_timeout"),
    # --- anything else: a polite answer to the user; a stale view result or time-out is ignored --------
    *[_t(trigger, "*", None, after="answer_unexpected") for trigger in USER_TRIGGERS],
    *[_t(trigger, "*", None) for trigger in WORLD_TRIGGERS],
    _t(ABORT, IDLE, None, after="clear_timers"),
    _t(ABORT, NOT_IDLE, IDLE, after="clear_timers"),
]  # fmt: skip

# The owner's events: each is understood (NLU, recognition, which timer) and fires one trigger above.
INPUTS: list[dict[str, Any]] = [
    _t(HEARD, "*", None, after="interpret_utterance"),
    _t(PROGRESSED, "*", None, after="interpret_progress"),
    _t(COLLECTED, "*", None, after="interpret_collected"),
    _t(TIMER_DUE, "*", None, after="interpret_timer"),
    _t(TICKED, "*", None, after="fire_due_timers"),
    _t(COMPONENT_CHANGED, "*", None, after="interpret_component"),
]

# The question a state asks, said again after help, a greeting, thanks or the list of known objects.
QUESTION_PROMPTS = {
    CONFIRMING_LABEL: "did_you_say",
    CONFIRMING_FORGET: "confirm_forget",
    CONFIRMING_FORGET_ALL: "confirm_forget_all",
    CONFIRMING_ALIAS: "same_as_known",
    DOUBTING_NAME: "name_looks_wrong",
    ASKING_NAME: "ask_name",
    CHOOSING_OBJECT: "several_objects",
}
# The answer to an intent the state has no row for.
UNEXPECTED = {
    IDLE: "nothing_pending",
    RECOGNISING: "still_looking",
    LEARNING: "still_learning",
    OBJECT_LOST: "still_learning",
    ASKING_NAME: "ask_name",
    CHOOSING_OBJECT: "still_several",
    AWAITING_FEEDBACK: "not_now",
}  # default: "Please answer yes or no."
# Components an intent needs; asked for while one is down, the robot says so instead of trying.
NEEDS = {
    Intent.RECOGNIZE: ("camera", "vision", "memory"),
    Intent.REQUEST_LEARN: ("memory",),
    Intent.FORGET: ("memory",),
    Intent.FORGET_ALL: ("memory",),
    Intent.LIST_KNOWN: ("memory",),
}
# Intents that, where a name was asked for, are an attempt at answering it (with or without a name);
# the others (help, greet, thanks, list, cancel, goodbye, out of scope) are handled as themselves anywhere.
NAME_ANSWERS = frozenset(
    {Intent.REQUEST_LEARN, Intent.REJECT, Intent.CONFIRM, Intent.RECOGNIZE, Intent.FORGET}
)
# Intents a bare noun phrase ("Soda can.") is taken as a name for, however sure the NLU is.
NAMING_INTENTS = frozenset({Intent.REQUEST_LEARN, Intent.OUT_OF_SCOPE})
