"""What every stage of a run shares: the progress callback type and the per-stage timer.

The library never prints; stages report ``progress(stage, done, total)`` and add their wall
time to a :class:`Timer`, whose totals go into the report.
"""

from __future__ import annotations

import contextlib
import time
from typing import Callable

Progress = Callable[[str, int, int], None]


def no_progress(stage: str, done: int, total: int) -> None:
    """The progress callback that reports nothing."""


class Timer:
    """Seconds per stage name, summed over every time the stage ran."""

    def __init__(self):
        self.t: dict[str, float] = {}

    def add(self, stage: str, seconds: float) -> None:
        self.t[stage] = self.t.get(stage, 0.0) + seconds

    @contextlib.contextmanager
    def stage(self, name: str):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.add(name, time.perf_counter() - t0)
