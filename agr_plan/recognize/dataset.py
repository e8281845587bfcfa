"""Run recognition over a folder of benchmark problems and score it.

A problem is a directory holding ``domain.pddl``, ``template.pddl``,
``hyps.dat``, ``obs.dat`` and ``real_hyp.dat``, or a ``.tar.bz2`` archive
with those five files (at its root or in one folder).  The folder is searched
recursively; problems are run in natural order of their paths and grouped by
the folder that holds them (e.g. ``30`` and ``100`` for the observability
levels of one benchmark domain).

Scores per problem: the top-ranked set T (the goals of maximal posterior);
``hit`` = 1/|T| if the true goal is in T, else 0 (ties are split, so a
recogniser that ranks every goal first scores 1/|G|, not 1); ``top_hit`` =
1 if the true goal is in T (ties counted as success, the lenient score
some papers report); ``spread`` = |T|.  Accuracy is the mean of ``hit``.
"""

from __future__ import annotations

import re
import sys
import tarfile
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, TextIO

from agr_plan.errors import AgrError, GoalsError, InputError, Location
from agr_plan.recognize.loader import load_recognition_problem
from agr_plan.recognize.recognizer import Recognition, recognize

FILES = ("domain.pddl", "template.pddl", "hyps.dat", "obs.dat", "real_hyp.dat")
ARCHIVE = ".tar.bz2"


def _natural(text: str) -> tuple:
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", text))


@dataclass(frozen=True, slots=True)
class ProblemSource:
    path: Path  # a directory or an archive
    name: str  # relative to the dataset folder
    group: str  # the relative folder holding it (the dataset folder's name at the top)


def discover(root: str | Path) -> list[ProblemSource]:
    """Every problem under ``root`` (see the module docstring)."""
    root = Path(root)
    if not root.is_dir():
        raise InputError("--dataset: not a directory", Location(str(root)))
    found: list[ProblemSource] = []

    def add(p: Path) -> None:
        rel = p.relative_to(root)
        group = str(rel.parent) if p != root and str(rel.parent) != "." else root.name
        found.append(ProblemSource(p, str(rel) if p != root else p.name, group))

    if all((root / f).is_file() for f in FILES):
        add(root)
    for p in sorted(root.rglob("*"), key=lambda x: _natural(str(x.relative_to(root)))):
        if p.is_file() and p.name.endswith(ARCHIVE):
            add(p)
        elif p.is_dir() and all((p / f).is_file() for f in FILES):
            add(p)
    return found


def _extract(archive: Path, into: Path) -> None:
    """Write the five files of ``archive`` into ``into`` (nothing else is
    extracted; paths inside the archive are never used as paths here)."""
    try:
        with tarfile.open(archive, "r:bz2") as tar:
            members = {}
            for m in tar.getmembers():
                base = m.name.rsplit("/", 1)[-1]
                if m.isfile() and base in FILES and not base.startswith("._"):
                    members.setdefault(base, m)
            missing = [f for f in FILES if f not in members]
            if missing:
                raise InputError(f"the archive lacks {', '.join(missing)}", Location(str(archive)))
            for base, m in members.items():
                data = tar.extractfile(m)
                assert data is not None
                (into / base).write_bytes(data.read())
    except (tarfile.TarError, OSError, EOFError) as e:
        raise InputError(f"cannot read the archive: {e}", Location(str(archive))) from None


def _relocate(e: AgrError, tmp: Path, archive: Path) -> AgrError:
    """The same error, naming ``archive/<file>`` instead of the temporary copy."""
    loc = e.location
    if loc is None or not loc.file.startswith(str(tmp)):
        return e
    inner = Path(loc.file).name
    new = type(e)(e.message, Location(f"{archive}/{inner}", loc.line, loc.column))
    return new


def load_source(src: ProblemSource, tmp: Path):
    """Load one problem; archives are unpacked into ``tmp``."""
    d = src.path
    if src.path.is_file():
        _extract(src.path, tmp)
        d = tmp
    try:
        return load_recognition_problem(d / "domain.pddl", d / "template.pddl", d / "hyps.dat", d / "obs.dat",
                                        true_goal_path=d / "real_hyp.dat")
    except AgrError as e:
        if src.path.is_file():
            raise _relocate(e, tmp, src.path) from None
        raise


@dataclass(frozen=True, slots=True)
class ProblemScore:
    name: str
    group: str
    goals: int
    observations: int
    true_goal: int | None
    top: tuple[int, ...]
    hit: float
    top_hit: bool
    seconds: float
    error: str | None = None

    @property
    def spread(self) -> int:
        return len(self.top)

    def as_json(self) -> dict:
        return {"name": self.name, "group": self.group, "goals": self.goals, "observations": self.observations,
                "true_goal": self.true_goal, "top": list(self.top), "hit": self.hit, "top_hit": self.top_hit,
                "spread": self.spread, "seconds": self.seconds, "error": self.error}


def score(name: str, group: str, rec: Recognition, true_goal: int, seconds: float) -> ProblemScore:
    top = rec.top
    hit = 1.0 / len(top) if true_goal in top else 0.0
    return ProblemScore(name, group, len(rec.goals), rec.embedded.n_observations, true_goal, top, hit,
                        true_goal in top, seconds)


@dataclass
class Summary:
    problems: int = 0
    solved: int = 0
    failed: int = 0
    accuracy: float = 0.0  # mean hit, ties split
    top_hit_rate: float = 0.0  # ties counted as success
    mean_spread: float = 0.0
    mean_seconds: float = 0.0  # per solved problem
    total_seconds: float = 0.0

    @staticmethod
    def of(scores: list[ProblemScore]) -> "Summary":
        ok = [s for s in scores if s.error is None]
        n = len(ok)
        return Summary(len(scores), n, len(scores) - n,
                       sum(s.hit for s in ok) / n if n else 0.0,
                       sum(s.top_hit for s in ok) / n if n else 0.0,
                       sum(s.spread for s in ok) / n if n else 0.0,
                       sum(s.seconds for s in ok) / n if n else 0.0,
                       sum(s.seconds for s in scores))

    def as_json(self) -> dict:
        return dict(self.__dict__)


@dataclass
class DatasetResult:
    scores: list[ProblemScore] = field(default_factory=list)

    @property
    def summary(self) -> Summary:
        return Summary.of(self.scores)

    def groups(self) -> dict[str, Summary]:
        names = sorted({s.group for s in self.scores}, key=_natural)
        return {g: Summary.of([s for s in self.scores if s.group == g]) for g in names}


class ProgressBar:
    """``[#####.....] 12/50 acc 0.917 1.3 s/problem`` on one rewritten line."""

    def __init__(self, total: int, stream: TextIO | None = None, width: int = 30) -> None:
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.last = 0  # length of the line shown, to blank its rest

    def update(self, done: int, result: DatasetResult, current: str = "") -> None:
        s = result.summary
        filled = int(self.width * done / self.total) if self.total else self.width
        bar = "#" * filled + "." * (self.width - filled)
        tail = f" acc {s.accuracy:.3f} {s.mean_seconds:.2f} s/problem" if s.solved else ""
        fails = f" {s.failed} failed" if s.failed else ""
        name = f"  {current}" if current else ""
        line = f"[{bar}] {done}/{self.total}{tail}{fails}{name}"[:150]
        self.stream.write("\r" + line.ljust(self.last))
        self.stream.flush()
        self.last = len(line)

    def close(self) -> None:
        if self.last:
            self.stream.write("\n")
            self.stream.flush()


def run_dataset(sources: list[ProblemSource], planner, method: str, beta: float,
                progress: ProgressBar | None = None,
                on_error: Callable[[ProblemSource, AgrError], None] | None = None) -> DatasetResult:
    """Recognise every problem; a problem that fails (bad input, a planner
    budget) is recorded with its error and the run goes on."""
    result = DatasetResult()
    for i, src in enumerate(sources):
        if progress is not None:
            progress.update(i, result, src.name)
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="agr-gr-") as tmp:
            try:
                rp = load_source(src, Path(tmp))
                if rp.true_goal is None:  # pragma: no cover - load_source always reads real_hyp.dat
                    raise GoalsError("no true goal", Location(str(src.path)))
                rec = recognize(rp, planner, method, beta)
                result.scores.append(score(src.name, src.group, rec, rp.true_goal, time.perf_counter() - t0))
            except AgrError as e:
                if on_error is not None:
                    on_error(src, e)
                result.scores.append(ProblemScore(src.name, src.group, 0, 0, None, (), 0.0, False,
                                                  time.perf_counter() - t0, str(e)))
    if progress is not None:
        progress.update(len(sources), result)
        progress.close()
    return result
