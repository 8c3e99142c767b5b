"""Voice activity detection: cut an audio stream into utterances with pocketsphinx's Endpointer.

The Endpointer runs WebRTC-style VAD on 30 ms frames and switches between silence and speech when
``ratio`` of the last ``window`` seconds agree, so a short click does not start an utterance and a
short pause inside a sentence does not end it. The same code cuts a WAV file and the live
microphone, so tests exercise exactly the path a spoken conversation takes.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass

from pocketsphinx import Endpointer, Vad

from bridge.speech.audio import AudioFormatError, AudioSource

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class VadConfig:
    """Endpointer settings; ``mode`` 0 (loose) .. 3 (very strict about what counts as speech).

    ``margin_s`` of the surrounding audio is kept on both sides of each utterance: the Endpointer
    cuts right at the speech, and the recogniser needs some silence around the words (measured:
    without it, "no" became "nope" and "what is this" fell out of the grammar).
    """

    window_s: float = 0.3
    ratio: float = 0.9
    mode: int = Vad.LOOSE
    margin_s: float = 0.3
    max_utterance_s: float = 15.0


@dataclass(frozen=True)
class Utterance:
    """One stretch of speech with its margins: the samples, and where the speech lies (seconds)."""

    pcm: bytes
    start_s: float
    end_s: float


@dataclass(frozen=True)
class SpeechStarted:
    """Speech began at ``start_s``; the utterance's samples (from ``start_s`` less the margin) follow."""

    start_s: float


@dataclass(frozen=True)
class SpeechAudio:
    """The utterance's next samples, in order: together, exactly what ``Utterance.pcm`` holds."""

    pcm: bytes


@dataclass(frozen=True)
class SpeechEnded:
    """The utterance ended: its speech lay between ``start_s`` and ``end_s``; its last samples came before."""

    start_s: float
    end_s: float


UtteranceEvent = SpeechStarted | SpeechAudio | SpeechEnded


def utterances(source: AudioSource, config: VadConfig | None = None) -> Iterator[Utterance]:
    """Each speech segment of ``source``, as soon as its end (and trailing margin) has been heard."""
    pcm = bytearray()
    for event in utterance_events(source, config):
        if isinstance(event, SpeechStarted):
            pcm = bytearray()
        elif isinstance(event, SpeechAudio):
            pcm += event.pcm
        else:
            yield Utterance(bytes(pcm), event.start_s, event.end_s)


def utterance_events(source: AudioSource, config: VadConfig | None = None) -> Iterator[UtteranceEvent]:
    """Each utterance of ``source`` as it is spoken: its start, its samples as they arrive, its end.

    A recogniser fed these decodes while the user speaks, so only the tail of the search is left when
    the speech ends. The Endpointer reports speech about one window late, so the samples come from a
    history of the raw stream: from the speech start less ``margin_s`` (already in the history when
    the start is seen) to the speech end plus ``margin_s``. While the speech goes on, samples are
    passed on at most ``window_s - margin_s`` behind the stream (none with the defaults: the end is
    seen 0.27 s late, inside the 0.3 s trailing margin), so none after the end's margin is ever passed.
    """
    config = config or VadConfig()
    try:
        endpointer = Endpointer(
            window=config.window_s, ratio=config.ratio, vad_mode=config.mode, sample_rate=source.sample_rate
        )
    except ValueError as exc:
        raise AudioFormatError(f"voice activity detection cannot run on this input: {exc}") from None
    history = _History(source.sample_rate, keep_s=config.window_s + config.margin_s + 1.0)
    lag_s = max(config.window_s - config.margin_s, 0.0)
    opened: float | None = None  # speech start of the utterance being passed on
    resume_s = 0.0  # where speech cut at max_utterance_s goes on (the Endpointer keeps its old start)
    pending: tuple[float, float] | None = None  # (start, end) of speech whose trailing margin is due
    while True:
        frame = source.read(endpointer.frame_bytes)
        history.append(frame)
        last = len(frame) < endpointer.frame_bytes
        speaking = endpointer.in_speech
        found = endpointer.process(frame) if not last else endpointer.end_stream(frame) if speaking else None
        if (speaking or found is not None) and pending is None:
            if opened is None:
                opened = max(endpointer.speech_start, resume_s)
                history.hold_from(opened - config.margin_s)
                yield SpeechStarted(opened)
            if last or not endpointer.in_speech or endpointer.speech_end - opened > config.max_utterance_s:
                pending = (opened, endpointer.speech_end)
        if pending is not None and (last or history.end_s >= pending[1] + config.margin_s):
            yield from _audio(history.take(pending[1] + config.margin_s))
            yield SpeechEnded(*pending)
            history.release()
            resume_s = pending[1] if endpointer.in_speech and not last else 0.0
            opened = pending = None
        elif opened is not None:
            yield from _audio(history.take(history.end_s - lag_s))
        if last:
            break


def _audio(pcm: bytes) -> Iterator[SpeechAudio]:
    if pcm:
        yield SpeechAudio(pcm)


class _History:
    """The most recent samples of a stream, addressed by time since the stream began; while held,
    everything from the hold on is kept until taken."""

    def __init__(self, sample_rate: int, keep_s: float) -> None:
        self._bytes_per_s = 2 * sample_rate
        self._keep = int(keep_s * self._bytes_per_s) // 2 * 2
        self._buffer = bytearray()
        self._start = 0  # stream offset (bytes) of _buffer[0]
        self._taken: int | None = None  # stream offset up to which a held stretch was taken

    @property
    def end_s(self) -> float:
        return (self._start + len(self._buffer)) / self._bytes_per_s

    def append(self, frame: bytes) -> None:
        self._buffer += frame
        excess = len(self._buffer) - self._keep
        if self._taken is None and excess > 0:
            del self._buffer[:excess]
            self._start += excess

    def hold_from(self, start_s: float) -> None:
        """Keep everything from ``start_s`` on (speech is going on) for ``take``."""
        self._taken = max(self._offset(start_s), self._start)

    def take(self, end_s: float) -> bytes:
        """The held samples not taken yet, up to ``end_s``; the history keeps them until released."""
        if self._taken is None:
            return b""
        stop = min(max(self._offset(end_s), self._taken), self._start + len(self._buffer))
        pcm = bytes(self._buffer[self._taken - self._start : stop - self._start])
        self._taken = stop
        return pcm

    def release(self) -> None:
        self._taken = None

    def _offset(self, time_s: float) -> int:
        return int(time_s * self._bytes_per_s) // 2 * 2
