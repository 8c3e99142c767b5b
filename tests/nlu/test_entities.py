from __future__ import annotations

import pytest

from nlu import entities, spacy_model
from nlu.text import normalise


def _entity(text: str) -> str | None:
    return entities.extract(spacy_model.analyse(normalise(text)))


@pytest.mark.parametrize(
    ("text", "entity"),
    [
        # The paper's Fig. 3: "of" joins the NPs, the NP on the table is dropped.
        ("This is a box of cookies on the kitchen table", "box of cookies"),
        ("this is my coffee mug", "coffee mug"),
        ("That's a Water Bottle.", "water bottle"),
        ("learn the tea kettle", "tea kettle"),
        ("call this a sponge", "sponge"),
        ("this is called a spatula", "spatula"),
        ("forget the stapler", "stapler"),
        ("remove salt shaker from your memory", "salt shaker"),
        ("No, it's laundry detergent", "laundry detergent"),
        ("no it's not a cup it's a bowl", "bowl"),
        ("here is a pair of scissors", "pair of scissors"),
        ("get rid of the whisk", "whisk"),
        ("no its a tea kettle", "tea kettle"),  # ASR lost the apostrophe
        ("thats a salt shaker", "salt shaker"),
        ("delete banana from your memory", "banana"),  # the imperative misparsed as an adjective
        ("this is a name tag", "name tag"),  # ...but a teaching verb inside a phrase stays
        ("No, I said apple", "apple"),  # a correction reports the name, however "said" was parsed
        ("nope, I said banana", "banana"),
        ("no I meant the whisk", "whisk"),
        ("this is a blue ceramic coffee mug from Lisbon", "coffee mug"),  # a description is not a name
        ("it is a tall black metal desk lamp", "desk lamp"),
        ("learn this as a wooden spoon", "wooden spoon"),  # ...but one adjective is part of it
        ("sorry, this is a long sentence, but this is a red plastic lunch box", "lunch box"),
        ("that's a cup", "cup"),
    ],
)
def test_entity(text: str, entity: str) -> None:
    assert _entity(text) == entity


@pytest.mark.parametrize(
    "text", ["what is this", "what is this thing", "forget this object", "of course", "not a cup", "yes", ""]
)
def test_no_entity(text: str) -> None:
    assert _entity(text) is None


@pytest.mark.parametrize("noun", ["soda", "paint", "trash", "watering", "garbage", "beer", "tin", "spray"])
def test_a_modal_that_governs_no_verb_is_read_as_a_noun(noun: str) -> None:
    """The paper's failure: the small model tags "can" as a modal and loses it from the NP."""
    doc = spacy_model.analyse(f"this is a {noun} can")
    assert _entity(f"this is a {noun} can") == f"{noun} can"
    assert any(t.lower_ == "can" and t.tag_ in ("MD", "NN") for t in doc)


@pytest.mark.parametrize(
    ("text", "entity"),
    [("you can call this a can of beans", "can of beans"), ("this is the can opener", "can opener")],
)
def test_real_modals_and_noun_cans_are_untouched(text: str, entity: str) -> None:
    doc = spacy_model.analyse(text)
    assert [t.i for t in doc if entities.is_misread_modal(t) and t.i == 1] == []
    assert _entity(text) == entity


def test_a_modal_attached_to_its_verb_is_not_misread() -> None:
    doc = spacy_model.analyse("can you learn this")
    assert not any(entities.is_misread_modal(t) for t in doc)
    assert _entity("can you learn this") is None
