"""The contracts between nodes, coded once: key expressions, payload schemas, size limits.

docs/PROTOCOL.md is the prose version of this module; keep the two in step.
Every payload is validated here at the boundary, so a node never acts on a malformed message:
``validate(key, payload)`` returns the parsed message or raises ``ProtocolError``.
"""

from __future__ import annotations

import base64
import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from vision.frame import FrameDecodeError, RGBDFrame, decode_frame

PREFIX = "apprentice"
DEFAULT_ROBOT = "local"

# Key expressions, relative to apprentice/<robot>/.
SPEECH_IN = "speech/in"
SPEECH_OUT = "speech/out"
CAMERA_RGBD = "camera/rgbd"
VISION_OBJECTS = "vision/objects"
VISION_COLLECT = "vision/collect"
VISION_PROGRESS = "vision/progress"
VISION_CANCEL = "vision/cancel"
CAMERA_SCENE = "camera/scene"
NLU_PARSE = "nlu/parse"
MEMORY_LEARN = "memory/learn"
MEMORY_RECOGNIZE = "memory/recognize"
MEMORY_FORGET = "memory/forget"
MEMORY_LABELS = "memory/labels"
MEMORY_ALIAS = "memory/alias"
DIALOGUE_STATE = "dialogue/state"
ERRORS = "errors"
ALIVE = "alive"

COMPONENTS = ("camera", "vision", "memory", "nlu", "dialogue", "io")

KIB = 1024
MIB = 1024 * KIB
MAX_SIZE = {
    SPEECH_IN: 64 * KIB,
    SPEECH_OUT: 64 * KIB,
    CAMERA_RGBD: 32 * MIB,
    VISION_OBJECTS: 4 * MIB,
    VISION_COLLECT: 64 * KIB,
    VISION_PROGRESS: 4 * KIB,
    VISION_CANCEL: 4 * KIB,
    CAMERA_SCENE: 4 * KIB,
    NLU_PARSE: 64 * KIB,
    MEMORY_LEARN: 128 * MIB,
    MEMORY_RECOGNIZE: 128 * MIB,
    MEMORY_FORGET: 4 * KIB,
    MEMORY_LABELS: 4 * KIB,
    MEMORY_ALIAS: 4 * KIB,
    DIALOGUE_STATE: 16 * KIB,
    ERRORS: 64 * KIB,
}
MAX_TEXT = 10 * KIB


class ProtocolError(ValueError):
    """A payload breaks its contract. ``code`` is a short machine-readable reason."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code

    def to_reply(self) -> dict[str, Any]:
        return {"error": {"code": self.code, "message": str(self)}}


def key(robot: str, relative: str) -> str:
    """The absolute key expression of ``relative`` for ``robot``."""
    if not robot or any(c in robot for c in "/*$?#"):
        raise ValueError(f"robot name {robot!r} must be a single key chunk")
    return f"{PREFIX}/{robot}/{relative}"


def alive_key(robot: str, component: str) -> str:
    return key(robot, f"{ALIVE}/{component}")


# --- payload helpers -------------------------------------------------------------------------


def dumps(obj: Any) -> bytes:
    return json.dumps(obj, allow_nan=False, separators=(",", ":")).encode()


def check_size(relative: str, payload: bytes | bytearray | memoryview) -> None:
    limit = MAX_SIZE.get(relative, 64 * KIB)
    if len(payload) > limit:
        raise ProtocolError("too_large", f"{relative}: {len(payload)} bytes exceeds the {limit}-byte limit")


def loads_object(relative: str, payload: bytes | bytearray | memoryview) -> dict[str, Any]:
    check_size(relative, payload)
    try:
        obj = json.loads(bytes(payload), parse_constant=_reject_constant)
    except (UnicodeDecodeError, json.JSONDecodeError, ValueError) as exc:
        raise ProtocolError("malformed", f"{relative}: not valid JSON ({exc})") from None
    if not isinstance(obj, dict):
        raise ProtocolError("malformed", f"{relative}: expected a JSON object, got {type(obj).__name__}")
    return obj


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not allowed")


def encode_array(array: npt.ArrayLike) -> dict[str, Any]:
    """A float32 array as JSON: ``{"dtype": "float32", "shape": [...], "data": base64}``."""
    arr = np.ascontiguousarray(array, dtype="<f4")
    return {"dtype": "float32", "shape": list(arr.shape), "data": base64.b64encode(arr.tobytes()).decode()}


def decode_array(obj: Any, field: str, ndim: int) -> npt.NDArray[np.float32]:
    if not isinstance(obj, dict) or obj.get("dtype") != "float32":
        raise ProtocolError("malformed", f"{field}: expected a float32 array object")
    shape = obj.get("shape")
    if not isinstance(shape, list) or len(shape) != ndim or not all(_is_count(n) for n in shape):
        raise ProtocolError("malformed", f"{field}: shape must be {ndim} non-negative integers")
    try:
        raw = base64.b64decode(obj.get("data", ""), validate=True)
    except (ValueError, TypeError):
        raise ProtocolError("malformed", f"{field}: data is not base64") from None
    if len(raw) != 4 * math.prod(shape):
        raise ProtocolError("malformed", f"{field}: {len(raw)} bytes do not match shape {shape}")
    arr = np.frombuffer(raw, dtype="<f4").reshape(shape).astype(np.float32)
    if not np.isfinite(arr).all():
        raise ProtocolError("malformed", f"{field}: contains NaN or infinity")
    return arr


def encode_mask(mask: npt.NDArray[np.bool_]) -> dict[str, Any]:
    """Row-major run lengths over the whole image, alternating background/foreground, background first."""
    flat = np.ascontiguousarray(mask, dtype=bool).ravel()
    edges = np.flatnonzero(np.diff(flat.astype(np.int8))) + 1
    bounds = np.concatenate([[0], edges, [flat.size]])
    counts = np.diff(bounds).tolist()
    if flat.size and flat[0]:
        counts.insert(0, 0)
    return {"encoding": "rle", "size": list(mask.shape), "counts": counts}


def decode_mask(obj: Any) -> npt.NDArray[np.bool_]:
    if not isinstance(obj, dict) or obj.get("encoding") != "rle":
        raise ProtocolError("malformed", "mask: expected an rle mask object")
    size, counts = obj.get("size"), obj.get("counts")
    if not (isinstance(size, list) and len(size) == 2 and all(_is_count(n) for n in size)):
        raise ProtocolError("malformed", "mask: size must be [height, width]")
    if not isinstance(counts, list) or not all(_is_count(n) for n in counts):
        raise ProtocolError("malformed", "mask: run lengths must be non-negative integers")
    if sum(counts) != size[0] * size[1]:
        raise ProtocolError("malformed", "mask: run lengths do not cover the image")
    values = np.arange(len(counts)) % 2 == 1
    return np.repeat(values, counts).reshape(size)


def _is_count(n: Any) -> bool:
    return isinstance(n, int) and not isinstance(n, bool) and n >= 0


def _text(obj: dict[str, Any], name: str, relative: str, *, optional: bool = False) -> str | None:
    value = obj.get(name)
    if value is None and optional:
        return None
    if not isinstance(value, str):
        raise ProtocolError("malformed", f"{relative}: field {name!r} must be a string")
    if len(value) > MAX_TEXT:
        raise ProtocolError("too_large", f"{relative}: field {name!r} longer than {MAX_TEXT} characters")
    return value


def _number(obj: dict[str, Any], name: str, relative: str, *, optional: bool = False) -> float | None:
    value = obj.get(name)
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ProtocolError("malformed", f"{relative}: field {name!r} must be a finite number")
    return float(value)


# --- messages --------------------------------------------------------------------------------


@dataclass(frozen=True)
class SpeechIn:
    """What the user said (typed, or heard by the speech recogniser with a confidence)."""

    text: str
    source: str = "typed"
    confidence: float | None = None
    stamp: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {"text": self.text, "source": self.source, "confidence": self.confidence, "stamp": self.stamp}

    @classmethod
    def parse(cls, payload: bytes | bytearray | memoryview) -> SpeechIn:
        obj = loads_object(SPEECH_IN, payload)
        text = _text(obj, "text", SPEECH_IN)
        source = obj.get("source", "typed")
        if source not in ("typed", "asr"):
            raise ProtocolError("malformed", f"{SPEECH_IN}: source must be 'typed' or 'asr'")
        confidence = _number(obj, "confidence", SPEECH_IN, optional=True)
        if confidence is not None and not 0.0 <= confidence <= 1.0:
            raise ProtocolError("malformed", f"{SPEECH_IN}: confidence must be within [0, 1]")
        stamp = _number(obj, "stamp", SPEECH_IN, optional=True) or 0.0
        assert text is not None
        return cls(text=text, source=source, confidence=confidence, stamp=stamp)


@dataclass(frozen=True)
class SpeechOut:
    """What the robot says."""

    text: str
    stamp: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {"text": self.text, "stamp": self.stamp}

    @classmethod
    def parse(cls, payload: bytes | bytearray | memoryview) -> SpeechOut:
        obj = loads_object(SPEECH_OUT, payload)
        text = _text(obj, "text", SPEECH_OUT)
        assert text is not None
        return cls(text=text, stamp=_number(obj, "stamp", SPEECH_OUT, optional=True) or 0.0)


def parse_frame(payload: bytes | bytearray | memoryview) -> RGBDFrame:
    """A ``camera/rgbd`` payload (the binary encoding of vision.frame)."""
    check_size(CAMERA_RGBD, payload)
    try:
        return decode_frame(payload)
    except FrameDecodeError as exc:
        raise ProtocolError("malformed", f"{CAMERA_RGBD}: {exc}") from None


def error_event(component: str, relative: str, error: ProtocolError) -> dict[str, Any]:
    """What a node publishes on ``errors`` when it drops a message."""
    return {"component": component, "key": relative, **error.to_reply()}
