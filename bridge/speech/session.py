"""A spoken conversation for ``chat --speech``: the microphone through VAD and ASR in, espeak-ng out.

The grammar covers the NLU training sentences with every object name of the corpus, so the
recogniser hears the words a teaching conversation uses; names outside it and out-of-grammar speech
go to Whisper (bridge.speech.open_vocabulary). The transcript's confidence reaches the dialogue
(``speech/in`` ``source="asr"``), which asks to repeat when it is low, whichever engine heard it.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path

from bridge.nodes.io import Heard
from bridge.paths import CORPORA
from bridge.speech.asr import Recognizer, SpeechRecognizer, transcripts
from bridge.speech.audio import AudioSource
from bridge.speech.grammar import Grammar
from bridge.speech.tts import EspeakSpeaker

NLU_DATA = CORPORA / "nlu" / "nlu.yml"
log = logging.getLogger(__name__)


class SpokenInput:
    """Utterances heard on an audio source (a microphone, or a WAV file in tests)."""

    def __init__(self, source: AudioSource, recognizer: Recognizer) -> None:
        self.source = source
        self.recognizer = recognizer

    def utterances(self) -> Iterator[Heard]:
        for heard in transcripts(self.recognizer, self.source):
            yield Heard(heard.text, "asr", heard.confidence)

    def learn_labels(self, labels: Iterable[str]) -> None:
        """The names the memory knows (the io node asks it): Whisper favours them from the next
        utterance on; the grammar alone cannot take new names without a rebuild."""
        learn = getattr(self.recognizer, "learn_labels", None)
        if learn is not None:
            learn(labels)


class SpokenVoice:
    """Says the robot's lines with espeak-ng, and shows them too."""

    def __init__(self, speaker: EspeakSpeaker | None = None) -> None:
        self.speaker = speaker or EspeakSpeaker()

    def say(self, text: str) -> None:
        print(f"robot> {text}", flush=True)
        self.speaker.say(text)


def teaching_grammar(nlu_data: Path = NLU_DATA) -> Grammar:
    """The NLU sentences, with the corpus's object names in the object slot."""
    from vision.synthetic import list_categories

    return Grammar.from_nlu(nlu_data, [c.replace("_", " ") for c in list_categories()])


def spoken_conversation() -> tuple[SpokenInput, SpokenVoice]:
    """The microphone and the speaker (raises MicrophoneUnavailable without an input device)."""
    from bridge.speech.microphone import MicrophoneSource

    print("building the speech recogniser's grammar ...", file=sys.stderr)
    return SpokenInput(MicrophoneSource(), open_recognizer(teaching_grammar())), SpokenVoice()


def open_recognizer(grammar: Grammar) -> Recognizer:
    """The grammar with Whisper beside it; the grammar alone (one warning) if Whisper cannot load."""
    from bridge.speech.open_vocabulary import OpenVocabularyRecognizer
    from bridge.speech.whisper import WhisperUnavailable

    try:
        return OpenVocabularyRecognizer(grammar)
    except WhisperUnavailable as exc:
        log.warning("no open-vocabulary speech (%s): new names cannot be heard, only the grammar's", exc)
        return SpeechRecognizer(grammar)
