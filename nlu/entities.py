"""Open-set entity extraction with spaCy's dependency parser (Part et al., Sec. III-B.2).

Every noun phrase is analysed; a phrase is kept when it is the predicate of "be" ("this is *a box*"),
the object of a teaching verb ("learn *the tea kettle*", "call this *a sponge*"), or hangs off "of"
("get rid of *the whisk*"). Phrases joined by "of" become one entity ("a box of cookies"), and
determiners, possessives and pronouns are dropped. Repairs of the small model's known misparses are
grammatical rules rather than word lists (measured in docs/NLU.md):

* a *modal* that governs no verb is a noun: English modals always head a verb chain, so "can" tagged
  MD but not attached as ``aux`` ("this is a soda can", "a paint can") is read as the phrase's head;
* adjacent nominal siblings are one compound ("a trash can" parsed as two ``attr`` of "is");
* a sentence-initial teaching verb parsed as an adjective is the imperative ("delete banana").

Corrections report what was said ("no, I said *apple*", "I meant *the whisk*"): the object of a
reporting verb is a name too. A description is not a name: when two or more pre-modifiers include an
adjective ("a blue ceramic coffee mug", "a tall black metal desk lamp"), the name is the head noun and
the one noun (or gerund) right before it ("coffee mug", "desk lamp"); a single adjective stays ("wooden
spoon"). Nouns about the talk itself ("a long *sentence*", "a *lot* to take in") name nothing.
"""

from __future__ import annotations

from collections.abc import Iterator

from spacy.tokens import Doc, Token

_BE = "be"
# Verbs whose object is the thing being taught, asked about or forgotten.
TEACHING_VERBS = frozenset(
    {
        "learn", "call", "name", "label", "teach", "remember", "memorize", "memorise", "forget",
        "unlearn", "delete", "remove", "erase", "wipe", "drop", "hold", "show",
    }
)  # fmt: skip
# Verbs that report the words of a correction: "no, I said apple", "I meant the whisk".
REPORTING_VERBS = frozenset({"say", "mean"})
# Nouns that point at the held object instead of naming it ("forget this thing").
PLACEHOLDERS = frozenset({"thing", "object", "one", "item", "stuff", "it"})
# Nouns about the talk itself, never the object's name ("this is a long sentence", "this is a lot").
DISCOURSE_NOUNS = frozenset(
    {"sentence", "question", "story", "description", "explanation", "lot", "bit", "moment", "while"}
)
_PREDICATE_DEPS = frozenset({"attr", "acomp", "oprd"})
_OBJECT_DEPS = frozenset({"dobj", "oprd", "attr"})
_SUBJECT_DEPS = frozenset({"nsubj", "nsubjpass"})
_MODIFIER_DEPS = frozenset(
    {"compound", "amod", "nmod", "nummod", "quantmod", "poss", "det", "predet", "case"}
)
_DROPPED_DEPS = frozenset({"det", "predet", "poss", "case"})
_ANCHORING_PREPOSITIONS = frozenset({"as", "about"})
_STRIP = " \t.,;:!?'\"()[]{}-"


def extract(doc: Doc) -> str | None:
    """The entity the utterance names, lower-cased and normalised, or None."""
    for head in _nominals(doc):
        if _anchored(head) and not _negated(head):
            phrase = _phrase(head)
            if phrase and phrase not in PLACEHOLDERS and head.lower_ not in DISCOURSE_NOUNS:
                return phrase
    return None


def is_misread_modal(token: Token) -> bool:
    """A modal ("can") that the parser did not attach to a verb: grammatically it must be a noun."""
    return token.tag_ == "MD" and token.dep_ not in ("aux", "auxpass")


def _nominal(token: Token) -> bool:
    return token.pos_ in ("NOUN", "PROPN") or is_misread_modal(token)


def _nominals(doc: Doc) -> Iterator[Token]:
    """Phrase heads in order; a split compound ("soda | can") yields its last part once."""
    seen = set()
    for token in doc:
        if _nominal(token) and token.dep_ not in _MODIFIER_DEPS:
            head = _completed(token)
            if head.i not in seen:
                seen.add(head.i)
                yield head


def _absorbed_by_next(token: Token) -> Token | None:
    """The token that completes a split compound: the next token, if it is a misread modal or a
    nominal sibling with the same head ("a trash | can")."""
    if token.i + 1 >= len(token.doc):
        return None
    nxt = token.doc[token.i + 1]
    if is_misread_modal(nxt) and nxt.head in (token, token.head):
        return nxt
    if _nominal(nxt) and nxt.head == token.head and nxt.dep_ == token.dep_:
        return nxt
    return None


def _governor(token: Token) -> Token:
    """The syntactic head of the phrase whose head is ``token``; a split compound uses its first part."""
    if token.i > 0 and _absorbed_by_next(token.doc[token.i - 1]) == token:
        return token.doc[token.i - 1].head
    return token.head


def _anchored(token: Token) -> bool:
    head, dep = _governor(token), _dep(token)
    if head.lemma_ == _BE and dep in _SUBJECT_DEPS and _teaching(head.head):
        return True  # "forget what a hairbrush is"
    if head.lemma_ == _BE and head.i < token.i:
        if dep in _PREDICATE_DEPS:
            return True
        # "here is a pair of scissors": an inverted subject, when "be" has no other predicate.
        return dep in _SUBJECT_DEPS and not any(c.dep_ in _PREDICATE_DEPS for c in head.children)
    if _teaching(head) and dep in _OBJECT_DEPS:
        return True
    if head.lemma_.lower() in REPORTING_VERBS and head.i < token.i:
        # "I said apple": what follows the verb is what was said, however the parser attached it
        # (the small model makes a bare name after "said" a dobj, a dep or even punct).
        return dep not in _SUBJECT_DEPS
    if dep == "pobj" and head.lower_ == "of":
        # "get rid of X"; "box of X" is joined to its box instead, "of course" hangs off nothing.
        return head.dep_ == "prep" and head.head.pos_ in ("VERB", "ADJ", "AUX")
    if dep == "pobj" and head.lower_ in _ANCHORING_PREPOSITIONS:
        return any(_teaching(a) for a in head.ancestors)
    return any(_misread_imperative(c) for c in token.lefts)


def _dep(token: Token) -> str:
    if token.i > 0 and _absorbed_by_next(token.doc[token.i - 1]) == token:
        return token.doc[token.i - 1].dep_
    return token.dep_


def _teaching(token: Token) -> bool:
    return token.lemma_.lower() in TEACHING_VERBS or token.lower_ in TEACHING_VERBS


def _misread_imperative(token: Token) -> bool:
    """ "delete banana": a sentence-initial teaching verb that the parser made a modifier of the noun
    (not "a name tag", where the modifier follows a determiner)."""
    first = token.i == 0 or token.doc[token.i - 1].pos_ in ("INTJ", "PUNCT")
    return first and _teaching(token) and token.dep_ in ("amod", "compound")


def _negated(token: Token) -> bool:
    """ "it's not a cup": the predicate of a negated "be" is what the object is *not*."""
    return any(c.dep_ == "neg" for c in _governor(token).children)


def _phrase(head: Token) -> str:
    words = _name_modifiers([t for t in _left_modifiers(head) if _kept(t)])
    if not words and not _kept(head):
        return ""
    if _kept(head):
        words.append(head.lower_)
    for child in _phrase_children(head):
        if child.lower_ == "of" and child.dep_ == "prep":
            objects = [c for c in child.children if c.dep_ == "pobj"]
            tail = _phrase(_completed(objects[0])) if objects else ""
            if tail:
                words += ["of", tail]
            break
    return " ".join(" ".join(words).split()).strip(_STRIP)


def _name_modifiers(modifiers: list[Token]) -> list[str]:
    """The pre-modifiers that belong to the name: a description ("blue ceramic coffee") keeps only the
    noun or gerund next to the head ("coffee"); a single modifier is always kept ("wooden spoon")."""
    descriptive = len(modifiers) >= 2 and any(t.pos_ == "ADJ" and t.tag_ != "VBG" for t in modifiers)
    if not descriptive:
        return [t.lower_ for t in modifiers]
    last = modifiers[-1]
    return [last.lower_] if last.pos_ in ("NOUN", "PROPN") or last.tag_ in ("VBG", "NN") else []


def _completed(token: Token) -> Token:
    return _absorbed_by_next(token) or token


def _phrase_children(head: Token) -> list[Token]:
    """Right dependents of the phrase, including those of a split compound's first part."""
    children = list(head.rights)
    if head.i > 0 and _absorbed_by_next(head.doc[head.i - 1]) == head:
        children = list(head.doc[head.i - 1].rights) + children
    return [c for c in children if c.i > head.i]


def _left_modifiers(head: Token) -> list[Token]:
    """The contiguous pre-modifiers of ``head`` (a split compound's first part counts as one)."""
    start = head.i
    while start > 0:
        prev = head.doc[start - 1]
        modifies = prev.dep_ in _MODIFIER_DEPS and start <= prev.head.i <= head.i
        if not (modifies or _absorbed_by_next(prev) == head):
            break
        start -= 1
    return list(head.doc[start : head.i])


def _kept(token: Token) -> bool:
    return (
        token.dep_ not in _DROPPED_DEPS
        and token.pos_ not in ("PRON", "PUNCT", "DET", "INTJ")
        and token.tag_ not in ("PRP$", "WP", "WDT", "DT")
        and not _misread_imperative(token)
        and any(c.isalnum() for c in token.text)
    )
