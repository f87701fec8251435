"""A quiet stderr progress bar for long integrations.

``ProgressBar(label, t_end)`` is a callable ``progress(t, t_end)`` for ``flexbeam.simulate``: it
is called from the integration loop (possibly at every right-hand-side evaluation), so a call that
does not redraw costs one clock read.  Nothing is shown during the first ``delay`` seconds (2 s)
of wall time -- short runs stay silent -- and only when the stream is a terminal (or
``force=True``, or the environment variable ``FLEXBEAM_PROGRESS=1``; ``FLEXBEAM_PROGRESS=0``
disables it).  The bar is redrawn at most ``1/interval`` (5) times a second and :meth:`close`
(or leaving a ``with`` block) finishes the line cleanly.
"""

from __future__ import annotations

import math
import os
import shutil
import sys
import time
from typing import TextIO

__all__ = ["ProgressBar"]


def _fmt_time(seconds: float) -> str:
    if not math.isfinite(seconds) or seconds < 0:
        return "?"
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds}s"
    minutes, s = divmod(seconds, 60)
    if minutes < 60:
        return f"{minutes}m{s:02d}s"
    hours, m = divmod(minutes, 60)
    return f"{hours}h{m:02d}m"


class ProgressBar:
    """``progress(t, t_end)`` drawing ``label [#####.....] 48% t=28.8/60 s 3s left`` on stderr."""

    def __init__(self, label: str, t_end: float, *, stream: TextIO | None = None,
                 force: bool | None = None, delay: float = 2.0, interval: float = 0.2,
                 clock=time.monotonic):
        self.label = str(label)
        self.t_end = float(t_end)
        self.stream = stream if stream is not None else sys.stderr
        self.delay = float(delay)
        self.interval = float(interval)
        self._clock = clock
        self._start = clock()
        self._next = self._start + self.delay  # earliest time of the next redraw
        self._t = 0.0
        self._shown = False
        self._closed = False
        self._width = 0
        if force is None:
            env = os.environ.get("FLEXBEAM_PROGRESS", "").strip().lower()
            if env in ("0", "no", "false", "off"):
                force = False
            elif env in ("1", "yes", "true", "on"):
                force = True
        if force is None:
            try:
                force = bool(self.stream.isatty())
            except (AttributeError, ValueError):
                force = False
        self.enabled = bool(force)

    # the hot path ---------------------------------------------------------------------------
    def __call__(self, t: float, t_end: float | None = None) -> None:
        if not self.enabled or self._closed:
            return
        if t > self._t:
            self._t = t
        now = self._clock()
        if now < self._next:
            return
        self._next = now + self.interval
        if t_end is not None:
            self.t_end = float(t_end)
        self._draw(now)

    # ------------------------------------------------------------------------------------------
    def _draw(self, now: float, final: str | None = None) -> None:
        t_end = self.t_end if self.t_end > 0 else 1.0
        frac = min(max(self._t / t_end, 0.0), 1.0)
        elapsed = now - self._start
        if final is not None:
            tail = f" {final} in {_fmt_time(elapsed)}"
        else:
            left = elapsed * (1.0 - frac) / frac if frac > 0 else math.inf
            tail = f" {_fmt_time(left)} left"
        text = f"t={self._t:.4g}/{self.t_end:.4g} s{tail}"
        columns = shutil.get_terminal_size((80, 24)).columns
        bar_width = max(10, min(40, columns - len(self.label) - len(text) - 10))
        filled = int(round(frac * bar_width))
        line = f"{self.label} [{'#' * filled}{'.' * (bar_width - filled)}] {100 * frac:3.0f}% {text}"
        line = line[: max(columns - 1, 20)]
        pad = " " * max(0, self._width - len(line))
        self._width = len(line)
        try:
            self.stream.write("\r" + line + pad)
            self.stream.flush()
        except (OSError, ValueError):  # closed or broken stream: stop drawing
            self.enabled = False
            return
        self._shown = True

    @property
    def shown(self) -> bool:
        """True once the bar has been drawn."""
        return self._shown

    def close(self, status: str = "done") -> None:
        """Finish the line (only if the bar was ever drawn); further calls are ignored."""
        if self._closed:
            return
        self._closed = True
        if self._shown and self.enabled:
            self._draw(self._clock(), final=status)
            try:
                self.stream.write("\n")
                self.stream.flush()
            except (OSError, ValueError):
                pass

    def __enter__(self) -> "ProgressBar":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close("interrupted" if exc_type is KeyboardInterrupt
                   else ("failed" if exc_type is not None else "done"))
