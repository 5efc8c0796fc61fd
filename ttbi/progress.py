"""A progress bar on stderr for long commands: ``speeds  45/96 [██████████        ] 47 %  12 s, 14 s left``.

On a terminal it is redrawn in place; in a log or a pipe it writes a line whenever another tenth of the work is
done (and at the end), so logs stay short.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

WIDTH = 24  # characters of the bar


class ProgressBar:
    """``with ProgressBar("speeds", 96) as bar: bar.update(done, total)``."""

    def __init__(self, label: str, total: int, stream: TextIO | None = None):
        self.label, self.total, self.done = label, max(total, 0), 0
        self.stream = stream or sys.stderr
        self.live = self.stream.isatty()
        self.start = time.monotonic()
        self._tenths = -1

    def __enter__(self) -> ProgressBar:
        self._draw()
        return self

    def __exit__(self, *exc) -> None:
        if self.live:
            self.stream.write("\n")
            self.stream.flush()

    def update(self, done: int, total: int) -> None:
        """``done`` of ``total`` units finished."""
        self.done, self.total = done, total
        self._draw()

    def line(self) -> str:
        """The bar as text."""
        fraction = self.done / self.total if self.total else 1.0
        filled = round(WIDTH * fraction)
        elapsed = time.monotonic() - self.start
        left = f", {elapsed * (1 - fraction) / fraction:.0f} s left" if 0 < fraction < 1 else ""
        bar = "█" * filled + " " * (WIDTH - filled)
        return (f"{self.label} {self.done:>{len(str(self.total))}}/{self.total} [{bar}]"
                f" {100 * fraction:3.0f} %  {elapsed:.0f} s{left}")

    def _draw(self) -> None:
        tenths = int(10 * self.done / self.total) if self.total else 10
        if self.live:
            self.stream.write("\r" + self.line())
        elif tenths != self._tenths:
            self.stream.write(self.line() + "\n")
        else:
            return
        self._tenths = tenths
        self.stream.flush()
