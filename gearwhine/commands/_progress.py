"""A small stderr progress bar for long CLI work (no dependency).

Library functions take ``progress: Callable[[int, int], None] | None`` (done, total); the CLI
passes a :class:`Progress` instance. It draws only when stderr is a terminal, else it prints a
line at 0 %, every 10 % and 100 %, so logs stay short.
"""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """Callable ``(done, total)`` progress reporter writing to stderr."""

    def __init__(self, label: str, *, stream=None) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.t0 = time.perf_counter()
        self._last_decile = -1
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def __call__(self, done: int, total: int) -> None:
        total = max(int(total), 1)
        frac = min(max(done / total, 0.0), 1.0)
        elapsed = time.perf_counter() - self.t0
        if self._tty:
            width = 30
            bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
            end = "\n" if done >= total else ""
            self.stream.write(
                f"\r{self.label} [{bar}] {done}/{total} {elapsed:6.1f}s{end}"
            )
            self.stream.flush()
            return
        decile = int(frac * 10)
        if decile != self._last_decile:
            self._last_decile = decile
            pct = 100 * frac
            self.stream.write(f"{self.label}: {pct:3.0f}% ({done}/{total}, {elapsed:.1f}s)\n")
            self.stream.flush()
