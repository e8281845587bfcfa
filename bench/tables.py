"""The tables every benchmark prints and keeps (shared by bench/*.py, which
import it as a sibling module when run as scripts).

:func:`markdown_table` formats a table; :class:`Results` times the rows of
one run and writes the table with the facts that make it a measurement --
the date (UTC), the machine (cores; load average at the start and at the
end), the git commit, the command line, and per row the CPU seconds beside
the wall seconds -- to ``bench/results/<name>.md`` and ``.json``.  The
README and docs/ quote figures from those files (tests/test_docs_figures.py
checks the quotes).  A quick run (``quick=True``: a script's smallest
settings, to see that it works) writes ``<name>.quick.md`` / ``.quick.json``
instead, which are not results and are never committed
(bench/results/.gitignore).
"""

from __future__ import annotations

import json
import os
import resource
import shlex
import subprocess
import sys
import time
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results"

# a benchmark measures the checkout it belongs to, not an agr-plan installed
# elsewhere: every script imports this module before agr_plan
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

#: the columns :meth:`Results.timed` appends to every row
TIME_HEADER = ("CPU s", "wall s")


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """Columns padded to their widest cell, one row a line."""
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    out = ["| " + " | ".join(h.ljust(w) for h, w in zip(header, widths)) + " |",
           "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
    out += ["| " + " | ".join(c.ljust(w) for c, w in zip(r, widths)) + " |" for r in rows]
    return "\n".join(out)


def cpu_seconds() -> float:
    """CPU seconds (user + system) of this process and of its children that
    have ended and been waited for (subprocess rows, pool workers)."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def git_commit(root: Path = ROOT) -> str:
    """The commit checked out at ``root``, marked ``(modified)`` when tracked files differ."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=root, capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + (" (modified)" if dirty else "")


def _load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


class Results:
    """One run of benchmark ``name``: created when the run starts (the date
    and the load average are taken then); :meth:`timed` closes a row with its
    CPU and wall seconds since the previous row (or the start); :meth:`write`
    writes the table and returns its Markdown."""

    def __init__(self, name: str, quick: bool = False, argv: Sequence[str] | None = None,
                 results_dir: Path = RESULTS) -> None:
        self.name = name
        self.quick = quick
        self.argv = list(sys.argv if argv is None else argv)
        self.results_dir = results_dir
        self.started = datetime.now(UTC)
        self.load_start = _load()
        self.notes: list[str] = []
        self._cpu0 = self._cpu = cpu_seconds()
        self._wall0 = self._wall = time.perf_counter()

    def mark(self) -> None:
        """Start the next row's clocks now (leave out set-up the row should not carry)."""
        self._cpu, self._wall = cpu_seconds(), time.perf_counter()

    def timed(self, row: Sequence[str]) -> list[str]:
        """``row`` with its CPU seconds and wall seconds (:data:`TIME_HEADER`)
        since the previous row, or since the start or :meth:`mark`."""
        cpu, wall = cpu_seconds(), time.perf_counter()
        out = [*row, f"{cpu - self._cpu:.2f}", f"{wall - self._wall:.2f}"]
        self._cpu, self._wall = cpu, wall
        return out

    def untimed(self, row: Sequence[str]) -> list[str]:
        """``row`` with ``-`` for its CPU and wall seconds: a row that sums
        up others (the run's totals are in the header)."""
        return [*row, "-", "-"]

    def note(self, text: str) -> None:
        """A line printed above the table (settings, totals)."""
        self.notes.append(text)

    def paths(self) -> tuple[Path, Path]:
        stem = f"{self.name}.quick" if self.quick else self.name
        return self.results_dir / f"{stem}.md", self.results_dir / f"{stem}.json"

    def write(self, header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
        """Write the table (``header`` without the time columns, ``rows`` as
        :meth:`timed` returned them) and its facts; return the Markdown table."""
        header = [*header, *TIME_HEADER]
        ended = datetime.now(UTC)
        cpu, wall = cpu_seconds() - self._cpu0, time.perf_counter() - self._wall0
        facts = {
            "benchmark": self.name,
            "quick": self.quick,
            "date": self.started.strftime("%Y-%m-%dT%H:%M:%SZ"),
            "ended": ended.strftime("%Y-%m-%dT%H:%M:%SZ"),
            "cores": os.cpu_count(),
            "load_start": self.load_start,
            "load_end": _load(),
            "commit": git_commit(),
            "command": shlex.join(["python", *self.argv]),
            "python": sys.version.split()[0],
            "cpu_seconds": round(cpu, 2),
            "wall_seconds": round(wall, 2),
        }
        table = markdown_table(header, rows)
        md_path, json_path = self.paths()
        md_path.parent.mkdir(parents=True, exist_ok=True)
        lines = [f"# bench: {self.name}" + (" (quick run: not a result to quote)" if self.quick else ""), "",
                 f"- date: {facts['date']} to {facts['ended']} (UTC)",
                 (f"- machine: {facts['cores']} cores; load average (1, 5, 15 min) "
                  f"{' '.join(map(str, facts['load_start']))} at the start, "
                  f"{' '.join(map(str, facts['load_end']))} at the end"),
                 f"- commit: {facts['commit']}; Python {facts['python']}",
                 f"- command: `{facts['command']}`",
                 f"- the run: {facts['cpu_seconds']:.2f} CPU s, {facts['wall_seconds']:.2f} wall s",
                 ("- CPU s: user + system seconds of the row, this process and the child processes it waited "
                  "for; wall s: elapsed seconds")]
        lines += ["", *self.notes] if self.notes else []
        md_path.write_text("\n".join(lines) + "\n\n" + table + "\n", encoding="utf-8")
        json_path.write_text(json.dumps({**facts, "notes": self.notes, "header": header,
                                         "rows": [list(r) for r in rows]}, indent=1) + "\n", encoding="utf-8")
        print(f"wrote {md_path.relative_to(ROOT) if md_path.is_relative_to(ROOT) else md_path}", file=sys.stderr)
        return table
