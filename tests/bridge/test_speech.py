"""Speech I/O without a microphone: espeak-ng speaks to WAV, the live path (VAD, then ASR) transcribes it."""

from __future__ import annotations

import json
import shutil
import wave
from pathlib import Path

import pytest

from bridge.cli import main as cli_main
from bridge.speech.asr import (
    ConfidenceModel,
    Evidence,
    SpeechRecognizer,
    Transcript,
    transcribe_source_first,
    transcribe_wav,
    transcripts,
)
from bridge.speech.audio import SAMPLE_RATE, AudioFormatError, WavSink, WavSource, read_wav, write_wav
from bridge.speech.calibration import (
    OUT_OF_GRAMMAR_CALIBRATION,
    OUT_OF_GRAMMAR_HELD_OUT,
    Observation,
    Sample,
    calibration_sets,
    fit,
    report,
)
from bridge.speech.evaluation import synthesise_utterance, with_noise_floor, word_errors
from bridge.speech.grammar import SLOT, Grammar, GrammarError
from bridge.speech.microphone import (
    MicrophoneSource,
    MicrophoneUnavailable,
    SpeakerSink,
    SpeakerUnavailable,
    input_devices,
)
from bridge.speech.open_evaluation import NEW_OBJECT_NAMES, VOICES, held_out, name_right, name_utterances
from bridge.speech.open_vocabulary import OpenVocabularyRecognizer, _reconciled, transcribe_file
from bridge.speech.tts import EspeakSpeaker, SpeechOutputError
from bridge.speech.vad import utterances
from bridge.speech.whisper import WhisperResult, WhisperUnavailable, hotwords, without_loop
from dialogue.config import DialogueConfig
from nlu import corpus
from vision.synthetic import list_categories

pytestmark = pytest.mark.skipif(
    shutil.which("espeak-ng") is None or shutil.which("sox") is None, reason="espeak-ng and sox are needed"
)


@pytest.fixture(scope="module")
def grammar(repo_root_module: Path) -> Grammar:
    return Grammar.from_nlu(repo_root_module / "corpora" / "nlu" / "nlu.yml", ["pineapple", "hairbrush"])


@pytest.fixture(scope="module")
def repo_root_module() -> Path:
    return Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def recognizer(grammar: Grammar) -> SpeechRecognizer:
    return SpeechRecognizer(grammar)


def _say(text: str, tmp_path: Path, seed: int = 0) -> Path:
    return synthesise_utterance(text, tmp_path / "said.wav", seed=seed)


# --- grammar ---------------------------------------------------------------------------------------


def test_grammar_from_nlu_strips_entity_markup_and_collects_labels(grammar: Grammar) -> None:
    assert f"this is a {SLOT}" in grammar.sentences
    assert "what is this" in grammar.sentences
    assert not any("[" in s or "(object)" in s for s in grammar.sentences)
    assert {"box of cookies", "mug", "pineapple"} <= set(grammar.labels)
    assert grammar.accepts("This is a box of cookies.")
    assert grammar.accepts("this is a pineapple") and not grammar.accepts("this is a")
    jsgf = grammar.to_jsgf()
    assert jsgf.startswith("#JSGF V1.0;") and "public <utterance> =" in jsgf


def test_grammar_rejects_unusable_input(tmp_path: Path) -> None:
    with pytest.raises(GrammarError):
        Grammar.from_nlu(tmp_path / "missing.yml")
    (tmp_path / "bad.yml").write_text("nlu: [unclosed")
    with pytest.raises(GrammarError):
        Grammar.from_nlu(tmp_path / "bad.yml")
    with pytest.raises(GrammarError, match="no label"):
        Grammar.build([f"this is a {SLOT}"], [])


def test_recognizer_fits_the_grammar_to_its_dictionary(grammar: Grammar) -> None:
    restricted = SpeechRecognizer(grammar.with_labels(["zorblax"])).grammar
    assert "hairbrush" in restricted.labels  # not in CMUdict: pronounced as hair + brush
    assert "zorblax" not in restricted.labels
    assert "thats" in grammar.words() and "thats" not in restricted.words()  # respelled "that's"
    assert "that's right" in restricted.sentences


# --- recognition through the live path ----------------------------------------------------------------


@pytest.mark.parametrize(
    "said",
    ["this is my coffee mug", "what am i holding", "yes it is a box of cookies", "do you know what this is"],
)
def test_grammar_transcribes_teaching_utterances(
    recognizer: SpeechRecognizer, tmp_path: Path, said: str
) -> None:
    heard = transcribe_source_first(recognizer, _say(said, tmp_path))
    assert heard.text == said
    assert heard.search == "grammar"
    assert 0.5 < heard.confidence <= 1.0


def test_grammar_beats_the_default_language_model(grammar: Grammar, tmp_path: Path) -> None:
    """The issue's example: the general LM mishears it, the grammar does not."""
    from bridge.speech.asr import AsrConfig

    wav = _say("yes it is a box of cookies", tmp_path)
    with_grammar = transcribe_wav(wav, grammar)
    lm_only = transcribe_source_first(SpeechRecognizer(grammar, AsrConfig(use_grammar=False)), wav)
    assert with_grammar.text == "yes it is a box of cookies"
    assert word_errors("yes it is a box of cookies", lm_only.text) > 0
    assert lm_only.confidence < with_grammar.confidence


THRESHOLD = DialogueConfig().asr_min_confidence


@pytest.mark.parametrize(
    "said",
    [
        "please open the window and then close the door",
        "the quick brown fox jumps over the lazy dog",
        "sphinx of black quartz judge my vow",
        "the train leaves at noon",  # forced onto "not really", silence swallowing the rest
    ],
)
def test_out_of_grammar_speech_gets_low_confidence(
    recognizer: SpeechRecognizer, tmp_path: Path, said: str
) -> None:
    """Forced onto a grammar sentence (or the LM fallback), the words no longer fit the sound."""
    heard = transcribe_source_first(recognizer, _say(said, tmp_path))
    assert heard.text != said
    assert heard.confidence < THRESHOLD, heard


@pytest.mark.parametrize("said", ["hello", "yes"])
def test_one_word_in_grammar_is_confident(recognizer: SpeechRecognizer, tmp_path: Path, said: str) -> None:
    """Short utterances heard right are not asked again (before the word-count term: "hello" 0.13)."""
    heard = transcribe_source_first(recognizer, _say(said, tmp_path))
    assert heard.text == said
    assert heard.confidence >= THRESHOLD, heard


# --- confidence model and calibration (no audio) -------------------------------------------------------


def _evidence(margin: float = -5.0, grammar: bool = True, words: int = 3, unexplained: int = 0) -> Evidence:
    return Evidence(margin=margin, grammar_path=grammar, words=words, unexplained_frames=unexplained)


def test_confidence_falls_with_the_evidence_against_the_transcript() -> None:
    model = ConfidenceModel()
    base = model.confidence(_evidence())
    assert 0.0 < base < 1.0
    assert model.confidence(_evidence(unexplained=60)) < base  # speech swallowed by silence
    assert model.confidence(_evidence(grammar=False)) < base  # n-best rescue or LM fallback
    assert model.confidence(_evidence(margin=-15.0)) < base
    assert model.confidence(_evidence(words=40)) == model.confidence(_evidence(words=model.max_words))


def test_calibration_sets_are_reproducible_and_disjoint(recognizer: SpeechRecognizer) -> None:
    calibration, held_out = calibration_sets(recognizer.grammar)
    assert calibration_sets(recognizer.grammar) == (calibration, held_out)
    assert not {s.text for s in calibration} & {s.text for s in held_out}
    assert not set(OUT_OF_GRAMMAR_CALIBRATION) & set(OUT_OF_GRAMMAR_HELD_OUT)
    inside = [s for s in calibration if s.in_grammar]
    assert inside and all(recognizer.grammar.accepts(s.text) for s in inside)
    assert sum(len(s.text.split()) <= 2 for s in inside) >= len(inside) // 2
    assert not any(recognizer.grammar.accepts(s.text) for s in calibration if not s.in_grammar)


def _observation(text: str, heard: str, in_grammar: bool, evidence: Evidence | None) -> Observation:
    return Observation(Sample(text, in_grammar, "en-us", 0), heard, evidence)


def test_fit_and_report_separate_right_from_wrong() -> None:
    right = [_observation("yes", "yes", True, _evidence(margin=-2.0 - i, words=1)) for i in range(4)]
    right.append(_observation("okay", "ok", True, _evidence(margin=-3.0, words=1)))  # same sound
    wrong = [
        _observation("the train", "not really", False, _evidence(margin=-12.0 - i, unexplained=50))
        for i in range(4)
    ]
    wrong.append(_observation("giraffe", "", False, None))  # nothing heard: counts as confidence 0
    model = fit(right + wrong)
    figures = report(right + wrong, model, 0.5)
    assert figures["heard_right"] == 5 and figures["auroc"] == 1.0
    assert figures["repeat_right_all"] == "0/5" and figures["accept_wrong_all"] == "0/5"
    with pytest.raises(ValueError, match="heard right and utterances heard wrong"):
        fit(right)


def test_silence_and_noise_give_no_transcript(recognizer: SpeechRecognizer, tmp_path: Path) -> None:
    wav = tmp_path / "quiet.wav"
    write_wav(wav, with_noise_floor(bytes(2 * SAMPLE_RATE * 2)))
    assert transcribe_source_first(recognizer, wav) == Transcript.nothing()
    assert recognizer.transcribe(b"").text == ""
    with pytest.raises(AudioFormatError):
        recognizer.transcribe(b"\x00\x01\x02")


def test_vad_cuts_two_utterances_and_each_is_transcribed(
    recognizer: SpeechRecognizer, tmp_path: Path
) -> None:
    speaker = EspeakSpeaker()
    pause = with_noise_floor(bytes(2 * SAMPLE_RATE), seed=3)  # 1 s of noise floor
    first, second = speaker.synthesise("what is this", tmp_path), speaker.synthesise("yes", tmp_path)
    wav = tmp_path / "two.wav"
    write_wav(wav, pause + with_noise_floor(first, seed=1) + pause + with_noise_floor(second, seed=2) + pause)
    with WavSource(wav) as source:
        found = list(utterances(source))
    assert len(found) == 2
    assert found[0].start_s == pytest.approx(1.0, abs=0.15)
    assert found[1].start_s == pytest.approx(2.0 + len(first) / (2 * SAMPLE_RATE), abs=0.15)
    assert len(found[0].pcm) > len(first)  # the speech plus silence margins
    with WavSource(wav) as source:
        assert [t.text for t in transcripts(recognizer, source)] == ["what is this", "yes"]


# --- audio formats, speech output, microphone -----------------------------------------------------


def test_wav_in_the_wrong_format_is_refused_with_advice(tmp_path: Path) -> None:
    path = tmp_path / "stereo.wav"
    with wave.open(str(path), "wb") as out:
        out.setnchannels(2)
        out.setsampwidth(2)
        out.setframerate(44100)
        out.writeframes(bytes(400))
    with pytest.raises(AudioFormatError, match="sox"):
        WavSource(path)
    (tmp_path / "junk.wav").write_bytes(b"not a wav")
    with pytest.raises(AudioFormatError):
        transcribe_wav(tmp_path / "junk.wav", Grammar.build(["yes"], []))


def test_tts_writes_16_khz_speech_and_refuses_empty_text(tmp_path: Path) -> None:
    speaker = EspeakSpeaker()
    path = speaker.to_wav("-- I finished learning the mug", tmp_path / "out.wav")
    assert len(read_wav(path)) > SAMPLE_RATE  # more than half a second of 16 kHz int16
    with pytest.raises(SpeechOutputError):
        speaker.to_wav("   ", tmp_path / "empty.wav")
    sink = WavSink(tmp_path)
    speaker.speak_to("I can't see right now", sink, tmp_path)
    assert len(sink.written) == 1 and len(read_wav(sink.written[0])) > SAMPLE_RATE


def test_missing_microphone_is_a_typed_error() -> None:
    try:
        devices: list[dict[str, object]] | None = input_devices()
    except MicrophoneUnavailable:  # no PortAudio at all: the same typed error
        devices = None
    if devices:
        pytest.skip("this machine has a microphone")
    with pytest.raises(MicrophoneUnavailable, match="no audio input device" if devices == [] else ""):
        MicrophoneSource()


def test_missing_speaker_is_a_typed_error() -> None:
    sd = pytest.importorskip("sounddevice")
    try:
        outputs = [d for d in sd.query_devices() if d.get("max_output_channels", 0) > 0]
    except sd.PortAudioError:
        outputs = []
    if outputs:
        pytest.skip("this machine has an audio output")
    with pytest.raises(SpeakerUnavailable):
        SpeakerSink().play(bytes(320), SAMPLE_RATE)


# --- open vocabulary: Whisper beside the grammar -----------------------------------------------------


@pytest.fixture(scope="module")
def open_recognizer(grammar: Grammar) -> OpenVocabularyRecognizer:
    try:
        return OpenVocabularyRecognizer(grammar)
    except WhisperUnavailable as exc:
        pytest.skip(f"Whisper is not available: {exc}")


def test_new_object_names_are_new_and_enough() -> None:
    known = {ex.entity for f in (corpus.TRAIN_FILE, corpus.TEST_FILE) for ex in corpus.load(f) if ex.entity}
    known |= {c.replace("_", " ") for c in list_categories()}
    assert len(NEW_OBJECT_NAMES) >= 50 and len(set(NEW_OBJECT_NAMES)) == len(NEW_OBJECT_NAMES)
    assert [n for n in NEW_OBJECT_NAMES if n in known] == []


def test_the_new_names_split_into_two_fixed_halves_of_every_carrier_and_voice() -> None:
    named = name_utterances()
    halves = [[u for i, u in enumerate(named) if held_out(i) == held] for held in (False, True)]
    assert [len(h) for h in halves] == [32, 28]
    assert not {n for _, n, _ in halves[0]} & {n for _, n, _ in halves[1]}
    for half in halves:
        assert {v for _, _, v in half} == set(VOICES)
        assert {s.split()[0] for s, _, _ in half} == {"this", "it's", "learn", "that"}


def test_hotwords_keep_the_most_recent_labels_within_the_prompt() -> None:
    assert hotwords([]) is None
    assert hotwords(["mug", "tea kettle"]) == "mug, tea kettle"
    many = hotwords([f"label number {i}" for i in range(200)])
    assert many is not None and len(many) <= 600 and many.endswith("label number 199")


@pytest.mark.parametrize(
    ("decoded", "kept"),
    [
        ("it's a fork it's a fork it's a fork", "it's a fork"),
        ("it's a dark screw it's a dark screw it", "it's a dark screw"),  # cut short by the length cap
        ("bye bye", "bye bye"),  # a one-word phrase twice is a phrase
        ("no no no", "no"),
        ("this is a mug", "this is a mug"),
        ("this is a tea kettle this is", "this is a tea kettle this is"),  # not a whole repeat
    ],
)
def test_a_decoder_loop_is_cut_to_one_phrase(decoded: str, kept: str) -> None:
    assert without_loop(decoded) == kept


def _grammar_said(text: str, confidence: float = 0.9) -> Transcript:
    return Transcript(text, confidence, "grammar", 0.0, 1.0, None)


@pytest.mark.parametrize(
    ("grammar_text", "whisper_text", "kept"),
    [
        ("this is a tea kettle", "this is a tea cattle", "this is a tea kettle"),  # the known spelling
        ("this is a tea kettle", "this is a spirit level", "this is a spirit level"),  # a new name
        ("this is a mug", "it is a mug", "it is a mug"),  # other words: Whisper's
        ("forget the teapot", "forget the tea pot", "forget the teapot"),
        ("goodbye", "good bye", "goodbye"),  # the same sentence split differently: the grammar's words
        ("this is a mug", "this is a mop", "this is a mop"),  # a new name, not a respelling
    ],
)
def test_the_grammar_keeps_a_known_label_only_when_whisper_heard_it_too(
    grammar_text: str, whisper_text: str, kept: str
) -> None:
    second = WhisperResult(whisper_text, 0.7, -0.35, 0.01)
    result = _reconciled(_grammar_said(grammar_text), second, ("tea kettle", "mug", "teapot"))
    assert result.text == kept
    assert result.engine == ("pocketsphinx" if kept == grammar_text else "whisper")


def test_pocketsphinx_chooses_the_sentence_it_hears_among_whisper_hypotheses(
    recognizer: SpeechRecognizer, tmp_path: Path
) -> None:
    pcm = read_wav(_say("this is a ruler", tmp_path))
    assert recognizer.choose(pcm, ["and remove it", "this is a ruler", "what is this"]) == "this is a ruler"
    # A sentence with a word outside the dictionary cannot be heard: the other one is the choice.
    assert recognizer.choose(pcm, ["this is a rulerr", "this is a mop"]) == "this is a mop"
    assert recognizer.choose(pcm, ["this is a rulerr", ""]) is None


def test_whisper_alternatives_reach_the_choice_only_when_there_are_some(
    open_recognizer: OpenVocabularyRecognizer, tmp_path: Path
) -> None:
    pcm = read_wav(_say("this is a ruler", tmp_path))
    alone = WhisperResult("this is a rule", 0.4, -0.9, 0.01)
    assert open_recognizer._chosen(pcm, alone) == alone
    beam = WhisperResult("and remove it", 0.4, -0.9, 0.01, ("this is a ruler",))
    assert open_recognizer._chosen(pcm, beam).text == "this is a ruler"


@pytest.mark.slow
def test_known_labels_bias_whisper(open_recognizer: OpenVocabularyRecognizer, tmp_path: Path) -> None:
    pcm = read_wav(_say("this is a tea kettle", tmp_path))
    assert open_recognizer.whisper.transcribe(pcm, ["tea kettle"]).text == "this is a tea kettle"


@pytest.mark.slow
def test_commands_stay_with_the_grammar_and_new_names_go_to_whisper(
    open_recognizer: OpenVocabularyRecognizer, tmp_path: Path
) -> None:
    command = transcribe_file(open_recognizer, _say("what is this", tmp_path))
    assert (command.text, command.engine) == ("what is this", "pocketsphinx")
    named = transcribe_file(open_recognizer, _say("this is a screwdriver", tmp_path))
    assert named.engine == "whisper" and name_right(named.text, "screwdriver"), named
    assert named.confidence >= DialogueConfig().asr_min_confidence


@pytest.mark.slow
def test_out_of_grammar_speech_is_heard_by_whisper_not_forced_into_the_grammar(
    open_recognizer: OpenVocabularyRecognizer, tmp_path: Path
) -> None:
    said = "please open the window and then close the door"
    heard = transcribe_file(open_recognizer, _say(said, tmp_path))
    assert heard.engine == "whisper" and word_errors(said, heard.text) <= 2, heard


@pytest.mark.slow
def test_transcribe_command_prints_one_json_line_per_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = _say("what is this", tmp_path)
    (tmp_path / "bad.wav").write_bytes(b"not a wav")
    code = cli_main(["speech", "transcribe", str(good), str(tmp_path / "bad.wav"), "--json"])
    out, err = capsys.readouterr()
    lines = [json.loads(line) for line in out.splitlines()]
    assert code == 1
    assert lines == [{"file": str(good), "text": "what is this", "confidence": lines[0]["confidence"],
                      "engine": "pocketsphinx"}]  # fmt: skip
    assert err.count("\n") == 1 and "bad.wav" in err and "Traceback" not in err
