"""One rewritten progress line on stderr.

:class:`ProgressLine` redraws a single line with ``\\r`` (blanking what
the previous text left over) and ends it with a newline when closed.  The
line currently open is remembered (module state: there is one terminal),
so that a message printed while it is open -- ``agr-plan: interrupted``
on Ctrl-C -- can first end it with :func:`end_open_line` and start on a
line of its own.
"""

from __future__ import annotations

import sys
from typing import TextIO

_OPEN: list["ProgressLine"] = []  # the line drawn last and not yet closed


class ProgressLine:
    def __init__(self, stream: TextIO | None = None, width: int = 150) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.last = 0  # length of the text shown, to blank its rest

    def show(self, text: str) -> None:
        text = text[:self.width]
        self.stream.write("\r" + text.ljust(self.last))
        self.stream.flush()
        self.last = len(text)
        _OPEN[:] = [self]

    def close(self) -> None:
        if self.last:
            self.stream.write("\n")
            self.stream.flush()
            self.last = 0
        if _OPEN and _OPEN[0] is self:
            _OPEN.clear()


def end_open_line() -> None:
    """End the progress line that is still open, if any."""
    if _OPEN:
        _OPEN[0].close()
