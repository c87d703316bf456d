"""The progress bar of a sweep on a stream (stderr by default): runs done / total, success so far, rate, ETA.

On a terminal the line is redrawn in place (at most every ``interval_s``); otherwise a line is
written about every 5 % of the runs and at the end. Only the CLI turns it on.
"""
from __future__ import annotations

import math
import sys
import time
from collections import Counter
from dataclasses import dataclass, field


@dataclass
class Progress:
    """Progress bar on a stream: runs done / total, success so far, rate, ETA (printed by the CLI only)."""

    total: int
    resumed: int = 0
    stream: object = None
    enabled: bool = True
    interval_s: float = 0.25
    done: int = 0
    ok: int = 0
    statuses: Counter = field(default_factory=Counter)
    t0: float = field(default_factory=time.monotonic)
    _last: float = 0.0
    _shown: int = -1

    def update(self, record: dict) -> None:
        self.done += 1
        self.ok += bool(record.get("success"))
        self.statuses[record.get("status", "")] += 1
        now = time.monotonic()
        if now - self._last >= self.interval_s or self.resumed + self.done == self.total:
            self._last = now
            self.show()

    def _tty(self) -> bool:
        return bool(getattr(self.stream or sys.stderr, "isatty", lambda: False)())

    def line(self) -> str:
        n = self.resumed + self.done
        el = time.monotonic() - self.t0
        rate = self.done / el if el > 0 else 0.0
        left = self.total - n
        eta = left / rate if rate > 0 else math.inf
        width = 30
        fill = int(width * n / self.total) if self.total else width
        pct = 100.0 * self.ok / self.done if self.done else 0.0
        eta_s = "--:--" if not math.isfinite(eta) else f"{int(eta // 60)}:{int(eta % 60):02d}"
        extra = f" ({self.resumed} resumed)" if self.resumed else ""
        return (f"sweep [{'#' * fill}{'.' * (width - fill)}] {n}/{self.total}{extra} ok {pct:.1f}% "
                f"| {rate:.1f} runs/s | ETA {eta_s}")

    def show(self, final: bool = False) -> None:
        if not self.enabled or (final and self._shown == self.done and not self._tty()):
            return
        self._shown = self.done
        stream = self.stream or sys.stderr
        tty = self._tty()
        if tty:
            stream.write("\r" + self.line() + ("\n" if final else ""))
        elif final or self.done % max(1, self.total // 20) == 0:
            stream.write(self.line() + "\n")
        stream.flush()
