"""Each transition of the dialogue manager, driven through fake ports."""

from __future__ import annotations

import pytest
from dialogue_fakes import Rig

from dialogue.config import DialogueConfig
from dialogue.machine import STATES, TRANSITIONS, DialogueManager, clean_label
from dialogue.ports import CollectPurpose, CollectStatus, Intent, MemoryAnswer, Scene, SceneObject, Understood
from dialogue.table import INPUTS

SEVERAL = Scene((SceneObject("a"), SceneObject("b")))


def learning_rig(label: str = "mug", **config: object) -> Rig:
    rig = Rig(config=DialogueConfig().replace(config))
    assert rig.user("request_learn", label) == [f"Did you say {label}?"]
    assert rig.user("confirm") == [f"Ok, could you show me the {label}?"]
    assert rig.state == "learning"
    return rig


# --- the paper's dialogues (Sec. V-A) ---------------------------------------------------------------


def test_paper_dialogue_wrong_recognition_is_corrected() -> None:
    rig = Rig()
    rig.teach("shampoo")
    rig.memory.answer = MemoryAnswer("shampoo", 0.9)
    assert rig.user("recognize") == []
    assert rig.state == "recognising" and rig.request.purpose == CollectPurpose.RECOGNISE
    assert rig.views() == ["It's a shampoo."]
    assert rig.user("reject", "laundry detergent") == ["Did you say laundry detergent?"]
    assert rig.user("confirm") == ["Ok, could you show me the laundry detergent?"]
    assert rig.request.purpose == CollectPurpose.LEARN and rig.request.n_views == 30
    assert rig.views() == ["I finished learning the laundry detergent."]
    assert rig.state == "idle"
    assert sorted(rig.memory.known) == ["laundry detergent", "shampoo"]
    assert rig.memory.known["laundry detergent"] == [f"views#{rig.request.request_id}"]


def test_paper_dialogue_wrong_entity_is_clarified() -> None:
    rig = Rig()
    assert rig.user("request_learn", "soda") == ["Did you say soda?"]
    assert rig.user("reject") == ["Ohh, I see... Could you say just the name of the object again please?"]
    assert rig.state == "asking_name"
    said = rig.manager.on_user_utterance("Soda can.")  # out of scope for the NLU: a bare name
    assert said == ["Did you say soda can?"]
    assert rig.user("confirm") == ["Ok, could you show me the soda can?"]
    assert rig.views() == ["I finished learning the soda can."]
    assert list(rig.memory.known) == ["soda can"]


# --- recognition -------------------------------------------------------------------------------------


def test_confident_recognition_confirmed() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.memory.answer = MemoryAnswer("mug", 0.95)
    rig.user("recognize")
    assert rig.views() == ["It's a mug."]
    assert rig.state == "awaiting_feedback"
    assert rig.user("confirm") == ["Great!"]
    assert rig.state == "idle"


def test_low_confidence_recognition_is_a_question() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.memory.answer = MemoryAnswer("mug", 0.3)
    rig.user("recognize")
    assert rig.views() == ["I think it's a mug?"]


def test_article_follows_the_label() -> None:
    rig = Rig()
    rig.teach("apple")
    rig.memory.answer = MemoryAnswer("apple", 0.9)
    rig.user("recognize")
    assert rig.views() == ["It's an apple."]


def test_unknown_object_is_learned_from_the_answer() -> None:
    rig = Rig()
    rig.teach("banana")
    rig.user("recognize")
    assert rig.views() == ["I don't know this object. What is it?"]
    assert rig.state == "asking_name"
    assert rig.user("request_learn", "apple") == ["Did you say apple?"]
    rig.user("confirm")
    rig.views()
    assert "apple" in rig.memory.known


def test_knowing_nothing_skips_the_recognition() -> None:
    rig = Rig()
    assert rig.user("recognize") == ["I don't know this object. What is it?"]
    assert rig.perception.requests == []


def test_no_object_in_front() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.perception.scene_now = Scene()
    assert rig.user("recognize") == ["I can't see any object. Please put it on the table in front of me."]
    assert rig.state == "idle" and rig.perception.requests == []


def test_several_objects_then_one_chosen() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.perception.scene_now = SEVERAL
    assert rig.user("recognize")[0].startswith("I can see several objects.")
    assert rig.state == "choosing_object"
    assert rig.user("confirm")[0].startswith("I still can't tell")
    rig.perception.scene_now = Scene((SceneObject("a"), SceneObject("b", moving=True)))
    rig.user("confirm")
    assert rig.state == "recognising" and rig.request.object_id == "b"


def test_the_moving_object_is_taken_at_once() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.perception.scene_now = Scene((SceneObject("a"), SceneObject("b", moving=True)))
    rig.user("recognize")
    assert rig.state == "recognising" and rig.request.object_id == "b"


def test_scene_event_resolves_the_choice() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.perception.scene_now = SEVERAL
    rig.user("recognize")
    rig.perception.scene_now = Scene((SceneObject("a"),))
    rig.manager.on_scene(rig.perception.scene_now)
    assert rig.state == "recognising"


def test_choice_time_out() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.perception.scene_now = SEVERAL
    rig.user("recognize")
    assert rig.advance(19.9) == []
    assert rig.advance(0.2) == ["I still don't know which object you mean, so let's leave it for now."]
    assert rig.state == "idle"


@pytest.mark.parametrize(
    ("status", "reply"),
    [
        (CollectStatus.LOST, "I can't see the object any more."),
        (CollectStatus.NO_OBJECT, "I can't see any object. Please put it on the table in front of me."),
        (
            CollectStatus.TIMEOUT,
            "I couldn't get a good look at the object in time. Please hold it still in front of me.",
        ),
        (CollectStatus.FAILED, "Sorry, I can't do that right now: my vision is not working."),
    ],
)
def test_recognition_collection_fails(status: CollectStatus, reply: str) -> None:
    rig = Rig()
    rig.teach("mug")
    rig.user("recognize")
    assert rig.views(status, 0) == [reply]
    assert rig.state == "idle"


def test_recognition_ambiguous_asks_which() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.user("recognize")
    rig.views(CollectStatus.AMBIGUOUS, 0)
    assert rig.state == "choosing_object"


def test_recognition_views_watchdog() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.user("recognize")
    request = rig.request
    assert rig.advance(rig.manager.config.views_timeout_s + 2.5)[0].startswith("I couldn't get a good look")
    assert rig.state == "idle" and request.request_id in rig.perception.cancelled
    assert rig.views() == []  # the late answer is stale and ignored


def test_feedback_rejection_without_name() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.memory.answer = MemoryAnswer("mug", 0.9)
    rig.user("recognize")
    rig.views()
    assert rig.user("reject") == ["Oh, what is it then?"]
    assert rig.state == "asking_name"


def test_feedback_time_out() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.memory.answer = MemoryAnswer("mug", 0.3)
    rig.user("recognize")
    assert rig.views() == ["I think it's a mug?"]
    assert rig.advance(21) == ["I didn't get an answer, so let's leave it for now."]
    assert rig.state == "idle"


def test_a_statement_is_not_followed_by_an_unanswered_question() -> None:
    # "It's a mug." asked nothing: the feedback window closes without "I didn't get an answer".
    rig = Rig()
    rig.teach("mug")
    rig.memory.answer = MemoryAnswer("mug", 0.9)
    rig.user("recognize")
    assert rig.views() == ["It's a mug."]
    assert rig.advance(21) == []
    assert rig.state == "idle"


# --- naming, similar labels -------------------------------------------------------------------------


def test_learn_request_without_a_name() -> None:
    rig = Rig()
    assert rig.user("request_learn", None) == ["What is the name of the object?"]
    assert rig.state == "asking_name"
    assert rig.user("confirm") == ["What is the name of the object?"]


def test_correction_while_confirming() -> None:
    rig = Rig()
    rig.user("request_learn", "soda")
    assert rig.user("reject", "soda can") == ["Did you say soda can?"]
    assert rig.state == "confirming_label"


def name_rig() -> Rig:
    rig = Rig()
    rig.user("request_learn", "soda")
    rig.user("reject")
    assert rig.state == "asking_name"
    return rig


@pytest.mark.parametrize(
    ("intent", "confidence"), [("request_learn", 0.41), ("out_of_scope", 0.9), ("confirm", 0.25)]
)
def test_bare_name_with_punctuation_is_a_name(intent: str, confidence: float) -> None:
    # What a real NLU makes of "Soda can." / "Mug.": some intent, no entity, low confidence.
    rig = name_rig()
    said = rig.manager.on_user_utterance("Soda can.", understood=Understood(Intent(intent), confidence))
    assert said == ["Did you say soda can?"]


@pytest.mark.parametrize(("text", "intent"), [("Yes.", "confirm"), ("cancel", "cancel"), ("help", "help")])
def test_a_sure_intent_is_not_taken_for_a_name(text: str, intent: str) -> None:
    rig = name_rig()
    said = rig.manager.on_user_utterance(text, understood=Understood(Intent(intent), 0.9))
    assert not any("Did you say" in line for line in said)


def test_confirm_with_a_new_name_is_a_name() -> None:
    # "It's mug." comes out of the NLU as confirm + entity: a statement of the name, not a yes.
    rig = name_rig()
    assert rig.user("confirm", "mug") == ["Did you say mug?"]
    assert rig.user("confirm", "cup") == ["Did you say cup?"]
    assert rig.user("confirm", "cup") == ["Ok, could you show me the cup?"]


def test_confirm_with_another_label_corrects_a_recognition() -> None:
    rig = Rig()
    rig.teach("shampoo")
    rig.memory.answer = MemoryAnswer("shampoo", 0.9)
    rig.user("recognize")
    assert rig.views() == ["It's a shampoo."]
    assert rig.user("confirm", "laundry detergent") == ["Did you say laundry detergent?"]


def test_confirm_with_a_name_in_idle_teaches_it() -> None:
    assert Rig().user("confirm", "mug") == ["Did you say mug?"]


def test_name_asked_at_most_max_name_attempts_times() -> None:
    rig = Rig(config=DialogueConfig(max_name_attempts=3))
    assert rig.user("request_learn") == ["What is the name of the object?"]  # no name: attempt 1
    assert rig.user("confirm") == ["What is the name of the object?"]
    assert rig.user("recognize") == ["Sorry, I can't get the name right. Let's try again later."]
    assert rig.state == "idle"


def test_names_rejected_too_often() -> None:
    rig = Rig(config=DialogueConfig(max_name_attempts=2))
    rig.user("request_learn", "box")
    rig.user("reject")
    rig.user("request_learn", "cookie")
    assert rig.user("reject") == ["Sorry, I can't get the name right. Let's try again later."]
    assert rig.state == "idle"


def test_label_not_confirmed_in_time() -> None:
    rig = Rig()
    rig.user("request_learn", "bowl")
    assert rig.advance(25) == ["I didn't get an answer, so let's leave it for now."]
    assert rig.state == "idle" and rig.memory.known == {}


def test_confirmation_can_be_skipped() -> None:
    rig = Rig(config=DialogueConfig(confirm_labels=False))
    assert rig.user("request_learn", "bowl") == ["Ok, could you show me the bowl?"]
    assert rig.state == "learning"


def test_similar_label_merged_as_alias() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.user("request_learn", "cup")
    assert rig.user("confirm") == ["Is a cup the same as the mug?"]
    assert rig.state == "confirming_alias"
    assert rig.user("confirm") == [
        "Ok, I will remember that a cup is the same as the mug.",
        "Ok, could you show me the mug?",
    ]
    rig.views()
    assert rig.memory.aliases == {"cup": "mug"} and sorted(rig.memory.known) == ["mug"]


def test_similar_label_kept_apart() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.user("request_learn", "cup")
    rig.user("confirm")
    assert rig.user("reject") == ["Ok, a cup is something new for me.", "Ok, could you show me the cup?"]
    rig.views()
    assert sorted(rig.memory.known) == ["cup", "mug"] and rig.memory.aliases == {}


def test_dissimilar_label_is_not_asked_about() -> None:
    rig = Rig()
    rig.teach("shampoo")
    rig.user("request_learn", "laundry detergent")
    assert rig.user("confirm") == ["Ok, could you show me the laundry detergent?"]


def test_a_corrected_recognition_is_not_offered_as_the_same() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.memory.answer = MemoryAnswer("mug", 0.9)
    rig.user("recognize")
    rig.views()
    rig.user("reject", "cup")
    assert rig.user("confirm") == ["Ok, could you show me the cup?"]


def test_known_alias_learns_into_its_label() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.memory.aliases["cup"] = "mug"
    rig.user("request_learn", "cup")
    assert rig.user("confirm") == ["Ok, could you show me the cup?"]
    rig.views()
    assert sorted(rig.memory.known) == ["mug"] and len(rig.memory.known["mug"]) == 2


# --- learning ----------------------------------------------------------------------------------------


def test_progress_is_published() -> None:
    rig = learning_rig()
    rig.progress(7)
    last = rig.states.changes[-1]
    assert (last.state, last.collected, last.total, last.label) == ("learning", 7, 30, "mug")


def test_object_lost_keeps_views_and_resumes() -> None:
    rig = learning_rig()
    assert rig.views(CollectStatus.LOST, 12) == ["I lost sight of the mug. Could you show it to me again?"]
    assert rig.state == "object_lost"
    assert rig.request.n_views == 18 and rig.request.timeout_s == rig.manager.config.reappear_timeout_s
    rig.progress(1)
    assert rig.state == "learning"
    assert rig.views() == ["I finished learning the mug."]
    assert len(rig.memory.known["mug"]) == 2  # both partial collections


def test_lost_object_not_back_learns_partially() -> None:
    rig = learning_rig()
    rig.views(CollectStatus.LOST, 12)
    assert rig.advance(20) == ["I could only see the mug for a while, so I learned it from 12 views."]
    assert rig.state == "idle" and "mug" in rig.memory.known


def test_lost_with_too_few_views_gives_up() -> None:
    rig = learning_rig()
    rig.views(CollectStatus.LOST, 3)
    assert rig.views(CollectStatus.TIMEOUT, 0) == [
        "I couldn't see the mug long enough, so I stopped learning it."
    ]
    assert rig.memory.known == {}


def test_lost_again_after_reappearing_ends_learning() -> None:
    rig = learning_rig()
    rig.views(CollectStatus.LOST, 12)
    assert rig.views(CollectStatus.LOST, 2)[0].startswith("I could only see the mug")
    assert rig.state == "idle"


def test_an_empty_table_is_watched_until_the_deadline() -> None:
    # Real vision reports "no object" after about a second; the user has views_timeout_s to show it.
    rig = learning_rig()
    first = rig.request
    rig.clock.advance(10)
    assert rig.views(CollectStatus.NO_OBJECT, 0) == []
    assert rig.state == "learning" and rig.request.request_id != first.request_id
    assert rig.request.timeout_s == pytest.approx(first.timeout_s - 10)
    assert rig.views() == ["I finished learning the mug."]


def test_an_empty_table_after_the_deadline_ends_learning() -> None:
    rig = learning_rig()
    rig.clock.advance(rig.manager.config.views_timeout_s)
    assert rig.views(CollectStatus.NO_OBJECT, 0) == [
        "I couldn't see the mug long enough, so I stopped learning it."
    ]
    assert rig.state == "idle"


def test_a_lost_object_is_awaited_for_the_reappear_time_out() -> None:
    rig = learning_rig()
    rig.views(CollectStatus.LOST, 12)
    assert rig.views(CollectStatus.NO_OBJECT, 0) == []
    assert rig.state == "object_lost"
    assert rig.advance(20) == ["I could only see the mug for a while, so I learned it from 12 views."]


def test_learning_with_several_objects_asks_which_before_any_view() -> None:
    rig = Rig()
    rig.perception.scene_now = SEVERAL
    rig.user("request_learn", "mug")
    assert rig.user("confirm") == [
        "Ok, could you show me the mug?",
        "I can see several objects. Please pick up the one you mean and move it a little.",
    ]
    assert rig.state == "choosing_object" and rig.perception.requests == []


def test_nothing_shown_times_out() -> None:
    rig = learning_rig()
    assert rig.advance(33) == ["I couldn't see the mug long enough, so I stopped learning it."]
    assert rig.memory.known == {}


def test_several_objects_when_learning() -> None:
    rig = learning_rig()
    rig.views(CollectStatus.AMBIGUOUS, 0)
    assert rig.state == "choosing_object"
    rig.perception.scene_now = Scene((SceneObject("x"),))
    assert rig.user("confirm") == ["Ok, could you show me the mug?"]
    assert rig.state == "learning" and rig.request.purpose == CollectPurpose.LEARN


def test_talking_while_learning_is_answered() -> None:
    rig = learning_rig()
    assert rig.user("recognize") == [
        "I'm still learning the mug. Keep moving it slowly, or say cancel to stop."
    ]
    assert rig.state == "learning"


# --- cancel, forget, social ----------------------------------------------------------------------------


@pytest.mark.parametrize("intent", ["cancel", "goodbye"])
def test_cancel_or_goodbye_while_learning(intent: str) -> None:
    rig = learning_rig()
    request = rig.request
    assert rig.user(intent) == ["Ok, I stopped." if intent == "cancel" else "Goodbye!"]
    assert rig.state == "idle" and request.request_id in rig.perception.cancelled
    assert rig.views() == [] and rig.memory.known == {}


@pytest.mark.parametrize("state_setup", ["confirming_label", "asking_name", "recognising"])
def test_cancel_anywhere(state_setup: str) -> None:
    rig = Rig()
    rig.teach("mug")
    {
        "confirming_label": lambda: rig.user("request_learn", "cup"),
        "asking_name": lambda: rig.user("request_learn"),
        "recognising": lambda: rig.user("recognize"),
    }[state_setup]()
    assert rig.state == state_setup
    assert rig.user("cancel") == ["Ok, I stopped."]
    assert rig.state == "idle"


def test_nothing_to_cancel() -> None:
    assert Rig().user("cancel") == ["There is nothing to cancel."]


def test_forget_with_confirmation() -> None:
    rig = Rig()
    rig.teach("apple", "banana")
    assert rig.user("forget", "apple") == ["Do you want me to forget the apple?"]
    assert rig.memory.known.keys() == {"apple", "banana"}
    assert rig.user("confirm") == ["Ok, I forgot the apple."]
    assert list(rig.memory.known) == ["banana"]


def test_forget_declined_or_unanswered() -> None:
    rig = Rig()
    rig.teach("apple")
    rig.user("forget", "apple")
    assert rig.user("reject") == ["Ok, I will keep the apple."]
    rig.user("forget", "the apple")
    assert rig.advance(30) == ["I didn't get an answer, so I kept the apple."]
    assert list(rig.memory.known) == ["apple"]


def test_forget_an_alias_forgets_its_label() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.memory.aliases["cup"] = "mug"
    assert rig.user("forget", "cup") == ["Do you want me to forget the mug?"]


def test_forget_unknown_or_unnamed() -> None:
    rig = Rig()
    assert rig.user("forget", "kettle") == ["I don't know anything called kettle."]
    assert rig.user("forget") == ["Which object should I forget?"]
    assert rig.state == "idle"


def test_list_known() -> None:
    rig = Rig()
    assert rig.user("list_known") == ["I don't know any objects yet."]
    rig.teach("mug", "bowl", "apple")
    assert rig.user("list_known") == ["I know the apple, the bowl and the mug."]
    rig.memory.aliases.update({"cup": "mug", "coffee mug": "mug"})
    assert rig.user("list_known") == [
        "I know the apple, the bowl and the mug (also called coffee mug and cup)."
    ]


def test_help_and_greeting_reprompt_a_pending_question() -> None:
    rig = Rig()
    assert rig.user("greet")[0].startswith("Hello!")
    rig.user("request_learn", "bowl")
    said = rig.user("help")
    assert said[0].startswith("You can show me an object") and said[1] == "Did you say bowl?"
    assert rig.state == "confirming_label"


def test_out_of_scope_rephrase_then_help() -> None:
    rig = Rig()
    rephrase = "Sorry, I didn't understand that. Could you say it another way?"
    assert rig.user("out_of_scope") == [rephrase]
    assert rig.user("out_of_scope") == [rephrase]
    assert rig.user("out_of_scope")[0].startswith("Sorry, I still didn't understand.")
    assert rig.user("out_of_scope") == [rephrase]
    rig.user("greet")
    assert rig.user("out_of_scope") == [rephrase]


def test_unexpected_intents_are_answered_politely() -> None:
    rig = Rig()
    assert rig.user("confirm")[0].startswith("I'm not waiting for an answer.")
    rig.user("request_learn", "bowl")
    assert rig.user("forget", "bowl") == ["Please answer yes or no."]
    assert rig.state == "confirming_label"


def test_asr_low_confidence_asks_to_repeat() -> None:
    rig = Rig()
    assert rig.manager.on_user_utterance("what is this", "asr", 0.2) == [
        "Sorry, I didn't catch that. Could you repeat it please?"
    ]
    assert rig.manager.on_user_utterance("   ") == ["Sorry, I didn't catch that. Could you repeat it please?"]


def test_answer_timer_restarts_when_the_user_speaks() -> None:
    rig = Rig()
    rig.user("request_learn", "bowl")
    rig.advance(15)
    rig.user("help")
    assert rig.advance(15) == []
    assert rig.advance(6) == ["I didn't get an answer, so let's leave it for now."]


def test_on_timeout_fires_only_armed_timers() -> None:
    rig = Rig()
    rig.manager.on_timeout("answer")
    rig.manager.on_timeout("bogus")
    assert rig.speech.said == []
    rig.user("request_learn", "bowl")
    rig.manager.on_timeout("answer")
    assert rig.state == "idle"


# --- components ---------------------------------------------------------------------------------------


def test_component_down_during_learning_and_back() -> None:
    rig = learning_rig()
    rig.manager.on_component_down("vision")
    assert rig.speech.said[-1] == "My vision is not working right now."
    assert rig.state == "idle"
    rig.teach("mug")
    assert rig.user("recognize") == ["Sorry, I can't do that right now: my vision is not working."]
    rig.manager.on_component_down("vision")  # announced once
    rig.manager.on_component_up("vision")
    assert rig.speech.said[-1] == "My vision is working again."
    rig.user("recognize")
    assert rig.state == "recognising"


def test_failing_ports_are_answered_and_knowledge_kept() -> None:
    rig = learning_rig()
    rig.teach("bowl")
    rig.memory.fail = True
    assert rig.views() == ["Sorry, I can't do that right now: my memory is not working."]
    assert rig.state == "idle"
    rig.memory.fail = False
    assert list(rig.memory.known) == ["bowl"]
    rig.understanding.fail = True
    assert rig.manager.on_user_utterance("hello") == [
        "Sorry, I can't do that right now: my language understanding is not working."
    ]
    rig.perception.fail = True
    assert rig.user("recognize") == ["Sorry, I can't do that right now: my vision is not working."]


def test_nlu_down_is_known_without_calling_it() -> None:
    rig = Rig()
    rig.manager.on_component_down("nlu")
    assert rig.manager.on_user_utterance("hello")[0].endswith("my language understanding is not working.")


def test_stale_and_foreign_results_are_ignored() -> None:
    rig = learning_rig()
    rig.user("cancel")
    assert rig.views() == []
    rig.user("request_learn", "cup")
    assert rig.state == "confirming_label"


# --- the table itself ------------------------------------------------------------------------------------


def test_every_state_is_reachable_and_every_callback_and_sentence_exists() -> None:
    rig = Rig()
    dests = {t["dest"] for t in TRANSITIONS if t["dest"]}
    assert set(STATES) - {"idle"} <= dests
    for transition in TRANSITIONS + INPUTS:
        for key in ("prepare", "conditions", "unless", "before", "after"):
            names = transition.get(key, [])
            for name in [names] if isinstance(names, str) else names:
                assert callable(getattr(rig.manager, name)), transition
        if "say" in transition:
            assert transition["say"] in rig.manager.templates.texts, transition


def test_no_say_wrappers_and_no_prepare_callbacks() -> None:
    # What the robot says is the rows' say=; preparations that only ran on a group's first row are gone.
    assert not [name for name in vars(DialogueManager) if name.startswith("say_")]
    assert not [t for t in TRANSITIONS if "prepare" in t]


def test_state_changes_are_published() -> None:
    rig = learning_rig()
    rig.views()
    path = [(c.previous, c.state) for c in rig.states.changes if c.trigger != "views_progress"]
    assert path == [("idle", "confirming_label"), ("confirming_label", "learning"), ("learning", "idle")]


@pytest.mark.parametrize(
    ("raw", "clean"),
    [
        ("The Laundry_Detergent.", "laundry detergent"),
        ("  a   box of cookies ", "box of cookies"),
        ("...", None),
        ("x" * 200, None),
        (None, None),
        ("mug\u0000\u0007", "mug"),
    ],
)
def test_clean_label(raw: str | None, clean: str | None) -> None:
    assert clean_label(raw) == clean


def test_broken_speech_and_listener_do_not_break_the_dialogue() -> None:
    rig = Rig()

    def broken(*_: object) -> None:
        raise RuntimeError("speaker unplugged")

    rig.speech.say = broken  # type: ignore[method-assign]
    rig.states.on_state = broken  # type: ignore[method-assign]
    assert rig.user("request_learn", "mug") == ["Did you say mug?"]
    assert rig.state == "confirming_label"


def test_an_unexpected_port_exception_is_answered() -> None:
    rig = Rig()

    def crash() -> list[object]:
        raise ValueError("bug in a port")

    rig.memory.labels = crash  # type: ignore[method-assign]
    rig.user("request_learn", "mug")
    assert rig.user("confirm") == ["Sorry, something went wrong. Let's start again."]
    assert rig.state == "idle"


# --- a name that looks wrong (issue 12) ------------------------------------------------------------------


MUG_SURELY = MemoryAnswer("mug", 0.9)


def doubting_rig(answer: MemoryAnswer = MUG_SURELY) -> Rig:
    rig = Rig()
    rig.teach("mug")
    rig.memory.answer = answer
    rig.user("request_learn", "banana")
    assert rig.user("confirm") == ["Ok, could you show me the banana?"]
    return rig


def test_a_name_that_looks_wrong_is_asked_about_and_learned_on_yes() -> None:
    rig = doubting_rig()
    assert rig.views() == ["I thought this was the mug. Is it really a banana?"]
    assert rig.state == "doubting_name" and "banana" not in rig.memory.known
    assert rig.user("confirm") == ["I finished learning the banana."]
    assert rig.memory.known["banana"] == [f"views#{rig.request.request_id}"]


def test_a_name_that_looks_wrong_is_not_learned_on_no_or_silence() -> None:
    rig = doubting_rig()
    rig.views()
    assert rig.user("reject") == ["Ok, I won't learn it as a banana."]
    assert sorted(rig.memory.known) == ["mug"] and rig.state == "idle"
    rig.user("request_learn", "banana")
    rig.user("confirm")
    rig.views()
    assert rig.advance(21) == ["I didn't get an answer, so I didn't learn the banana."]
    assert sorted(rig.memory.known) == ["mug"]


def test_a_yes_naming_another_object_is_a_no() -> None:
    rig = doubting_rig()
    rig.views()
    assert rig.user("confirm", "mug") == ["Ok, I won't learn it as a banana."]


def test_help_repeats_the_doubt() -> None:
    rig = doubting_rig()
    rig.views()
    assert rig.user("help")[1] == "I thought this was the mug. Is it really a banana?"


@pytest.mark.parametrize(
    "answer",
    [MemoryAnswer("mug", 0.4), MemoryAnswer(None, 0.0), MemoryAnswer("banana", 0.9)],
    ids=["unsure", "unknown", "same name"],
)
def test_no_doubt_when_unsure_unknown_or_the_same(answer: MemoryAnswer) -> None:
    rig = doubting_rig(answer)
    assert rig.views() == ["I finished learning the banana."]


def test_no_doubt_about_a_label_the_user_already_corrected() -> None:
    # "It's a shampoo." "No, it's laundry detergent.": the shampoo look-alike is what the user corrected.
    rig = Rig()
    rig.teach("shampoo")
    rig.memory.answer = MemoryAnswer("shampoo", 0.9)
    rig.user("recognize")
    rig.views()
    rig.user("reject", "laundry detergent")
    rig.user("confirm")
    assert rig.views() == ["I finished learning the laundry detergent."]


def test_no_doubt_after_the_user_said_it_is_something_new() -> None:
    rig = Rig()
    rig.teach("mug")
    rig.memory.answer = MemoryAnswer("mug", 0.9)
    rig.user("request_learn", "cup")
    assert rig.user("confirm") == ["Is a cup the same as the mug?"]
    rig.user("reject")
    assert rig.views() == ["I finished learning the cup."]


def test_nothing_known_is_not_recognised_while_learning() -> None:
    rig = learning_rig()
    rig.views()
    assert rig.memory.recognised_with == []


# --- thanks, forgetting everything, answer time-outs (issue 16) ----------------------------------------


def test_thanks_is_answered_and_a_question_asked_again() -> None:
    rig = Rig()
    assert rig.user("thanks") == ["You're welcome!"]
    rig.user("request_learn", "bowl")
    assert rig.user("thanks") == ["You're welcome!", "Did you say bowl?"]
    assert rig.state == "confirming_label"


def test_forget_everything_asks_and_forgets_on_yes() -> None:
    rig = Rig()
    assert rig.user("forget_all") == ["I don't know any objects yet."]
    rig.teach("apple", "banana")
    assert rig.user("forget_all") == ["Do you want me to forget everything I know?"]
    assert rig.state == "confirming_forget_all" and len(rig.memory.known) == 2
    assert rig.user("confirm") == ["Ok, I forgot everything."]
    assert rig.memory.known == {}


def test_forget_everything_declined_or_unanswered() -> None:
    rig = Rig()
    rig.teach("apple")
    rig.user("forget_all")
    assert rig.user("reject") == ["Ok, I will keep everything I know."]
    rig.user("forget_all")
    assert rig.advance(21) == ["I didn't get an answer, so I kept everything I know."]
    assert list(rig.memory.known) == ["apple"]


def test_forget_everything_with_a_failing_memory_keeps_the_dialogue() -> None:
    rig = Rig()
    rig.teach("apple")
    rig.user("forget_all")
    rig.memory.fail = True
    assert rig.user("confirm") == ["Sorry, I can't do that right now: my memory is not working."]
    assert rig.state == "idle" and rig.states.changes[-1].trigger == "abort"


def test_a_correction_carrying_a_name_is_taken() -> None:
    rig = Rig()
    rig.user("request_learn", "maple")
    assert rig.user("reject", "apple") == ["Did you say apple?"]
    assert rig.user("confirm") == ["Ok, could you show me the apple?"]


def test_typed_input_waits_the_typed_answer_time_out() -> None:
    rig = Rig(config=DialogueConfig(typed_answer_timeout_s=120))
    rig.user("request_learn", "bowl")
    assert rig.advance(60) == []
    assert rig.advance(61) == ["I didn't get an answer, so let's leave it for now."]


def test_spoken_input_keeps_the_spoken_answer_time_out() -> None:
    rig = Rig(config=DialogueConfig(typed_answer_timeout_s=120))
    understood = Understood(Intent.REQUEST_LEARN, 1.0, "bowl")
    rig.manager.on_user_utterance("this is a bowl", "asr", 0.9, understood)
    assert rig.advance(21) == ["I didn't get an answer, so let's leave it for now."]


def test_the_typed_answer_time_out_is_a_checked_setting() -> None:
    assert DialogueConfig().replace({"typed_answer_timeout_s": 90}).typed_answer_timeout_s == 90.0
    assert DialogueConfig().replace({"typed_answer_timeout_s": None}).typed_answer_timeout_s is None
    with pytest.raises(ValueError, match="typed_answer_timeout_s"):
        DialogueConfig().replace({"typed_answer_timeout_s": "long"})
    with pytest.raises(ValueError, match="positive"):
        DialogueConfig(typed_answer_timeout_s=0)
