"""Audio in and out behind two small interfaces, so a WAV file can stand in for the microphone.

Everything in the speech path is 16 kHz mono signed 16-bit PCM (pocketsphinx's acoustic model and
its voice activity detector both expect it); a WAV file in another format is refused with a typed
error that says how to convert it, rather than resampled silently.
"""

from __future__ import annotations

import time
import wave
from pathlib import Path
from types import TracebackType
from typing import Protocol

SAMPLE_RATE = 16000
SAMPLE_WIDTH = 2


class AudioFormatError(ValueError):
    """Audio that is not 16 kHz mono int16 PCM, or a file that is not a readable WAV."""


class AudioSource(Protocol):
    """A stream of 16 kHz mono int16 PCM; ``read`` returns fewer bytes only at the end (``b""`` after)."""

    sample_rate: int

    def read(self, n_bytes: int) -> bytes: ...

    def close(self) -> None: ...


class AudioSink(Protocol):
    """Somewhere to play 16-bit mono PCM (the speaker, or a file in tests)."""

    def play(self, pcm: bytes, sample_rate: int) -> None: ...


class WavSource:
    """A WAV file as an AudioSource."""

    def __init__(self, path: Path | str) -> None:
        try:
            self._wav = wave.open(str(path), "rb")  # noqa: SIM115 (closed by close())
        except (OSError, EOFError, wave.Error) as exc:
            raise AudioFormatError(f"{path}: not a readable WAV file ({exc or type(exc).__name__})") from None
        rate, channels, width = self._wav.getframerate(), self._wav.getnchannels(), self._wav.getsampwidth()
        if (rate, channels, width) != (SAMPLE_RATE, 1, SAMPLE_WIDTH):
            self._wav.close()
            raise AudioFormatError(
                f"{path}: {rate} Hz, {channels} channel(s), {8 * width}-bit; need 16000 Hz mono 16-bit "
                f"(convert with: sox IN.wav -r 16000 -c 1 -b 16 OUT.wav)"
            )
        self.sample_rate = rate

    def read(self, n_bytes: int) -> bytes:
        return self._wav.readframes(max(n_bytes // SAMPLE_WIDTH, 0))

    def read_all(self) -> bytes:
        return self._wav.readframes(self._wav.getnframes())

    def close(self) -> None:
        self._wav.close()

    def __enter__(self) -> WavSource:
        return self

    def __exit__(self, *_exc: type[BaseException] | BaseException | TracebackType | None) -> None:
        self.close()


class RealTimeSource:
    """An AudioSource that delivers another one's samples no faster than real time, like a microphone:
    the samples up to stream time t are returned no sooner than t after the first read. A reader that
    falls behind gets what has arrived at once (the microphone's buffer). Benchmarks of a streaming
    recogniser need it: with a file read at full speed, decoding "while the user speaks" costs nothing.
    """

    def __init__(self, source: AudioSource) -> None:
        self.source = source
        self.sample_rate = source.sample_rate
        self._read_bytes = 0
        self._started: float | None = None

    def read(self, n_bytes: int) -> bytes:
        if self._started is None:
            self._started = time.perf_counter()
        data = self.source.read(n_bytes)
        self._read_bytes += len(data)
        wait = self.arrival(self._read_bytes / (SAMPLE_WIDTH * self.sample_rate)) - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        return data

    def arrival(self, stream_s: float) -> float:
        """When (``time.perf_counter``) the sample at ``stream_s`` into the stream arrived."""
        return (self._started if self._started is not None else time.perf_counter()) + stream_s

    def close(self) -> None:
        self.source.close()


class WavSink:
    """An AudioSink that writes each played clip to ``<directory>/<n>.wav`` (for tests and logs)."""

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory)
        self.written: list[Path] = []

    def play(self, pcm: bytes, sample_rate: int) -> None:
        path = self.directory / f"{len(self.written):04d}.wav"
        write_wav(path, pcm, sample_rate)
        self.written.append(path)


def read_wav(path: Path | str) -> bytes:
    """All samples of a 16 kHz mono int16 WAV file."""
    with WavSource(path) as source:
        return source.read_all()


def write_wav(path: Path | str, pcm: bytes, sample_rate: int = SAMPLE_RATE) -> None:
    with wave.open(str(path), "wb") as out:
        out.setnchannels(1)
        out.setsampwidth(SAMPLE_WIDTH)
        out.setframerate(sample_rate)
        out.writeframes(pcm)
