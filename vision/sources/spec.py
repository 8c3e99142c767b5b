"""The camera-spec grammar, owned here: ``SCHEME:REST`` strings such as ``synthetic:mug/2@3`` or ``pcd:FILE``.

Everything that reads or writes a camera spec goes through this module: :func:`vision.sources.open_source`,
:class:`~vision.sources.synthetic.SyntheticSource`, and the bridge (camera node, scripted worlds, demo).
The dialogue library may not import vision; its script reader keeps the subset it simulates
(``synthetic:``, ``pcd:``, ``replay:``) and tests/test_vocabulary.py holds it to this grammar.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from vision.sources.base import SourceError

SCHEME_NAMES = ("synthetic", "pcd", "images", "rosbag", "replay", "realsense")
EMPTY = "empty"  # synthetic:empty — the bare table
EMPTY_SCENE = f"synthetic:{EMPTY}"
SYNTHETIC_FORM = "synthetic:CATEGORY[/INSTANCE][@SESSION]"
_SYNTHETIC = re.compile(r"^(?P<category>[a-z0-9_ ]+?)(?:/(?P<instance>\d+))?(?:@(?P<session>\d+))?$")


def split_spec(spec: str) -> tuple[str, str]:
    """``(scheme, rest)`` of a spec; a :class:`SourceError` names the known schemes."""
    scheme, _, rest = spec.strip().partition(":")
    if scheme not in SCHEME_NAMES:
        raise SourceError(f"unknown source {spec!r}; use one of {', '.join(s + ':' for s in SCHEME_NAMES)}")
    return scheme, rest


def category_id(name: str) -> str:
    """Corpus category ids use underscores; a spec may write spaces and capitals."""
    return "_".join(name.strip().lower().split())


@dataclass(frozen=True)
class SyntheticSpec:
    """``synthetic:CATEGORY[/INSTANCE][@SESSION]`` (instance and session default to 1)."""

    category: str
    instance: int = 1
    session: int = 1

    @property
    def empty(self) -> bool:
        return self.category == EMPTY

    def __str__(self) -> str:
        if self.empty and self.instance == 1:
            return EMPTY_SCENE if self.session == 1 else f"{EMPTY_SCENE}@{self.session}"
        return f"synthetic:{self.category}/{self.instance}@{self.session}"

    @classmethod
    def parse(cls, rest: str) -> SyntheticSpec:
        """The part after ``synthetic:``; a :class:`SourceError` says what is expected."""
        match = _SYNTHETIC.match(rest.strip().lower())
        if match is None:
            raise SourceError(f"synthetic:{rest}: expected {SYNTHETIC_FORM}")
        instance, session = int(match["instance"] or 1), int(match["session"] or 1)
        if instance < 1 or session < 1:
            raise SourceError(f"synthetic:{rest}: instance and session numbers start at 1")
        return cls(category_id(match["category"]), instance, session)


def synthetic_spec(category: str, instance: int = 1, session: int = 1) -> str:
    """The canonical spec of a synthetic showing: ``synthetic:mug/2@3``."""
    return str(SyntheticSpec(category_id(category), instance, session))


def canonical(spec: str) -> str:
    """A spec written the one way: synthetic specs with instance and session, the others as given."""
    scheme, rest = split_spec(spec)
    if scheme == "synthetic":
        return str(SyntheticSpec.parse(rest))
    return f"{scheme}:{rest}"
