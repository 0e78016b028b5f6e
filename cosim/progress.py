"""The run's progress line with its ETA: redrawn in place on a terminal, every 10 % of the windows into a log."""
from __future__ import annotations

import sys
import time

# a terminal's line is redrawn at most this often
REDRAW_S = 0.2


class Progress:
    def __init__(self, total_windows: int, quiet: bool):
        self.total = total_windows
        self.quiet = quiet
        self.started = time.perf_counter()
        self.last_drawn = 0.0

    def show(self, window: int, sim_time: float, iterations: int) -> None:
        total = self.total
        tty = sys.stderr.isatty()
        if self.quiet or (not tty and window % max(1, total // 10) and window != total):
            return
        now = time.perf_counter()
        if tty and window != total and now - self.last_drawn < REDRAW_S:
            return
        self.last_drawn = now
        elapsed = now - self.started
        eta = elapsed / window * (total - window)
        done = window / total
        bar = "#" * int(30 * done) + "-" * (30 - int(30 * done))
        line = (f"[{bar}] {100 * done:5.1f}%  window {window}/{total}  t = {sim_time:.4g} s  "
                f"iterations {iterations}  ETA {eta:.0f} s")
        print(("\r" + line) if tty else line, end="\n" if not tty or window == total else "",
              file=sys.stderr, flush=True)
