"""Input texts and the names their error locations carry.

Every reader of agr-plan works on a :class:`Source`: the text, and the name
that :class:`~agr_plan.errors.Location` prints -- a path for files, or a
role in angle brackets (``<domain>``, ``<observer>``, ``<goals>``) for texts
handed over from Python (:func:`agr_plan.load_text`).  Files are read once,
here, as UTF-8 (a BOM is skipped, undecodable bytes replaced so that the
parser can point at them).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from agr_plan.errors import AgrError, Location, PddlSyntaxError


@dataclass(frozen=True, slots=True)
class Source:
    """An input text; ``name`` is what error locations call it."""

    name: str
    text: str


def read_source(path: str | Path, error: type[AgrError] = PddlSyntaxError, what: str = "file") -> Source:
    """Read ``path``; a read failure raises ``error`` naming the file."""
    path = Path(path)
    try:
        return Source(str(path), path.read_text(encoding="utf-8-sig", errors="replace"))
    except OSError as e:
        raise error(f"cannot read {what}: {e.strerror}", Location(str(path))) from None
