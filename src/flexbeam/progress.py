"""Progress on stderr: the integration's progress bar and the compile notice, both on ``tqdm``.

``ProgressBar(label, t_end)`` is a callable ``progress(t, t_end)`` for ``flexbeam.simulate`` (the
runtime calls it at most 5 times a second).  Nothing is shown during the first ``delay`` seconds
(2 s) of wall time -- short runs stay silent -- and only when the stream is a terminal (or
``force=True``, or the environment variable ``FLEXBEAM_PROGRESS=1``; ``FLEXBEAM_PROGRESS=0``
disables it).  :meth:`ProgressBar.close` (or leaving a ``with`` block) finishes the line with the
run's status.  The drawing, rate limiting and time estimates are tqdm's.

``CompileNotice(what)`` is a context manager around the numba compilation of a model: when it
takes longer than ``delay`` (1 s, i.e. not a load from the disk cache) it says what is happening,
that it happens once per model and machine, and shows the elapsed time (a tqdm line on a
terminal, one line before and one after otherwise).
"""

from __future__ import annotations

import os
import sys
import threading
import time
from typing import TextIO

__all__ = ["ProgressBar", "CompileNotice", "progress_enabled"]


def progress_enabled(stream: TextIO, force: bool | None = None) -> bool:
    """``force`` if given, else ``FLEXBEAM_PROGRESS`` (1/0), else whether ``stream`` is a TTY."""
    if force is None:
        env = os.environ.get("FLEXBEAM_PROGRESS", "").strip().lower()
        if env in ("0", "no", "false", "off"):
            force = False
        elif env in ("1", "yes", "true", "on"):
            force = True
    if force is None:
        try:
            force = bool(stream.isatty())
        except (AttributeError, ValueError):
            force = False
    return bool(force)


class _Recorder:
    """A stream wrapper that remembers whether anything was written (tqdm draws lazily)."""

    def __init__(self, stream: TextIO):
        self.stream = stream
        self.written = False

    def write(self, text: str) -> int:
        if text:
            self.written = True
        try:
            return self.stream.write(text)
        except (OSError, ValueError):  # closed or broken stream: drop the output
            return 0

    def flush(self) -> None:
        try:
            self.stream.flush()
        except (OSError, ValueError):
            pass

    def isatty(self) -> bool:
        try:
            return bool(self.stream.isatty())
        except (AttributeError, ValueError):
            return False


class ProgressBar:
    """``progress(t, t_end)`` drawing ``label  48%|####     | 28.8/60 s [00:03<00:03]`` on stderr."""

    def __init__(self, label: str, t_end: float, *, stream: TextIO | None = None,
                 force: bool | None = None, delay: float = 2.0, interval: float = 0.2,
                 clock=None):
        self.label = str(label)
        self.t_end = float(t_end)
        self._out = _Recorder(stream if stream is not None else sys.stderr)
        self.enabled = progress_enabled(self._out.stream, force)
        self._closed = False
        self._bar = None
        if self.enabled:
            from tqdm import tqdm  # (imported when a bar is drawn: start-up, issue 23)

            self._bar = tqdm(total=max(self.t_end, 1e-300), desc=self.label, unit="s",
                             file=self._out, delay=delay, mininterval=interval, leave=True,
                             dynamic_ncols=True, bar_format="{l_bar}{bar}| {n:.4g}/{total:.4g} s "
                             "[{elapsed}<{remaining}{postfix}]")
            if clock is not None:  # tests: a fake clock
                self._bar._time = clock
                self._bar.start_t = self._bar.last_print_t = clock()

    def __call__(self, t: float, t_end: float | None = None) -> None:
        bar = self._bar
        if bar is None or self._closed:
            return
        if t_end is not None and float(t_end) != bar.total:
            bar.total = self.t_end = float(t_end)
        t = min(float(t), bar.total)
        if t > bar.n:
            bar.update(t - bar.n)

    @property
    def shown(self) -> bool:
        """True once the bar has been drawn."""
        return self._out.written

    def close(self, status: str = "done") -> None:
        """Finish the line (only if the bar was ever drawn); further calls are ignored."""
        if self._closed:
            return
        self._closed = True
        if self._bar is None:
            return
        if self.shown:
            self._bar.set_postfix_str(status, refresh=False)
        self._bar.close()

    def __enter__(self) -> "ProgressBar":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close("interrupted" if exc_type is KeyboardInterrupt
                   else ("failed" if exc_type is not None else "done"))


class CompileNotice:
    """``with CompileNotice("model Sz (n_b = 4)"):`` around a compilation that may take a while.

    Silent when the block ends within ``delay`` seconds (the compiled code came from numba's disk
    cache).  Otherwise it writes ``flexbeam: compiling ... for the numba backend: once per model
    and machine, cached in DIR`` and the elapsed seconds, and at the end how long it took.
    ``enabled=False`` silences it (``flexbeam simulate --no-progress``, ``FLEXBEAM_PROGRESS=0``).
    """

    def __init__(self, what: str, *, stream: TextIO | None = None, delay: float = 1.0,
                 enabled: bool | None = None, cache: str = "~/.cache/flexbeam",
                 expected: str = "typically 15-50 s"):
        self.what, self.delay, self.cache, self.expected = what, float(delay), cache, expected
        self.stream = stream if stream is not None else sys.stderr
        env = os.environ.get("FLEXBEAM_PROGRESS", "").strip().lower()
        self.enabled = (env not in ("0", "no", "false", "off")) if enabled is None else bool(enabled)
        self.shown = False
        self.seconds = 0.0
        self._done = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def message(self) -> str:
        return (f"flexbeam: compiling {self.what} for the numba backend ({self.expected}; "
                f"once per model and integrator kind on this machine, then cached in {self.cache})")

    def _run(self) -> None:
        if self._done.wait(self.delay):
            return
        self.shown = True
        out = _Recorder(self.stream)
        if out.isatty():
            from tqdm import tqdm

            with tqdm(total=None, file=out, desc=self.message, bar_format="{desc} {elapsed}",
                      mininterval=0.5, leave=False) as bar:
                while not self._done.wait(0.5):
                    bar.refresh()
        else:
            out.write(self.message + " ...\n")
            out.flush()

    def __enter__(self) -> "CompileNotice":
        self._t0 = time.perf_counter()
        if self.enabled:
            self._thread = threading.Thread(target=self._run, name="flexbeam-compile-notice",
                                            daemon=True)
            self._thread.start()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.seconds = time.perf_counter() - self._t0
        self._done.set()
        if self._thread is not None:
            self._thread.join()
        if self.shown:
            state = "compiled" if exc_type is None else "compilation interrupted"
            out = _Recorder(self.stream)
            out.write(f"flexbeam: {state} {self.what} in {self.seconds:.1f} s"
                      + (" (the next run of this model starts at once)\n" if exc_type is None
                         else "\n"))
            out.flush()
