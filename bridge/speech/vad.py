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


def utterances(source: AudioSource, config: VadConfig | None = None) -> Iterator[Utterance]:
    """Each speech segment of ``source``, as soon as its end (and trailing margin) has been heard.

    The Endpointer returns speech with a delay of about one window, so the samples are cut from a
    history of the raw stream at the Endpointer's start and end times rather than taken from its output.
    """
    config = config or VadConfig()
    try:
        endpointer = Endpointer(
            window=config.window_s, ratio=config.ratio, vad_mode=config.mode, sample_rate=source.sample_rate
        )
    except ValueError as exc:
        raise AudioFormatError(f"voice activity detection cannot run on this input: {exc}") from None
    history = _History(source.sample_rate, keep_s=config.window_s + config.margin_s + 1.0)
    pending: tuple[float, float] | None = None  # (start, end) of speech whose trailing margin is due
    while True:
        frame = source.read(endpointer.frame_bytes)
        history.append(frame)
        last = len(frame) < endpointer.frame_bytes
        speaking = endpointer.in_speech
        found = endpointer.process(frame) if not last else endpointer.end_stream(frame) if speaking else None
        if speaking or found is not None:
            history.hold()
            length = endpointer.speech_end - endpointer.speech_start
            if last or not endpointer.in_speech or length > config.max_utterance_s:
                pending = (endpointer.speech_start, endpointer.speech_end)
        if pending is not None and (last or history.end_s >= pending[1] + config.margin_s):
            yield Utterance(history.cut(pending[0] - config.margin_s, pending[1] + config.margin_s), *pending)
            pending = None
        if last:
            break


class _History:
    """The most recent samples of a stream, addressed by time since the stream began."""

    def __init__(self, sample_rate: int, keep_s: float) -> None:
        self._bytes_per_s = 2 * sample_rate
        self._keep = int(keep_s * self._bytes_per_s) // 2 * 2
        self._buffer = bytearray()
        self._start = 0  # stream offset (bytes) of _buffer[0]
        self._held = False

    @property
    def end_s(self) -> float:
        return (self._start + len(self._buffer)) / self._bytes_per_s

    def append(self, frame: bytes) -> None:
        self._buffer += frame
        excess = len(self._buffer) - self._keep
        if not self._held and excess > 0:
            del self._buffer[:excess]
            self._start += excess

    def hold(self) -> None:
        """Keep everything from now on (speech is going on) until the next cut."""
        self._held = True

    def cut(self, start_s: float, end_s: float) -> bytes:
        first = max(int(start_s * self._bytes_per_s) // 2 * 2 - self._start, 0)
        stop = max(int(end_s * self._bytes_per_s) // 2 * 2 - self._start, first)
        self._held = False
        return bytes(self._buffer[first:stop])
