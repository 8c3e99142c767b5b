"""Reading and writing NLU examples in Rasa's training-data format (version "3.1").

The same files train Rasa and the builtin backend, so they share this one reader. Entities are marked
inline as Rasa does, ``[box of cookies](object)``; the annotation is stripped from the text the
classifiers see and kept as the expected entity for evaluation.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml

CORPUS_DIR = Path(__file__).resolve().parent.parent / "corpora" / "nlu"
TRAIN_FILE = CORPUS_DIR / "nlu.yml"
TEST_FILE = CORPUS_DIR / "test.yml"
RASA_CONFIG_FILE = CORPUS_DIR / "config.yml"
ENTITY_NAME = "object"

_ANNOTATION = re.compile(r"\[(?P<value>[^\]]+)\]\((?P<entity>[^)]+)\)")


class CorpusError(ValueError):
    """A training or test file that is not valid Rasa NLU data."""


@dataclass(frozen=True)
class Example:
    text: str
    intent: str
    entity: str | None = None
    annotated: str = ""  # the line as written, annotation included (for writing Rasa files back)


def parse_example(line: str, intent: str) -> Example:
    """One ``- text`` line: the plain text and the first ``object`` entity marked in it."""
    entity = None
    for match in _ANNOTATION.finditer(line):
        if match.group("entity") == ENTITY_NAME and entity is None:
            entity = match.group("value").strip().lower()
    return Example(text=_ANNOTATION.sub(r"\g<value>", line), intent=intent, entity=entity, annotated=line)


def objects(example: Example) -> list[str]:
    """Every object name marked in the example, as written."""
    line = example.annotated or example.text
    return [m.group("value") for m in _ANNOTATION.finditer(line) if m.group("entity") == ENTITY_NAME]


def with_slot(example: Example, slot: str) -> str:
    """The example's text with every marked object name replaced by ``slot`` (a grammar's label slot)."""
    line = example.annotated or example.text
    return _ANNOTATION.sub(
        lambda m: f" {slot} " if m.group("entity") == ENTITY_NAME else m.group("value"), line
    )


def load(path: Path) -> list[Example]:
    """All examples of ``path``, in file order; raises CorpusError on anything else than Rasa NLU data."""
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise CorpusError(f"{path}: {exc}") from exc
    if not isinstance(data, dict) or not isinstance(data.get("nlu"), list):
        raise CorpusError(f"{path}: expected a mapping with an 'nlu:' list (Rasa NLU format)")
    examples = []
    for block in data["nlu"]:
        if not isinstance(block, dict) or "intent" not in block:
            continue  # synonyms, regexes and lookups are valid Rasa data we do not use
        intent, body = str(block["intent"]), block.get("examples", "")
        if not isinstance(body, str):
            raise CorpusError(f"{path}: intent {intent!r} needs 'examples: |' with one '- text' per line")
        for raw in body.splitlines():
            line = raw.strip()
            if line.startswith("- ") and line[2:].strip():
                examples.append(parse_example(line[2:].strip(), intent))
    if not examples:
        raise CorpusError(f"{path}: no intent examples")
    return examples


def dump(examples: Iterable[Example]) -> str:
    """``examples`` as a Rasa NLU 3.1 document (used to write cross-validation folds for Rasa)."""
    by_intent: dict[str, list[str]] = {}
    for ex in examples:
        by_intent.setdefault(ex.intent, []).append(ex.annotated or ex.text)
    blocks = [
        {"intent": intent, "examples": "".join(f"- {line}\n" for line in lines)}
        for intent, lines in by_intent.items()
    ]
    return yaml.safe_dump({"version": "3.1", "nlu": blocks}, sort_keys=False, allow_unicode=True)


def intents_of(examples: Sequence[Example]) -> list[str]:
    """The distinct intents, in order of first appearance."""
    return list(dict.fromkeys(ex.intent for ex in examples))
