"""Progress on a terminal: one line per phase (read, fit, write; tiles fitted, tiles written),
drawn with tqdm, whose figure never moves backwards.

A ``Progress`` shows one phase at a time. ``phase(name)`` is a context manager giving a
``Phase``; ``Phase.advance_to(n)`` moves its count to ``n`` — never below a count it showed —
and ``Phase.note(text)`` sets the text after it (the current worst error, say). A thread
redraws the line every ``interval`` seconds, so the elapsed time runs on while a phase has
nothing new to count (reading a file, the optimizer inside the core). ``watch(poll)`` makes
that thread ask ``poll()`` for ``(count, text)`` at each redraw: the fit's live counters.

Off a terminal (a pipe, a file, ``enabled=False``) nothing is drawn and nothing is started.
"""

from __future__ import annotations

import shutil
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import IO, TYPE_CHECKING, Any

if TYPE_CHECKING:
    from tqdm import tqdm

# How often the line is redrawn (and the fit's counters read).
INTERVAL = 0.1


class Phase:
    """One phase's line: a monotone count (of ``total``, when known), elapsed time, a note."""

    def __init__(self, bar: "tqdm | None", name: str) -> None:
        self.name = name
        self.count = 0
        self.started = time.perf_counter()
        self.seconds = 0.0
        self._bar = bar
        self._poll: Callable[[], tuple[int, str | None]] | None = None
        self._lock = threading.Lock()

    def advance_to(self, n: int, total: int | None = None) -> None:
        """The count is now ``n`` (a smaller ``n`` than shown leaves the count where it is)."""
        with self._lock:
            if n <= self.count and total is None:
                return
            self.count = max(self.count, int(n))
            if self._bar is not None:
                if total is not None and total != self._bar.total:
                    self._bar.total = total
                self._bar.n = self.count
                self._bar.refresh()

    def note(self, text: str | None) -> None:
        with self._lock:
            if self._bar is not None:
                self._bar.set_postfix_str(text or "", refresh=True)

    def watch(self, poll: Callable[[], tuple[int, str | None]]) -> None:
        """Asks ``poll()`` for (count, note) at every redraw."""
        self._poll = poll

    def _tick(self) -> None:
        if self._poll is not None:
            n, text = self._poll()
            self.advance_to(n)
            if text is not None:
                self.note(text)
        with self._lock:
            if self._bar is not None:
                self._bar.refresh()


class Progress:
    """The phases of one command on ``stream`` (standard error by default), drawn only when it
    is a terminal (or ``enabled``)."""

    def __init__(self, stream: IO[str] | None = None, *, enabled: bool | None = None, interval: float = INTERVAL) -> None:
        self.stream = sys.stderr if stream is None else stream
        if enabled is None:
            enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.enabled = enabled
        self.interval = interval
        self.seconds: dict[str, float] = {}

    @contextmanager
    def phase(self, name: str, *, total: int | None = None, unit: str = "") -> Iterator[Phase]:
        """A phase's line while the block runs; its seconds are then in ``self.seconds[name]``."""
        bar = None
        if self.enabled:
            # (Imported here: tqdm costs a tenth of the CLI's start-up, and only a terminal draws.)
            from tqdm import tqdm

            size = shutil.get_terminal_size()
            bar = tqdm(
                total=total,
                desc=name,
                unit=f" {unit}" if unit else "",
                file=self.stream,
                leave=False,
                # The terminal's size (80×24 where it tells none, as a new pseudo-terminal does:
                # tqdm would take 0 rows as no room for a line, and draw nothing).
                ncols=size.columns,
                nrows=size.lines,
                mininterval=0,
                # Counts in full (no 12.3k): the figure a test or a person reads is the count itself.
                unit_scale=False,
                bar_format=_FORMAT_TOTAL if total is not None else _FORMAT_COUNT if unit else _FORMAT_PLAIN,
            )
        p = Phase(bar, name)
        stop = threading.Event()
        ticker = None
        if bar is not None:
            ticker = threading.Thread(target=_ticks, args=(p, stop, self.interval), daemon=True)
            ticker.start()
        try:
            yield p
        finally:
            stop.set()
            if ticker is not None:
                ticker.join()
            if bar is not None:
                if p._poll is not None:
                    p._tick()
                bar.close()
            p.seconds = time.perf_counter() - p.started
            self.seconds[name] = self.seconds.get(name, 0.0) + p.seconds

    def tasks(self) -> Callable[..., None]:
        """A ``progress(done, total, label="tiles")`` callback for the tile runners: one phase per
        label (and a new one whenever a runner starts counting again)."""
        state: dict[str, Any] = {}

        def show(done: int, total: int, label: str = "tiles") -> None:
            current = state.get("phase")
            if current is None or state["label"] != label or state["total"] != total or done < current[1].count:
                _close(state)
                cm = self.phase(label, total=total, unit="tiles")
                state.update(label=label, total=total, phase=(cm, cm.__enter__()))
            state["phase"][1].advance_to(done)
            if done >= total:
                _close(state)

        show.close = lambda: _close(state)  # type: ignore[attr-defined]
        return show


_FORMAT_COUNT = "{desc}: {n}{unit} [{elapsed}{postfix}]"
_FORMAT_PLAIN = "{desc} [{elapsed}{postfix}]"
_FORMAT_TOTAL = "{desc}: {percentage:3.0f}%|{bar}| {n}/{total} [{elapsed}<{remaining}{postfix}]"


def _close(state: dict[str, Any]) -> None:
    if state.get("phase") is not None:
        state["phase"][0].__exit__(None, None, None)
        state["phase"] = None


def _ticks(phase: Phase, stop: threading.Event, interval: float) -> None:
    while not stop.wait(interval):
        phase._tick()
