"""The dialogue's states, the tags that group them, and the triggers that are not intents.

Why tags: what the manager does on entering a state (arm the answer timer, keep or cancel a view collection)
depends on the kind of state, not on its name; transitions' ``Tags`` extension lets the table say so once.
"""

from __future__ import annotations

from typing import Any

from dialogue.ports import CollectStatus, Intent

IDLE = "idle"
RECOGNISING = "recognising"
AWAITING_FEEDBACK = "awaiting_feedback"
CONFIRMING_LABEL = "confirming_label"
ASKING_NAME = "asking_name"
CONFIRMING_ALIAS = "confirming_alias"
DOUBTING_NAME = "doubting_name"
LEARNING = "learning"
OBJECT_LOST = "object_lost"
CONFIRMING_FORGET = "confirming_forget"
CONFIRMING_FORGET_ALL = "confirming_forget_all"
CHOOSING_OBJECT = "choosing_object"

# Tags: ``collecting`` a view collection is in flight; ``question`` the robot asked something and says it
# again after help; ``awaits_answer`` the answer timer runs.
COLLECTING_TAG = "collecting"
QUESTION_TAG = "question"
AWAITS_ANSWER_TAG = "awaits_answer"
STATE_TAGS: dict[str, tuple[str, ...]] = {
    IDLE: (),
    RECOGNISING: (COLLECTING_TAG,),
    AWAITING_FEEDBACK: (QUESTION_TAG, AWAITS_ANSWER_TAG),
    CONFIRMING_LABEL: (QUESTION_TAG, AWAITS_ANSWER_TAG),
    ASKING_NAME: (QUESTION_TAG, AWAITS_ANSWER_TAG),
    CONFIRMING_ALIAS: (QUESTION_TAG, AWAITS_ANSWER_TAG),
    DOUBTING_NAME: (QUESTION_TAG, AWAITS_ANSWER_TAG),
    LEARNING: (COLLECTING_TAG,),
    OBJECT_LOST: (COLLECTING_TAG,),
    CONFIRMING_FORGET: (QUESTION_TAG, AWAITS_ANSWER_TAG),
    CONFIRMING_FORGET_ALL: (QUESTION_TAG, AWAITS_ANSWER_TAG),
    CHOOSING_OBJECT: (QUESTION_TAG, AWAITS_ANSWER_TAG),
}
STATES = list(STATE_TAGS)
NOT_IDLE = [s for s in STATES if s != IDLE]


def tagged(tag: str) -> frozenset[str]:
    return frozenset(s for s, tags in STATE_TAGS.items() if tag in tags)


def state_specs() -> list[dict[str, Any]]:
    """The states as transitions' ``Tags`` states take them."""
    return [{"name": name, "tags": list(tags)} for name, tags in STATE_TAGS.items()]


COLLECTING = tagged(COLLECTING_TAG)
ANSWERING = tagged(AWAITS_ANSWER_TAG)  # states with an answer time-out
QUESTIONS = tagged(QUESTION_TAG)

# Triggers derived from the user's words, or events from perception and timers.
NAME = "name"  # a name given where one was asked for (entity, or a bare noun phrase)
VIEWS_PROGRESS = "views_progress"
VIEWS_COMPLETE = "views_complete"
VIEWS_LOST = "views_lost"
VIEWS_NONE = "views_none"
VIEWS_AMBIGUOUS = "views_ambiguous"
VIEWS_FAILED = "views_failed"
VIEWS_TIMEOUT = "views_timeout"
ANSWER_TIMEOUT = "answer_timeout"
OBJECT_CHOSEN = "object_chosen"
ABORT = "abort"  # a port failed or a bug: back to idle, the memory untouched
TIMERS = {"answer": ANSWER_TIMEOUT, "views": VIEWS_TIMEOUT}
STATUS_TRIGGER = {
    CollectStatus.COMPLETE: VIEWS_COMPLETE,
    CollectStatus.LOST: VIEWS_LOST,
    CollectStatus.TIMEOUT: VIEWS_TIMEOUT,
    CollectStatus.NO_OBJECT: VIEWS_NONE,
    CollectStatus.AMBIGUOUS: VIEWS_AMBIGUOUS,
    CollectStatus.FAILED: VIEWS_FAILED,
}
USER_TRIGGERS = [str(i) for i in Intent] + [NAME]
WORLD_TRIGGERS = [*TIMERS.values(), *STATUS_TRIGGER.values(), VIEWS_PROGRESS, OBJECT_CHOSEN]

# The owner's events, each handled as one internal transition (so transitions queues them all alike).
HEARD = "heard"
PROGRESSED = "progressed"
COLLECTED = "collected"
TIMER_DUE = "timer_due"
TICKED = "ticked"
COMPONENT_CHANGED = "component_changed"
