"""The scripted-dialogue format: YAML files that say what the user says and what the robot must answer.

One dialogue per file, or a list under ``dialogues:``. See docs/DIALOGUE.md for the format; the loader
checks everything up front and names the file, the dialogue and the turn of any mistake, so a typo never
surfaces as a confusing failure in the middle of a run. Running scripts is ``dialogue.checker``'s job.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import yaml

from dialogue.config import ConfigError, DialogueConfig
from dialogue.machine import STATES
from dialogue.ports import Intent, Understood

SCRIPT_KEYS = frozenset({"name", "settings", "knowledge", "camera", "turns", "expect"})
TURN_KEYS = frozenset({"user", "robot", "show", "nlu", "wait", "confidence"})
NLU_KEYS = frozenset({"intent", "entity", "confidence"})
EXPECT_KEYS = frozenset({"knowledge", "aliases", "state"})
# The settings of the world that runs a script (simulated or the bridge's), beside DialogueConfig's fields:
# name -> type. Owned here; both worlds read them through Script.checked_world_settings().
WORLD_SETTINGS: Mapping[str, type] = MappingProxyType(
    {"open_set": bool, "showing_frames": int, "similarity": bool}
)
_SYNTHETIC = re.compile(r"^(?P<category>[a-z0-9_ ]+?)(?:/(?P<instance>\d+))?(?:@(?P<session>\d+))?$")
EMPTY = "empty"


class ScriptError(ValueError):
    """A dialogue script is malformed; the message says where."""


@dataclass(frozen=True)
class CameraSource:
    """What the camera sees: ``synthetic:CATEGORY[/INSTANCE][@SESSION]``, ``pcd:PATH`` or ``replay:FILE``.

    The camera-spec grammar is vision's (``vision.sources.spec``), which this library may not import: this is
    the subset a script may name and the simulation reads, and tests/test_vocabulary.py holds it to vision's
    (same specs accepted, same canonical ``str``). The bridge hands ``str(source)`` to the camera node.
    """

    kind: str
    category: str | None = None
    instance: int = 1
    session: int = 1
    path: str | None = None

    @property
    def empty(self) -> bool:
        return self.kind == "synthetic" and self.category == EMPTY

    def __str__(self) -> str:
        if self.kind != "synthetic":
            return f"{self.kind}:{self.path}"
        if self.empty and self.instance == 1:
            return "synthetic:empty" if self.session == 1 else f"synthetic:empty@{self.session}"
        return f"synthetic:{self.category}/{self.instance}@{self.session}"

    @classmethod
    def parse(cls, text: Any, where: str) -> CameraSource:
        if not isinstance(text, str) or ":" not in text:
            raise ScriptError(
                f"{where}: expected synthetic:CATEGORY[/INSTANCE][@SESSION], pcd:PATH or replay:FILE"
            )
        kind, _, rest = text.strip().partition(":")
        if kind in ("pcd", "replay"):
            if not rest:
                raise ScriptError(f"{where}: {kind}: needs a path")
            return cls(kind=kind, path=rest)
        if kind != "synthetic":
            raise ScriptError(f"{where}: unknown camera kind {kind!r} (synthetic, pcd or replay)")
        match = _SYNTHETIC.match(rest.strip().lower())
        if match is None:
            raise ScriptError(f"{where}: {text!r} is not synthetic:CATEGORY[/INSTANCE][@SESSION]")
        instance, session = int(match["instance"] or 1), int(match["session"] or 1)
        if instance < 1 or session < 1:
            raise ScriptError(f"{where}: instance and session numbers start at 1")
        return cls(
            kind="synthetic", category=category_id(match["category"]), instance=instance, session=session
        )


@dataclass(frozen=True)
class KnowledgeItem:
    """A label taught before the dialogue starts, from one showing of ``source``."""

    label: str
    source: CameraSource


@dataclass(frozen=True)
class Expected:
    """An expected robot sentence: exact text (whitespace-normalised) or ``/regex/`` (full match)."""

    text: str
    pattern: re.Pattern[str] | None = None

    @classmethod
    def parse(cls, value: Any, where: str) -> Expected:
        if not isinstance(value, str):
            raise ScriptError(f"{where}: a robot line must be a string, got {value!r}")
        text = normalise(value)
        if len(text) >= 2 and text.startswith("/") and text.endswith("/"):
            try:
                return cls(text=text, pattern=re.compile(text[1:-1]))
            except re.error as exc:
                raise ScriptError(f"{where}: bad regular expression {text!r}: {exc}") from None
        return cls(text=text)

    def matches(self, actual: str) -> bool:
        if self.pattern is not None:
            return self.pattern.fullmatch(normalise(actual)) is not None
        return normalise(actual) == self.text


@dataclass(frozen=True)
class Turn:
    """One step: the scene may change (``show``), time may pass (``wait``), the user may speak; then the
    robot's lines. A turn with only ``robot`` continues the previous turn's expected lines."""

    user: str | None = None
    robot: tuple[Expected, ...] = ()
    show: CameraSource | None = None
    nlu: Understood | None = None
    wait: float | None = None
    confidence: float | None = None  # the utterance came from speech recognition with this confidence

    @property
    def continues(self) -> bool:
        return self.user is None and self.show is None and self.wait is None


@dataclass(frozen=True)
class Script:
    name: str
    turns: tuple[Turn, ...]
    camera: CameraSource = field(default_factory=lambda: CameraSource("synthetic", EMPTY))
    knowledge: tuple[KnowledgeItem, ...] = ()
    settings: Mapping[str, Any] = field(default_factory=dict)
    expect_knowledge: tuple[str, ...] | None = None
    expect_aliases: Mapping[str, str] | None = None
    expect_state: str | None = None
    path: str = "<memory>"

    @property
    def dialogue_settings(self) -> dict[str, Any]:
        """Settings for the dialogue manager (the fields of DialogueConfig)."""
        return {k: v for k, v in self.settings.items() if k in DialogueConfig.field_names()}

    @property
    def world_settings(self) -> dict[str, Any]:
        """Settings for the components (learner, perception); the world that runs the script checks them."""
        return {k: v for k, v in self.settings.items() if k not in DialogueConfig.field_names()}

    def checked_world_settings(self) -> dict[str, Any]:
        """The world settings, each known and of its type (``showing_frames`` >= 1); else ScriptError."""
        settings = self.world_settings
        where = f"{self.path} ({self.name})"
        unknown = sorted(set(settings) - set(WORLD_SETTINGS))
        if unknown:
            raise ScriptError(
                f"{where}: unknown world setting(s) {unknown} (known: {', '.join(WORLD_SETTINGS)})"
            )
        for name, value in settings.items():
            kind = WORLD_SETTINGS[name]
            if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
                raise ScriptError(f"{where}: setting {name!r} must be of type {kind.__name__}, got {value!r}")
        if settings.get("showing_frames", 1) < 1:
            raise ScriptError(f"{where}: showing_frames must be a whole number of frames >= 1")
        return settings

    def config(self, base: DialogueConfig | None = None) -> DialogueConfig:
        return (base or DialogueConfig()).replace(self.dialogue_settings)


def normalise(text: str) -> str:
    return " ".join(text.split())


def category_id(name: str) -> str:
    """Corpus category ids use underscores; scripts may write spaces."""
    return "_".join(name.strip().lower().split())


def label_of(name: str) -> str:
    """The spoken label of a category id or label: "laundry_detergent" -> "laundry detergent"."""
    return " ".join(name.replace("_", " ").lower().split())


def load_scripts(path: str | Path) -> list[Script]:
    """Every dialogue in a YAML file; raises ScriptError naming the file and place of any mistake."""
    source = Path(path)
    try:
        data = yaml.safe_load(source.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ScriptError(f"{source}: cannot read ({exc.strerror or exc})") from None
    except yaml.YAMLError as exc:
        raise ScriptError(f"{source}: not valid YAML ({exc})") from None
    return parse_scripts(data, str(source))


def parse_scripts(data: Any, where: str = "<memory>") -> list[Script]:
    if isinstance(data, dict) and "dialogues" in data:
        if set(data) != {"dialogues"} or not isinstance(data["dialogues"], list) or not data["dialogues"]:
            raise ScriptError(f"{where}: 'dialogues:' must be the only key and hold a non-empty list")
        scripts = [
            parse_script(d, f"{where}: dialogues[{i}]", where) for i, d in enumerate(data["dialogues"])
        ]
    else:
        scripts = [parse_script(data, where, where)]
    names = [s.name for s in scripts]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ScriptError(f"{where}: duplicate dialogue names: {', '.join(duplicates)}")
    return scripts


def parse_script(data: Any, where: str, path: str = "<memory>") -> Script:
    if not isinstance(data, dict):
        raise ScriptError(f"{where}: a dialogue must be a mapping with name and turns")
    _check_keys(data, SCRIPT_KEYS, where)
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise ScriptError(f"{where}: 'name' must be a non-empty string")
    where = f"{where} ({name})"
    settings = data.get("settings") or {}
    if not isinstance(settings, dict):
        raise ScriptError(f"{where}: 'settings' must be a mapping")
    try:
        DialogueConfig().replace({k: v for k, v in settings.items() if k in DialogueConfig.field_names()})
    except ConfigError as exc:
        raise ScriptError(f"{where}: settings: {exc}") from None
    camera = CameraSource.parse(data.get("camera", "synthetic:empty"), f"{where}: camera")
    turns = data.get("turns")
    if not isinstance(turns, list) or not turns:
        raise ScriptError(f"{where}: 'turns' must be a non-empty list")
    parsed_turns = tuple(_parse_turn(t, f"{where}: turns[{i}]") for i, t in enumerate(turns))
    expect = data.get("expect") or {}
    if not isinstance(expect, dict):
        raise ScriptError(f"{where}: 'expect' must be a mapping")
    _check_keys(expect, EXPECT_KEYS, f"{where}: expect")
    return Script(
        name=name.strip(),
        turns=parsed_turns,
        camera=camera,
        knowledge=_parse_knowledge(data.get("knowledge") or [], f"{where}: knowledge"),
        settings=dict(settings),
        expect_knowledge=_parse_labels(expect["knowledge"], f"{where}: expect.knowledge")
        if "knowledge" in expect
        else None,
        expect_aliases=_parse_aliases(expect["aliases"], f"{where}: expect.aliases")
        if "aliases" in expect
        else None,
        expect_state=_parse_state(expect.get("state"), f"{where}: expect.state"),
        path=path,
    )


def _parse_turn(data: Any, where: str) -> Turn:
    if not isinstance(data, dict) or not data:
        raise ScriptError(f"{where}: a turn must be a mapping with user, robot, show or wait")
    _check_keys(data, TURN_KEYS, where)
    user = data.get("user")
    if user is not None and not isinstance(user, str):
        raise ScriptError(f'{where}: \'user\' must be a string (quote "Yes." and "No.")')
    robot = data.get("robot", [])
    lines = robot if isinstance(robot, list) else [robot]
    expected = tuple(Expected.parse(line, f"{where}: robot") for line in lines)
    if ("nlu" in data or "confidence" in data) and user is None:
        raise ScriptError(f"{where}: 'nlu' and 'confidence' need a 'user' line in the same turn")
    wait = data.get("wait")
    if wait is not None and (isinstance(wait, bool) or not isinstance(wait, int | float) or wait < 0):
        raise ScriptError(f"{where}: 'wait' must be a number of seconds >= 0")
    confidence = data.get("confidence")
    if confidence is not None and (
        isinstance(confidence, bool) or not isinstance(confidence, int | float) or not 0 <= confidence <= 1
    ):
        raise ScriptError(f"{where}: 'confidence' must be a number within [0, 1]")
    return Turn(
        user=user,
        robot=expected,
        show=CameraSource.parse(data["show"], f"{where}: show") if "show" in data else None,
        nlu=_parse_nlu(data["nlu"], f"{where}: nlu") if "nlu" in data else None,
        wait=float(wait) if wait is not None else None,
        confidence=float(confidence) if confidence is not None else None,
    )


def _parse_nlu(data: Any, where: str) -> Understood:
    if not isinstance(data, dict) or "intent" not in data:
        raise ScriptError(f"{where}: must be a mapping with at least 'intent'")
    _check_keys(data, NLU_KEYS, where)
    intent = data["intent"]
    if intent == "nlu_fallback":
        intent = Intent.OUT_OF_SCOPE.value
    if intent not in {i.value for i in Intent}:
        raise ScriptError(f"{where}: unknown intent {intent!r} (known: {', '.join(i.value for i in Intent)})")
    entity = data.get("entity")
    if entity is not None and not isinstance(entity, str):
        raise ScriptError(f"{where}: 'entity' must be a string or null")
    confidence = data.get("confidence", 1.0)
    if isinstance(confidence, bool) or not isinstance(confidence, int | float) or not 0 <= confidence <= 1:
        raise ScriptError(f"{where}: 'confidence' must be a number within [0, 1]")
    return Understood(Intent(intent), float(confidence), entity)


def _parse_knowledge(data: Any, where: str) -> tuple[KnowledgeItem, ...]:
    if not isinstance(data, list):
        raise ScriptError(f"{where}: must be a list of labels or {{label, from}} mappings")
    items = []
    for i, entry in enumerate(data):
        at = f"{where}[{i}]"
        if isinstance(entry, str) and entry.strip():
            items.append(KnowledgeItem(label_of(entry), CameraSource.parse(f"synthetic:{entry}", at)))
        elif isinstance(entry, dict) and isinstance(entry.get("label"), str):
            _check_keys(entry, frozenset({"label", "from"}), at)
            source = entry.get("from", f"synthetic:{entry['label']}")
            items.append(KnowledgeItem(label_of(entry["label"]), CameraSource.parse(source, f"{at}.from")))
        else:
            raise ScriptError(f"{at}: expected a label or {{label: NAME, from: CAMERA}}")
    return tuple(items)


def _parse_labels(data: Any, where: str) -> tuple[str, ...]:
    if not isinstance(data, list) or not all(isinstance(x, str) for x in data):
        raise ScriptError(f"{where}: must be a list of labels")
    return tuple(sorted({label_of(x) for x in data}))


def _parse_aliases(data: Any, where: str) -> dict[str, str]:
    if not isinstance(data, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in data.items()
    ):
        raise ScriptError(f"{where}: must map each alias to its label")
    return {label_of(k): label_of(v) for k, v in data.items()}


def _parse_state(data: Any, where: str) -> str | None:
    if data is not None and data not in STATES:
        raise ScriptError(f"{where}: unknown state {data!r} (states: {', '.join(STATES)})")
    return data


def _check_keys(data: dict[str, Any], allowed: frozenset[str], where: str) -> None:
    unknown = sorted(str(k) for k in data if k not in allowed)
    if unknown:
        raise ScriptError(
            f"{where}: unknown key(s) {', '.join(unknown)} (allowed: {', '.join(sorted(allowed))})"
        )
