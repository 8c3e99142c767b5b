"""Speech output with espeak-ng (the Debian binary), to the speaker or to 16 kHz WAV.

espeak-ng is called as a subprocess: it is small, offline, and the only synthesiser installed;
pyttsx3 would only wrap the same binary. ``synthesise`` also feeds the speech tests, which turn
text into audio and back through the recogniser.
"""

from __future__ import annotations

import logging
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from bridge.speech.audio import SAMPLE_RATE, AudioSink, read_wav

log = logging.getLogger(__name__)
_TIMEOUT_S = 30.0
MAX_TEXT = 2000


class SpeechOutputError(RuntimeError):
    """espeak-ng (or sox, for resampling) is missing or failed."""


@dataclass(frozen=True)
class Voice:
    """espeak-ng voice settings: ``name`` (e.g. en-us, en-gb), ``speed`` in words per minute."""

    name: str = "en-us"
    speed: int = 160
    pitch: int = 50


class EspeakSpeaker:
    """Says text aloud, or writes it as a 16 kHz mono WAV file."""

    def __init__(self, voice: Voice | None = None) -> None:
        self.voice = voice or Voice()

    def say(self, text: str) -> None:
        """Speak through espeak-ng's own audio output (the system's default device)."""
        _run(self._command(text), stdin=None)

    def to_wav(self, text: str, path: Path) -> Path:
        """Write ``text`` as speech to ``path`` (16 kHz mono 16-bit, what the recogniser takes)."""
        raw = _run(self._command(text, "--stdout"), stdin=None)
        # -D: no dither, so the same text gives the same samples (reproducible tests and calibration).
        _run(
            ["sox", "-q", "-D", "-t", "wav", "-", "-r", str(SAMPLE_RATE), "-c", "1", "-b", "16", str(path)],
            stdin=raw,
        )
        return path

    def speak_to(self, text: str, sink: AudioSink, workdir: Path) -> None:
        """Say ``text`` through an AudioSink (the speaker via sounddevice, or files in tests)."""
        sink.play(self.synthesise(text, workdir), SAMPLE_RATE)

    def synthesise(self, text: str, workdir: Path) -> bytes:
        """``text`` as 16 kHz mono int16 PCM (via a WAV file in ``workdir``)."""
        return read_wav(self.to_wav(text, workdir / "tts.wav"))

    def _command(self, text: str, *options: str) -> list[str]:
        if not text.strip():
            raise SpeechOutputError("nothing to say: the text is empty")
        if len(text) > MAX_TEXT:
            raise SpeechOutputError(f"text longer than {MAX_TEXT} characters")
        v = self.voice
        # "--" ends the options, so a text starting with "-" is spoken, not parsed.
        return ["espeak-ng", "-v", v.name, "-s", str(v.speed), "-p", str(v.pitch), *options, "--", text]


def _run(command: list[str], stdin: bytes | None) -> bytes:
    if shutil.which(command[0]) is None:
        raise SpeechOutputError(f"{command[0]} is not installed (Debian: apt-get install {command[0]})")
    try:
        done = subprocess.run(command, input=stdin, capture_output=True, timeout=_TIMEOUT_S, check=False)
    except subprocess.TimeoutExpired:
        raise SpeechOutputError(f"{command[0]} did not finish within {_TIMEOUT_S:.0f} s") from None
    if done.returncode != 0:
        raise SpeechOutputError(f"{command[0]} failed: {done.stderr.decode(errors='replace').strip()}")
    return done.stdout
