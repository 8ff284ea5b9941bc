"""Progress for logs: one line every ``interval`` seconds at most when there is no terminal.

tqdm draws a bar on a terminal; under ``nohup``, a scheduler or a pipe it prints nothing
useful. :class:`ProgressLine` prints ``<what>: 1200/3000 episodes (40 %), best 0.93,
success 75 %, ETA 2 min 10 s`` to stdout instead.
"""

from __future__ import annotations

import sys
import time
from typing import IO, Any

__all__ = ["ProgressLine", "format_duration"]


def format_duration(seconds: float) -> str:
    """``"2 h 5 min"``, ``"3 min 10 s"`` or ``"42 s"``."""
    seconds = max(0, int(round(seconds)))
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    if hours:
        return f"{hours} h {minutes} min"
    return f"{minutes} min {secs} s" if minutes else f"{secs} s"


class ProgressLine:
    """Rate-limited progress lines.

    Parameters
    ----------
    what : str
        Prefix, e.g. ``"optimize"``.
    total : int
        Units (episodes, steps) of the whole run.
    enabled : bool
        Print at all (callers pass "no terminal and no explicit progress choice").
    interval : float
        Minimum seconds between two lines.
    unit : str
    stream : file, optional
        Default ``sys.stdout``.
    clock : callable, optional
        Seconds (default :func:`time.monotonic`; tests pass a fake clock).
    """

    def __init__(self, what: str, total: int, *, enabled: bool = True, interval: float = 10.0,
                 unit: str = "episodes", stream: IO[str] | None = None,
                 clock: Any = None) -> None:
        clock = clock or (lambda: time.monotonic())
        self.what, self.total, self.enabled = what, int(total), bool(enabled)
        self.interval, self.unit, self.stream, self.clock = float(interval), unit, stream, clock
        self.started = clock()
        self.last = self.started
        self.first_done: int | None = None

    def update(self, done: int, **fields: float) -> bool:
        """Print a line if ``interval`` has passed since the last; returns whether it did.

        ``fields``: ``best`` (printed with 4 significant digits) and ``success`` (a fraction,
        printed in %), or any other number.
        """
        if not self.enabled:
            return False
        now = self.clock()
        if self.first_done is None:
            self.first_done = done
            self.started_done_at = now
        if now - self.last < self.interval:
            return False
        self.last = now
        parts = [f"{self.what}: {done}/{self.total} {self.unit} "
                 f"({100.0 * done / max(self.total, 1):.0f} %)"]
        for key, value in fields.items():
            parts.append(f"{key} {100 * value:.0f} %" if key == "success"
                         else f"{key} {value:.4g}")
        rate = (done - self.first_done) / max(now - self.started_done_at, 1e-9)
        if rate > 0 and done < self.total:
            parts.append(f"ETA {format_duration((self.total - done) / rate)}")
        print(", ".join(parts), file=self.stream or sys.stdout, flush=True)
        return True
