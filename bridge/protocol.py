"""The contracts between nodes, coded once: key expressions, payload classes, size limits.

docs/PROTOCOL.md is the prose version of this module; its table of message classes is generated
from ``MESSAGES`` (``message_table``) and tests/bridge/test_protocol.py checks the two agree.
Every payload is validated here at the boundary, so a node never acts on a malformed message: each
key has one frozen message class (a request and a reply class for a queryable) whose ``parse``
returns the typed message or raises ``ProtocolError``, and whose ``to_json`` is the only way a
payload is built. Nothing outside this module calls ``json.loads``/``json.dumps`` on a bus payload.
"""

from __future__ import annotations

import base64
import binascii
import json
import math
from collections.abc import Iterable
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar, cast

import numpy as np
import numpy.typing as npt

from vision.frame import FrameDecodeError, RGBDFrame, decode_frame
from vision.sources.spec import EMPTY_SCENE

if TYPE_CHECKING:
    from dialogue.ports import StateChange
    from vision.pipeline import FrameResult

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
MEMORY_RECOGNIZED = "memory/recognized"
DIALOGUE_STATE = "dialogue/state"
ERRORS = "errors"
ALIVE = "alive"

COMPONENTS = ("camera", "vision", "memory", "nlu", "dialogue", "io")
# What a session recording holds (bridge.recording): the frames and these JSON topics, one MCAP
# channel each, named by the relative key.
RECORDED_JSON_KEYS = (SPEECH_IN, SPEECH_OUT, DIALOGUE_STATE, VISION_OBJECTS, VISION_PROGRESS, ERRORS)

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
    MEMORY_RECOGNIZED: 256 * KIB,
    DIALOGUE_STATE: 16 * KIB,
    ERRORS: 64 * KIB,
}
REPLY_SIZE = {VISION_COLLECT: 128 * MIB, MEMORY_LABELS: 4 * MIB}  # replies larger than their request
MAX_TEXT = 10 * KIB  # characters of any text field
MAX_LABEL = 200  # characters of a label or alias
MAX_DEPTH = 16  # JSON nesting (the deepest message, vision/objects, has 5 levels)
MAX_COLLECT_VIEWS = 100  # views one collection may ask for (learning takes 30, recognition 5)
MAX_COLLECT_TIMEOUT_S = 120.0  # a collection's time-out (learning waits 30 s, teaching 60 s)
MAX_FEATURE_NORM = 1e6  # a view's feature vector (ResNet pooled features: ~10-100)
MIN_FEATURE_NORM = 1e-6  # below it a vector has no direction to normalise to
MAX_MASK_RUNS = 1_000_000  # run lengths of one mask (a 640x480 mask has at most 307,200)
MAX_OBJECTS = 256  # objects in one vision/objects message
MAX_RANKING = 1000  # ranking entries of an NLU or memory reply


class ProtocolError(ValueError):
    """A payload breaks its contract. ``code`` is a short machine-readable reason."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code

    def to_reply(self) -> dict[str, Any]:
        return ErrorReply(self.code, str(self)).to_json()

    def encode_reply(self) -> bytes:
        """The payload of the error reply a queryable answers with."""
        return dumps(self.to_reply())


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


def check_size(relative: str, payload: bytes | bytearray | memoryview, limit: int | None = None) -> None:
    limit = limit if limit is not None else MAX_SIZE.get(relative, 64 * KIB)
    if len(payload) > limit:
        raise ProtocolError("too_large", f"{relative}: {len(payload)} bytes exceeds the {limit}-byte limit")


def loads_object(
    relative: str, payload: bytes | bytearray | memoryview, limit: int | None = None
) -> dict[str, Any]:
    """A payload's JSON object, within the key's size limit and MAX_DEPTH, without NaN/infinity."""
    check_size(relative, payload, limit)
    try:
        obj = json.loads(bytes(payload), parse_constant=_reject_constant)
    except RecursionError:
        raise ProtocolError("malformed", f"{relative}: JSON nested deeper than {MAX_DEPTH} levels") from None
    except (UnicodeDecodeError, json.JSONDecodeError, ValueError) as exc:
        raise ProtocolError("malformed", f"{relative}: not valid JSON ({exc})") from None
    if not isinstance(obj, dict):
        raise ProtocolError("malformed", f"{relative}: expected a JSON object, got {type(obj).__name__}")
    if _depth(obj) > MAX_DEPTH:
        raise ProtocolError("malformed", f"{relative}: JSON nested deeper than {MAX_DEPTH} levels")
    return obj


def _depth(obj: Any) -> int:
    """Nesting depth of containers, iteratively (a deep message must not exhaust the stack)."""
    deepest, level = 0, [obj]
    while level:
        deepest += 1
        if deepest > MAX_DEPTH:
            return deepest
        level = [
            child
            for node in level
            for child in (node.values() if isinstance(node, dict) else node)
            if isinstance(child, dict | list)
        ]
    return deepest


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
    data = obj.get("data", "")
    if not isinstance(data, str):
        raise ProtocolError("malformed", f"{field}: data must be a base64 string")
    try:
        raw = base64.b64decode(data, validate=True)
    except (ValueError, TypeError):
        raise ProtocolError("malformed", f"{field}: data is not base64") from None
    if len(raw) != 4 * math.prod(shape):
        raise ProtocolError("malformed", f"{field}: {len(raw)} bytes do not match shape {shape}")
    arr = np.frombuffer(raw, dtype="<f4").reshape(shape).astype(np.float32)
    if not np.isfinite(arr).all():
        raise ProtocolError("malformed", f"{field}: contains NaN or infinity")
    return arr


def decode_features(obj: Any, field: str = "features") -> npt.NDArray[np.float32]:
    """An ``(n, d)`` feature array whose every row survives L2 normalisation: n, d >= 1 and a norm
    (computed in float64) within [MIN_FEATURE_NORM, MAX_FEATURE_NORM]. An all-3e38 row is finite
    float32 whose float32 norm overflows to infinity and would be stored as all-zero weights."""
    arr = decode_array(obj, field, ndim=2)
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ProtocolError("malformed", f"{field}: expected at least one view of at least one dimension")
    norms = np.linalg.norm(arr.astype(np.float64), axis=1)
    if not np.all((norms >= MIN_FEATURE_NORM) & (norms <= MAX_FEATURE_NORM)):
        raise ProtocolError(
            "malformed",
            f"{field}: every view's norm must be within [{MIN_FEATURE_NORM:g}, {MAX_FEATURE_NORM:g}]",
        )
    return arr


def encode_mask(mask: npt.NDArray[np.bool_]) -> dict[str, Any]:
    """Row-major run lengths over the whole image, alternating background/foreground, background first."""
    return Mask.of(mask).to_json()


def decode_mask(obj: Any) -> npt.NDArray[np.bool_]:
    return Mask.from_json(obj).to_array()


def _is_count(n: Any) -> bool:
    return isinstance(n, int) and not isinstance(n, bool) and n >= 0


class Fields:
    """Typed reads of one JSON object's fields, each failure a ProtocolError naming key and field."""

    def __init__(self, relative: str, obj: Any) -> None:
        if not isinstance(obj, dict):
            raise ProtocolError("malformed", f"{relative}: expected an object, got {type(obj).__name__}")
        self.relative = relative
        self.obj: dict[str, Any] = obj

    def bad(self, name: str, what: str, code: str = "malformed") -> ProtocolError:
        return ProtocolError(code, f"{self.relative}: field {name!r} {what}")

    def text(self, name: str, *, limit: int = MAX_TEXT, default: str | None = None) -> str:
        value = self.obj.get(name, default)
        if not isinstance(value, str):
            raise self.bad(name, "must be a string")
        if len(value) > limit:
            raise self.bad(name, f"is longer than {limit} characters", "too_large")
        return value

    def optional_text(self, name: str, *, limit: int = MAX_TEXT) -> str | None:
        return None if self.obj.get(name) is None else self.text(name, limit=limit)

    def label(self, name: str) -> str:
        value = self.text(name, limit=MAX_LABEL).strip()
        if not value:
            raise self.bad(name, "must be a non-empty label")
        return value

    def choice(self, name: str, allowed: Iterable[str], default: str | None = None) -> str:
        value = self.obj.get(name, default)
        options = tuple(allowed)
        if value not in options:
            raise self.bad(name, f"must be one of {', '.join(options)}")
        return str(value)

    def number(self, name: str, *, default: float | None = None, low: float = -math.inf) -> float:
        value = self.obj.get(name, default)
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise self.bad(name, "must be a finite number")
        if value < low:
            raise self.bad(name, f"must be at least {low:g}")
        return float(value)

    def optional_number(self, name: str) -> float | None:
        return None if self.obj.get(name) is None else self.number(name)

    def integer(self, name: str, *, default: int | None = None, low: int = 0, high: int = 2**53) -> int:
        value = self.obj.get(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.bad(name, "must be an integer")
        if not low <= value <= high:
            raise self.bad(name, f"must be within [{low}, {high}]")
        return value

    def optional_integer(self, name: str) -> int | None:
        return None if self.obj.get(name) is None else self.integer(name)

    def boolean(self, name: str, default: bool = False) -> bool:
        value = self.obj.get(name, default)
        if not isinstance(value, bool):
            raise self.bad(name, "must be true or false")
        return value

    def items(self, name: str, limit: int, *, default: list[Any] | None = None) -> list[Any]:
        value = self.obj.get(name, default)
        if not isinstance(value, list):
            raise self.bad(name, "must be a list")
        if len(value) > limit:
            raise self.bad(name, f"has more than {limit} items", "too_large")
        return value

    def numbers(self, name: str, length: int) -> tuple[float, ...]:
        values = self.items(name, length)
        if len(values) != length:
            raise self.bad(name, f"must hold {length} numbers")
        return tuple(Fields(self.relative, {name: v}).number(name) for v in values)

    def strings(self, name: str, limit: int, *, default: list[Any] | None = None) -> tuple[str, ...]:
        values = self.items(name, limit, default=default)
        return tuple(Fields(self.relative, {name: v}).text(name, limit=MAX_LABEL) for v in values)

    def object(self, name: str, *, default: dict[str, Any] | None = None) -> Fields:
        value = self.obj.get(name, default)
        return Fields(f"{self.relative}.{name}", value)


# --- messages --------------------------------------------------------------------------------

T = TypeVar("T", bound="Message")


class Message:
    """Base of every message class: its key and kind, its JSON form, and a validating parser."""

    KEY: ClassVar[str]
    KIND: ClassVar[str]  # "topic", "request", "reply" or "error"

    def to_json(self) -> dict[str, Any]:
        raise NotImplementedError

    @classmethod
    def from_json(cls: type[T], obj: dict[str, Any]) -> T:
        raise NotImplementedError

    @classmethod
    def parse(cls: type[T], payload: bytes | bytearray | memoryview) -> T:
        """``payload`` as this message (size, nesting depth and every field checked)."""
        limit = REPLY_SIZE.get(cls.KEY) if cls.KIND == "reply" else None
        return cls.from_json(loads_object(cls.KEY, payload, limit))

    def encode(self) -> bytes:
        """The payload bytes."""
        return dumps(self.to_json())


@dataclass(frozen=True)
class SpeechIn(Message):
    """What the user said (typed, or heard by the speech recogniser with a confidence)."""

    KEY: ClassVar[str] = SPEECH_IN
    KIND: ClassVar[str] = "topic"
    text: str
    source: str = "typed"
    confidence: float | None = None
    stamp: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {"text": self.text, "source": self.source, "confidence": self.confidence, "stamp": self.stamp}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> SpeechIn:
        f = Fields(SPEECH_IN, obj)
        confidence = f.optional_number("confidence")
        if confidence is not None and not 0.0 <= confidence <= 1.0:
            raise f.bad("confidence", "must be within [0, 1]")
        return cls(
            text=f.text("text"),
            source=f.choice("source", ("typed", "asr"), "typed"),
            confidence=confidence,
            stamp=f.optional_number("stamp") or 0.0,
        )


@dataclass(frozen=True)
class SpeechOut(Message):
    """What the robot says."""

    KEY: ClassVar[str] = SPEECH_OUT
    KIND: ClassVar[str] = "topic"
    text: str
    stamp: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {"text": self.text, "stamp": self.stamp}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> SpeechOut:
        f = Fields(SPEECH_OUT, obj)
        return cls(text=f.text("text"), stamp=f.optional_number("stamp") or 0.0)


@dataclass(frozen=True)
class Mask:
    """An object's mask as row-major run lengths, background first (decode with ``to_array``)."""

    size: tuple[int, int]
    counts: tuple[int, ...]

    @classmethod
    def of(cls, mask: npt.NDArray[np.bool_]) -> Mask:
        flat = np.ascontiguousarray(mask, dtype=bool).ravel()
        edges = np.flatnonzero(np.diff(flat.astype(np.int8))) + 1
        bounds = np.concatenate([[0], edges, [flat.size]])
        counts = np.diff(bounds).tolist()
        if flat.size and flat[0]:
            counts.insert(0, 0)
        return cls((int(mask.shape[0]), int(mask.shape[1])), tuple(counts))

    def to_json(self) -> dict[str, Any]:
        return {"encoding": "rle", "size": list(self.size), "counts": list(self.counts)}

    @classmethod
    def from_json(cls, obj: Any) -> Mask:
        if not isinstance(obj, dict) or obj.get("encoding") != "rle":
            raise ProtocolError("malformed", "mask: expected an rle mask object")
        size, counts = obj.get("size"), obj.get("counts")
        if not (isinstance(size, list) and len(size) == 2 and all(_is_count(n) for n in size)):
            raise ProtocolError("malformed", "mask: size must be [height, width]")
        if not isinstance(counts, list) or len(counts) > MAX_MASK_RUNS:
            raise ProtocolError("malformed", f"mask: run lengths must be a list of at most {MAX_MASK_RUNS}")
        if not all(_is_count(n) for n in counts):
            raise ProtocolError("malformed", "mask: run lengths must be non-negative integers")
        if sum(counts) != size[0] * size[1]:
            raise ProtocolError("malformed", "mask: run lengths do not cover the image")
        return cls((size[0], size[1]), tuple(counts))

    def to_array(self) -> npt.NDArray[np.bool_]:
        values = np.arange(len(self.counts)) % 2 == 1
        return np.repeat(values, self.counts).reshape(self.size)


TRACK_STATUSES = ("tracking", "occluded", "lost", "untracked")
FRAME_STATUSES = ("ok", "empty", "all_nan", "no_plane", "no_objects", "error")


@dataclass(frozen=True)
class SeenObject:
    """One object (tracked, or a candidate the tracker does not follow) in one processed frame."""

    track_id: int | None
    status: str
    bbox: tuple[int, int, int, int]
    centroid: tuple[float, float, float]
    points: int
    flags: tuple[str, ...] = ()
    moving: bool = False
    mask: Mask | None = None

    @property
    def in_view(self) -> bool:
        """A tracked object the user can mean: not an untracked blob (a hand alone, a speck), not lost."""
        return self.track_id is not None and self.points > 0 and self.status != "lost"

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "track_id": self.track_id,
            "status": self.status,
            "bbox": list(self.bbox),
            "centroid": list(self.centroid),
            "points": self.points,
            "flags": list(self.flags),
            "moving": self.moving,
        }
        if self.mask is not None:
            out["mask"] = self.mask.to_json()
        return out

    @classmethod
    def from_json(cls, obj: Any) -> SeenObject:
        f = Fields(f"{VISION_OBJECTS}.objects", obj)
        bbox = f.numbers("bbox", 4)
        if not all(float(b).is_integer() for b in bbox):
            raise f.bad("bbox", "must hold 4 integers")
        return cls(
            track_id=f.optional_integer("track_id"),
            status=f.choice("status", TRACK_STATUSES),
            bbox=(int(bbox[0]), int(bbox[1]), int(bbox[2]), int(bbox[3])),
            centroid=f.numbers("centroid", 3),  # type: ignore[arg-type]
            points=f.integer("points", default=0),
            flags=f.strings("flags", 16, default=[]),
            moving=f.boolean("moving"),
            mask=None if obj.get("mask") is None else Mask.from_json(obj["mask"]),
        )


@dataclass(frozen=True)
class Plane:
    """The supporting plane ``a x + b y + c z + d = 0`` and its inlier count."""

    coefficients: tuple[float, float, float, float]
    inliers: int

    def to_json(self) -> dict[str, Any]:
        return {"coefficients": list(self.coefficients), "inliers": self.inliers}

    @classmethod
    def from_json(cls, obj: Any) -> Plane:
        f = Fields(f"{VISION_OBJECTS}.plane", obj)
        return cls(f.numbers("coefficients", 4), f.integer("inliers"))  # type: ignore[arg-type]


@dataclass(frozen=True)
class SceneDecision:
    """Which objects the user can mean and which one they mean, decided once, by vision.

    ``candidates``: the settled tracks in view (a track younger than the tracker's confirmation may
    still be the hand, and counts only while nothing settled is in view); ``focus``: the only
    candidate, or the tracker's focus when it is being moved; None with several candidates is
    ``ambiguous`` (the dialogue asks which one); ``moving``: the candidates being moved."""

    candidates: tuple[int, ...] = ()
    focus: int | None = None
    moving: tuple[int, ...] = ()

    @property
    def ambiguous(self) -> bool:
        return self.focus is None and len(self.candidates) > 1

    def to_json(self) -> dict[str, Any]:
        return {
            "candidates": list(self.candidates),
            "focus": self.focus,
            "ambiguous": self.ambiguous,
            "moving": list(self.moving),
        }

    @classmethod
    def from_json(cls, obj: Any) -> SceneDecision:
        f = Fields(f"{VISION_OBJECTS}.scene", obj)
        candidates = tuple(
            Fields(f.relative, {"id": i}).integer("id") for i in f.items("candidates", MAX_OBJECTS)
        )
        moving = tuple(Fields(f.relative, {"id": i}).integer("id") for i in f.items("moving", MAX_OBJECTS))
        focus = f.optional_integer("focus")
        if focus is not None and focus not in candidates:
            raise f.bad("focus", "must be one of the candidates")
        if not set(moving) <= set(candidates):
            raise f.bad("moving", "must list candidates only")
        decision = cls(candidates, focus, moving)
        if f.boolean("ambiguous") != decision.ambiguous:
            raise f.bad("ambiguous", "must be true exactly when several candidates have no focus")
        return decision


@dataclass(frozen=True)
class VisionObjects(Message):
    """The tracked objects of one processed frame."""

    KEY: ClassVar[str] = VISION_OBJECTS
    KIND: ClassVar[str] = "topic"
    stamp: float
    frame_id: str
    status: str
    plane: Plane | None
    focus: int | None
    objects: tuple[SeenObject, ...]
    scene: SceneDecision | None = None  # None: a message of an older vision node, nothing decided

    @classmethod
    def from_result(
        cls, result: FrameResult, frame_id: str, scene: SceneDecision | None = None
    ) -> VisionObjects:
        """The message of a processed frame: the one serialiser of vision's FrameResult on the bus."""
        plane = None
        if result.plane is not None:
            coefficients = tuple(float(c) for c in result.plane.coefficients)
            plane = Plane(coefficients, int(result.plane.inliers))  # type: ignore[arg-type]
        objects = tuple(
            SeenObject(
                track_id=o.track_id,
                status=o.status,
                bbox=tuple(int(b) for b in o.bbox),  # type: ignore[arg-type]
                centroid=tuple(float(c) for c in o.centroid),  # type: ignore[arg-type]
                points=int(o.point_count),
                flags=tuple(o.flags),
                moving=bool(o.moving),
                mask=Mask.of(o.mask),
            )
            for o in result.objects
        )
        return cls(result.stamp, frame_id, result.status.value, plane, result.focus_id, objects, scene)

    @property
    def in_view(self) -> tuple[SeenObject, ...]:
        return tuple(o for o in self.objects if o.in_view)

    def to_json(self) -> dict[str, Any]:
        return {
            "stamp": self.stamp,
            "frame_id": self.frame_id,
            "status": self.status,
            "plane": None if self.plane is None else self.plane.to_json(),
            "focus": self.focus,
            "objects": [o.to_json() for o in self.objects],
            **({} if self.scene is None else {"scene": self.scene.to_json()}),
        }

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> VisionObjects:
        f = Fields(VISION_OBJECTS, obj)
        return cls(
            stamp=f.number("stamp"),
            frame_id=f.text("frame_id", limit=MAX_LABEL, default="camera"),
            status=f.choice("status", FRAME_STATUSES, "ok"),
            plane=None if obj.get("plane") is None else Plane.from_json(obj["plane"]),
            focus=f.optional_integer("focus"),
            objects=tuple(SeenObject.from_json(o) for o in f.items("objects", MAX_OBJECTS, default=[])),
            scene=None if obj.get("scene") is None else SceneDecision.from_json(obj["scene"]),
        )


COLLECT_STATUSES = ("complete", "lost", "timeout", "no_object", "ambiguous", "failed")


@dataclass(frozen=True)
class CollectRequest(Message):
    """Collect accepted views of an object (``track_id`` None: the object of interest)."""

    KEY: ClassVar[str] = VISION_COLLECT
    KIND: ClassVar[str] = "request"
    request_id: int
    count: int
    timeout_s: float
    track_id: str | None = None
    preview: bool = False
    wait_for_object: bool = False

    def to_json(self) -> dict[str, Any]:
        return {
            "request_id": self.request_id,
            "count": self.count,
            "timeout_s": self.timeout_s,
            "track_id": self.track_id,
            "preview": self.preview,
            "wait_for_object": self.wait_for_object,
        }

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> CollectRequest:
        f = Fields(VISION_COLLECT, obj)
        timeout = f.number("timeout_s")
        if not 0 < timeout <= MAX_COLLECT_TIMEOUT_S:
            raise f.bad("timeout_s", f"must be in (0, {MAX_COLLECT_TIMEOUT_S:g}]")
        track = obj.get("track_id")
        if isinstance(track, int) and not isinstance(track, bool):
            track = str(track)
        if track is not None and not (isinstance(track, str) and track.isdigit() and len(track) < 16):
            raise f.bad("track_id", "must be a track number or null")
        return cls(
            request_id=f.integer("request_id", default=0),
            count=f.integer("count", low=1, high=MAX_COLLECT_VIEWS),
            timeout_s=timeout,
            track_id=track,
            preview=f.boolean("preview"),
            wait_for_object=f.boolean("wait_for_object"),
        )


@dataclass(frozen=True, eq=False)
class CollectReply(Message):
    """The views a collection gathered (also those before a loss or time-out) and their features."""

    KEY: ClassVar[str] = VISION_COLLECT
    KIND: ClassVar[str] = "reply"
    request_id: int
    status: str
    track_id: str | None
    views: int
    backbone: str
    features: npt.NDArray[np.float32] | None
    message: str = ""
    preview: str | None = None  # base64 PNG strip of up to 8 colour crops

    def to_json(self) -> dict[str, Any]:
        return {
            "request_id": self.request_id,
            "status": self.status,
            "track_id": self.track_id,
            "views": self.views,
            "message": self.message,
            "backbone": self.backbone,
            "features": None if self.features is None else encode_array(self.features),
            "preview": self.preview,
        }

    def preview_png(self) -> bytes | None:
        if not self.preview:
            return None
        try:
            return base64.b64decode(self.preview, validate=True)
        except (binascii.Error, ValueError):
            raise ProtocolError("malformed", f"{VISION_COLLECT}: preview is not base64") from None

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> CollectReply:
        f = Fields(VISION_COLLECT, obj)
        features = None if obj.get("features") is None else decode_array(obj["features"], "features", 2)
        return cls(
            request_id=f.integer("request_id"),
            status=f.choice("status", COLLECT_STATUSES),
            track_id=f.optional_text("track_id", limit=16),
            views=f.integer("views", default=0),
            backbone=f.text("backbone", limit=MAX_LABEL),
            features=features,
            message=f.text("message", default=""),
            preview=f.optional_text("preview", limit=REPLY_SIZE[VISION_COLLECT]),
        )


@dataclass(frozen=True)
class CollectProgress(Message):
    """Views gathered so far; ``collected`` 0 with ``frame_stamp`` None when a collection starts."""

    KEY: ClassVar[str] = VISION_PROGRESS
    KIND: ClassVar[str] = "topic"
    request_id: int
    collected: int
    needed: int
    stamp: float = 0.0
    frame_stamp: float | None = None

    def to_json(self) -> dict[str, Any]:
        return {
            "request_id": self.request_id,
            "collected": self.collected,
            "needed": self.needed,
            "stamp": self.stamp,
            "frame_stamp": self.frame_stamp,
        }

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> CollectProgress:
        f = Fields(VISION_PROGRESS, obj)
        return cls(
            request_id=f.integer("request_id"),
            collected=f.integer("collected", high=MAX_COLLECT_VIEWS),
            needed=f.integer("needed", high=MAX_COLLECT_VIEWS),
            stamp=f.number("stamp", default=0.0),
            frame_stamp=f.optional_number("frame_stamp"),
        )


@dataclass(frozen=True)
class CollectCancel(Message):
    """Abandon the collection ``request_id``."""

    KEY: ClassVar[str] = VISION_CANCEL
    KIND: ClassVar[str] = "topic"
    request_id: int

    def to_json(self) -> dict[str, Any]:
        return {"request_id": self.request_id}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> CollectCancel:
        return cls(Fields(VISION_CANCEL, obj).integer("request_id"))


MAX_SHOWN_FRAMES = 100_000


@dataclass(frozen=True)
class SceneRequest(Message):
    """Switch the camera's source; with ``frames``, show it that long and then ``then``."""

    KEY: ClassVar[str] = CAMERA_SCENE
    KIND: ClassVar[str] = "request"
    scene: str
    frames: int | None = None
    then: str = EMPTY_SCENE

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"scene": self.scene}
        if self.frames is not None:
            out |= {"frames": self.frames, "then": self.then}
        return out

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> SceneRequest:
        f = Fields(CAMERA_SCENE, obj)
        scene, then = f.text("scene", limit=4 * KIB), f.text("then", limit=4 * KIB, default=EMPTY_SCENE)
        if not scene or not then:
            raise f.bad("scene", "must be a source spec")
        frames = None if obj.get("frames") is None else f.integer("frames", low=1, high=MAX_SHOWN_FRAMES)
        return cls(scene, frames, then)


@dataclass(frozen=True)
class SceneReply(Message):
    KEY: ClassVar[str] = CAMERA_SCENE
    KIND: ClassVar[str] = "reply"
    scene: str
    published: int

    def to_json(self) -> dict[str, Any]:
        return {"scene": self.scene, "published": self.published}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> SceneReply:
        f = Fields(CAMERA_SCENE, obj)
        return cls(f.text("scene", limit=4 * KIB), f.integer("published"))


@dataclass(frozen=True)
class ParseRequest(Message):
    """An utterance to understand (at most MAX_TEXT characters)."""

    KEY: ClassVar[str] = NLU_PARSE
    KIND: ClassVar[str] = "request"
    text: str

    def to_json(self) -> dict[str, Any]:
        return {"text": self.text}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> ParseRequest:
        return cls(Fields(NLU_PARSE, obj).text("text"))


@dataclass(frozen=True)
class Ranked:
    """One entry of a ranking: a name (intent or label) and its score."""

    name: str
    confidence: float

    @classmethod
    def from_json(cls, relative: str, obj: Any) -> Ranked:
        f = Fields(relative, obj)
        return cls(f.text("name", limit=MAX_LABEL), f.number("confidence"))


@dataclass(frozen=True)
class ParseReply(Message):
    KEY: ClassVar[str] = NLU_PARSE
    KIND: ClassVar[str] = "reply"
    text: str
    intent: str
    confidence: float
    entity: str | None = None
    ranking: tuple[Ranked, ...] = ()
    backend: str = "builtin"

    def to_json(self) -> dict[str, Any]:
        return {
            "text": self.text,
            "intent": self.intent,
            "confidence": self.confidence,
            "entity": self.entity,
            "ranking": [{"name": r.name, "confidence": r.confidence} for r in self.ranking],
            "backend": self.backend,
        }

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> ParseReply:
        f = Fields(NLU_PARSE, obj)
        ranking = f.items("ranking", MAX_RANKING, default=[])
        return cls(
            text=f.text("text"),
            intent=f.text("intent", limit=MAX_LABEL),
            confidence=f.number("confidence"),
            entity=f.optional_text("entity"),
            ranking=tuple(Ranked.from_json(NLU_PARSE, r) for r in ranking),
            backend=f.text("backend", limit=MAX_LABEL, default="builtin"),
        )


@dataclass(frozen=True, eq=False)
class LearnRequest(Message):
    """Learn one showing of ``label``: the features of its views, from ``backbone``."""

    KEY: ClassVar[str] = MEMORY_LEARN
    KIND: ClassVar[str] = "request"
    label: str
    features: npt.NDArray[np.float32]
    backbone: str

    def to_json(self) -> dict[str, Any]:
        return {"label": self.label, "features": encode_array(self.features), "backbone": self.backbone}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> LearnRequest:
        f = Fields(MEMORY_LEARN, obj)
        return cls(f.label("label"), decode_features(obj.get("features")), _backbone(f))


@dataclass(frozen=True)
class LearnReply(Message):
    KEY: ClassVar[str] = MEMORY_LEARN
    KIND: ClassVar[str] = "reply"
    label: str
    created: bool
    views: int
    nodes: int

    def to_json(self) -> dict[str, Any]:
        return {"label": self.label, "created": self.created, "views": self.views, "nodes": self.nodes}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> LearnReply:
        f = Fields(MEMORY_LEARN, obj)
        return cls(f.label("label"), f.boolean("created"), f.integer("views"), f.integer("nodes"))


@dataclass(frozen=True, eq=False)
class RecognizeRequest(Message):
    """Which known object the views show."""

    KEY: ClassVar[str] = MEMORY_RECOGNIZE
    KIND: ClassVar[str] = "request"
    features: npt.NDArray[np.float32]
    backbone: str

    def to_json(self) -> dict[str, Any]:
        return {"features": encode_array(self.features), "backbone": self.backbone}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> RecognizeRequest:
        f = Fields(MEMORY_RECOGNIZE, obj)
        return cls(decode_features(obj.get("features")), _backbone(f))


def _backbone(f: Fields) -> str:
    backbone = f.text("backbone", limit=MAX_LABEL, default="")
    if not backbone:
        raise f.bad("backbone", "must name the features' backbone")
    return backbone


@dataclass(frozen=True)
class Candidate:
    """One known label in a recognition's ranking."""

    label: str
    distance: float
    score: float

    def to_json(self) -> dict[str, Any]:
        return {"label": self.label, "distance": self.distance, "score": self.score}

    @classmethod
    def from_json(cls, obj: Any) -> Candidate:
        f = Fields(f"{MEMORY_RECOGNIZE}.ranking", obj)
        return cls(f.text("label", limit=MAX_LABEL), f.number("distance"), f.number("score"))


@dataclass(frozen=True)
class RecognizeReply(Message):
    """``label`` None is the open-set answer *unknown*; ``best`` is the nearest class regardless."""

    KEY: ClassVar[str] = MEMORY_RECOGNIZE
    KIND: ClassVar[str] = "reply"
    label: str | None
    best: str | None
    known: bool
    confidence: float
    distance: float | None
    ranking: tuple[Candidate, ...] = ()

    def to_json(self) -> dict[str, Any]:
        return {
            "label": self.label,
            "best": self.best,
            "known": self.known,
            "confidence": self.confidence,
            "distance": self.distance,
            "ranking": [c.to_json() for c in self.ranking],
        }

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> RecognizeReply:
        f = Fields(MEMORY_RECOGNIZE, obj)
        return cls(
            label=f.optional_text("label", limit=MAX_LABEL),
            best=f.optional_text("best", limit=MAX_LABEL),
            known=f.boolean("known"),
            confidence=f.number("confidence"),
            distance=f.optional_number("distance"),
            ranking=tuple(Candidate.from_json(c) for c in f.items("ranking", MAX_RANKING, default=[])),
        )


@dataclass(frozen=True)
class Recognized(Message):
    """Published by the memory after each recognition: the reply it gave and the open-set threshold
    the score was held against (None: open set off), for viewers; the reply itself only reaches
    the one who asked."""

    KEY: ClassVar[str] = MEMORY_RECOGNIZED
    KIND: ClassVar[str] = "topic"
    answer: RecognizeReply
    threshold: float | None
    stamp: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {**self.answer.to_json(), "threshold": self.threshold, "stamp": self.stamp}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> Recognized:
        f = Fields(MEMORY_RECOGNIZED, obj)
        return cls(
            RecognizeReply.from_json(obj), f.optional_number("threshold"), f.number("stamp", default=0.0)
        )


@dataclass(frozen=True)
class ForgetRequest(Message):
    KEY: ClassVar[str] = MEMORY_FORGET
    KIND: ClassVar[str] = "request"
    label: str

    def to_json(self) -> dict[str, Any]:
        return {"label": self.label}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> ForgetRequest:
        return cls(Fields(MEMORY_FORGET, obj).label("label"))


@dataclass(frozen=True)
class ForgetReply(Message):
    KEY: ClassVar[str] = MEMORY_FORGET
    KIND: ClassVar[str] = "reply"
    label: str
    forgotten: bool

    def to_json(self) -> dict[str, Any]:
        return {"label": self.label, "forgotten": self.forgotten}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> ForgetReply:
        f = Fields(MEMORY_FORGET, obj)
        return cls(f.label("label"), f.boolean("forgotten"))


@dataclass(frozen=True)
class LabelsRequest(Message):
    """The known labels (an empty request)."""

    KEY: ClassVar[str] = MEMORY_LABELS
    KIND: ClassVar[str] = "request"

    def to_json(self) -> dict[str, Any]:
        return {}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> LabelsRequest:
        Fields(MEMORY_LABELS, obj)
        return cls()


@dataclass(frozen=True)
class LabelInfo:
    label: str
    aliases: tuple[str, ...]
    nodes: int
    views: int
    showings: int = 0  # learning episodes the class was taught in

    def to_json(self) -> dict[str, Any]:
        return {
            "label": self.label,
            "aliases": list(self.aliases),
            "nodes": self.nodes,
            "views": self.views,
            "showings": self.showings,
        }

    @classmethod
    def from_json(cls, obj: Any) -> LabelInfo:
        f = Fields(f"{MEMORY_LABELS}.labels", obj)
        aliases = f.strings("aliases", MAX_RANKING, default=[])
        return cls(
            f.label("label"),
            aliases,
            f.integer("nodes"),
            f.integer("views"),
            f.integer("showings", default=0),
        )


@dataclass(frozen=True)
class LabelsReply(Message):
    KEY: ClassVar[str] = MEMORY_LABELS
    KIND: ClassVar[str] = "reply"
    labels: tuple[LabelInfo, ...]

    def to_json(self) -> dict[str, Any]:
        return {"labels": [info.to_json() for info in self.labels]}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> LabelsReply:
        items = Fields(MEMORY_LABELS, obj).items("labels", 100_000)
        return cls(tuple(LabelInfo.from_json(item) for item in items))


@dataclass(frozen=True)
class AliasRequest(Message):
    """Make ``alias`` another name of the known ``label``."""

    KEY: ClassVar[str] = MEMORY_ALIAS
    KIND: ClassVar[str] = "request"
    alias: str
    label: str

    def to_json(self) -> dict[str, Any]:
        return {"alias": self.alias, "label": self.label}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> AliasRequest:
        f = Fields(MEMORY_ALIAS, obj)
        return cls(f.label("alias"), f.label("label"))


@dataclass(frozen=True)
class AliasReply(Message):
    KEY: ClassVar[str] = MEMORY_ALIAS
    KIND: ClassVar[str] = "reply"
    label: str
    aliases: tuple[str, ...]

    def to_json(self) -> dict[str, Any]:
        return {"label": self.label, "aliases": list(self.aliases)}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> AliasReply:
        f = Fields(MEMORY_ALIAS, obj)
        return cls(f.label("label"), f.strings("aliases", MAX_RANKING, default=[]))


@dataclass(frozen=True)
class DialogueState(Message):
    """A state change of the dialogue manager (also every learning-progress step)."""

    KEY: ClassVar[str] = DIALOGUE_STATE
    KIND: ClassVar[str] = "topic"
    state: str
    previous: str
    trigger: str
    label: str | None = None
    collected: int = 0
    total: int = 0
    stamp: float = 0.0
    details: tuple[tuple[str, str], ...] = ()

    @classmethod
    def from_change(cls, change: StateChange) -> DialogueState:
        """The message of a dialogue manager's state change: the one mapping of StateChange to the bus."""
        return cls(
            state=change.state,
            previous=change.previous,
            trigger=change.trigger,
            label=change.label,
            collected=change.collected,
            total=change.total,
            stamp=change.stamp,
            details=tuple((str(k), str(v)) for k, v in change.details.items()),
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "state": self.state,
            "previous": self.previous,
            "trigger": self.trigger,
            "label": self.label,
            "collected": self.collected,
            "total": self.total,
            "stamp": self.stamp,
            "details": dict(self.details),
        }

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> DialogueState:
        f = Fields(DIALOGUE_STATE, obj)
        details = f.object("details", default={})
        return cls(
            state=f.text("state", limit=MAX_LABEL),
            previous=f.text("previous", limit=MAX_LABEL),
            trigger=f.text("trigger", limit=MAX_LABEL),
            label=f.optional_text("label", limit=MAX_LABEL),
            collected=f.integer("collected", default=0),
            total=f.integer("total", default=0),
            stamp=f.number("stamp", default=0.0),
            details=tuple((str(k), details.text(k)) for k in details.obj),
        )


@dataclass(frozen=True)
class ErrorReply(Message):
    """A queryable's error reply."""

    KEY: ClassVar[str] = "*"
    KIND: ClassVar[str] = "error"
    code: str
    message: str

    def to_json(self) -> dict[str, Any]:
        return {"error": {"code": self.code, "message": self.message}}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> ErrorReply:
        f = Fields("error reply", obj).object("error")
        return cls(f.text("code", limit=MAX_LABEL), f.text("message"))


@dataclass(frozen=True)
class ErrorEvent(Message):
    """A message a node dropped (published on ``errors``)."""

    KEY: ClassVar[str] = ERRORS
    KIND: ClassVar[str] = "topic"
    component: str
    key: str
    code: str
    message: str

    def to_json(self) -> dict[str, Any]:
        return {"component": self.component, "key": self.key, **ErrorReply(self.code, self.message).to_json()}

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> ErrorEvent:
        f = Fields(ERRORS, obj)
        error = ErrorReply.from_json(obj)
        return cls(
            f.text("component", limit=MAX_LABEL), f.text("key", limit=MAX_LABEL), error.code, error.message
        )


# Every key and its message classes (topic: one; queryable: request and reply). ``camera/rgbd`` is
# binary (``parse_frame``); ``alive/<component>`` is a liveliness token without a payload.
MESSAGES: dict[str, tuple[type[Message], ...]] = {
    SPEECH_IN: (SpeechIn,),
    SPEECH_OUT: (SpeechOut,),
    VISION_OBJECTS: (VisionObjects,),
    VISION_COLLECT: (CollectRequest, CollectReply),
    VISION_PROGRESS: (CollectProgress,),
    VISION_CANCEL: (CollectCancel,),
    CAMERA_SCENE: (SceneRequest, SceneReply),
    NLU_PARSE: (ParseRequest, ParseReply),
    MEMORY_LEARN: (LearnRequest, LearnReply),
    MEMORY_RECOGNIZE: (RecognizeRequest, RecognizeReply),
    MEMORY_RECOGNIZED: (Recognized,),
    MEMORY_FORGET: (ForgetRequest, ForgetReply),
    MEMORY_LABELS: (LabelsRequest, LabelsReply),
    MEMORY_ALIAS: (AliasRequest, AliasReply),
    DIALOGUE_STATE: (DialogueState,),
    ERRORS: (ErrorEvent,),
}
BINARY_KEYS = {CAMERA_RGBD: "vision.frame encoding (`parse_frame`)"}
TOKEN_KEYS = {f"{ALIVE}/<component>": "liveliness token, no payload"}


def message_table() -> str:
    """The Markdown table of keys, classes, fields and size limits that docs/PROTOCOL.md carries."""
    rows = ["| key | class | fields | size limit |", "|---|---|---|---|"]
    for relative, classes in MESSAGES.items():
        for cls in classes:
            names = ", ".join(f"`{field.name}`" for field in fields(cast(Any, cls)))
            limit = REPLY_SIZE.get(relative) if cls.KIND == "reply" else None
            size = _size_text(limit or MAX_SIZE[relative])
            rows.append(f"| `{relative}` ({cls.KIND}) | `{cls.__name__}` | {names or '—'} | {size} |")
    for relative, what in {**BINARY_KEYS, **TOKEN_KEYS}.items():
        size = _size_text(MAX_SIZE[relative]) if relative in MAX_SIZE else "—"
        rows.append(f"| `{relative}` | — | {what} | {size} |")
    return "\n".join(rows)


def _size_text(limit: int) -> str:
    return f"{limit // MIB} MiB" if limit >= MIB else f"{limit // KIB} KiB"


def parse_frame(payload: bytes | bytearray | memoryview) -> RGBDFrame:
    """A ``camera/rgbd`` payload (the binary encoding of vision.frame)."""
    check_size(CAMERA_RGBD, payload)
    try:
        return decode_frame(payload)
    except FrameDecodeError as exc:
        raise ProtocolError("malformed", f"{CAMERA_RGBD}: {exc}") from None


def error_event(component: str, relative: str, error: ProtocolError) -> dict[str, Any]:
    """What a node publishes on ``errors`` when it drops a message."""
    return ErrorEvent(component, relative, error.code, str(error)).to_json()


def reply_error(payload: bytes | bytearray | memoryview) -> tuple[str, str]:
    """The code and message of an error reply (a reply that is not one reads as code ``error``)."""
    try:
        error = ErrorReply.parse(payload)
    except ProtocolError:
        return "error", bytes(payload)[:MAX_TEXT].decode(errors="replace")
    return error.code, error.message
