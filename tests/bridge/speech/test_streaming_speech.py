"""The recogniser decodes while the user speaks: VAD events, begin/feed/finish, the paced source.

What must hold: the VAD passes on exactly the samples of each utterance with its margins, in order;
a streamed utterance is heard as the same utterance handed over at once; the live path uses the
streamed form; misuse and bad input are typed errors. Speed is the bench's (``apprentice bench
speech``), not a test's.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest

from bridge.speech.asr import SpeechRecognitionError, SpeechRecognizer, Transcript, streamed, transcripts
from bridge.speech.audio import SAMPLE_RATE, AudioFormatError, RealTimeSource, WavSource, read_wav, write_wav
from bridge.speech.evaluation import synthesise_utterance, with_noise_floor
from bridge.speech.grammar import Grammar
from bridge.speech.open_evaluation import name_right
from bridge.speech.open_vocabulary import OpenVocabularyRecognizer
from bridge.speech.tts import EspeakSpeaker, Voice
from bridge.speech.vad import (
    SpeechAudio,
    SpeechEnded,
    SpeechStarted,
    Utterance,
    VadConfig,
    utterance_events,
    utterances,
)
from bridge.speech.whisper import WhisperUnavailable

pytestmark = pytest.mark.skipif(
    shutil.which("espeak-ng") is None or shutil.which("sox") is None, reason="espeak-ng and sox are needed"
)
_BYTES_PER_S = 2 * SAMPLE_RATE
SAID = ("what is this", "this is a box of cookies", "no it's a stapler", "goodbye")


@pytest.fixture(scope="module")
def grammar() -> Grammar:
    nlu = Path(__file__).resolve().parents[3] / "corpora" / "nlu" / "nlu.yml"
    return Grammar.from_nlu(nlu, ["pineapple", "hairbrush"])


@pytest.fixture(scope="module")
def wavs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    folder = tmp_path_factory.mktemp("said")
    voices = (Voice("en-us", 160), Voice("en-gb", 200))
    return [
        synthesise_utterance(text, folder / f"{n}.wav", voices[n % 2], seed=n) for n, text in enumerate(SAID)
    ]


@pytest.fixture
def two_utterances(tmp_path: Path) -> Path:
    speaker = EspeakSpeaker()
    pause = with_noise_floor(bytes(2 * SAMPLE_RATE), seed=3)
    first, second = speaker.synthesise("what is this", tmp_path), speaker.synthesise("yes", tmp_path)
    wav = tmp_path / "two.wav"
    write_wav(wav, pause + with_noise_floor(first, seed=1) + pause + with_noise_floor(second, seed=2) + pause)
    return wav


def test_vad_events_carry_each_utterance_with_its_margins_in_order(two_utterances: Path) -> None:
    stream, margin = read_wav(two_utterances), VadConfig().margin_s
    with WavSource(two_utterances) as source:
        events = list(utterance_events(source))
    kinds = [type(e) for e in events]
    assert kinds.count(SpeechStarted) == kinds.count(SpeechEnded) == 2
    assert kinds[0] is SpeechStarted and kinds[-1] is SpeechEnded
    pcm, spans = bytearray(), []
    for event in events:
        if isinstance(event, SpeechAudio):
            pcm += event.pcm
        elif isinstance(event, SpeechEnded):
            first, stop = _offset(event.start_s - margin), _offset(event.end_s + margin)
            assert bytes(pcm) == stream[first:stop]  # exactly the samples, none lost or repeated
            spans.append((event.start_s, event.end_s))
            pcm = bytearray()
    assert [(u.start_s, u.end_s) for u in _utterances(two_utterances)] == spans
    assert spans[0][1] < spans[1][0]


def test_audio_comes_while_the_speech_goes_on_not_only_at_its_end(wavs: list[Path]) -> None:
    with WavSource(wavs[1]) as source:
        events = list(utterance_events(source))
    chunks = [e for e in events if isinstance(e, SpeechAudio)]
    assert len(chunks) > 20  # 30 ms frames as they arrive, not one utterance at the end
    assert max(len(c.pcm) for c in chunks) < len(b"".join(c.pcm for c in chunks)) / 2


def test_a_streamed_utterance_is_heard_as_the_same_utterance_at_once(
    grammar: Grammar, wavs: list[Path]
) -> None:
    live, at_once, in_pieces = (SpeechRecognizer(grammar) for _ in range(3))
    heard: list[str] = []
    for wav in wavs:
        with WavSource(wav) as source:
            streamed_heard = list(transcripts(live, source))
        whole = [at_once.transcribe(u.pcm) for u in _utterances(wav)]
        pieces = [_fed_in_pieces(in_pieces, u.pcm, 2222) for u in _utterances(wav)]
        assert [t.text for t in streamed_heard] == [t.text for t in whole] == [t.text for t in pieces]
        # Live cepstral mean normalisation and its state make the scores move a little with the
        # chunking; the confidence stays within a hair.
        for a, b in zip(streamed_heard, whole, strict=True):
            assert a.search == b.search and a.confidence == pytest.approx(b.confidence, abs=0.03)
        heard += [t.text for t in streamed_heard]
    assert "what is this" in heard and "goodbye" in heard


def test_the_open_recognizer_streamed_gives_its_one_shot_transcript(
    grammar: Grammar, wavs: list[Path], tmp_path: Path
) -> None:
    try:
        live, at_once = OpenVocabularyRecognizer(grammar), OpenVocabularyRecognizer(grammar)
    except WhisperUnavailable as exc:
        pytest.skip(f"Whisper is not available: {exc}")
    name = synthesise_utterance("this is a screwdriver", tmp_path / "name.wav")
    for wav in (wavs[0], name):  # the first utterance is decoded whole (see SpeechRecognizer); then live
        with WavSource(wav) as source:
            heard = list(transcripts(live, source))
        assert [t.text for t in heard] == [at_once.transcribe(u.pcm).text for u in _utterances(wav)]
    assert heard[0].engine == "whisper" and name_right(heard[0].text, "screwdriver")


def test_the_first_utterance_is_decoded_whole_and_the_next_ones_live(
    grammar: Grammar, wavs: list[Path]
) -> None:
    recognizer = SpeechRecognizer(grammar)
    first, second = _utterances(wavs[0])[0], _utterances(wavs[1])[0]
    recognizer.begin()
    recognizer.feed(first.pcm)
    assert recognizer._decoder.n_frames() <= 1  # held until the end: nothing decoded yet
    assert recognizer.finish().text == "what is this"
    recognizer.begin()
    recognizer.feed(second.pcm)
    assert recognizer._decoder.n_frames() > 100  # decoded as it came
    assert recognizer.finish().text.endswith("a box of cookies")


def test_streamed_yields_where_each_utterance_lay(grammar: Grammar, two_utterances: Path) -> None:
    with WavSource(two_utterances) as source:
        pairs = list(streamed(SpeechRecognizer(grammar), utterance_events(source)))
    assert [t.text for _, t in pairs] == ["what is this", "yes"]
    assert [(e.start_s, e.end_s) for e, _ in pairs] == [
        (u.start_s, u.end_s) for u in _utterances(two_utterances)
    ]


def test_misuse_and_bad_input_are_typed_errors(grammar: Grammar) -> None:
    recognizer = SpeechRecognizer(grammar)
    with pytest.raises(SpeechRecognitionError):
        recognizer.feed(bytes(320))
    with pytest.raises(SpeechRecognitionError):
        recognizer.finish()
    recognizer.begin()
    with pytest.raises(AudioFormatError):
        recognizer.feed(b"\x00\x01\x02")
    recognizer.feed(bytes(320))  # 10 ms: too short for a word, never decoded
    assert recognizer.finish() == Transcript.nothing(0.01)
    with pytest.raises(SpeechRecognitionError):
        recognizer.finish()  # the utterance is over


def test_the_real_time_source_delivers_the_same_samples_no_sooner_than_they_are_due(wavs: list[Path]) -> None:
    with WavSource(wavs[0]) as wav_source:
        source = RealTimeSource(wav_source)
        data = b"".join(iter(lambda: source.read(4800), b""))
        done = time.perf_counter()
    assert data == read_wav(wavs[0])
    assert done >= source.arrival(len(data) / _BYTES_PER_S)  # a lower bound only: never flaky


def _utterances(wav: Path) -> list[Utterance]:
    with WavSource(wav) as source:
        return list(utterances(source))


def _fed_in_pieces(recognizer: SpeechRecognizer, pcm: bytes, size: int) -> Transcript:
    recognizer.begin()
    for start in range(0, len(pcm), size):
        recognizer.feed(pcm[start : start + size])
    return recognizer.finish()


def _offset(time_s: float) -> int:
    return int(time_s * _BYTES_PER_S) // 2 * 2
