"""Time for the manager: an injectable clock and named one-shot timers.

The manager never sleeps or starts threads. It arms deadlines on a clock it is given and fires them when
its owner calls ``tick()`` (the bridge does so a few times a second; tests advance a ``ManualClock``), so
every time-out is deterministic under test.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

Clock = Callable[[], float]


@dataclass
class ManualClock:
    """A clock that only moves when told to: ``clock()`` reads it, ``advance(s)`` moves it."""

    now: float = 0.0

    def __call__(self) -> float:
        return self.now

    def advance(self, seconds: float) -> None:
        self.now += max(0.0, seconds)


@dataclass
class Timers:
    """Named deadlines; arming a name again replaces its deadline."""

    clock: Clock
    _deadlines: dict[str, float] = field(default_factory=dict)

    def arm(self, name: str, seconds: float) -> None:
        self._deadlines[name] = self.clock() + seconds

    def disarm(self, name: str) -> None:
        self._deadlines.pop(name, None)

    def clear(self) -> None:
        self._deadlines.clear()

    def armed(self, name: str) -> bool:
        return name in self._deadlines

    def names(self) -> list[str]:
        return sorted(self._deadlines)

    def next_deadline(self) -> float | None:
        return min(self._deadlines.values(), default=None)

    def pop_due(self) -> list[str]:
        """The names whose deadline has passed, earliest first, disarmed."""
        now = self.clock()
        due = sorted((t, n) for n, t in self._deadlines.items() if t <= now)
        for _, name in due:
            del self._deadlines[name]
        return [name for _, name in due]


@dataclass
class OffsetClock:
    """Real monotonic time that can also jump ahead: a scripted ``wait: 30`` fires a 30 s time-out at once."""

    base: Clock = time.monotonic
    offset: float = 0.0

    def __call__(self) -> float:
        return self.base() + self.offset

    def advance(self, seconds: float) -> None:
        self.offset += max(0.0, seconds)
