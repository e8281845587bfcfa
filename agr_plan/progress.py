"""One progress line on stderr.

On a terminal, :class:`ProgressLine` redraws a single line with ``\\r``
(blanking what the previous text left over) and ends it with a newline when
closed.  Anywhere else -- a log file, a pipe, a batch job's output -- a
redrawn line would pile up as one endless line of ``\\r``-separated
updates, so it writes a line of its own at most every ``log_every``
seconds, and the last state when closed.
"""

from __future__ import annotations

import sys
import time
from typing import Callable, TextIO

#: seconds between two progress lines when the stream is not a terminal
LOG_EVERY = 10.0


def is_terminal(stream: TextIO) -> bool:
    """Is ``stream`` an interactive terminal (where ``\\r`` redraws a line)?"""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):  # no isatty, or closed
        return False


class ProgressLine:
    """A progress line on ``stream`` (default stderr), at most ``width``
    characters; ``live``: redraw it in place (default: when the stream is a
    terminal), else log a line every ``log_every`` seconds of ``clock``."""

    def __init__(self, stream: TextIO | None = None, width: int = 150, live: bool | None = None,
                 log_every: float = LOG_EVERY, clock: Callable[[], float] = time.monotonic) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.live = is_terminal(self.stream) if live is None else live
        self.log_every = log_every
        self.clock = clock
        self.last = 0  # live: length of the text shown, to blank its rest
        self._next_log: float | None = None  # logged: when the next line may be written
        self._unlogged: str | None = None  # logged: the latest text not written yet

    def show(self, text: str) -> None:
        text = text[:self.width]
        if not self.live:
            now = self.clock()
            if self._next_log is None or now >= self._next_log:
                self._line(text)
                self._next_log = now + self.log_every
                self._unlogged = None
            else:
                self._unlogged = text
            return
        self.stream.write("\r" + text.ljust(self.last))
        self.stream.flush()
        self.last = len(text)

    def close(self) -> None:
        if not self.live:
            if self._unlogged is not None:
                self._line(self._unlogged)
            self._unlogged, self._next_log = None, None
            return
        if self.last:
            self._line("")
            self.last = 0

    def _line(self, text: str) -> None:
        """Write ``text`` and end its line."""
        self.stream.write(text + "\n")
        self.stream.flush()
