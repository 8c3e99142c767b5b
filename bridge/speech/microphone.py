"""The microphone as an AudioSource and the speaker as an AudioSink, through ``sounddevice`` (PortAudio).

sounddevice is imported only when a device is opened, and every way of failing (the module or
PortAudio missing, no such device, a device that refuses 16 kHz mono) becomes one typed error,
so ``chat --speech`` can tell the user why and fall back to typing.
"""

from __future__ import annotations

import logging
from types import ModuleType, TracebackType
from typing import Any

import numpy as np

from bridge.speech.audio import SAMPLE_RATE, SAMPLE_WIDTH

log = logging.getLogger(__name__)


class MicrophoneUnavailable(RuntimeError):
    """No usable audio input: the reason is in the message."""


class SpeakerUnavailable(RuntimeError):
    """No usable audio output: the reason is in the message."""


def _sounddevice() -> ModuleType:
    try:
        import sounddevice
    except (ImportError, OSError) as exc:  # OSError: the PortAudio library itself is missing
        raise MicrophoneUnavailable(f"sounddevice/PortAudio is not available: {exc}") from None
    return sounddevice


def input_devices() -> list[dict[str, Any]]:
    """The audio input devices PortAudio sees (empty when there is none)."""
    sd = _sounddevice()
    try:
        devices = sd.query_devices()
    except sd.PortAudioError as exc:
        raise MicrophoneUnavailable(f"PortAudio cannot list devices: {exc}") from None
    return [dict(d) for d in devices if d.get("max_input_channels", 0) > 0]


class MicrophoneSource:
    """16 kHz mono int16 from an input device (the default one unless ``device`` names another)."""

    def __init__(self, device: int | str | None = None, block_s: float = 0.03) -> None:
        sd = _sounddevice()
        if not input_devices():
            raise MicrophoneUnavailable("no audio input device found (is a microphone connected?)")
        self.sample_rate = SAMPLE_RATE
        try:
            self._stream = sd.RawInputStream(
                samplerate=SAMPLE_RATE,
                channels=1,
                dtype="int16",
                device=device,
                blocksize=int(block_s * SAMPLE_RATE),
            )
            self._stream.start()
        except (sd.PortAudioError, ValueError) as exc:
            raise MicrophoneUnavailable(f"cannot open the microphone at 16 kHz mono: {exc}") from None

    def read(self, n_bytes: int) -> bytes:
        data, overflowed = self._stream.read(n_bytes // SAMPLE_WIDTH)
        if overflowed:
            log.warning("microphone overflow: audio was lost (the recogniser is too slow?)")
        return bytes(data)

    def close(self) -> None:
        self._stream.stop()
        self._stream.close()

    def __enter__(self) -> MicrophoneSource:
        return self

    def __exit__(self, *_exc: type[BaseException] | BaseException | TracebackType | None) -> None:
        self.close()


class SpeakerSink:
    """Plays 16-bit mono PCM on the default output device (blocking until it has been played)."""

    def play(self, pcm: bytes, sample_rate: int) -> None:
        try:
            sd = _sounddevice()
        except MicrophoneUnavailable as exc:
            raise SpeakerUnavailable(str(exc)) from None
        try:
            sd.play(np.frombuffer(pcm, dtype=np.int16), samplerate=sample_rate, blocking=True)
        except (sd.PortAudioError, ValueError) as exc:
            raise SpeakerUnavailable(f"cannot play audio: {exc}") from None
