"""Progress bars on a terminal: one line per stage on stderr; silent when not a TTY or --quiet."""

from __future__ import annotations

import sys
import time


class StageBars:
    """A progress callback ``(stage, done, total)`` that draws one bar per stage."""

    def __init__(self, enabled: bool, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = enabled and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.stage = None
        self.t0 = 0.0

    def __call__(self, stage: str, done: int, total: int) -> None:
        if not self.enabled:
            return
        if stage != self.stage:
            if self.stage is not None:
                self.stream.write("\n")
            self.stage = stage
            self.t0 = time.perf_counter()
        frac = done / total if total else 1.0
        width = 30
        fill = int(round(frac * width))
        self.stream.write(f"\r{stage:<9} [{'#' * fill}{'.' * (width - fill)}] {frac * 100:5.1f}% {time.perf_counter() - self.t0:6.2f}s")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.stage is not None:
            self.stream.write("\n")
            self.stream.flush()
        self.stage = None
