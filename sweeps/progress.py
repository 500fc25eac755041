"""Progress of a sweep or a study, wherever it runs.

- stderr a terminal: a tqdm bar;
- a notebook (an IPython kernel): ``tqdm.auto``'s widget;
- anything else (``nohup``, a SLURM log, a pipe): a plain line every :data:`LINE_STEP_PCT`
  percent or :data:`LINE_INTERVAL_S` seconds, whichever comes first, e.g.
  ``groovewear sweep: 40 of 80 points (50 %), 12.5 points/s, ETA 00:03``.

:func:`progress` picks one of these; ``enabled=False`` (``--quiet``) shows nothing.
"""

from __future__ import annotations

import shutil
import sys
import time
from collections.abc import Callable
from typing import Any, TextIO

#: a plain line (not a terminal) at least every this many percent of the total
LINE_STEP_PCT = 5.0
#: ... and at least every this many seconds
LINE_INTERVAL_S = 60.0


def in_notebook() -> bool:
    """True in a Jupyter kernel (tqdm.autonotebook's test: an IPython shell run by IPKernelApp)."""
    ipython = sys.modules.get("IPython")
    if ipython is None:
        return False
    try:
        shell = ipython.get_ipython()
    except Exception:
        return False
    return shell is not None and "IPKernelApp" in getattr(shell, "config", {})


def progress_kind(enabled: bool | None, stream: TextIO | None = None) -> str:
    """ "off", "notebook", "bar" or "lines" for a run (``enabled`` None counts as True)."""
    if enabled is False:
        return "off"
    if in_notebook():
        return "notebook"
    stream = sys.stderr if stream is None else stream
    try:
        tty = stream.isatty()
    except (AttributeError, ValueError):
        tty = False
    return "bar" if tty else "lines"


class Lines:
    """The plain-line progress: a line when the count passes the next :data:`LINE_STEP_PCT`
    percent, or :data:`LINE_INTERVAL_S` seconds after the last line, and one at the end."""

    def __init__(
        self,
        total: int,
        *,
        initial: int = 0,
        unit: str = "point",
        label: str = "groovewear",
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.total = max(0, int(total))
        self.n = int(initial)
        self.initial = int(initial)
        self.unit = unit
        self.label = label
        self.stream = stream
        self.clock = clock
        self.start = self.last_time = clock()
        self.last_step = self._step(self.n)
        self.postfix = ""
        self.shown_n: int | None = None

    def _step(self, n: int) -> int:
        if not self.total:
            return 0
        return int(100.0 * n / self.total // LINE_STEP_PCT)

    def update(self, n: int = 1) -> None:
        self.n += int(n)
        self.refresh()

    def set_postfix_str(self, text: str) -> None:
        self.postfix = text

    def refresh(self) -> None:
        """Print a line if the count passed a step or the interval has passed."""
        now = self.clock()
        step = self._step(self.n)
        if step > self.last_step or now - self.last_time >= LINE_INTERVAL_S:
            self._show(now)
            self.last_step = step

    def _show(self, now: float) -> None:
        from tqdm import tqdm

        elapsed = now - self.start
        done_here = self.n - self.initial
        units = f"{self.unit}s"
        pct = 100.0 * self.n / self.total if self.total else 100.0
        line = f"{self.label}: {self.n:,} of {self.total:,} {units} ({pct:.0f} %)"
        if self.postfix:
            line += f", {self.postfix}"
        if done_here > 0 and elapsed > 0:
            rate = done_here / elapsed
            eta = max(0, self.total - self.n) / rate
            line += f", {rate:.3g} {units}/s, ETA {tqdm.format_interval(eta)}"
        print(line, file=self.stream or sys.stderr, flush=True)
        self.last_time = now
        self.shown_n = self.n

    def close(self) -> None:
        """The last line, unless the last one shown was at the same count."""
        if self.shown_n != self.n and self.n > self.initial:
            self._show(self.clock())


class _Off:
    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, text: str) -> None:
        pass

    def refresh(self) -> None:
        pass

    def close(self) -> None:
        pass


def progress(
    total: int,
    *,
    initial: int = 0,
    unit: str = "point",
    label: str = "groovewear",
    enabled: bool | None = True,
) -> Any:
    """A progress display with tqdm's ``update(n)``, ``set_postfix_str(text)``, ``refresh()``
    and ``close()``: a tqdm bar on a terminal, ``tqdm.auto`` in a notebook, :class:`Lines`
    otherwise, nothing when ``enabled`` is False."""
    kind = progress_kind(enabled)
    if kind == "off":
        return _Off()
    if kind == "lines":
        return Lines(total, initial=initial, unit=unit, label=label)
    if kind == "notebook":
        from tqdm.auto import tqdm as auto_tqdm

        return auto_tqdm(total=total, initial=initial, unit=unit, desc=label)
    from tqdm import tqdm

    size = shutil.get_terminal_size()
    return tqdm(
        total=total,
        initial=initial,
        unit=unit,
        file=sys.stderr,
        mininterval=0.5,
        # a pty that reports 0 x 0 (script, some CI) would hide the bar: fall back to 80 x 24
        ncols=min(100, size.columns),
        nrows=size.lines,
    )
