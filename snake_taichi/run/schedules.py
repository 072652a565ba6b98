"""When a writer acts: one :class:`Schedule` for every "each N steps, each T simulated
seconds or each S wall seconds" of a run (diagnostics, frames, snapshots, PLY files,
checkpoints)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

TIME_TOL = 1e-12  # s: a simulated time this close below a due time counts as reaching it


@dataclass
class Schedule:
    """Fires every ``steps`` steps, at every multiple of ``interval`` simulated seconds,
    and every ``wall_seconds`` of wall time; a zero leaves that trigger off.

    ``count`` is how often it fired: a time schedule's next due time is ``count *
    interval``, so that a resumed run, given its count back, fires at the same times.
    """

    steps: int = 0
    interval: float = 0.0
    wall_seconds: float = 0.0
    count: int = 0
    _wall_at: float = field(default_factory=time.monotonic)

    @property
    def next_time(self) -> float:
        """The simulated time of the next firing by time, s."""
        return self.count * self.interval

    def due(self, step: int, t: float) -> bool:
        """Whether the schedule fires after step ``step`` at simulated time ``t``."""
        by_steps = self.steps > 0 and step % self.steps == 0
        by_time = self.interval > 0 and t >= self.next_time - TIME_TOL
        by_wall = self.wall_seconds > 0 and time.monotonic() - self._wall_at >= self.wall_seconds
        return by_steps or by_time or by_wall

    def fired(self) -> None:
        """Record a firing: the next time is one interval on, the wall clock restarts."""
        self.count += 1
        self._wall_at = time.monotonic()
