"""One rewritten progress line on stderr.

:class:`ProgressLine` redraws a single line with ``\\r`` (blanking what
the previous text left over) and ends it with a newline when closed.
"""

from __future__ import annotations

import sys
from typing import TextIO


class ProgressLine:
    """A progress line on ``stream`` (default stderr), at most ``width`` characters."""

    def __init__(self, stream: TextIO | None = None, width: int = 150) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.last = 0  # length of the text shown, to blank its rest

    def show(self, text: str) -> None:
        text = text[:self.width]
        self.stream.write("\r" + text.ljust(self.last))
        self.stream.flush()
        self.last = len(text)

    def close(self) -> None:
        if self.last:
            self.stream.write("\n")
            self.stream.flush()
            self.last = 0
