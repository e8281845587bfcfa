"""Run recognition over a folder of benchmark problems and score it.

A problem is a directory holding ``domain.pddl``, ``template.pddl``,
``hyps.dat``, ``obs.dat`` and ``real_hyp.dat``, or a ``.tar.bz2`` archive
with those five files (at its root or in one folder).  The folder is searched
recursively; problems are run in natural order of their paths.  A problem's
*level* is the name of the folder holding it and its *domain* the name of
the folder above that (``blocks-world/30/p.tar.bz2``: domain
``blocks-world``, observability level ``30``); results are grouped by
``domain/level``.  :func:`select` filters by domain and level and samples
``limit`` problems per group, evenly spaced in natural order.

Each problem is one task for an :mod:`agr_plan.engine`: the task carries the
problem's file contents (so workers need no shared file system), the worker
runs every method on it (:func:`agr_plan.recognize.methods.run_methods`) and
returns a :class:`ProblemRecord`.  Scores per problem and method: the
top-ranked set T; ``hit`` = 1/|T| if the true goal is in T, else 0 (ties are
split, so a recogniser that ranks every goal first scores 1/|G|, not 1);
``top_hit`` = 1 if the true goal is in T (ties counted as success, the
lenient score some papers report); ``spread`` = |T|.  Accuracy is the mean
of ``hit``.  A problem that fails (bad input, a planner budget) is recorded
with its error and the run goes on.
"""

from __future__ import annotations

import re
import tarfile
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence, TextIO

from agr_plan.engine import Engine
from agr_plan.errors import AgrError, InputError, Location
from agr_plan.progress import ProgressLine
from agr_plan.recognize.loader import RecognitionProblem, load_recognition_problem
from agr_plan.recognize.methods import MethodConfig, run_methods
from agr_plan.task.ground import ground

FILES = ("domain.pddl", "template.pddl", "hyps.dat", "obs.dat", "real_hyp.dat")
ARCHIVE = ".tar.bz2"


def natural_key(text: str) -> tuple:
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", text))


@dataclass(frozen=True, slots=True)
class ProblemSource:
    path: Path  # a directory or an archive
    name: str  # relative to the dataset folder
    domain: str  # the name of the folder above the one holding it
    level: str  # the name of the folder holding it

    @property
    def group(self) -> str:
        return f"{self.domain}/{self.level}"


def discover(root: str | Path) -> list[ProblemSource]:
    """Every problem under ``root`` (see the module docstring)."""
    root = Path(root)
    if not root.is_dir():
        raise InputError("`dataset`: not a directory", Location(str(root)))
    found: list[ProblemSource] = []

    def add(p: Path) -> None:
        parent = p.resolve().parent
        found.append(ProblemSource(p, str(p.relative_to(root)) if p != root else p.name, parent.parent.name,
                                   parent.name))

    if all((root / f).is_file() for f in FILES):
        add(root)
    for p in sorted(root.rglob("*"), key=lambda x: natural_key(str(x.relative_to(root)))):
        if p.is_file() and p.name.endswith(ARCHIVE):
            add(p)
        elif p.is_dir() and all((p / f).is_file() for f in FILES):
            add(p)
    return found


def select(sources: Sequence[ProblemSource], limit: int | None = None, levels: Iterable[str] | None = None,
           domains: Iterable[str] | None = None) -> list[ProblemSource]:
    """The problems of the given domains and levels (all when None), at most
    ``limit`` per group, evenly spaced through the group's natural order
    (the first and, with two or more, the last included)."""
    levels = set(levels) if levels is not None else None
    domains = set(domains) if domains is not None else None
    groups: dict[str, list[ProblemSource]] = {}
    for s in sources:
        if (levels is None or s.level in levels) and (domains is None or s.domain in domains):
            groups.setdefault(s.group, []).append(s)
    keep: set[str] = set()
    for members in groups.values():
        n = len(members)
        if limit is None or n <= limit:
            picked = members
        elif limit == 1:
            picked = members[:1]
        else:
            picked = [members[round(i * (n - 1) / (limit - 1))] for i in range(limit)]
        keep.update(s.name for s in picked)
    return [s for s in sources if s.name in keep]


# ----------------------------------------------------------------------------- reading problems

@dataclass(frozen=True, slots=True)
class ProblemTask:
    """A problem and its five files' contents (name -> bytes), or the error
    reading them gave."""

    source: ProblemSource
    files: dict[str, bytes]
    error: str | None = None


def task_of(src: ProblemSource) -> ProblemTask:
    """:func:`read_source`, with a read error kept for the record."""
    try:
        return read_source(src)
    except InputError as e:
        return ProblemTask(src, {}, str(e))


def read_source(src: ProblemSource) -> ProblemTask:
    """Read a problem's five files (archives are read in memory; nothing
    else in them is extracted, and paths inside them are never used)."""
    if src.path.is_dir():
        try:
            return ProblemTask(src, {f: (src.path / f).read_bytes() for f in FILES})
        except OSError as e:
            raise InputError(f"cannot read the problem: {e.strerror}", Location(str(src.path))) from None
    try:
        with tarfile.open(src.path, "r:bz2") as tar:
            members = {}
            for m in tar.getmembers():
                base = m.name.rsplit("/", 1)[-1]
                if m.isfile() and base in FILES and not base.startswith("._"):
                    members.setdefault(base, m)
            missing = [f for f in FILES if f not in members]
            if missing:
                raise InputError(f"the archive lacks {', '.join(missing)}", Location(str(src.path)))
            files = {}
            for base, m in members.items():
                data = tar.extractfile(m)
                assert data is not None
                files[base] = data.read()
            return ProblemTask(src, files)
    except (tarfile.TarError, OSError, EOFError) as e:
        raise InputError(f"cannot read the archive: {e}", Location(str(src.path))) from None


def _relocate(e: AgrError, tmp: Path, src: ProblemSource) -> AgrError:
    """The same error, naming ``<problem>/<file>`` instead of the temporary copy."""
    loc = e.location
    if loc is None or not loc.file.startswith(str(tmp)):
        return e
    return type(e)(e.message, Location(f"{src.path}/{Path(loc.file).name}", loc.line, loc.column))


def load_task(task: ProblemTask, tmp: Path) -> RecognitionProblem:
    """Write the files into ``tmp`` and load them; errors name the
    problem's own path."""
    if task.error is not None:
        raise InputError(task.error)
    for name, data in task.files.items():
        (tmp / name).write_bytes(data)
    try:
        return load_recognition_problem(tmp / "domain.pddl", tmp / "template.pddl", tmp / "hyps.dat",
                                        tmp / "obs.dat", true_goal_path=tmp / "real_hyp.dat")
    except AgrError as e:
        raise _relocate(e, tmp, task.source) from None


def load_source(src: ProblemSource, tmp: Path) -> RecognitionProblem:
    """Load one problem, its files copied into ``tmp``."""
    return load_task(read_source(src), tmp)


# ----------------------------------------------------------------------------- results

@dataclass(frozen=True, slots=True)
class MethodResult:
    """One method on one problem (the module docstring's scores)."""

    method: str
    top: tuple[int, ...]
    hit: float
    top_hit: bool
    seconds: float  # reading and grounding the problem included
    own_seconds: float  # the method alone
    error: str | None = None

    @property
    def spread(self) -> int:
        return len(self.top)

    def as_json(self) -> dict:
        return {"method": self.method, "top": list(self.top), "hit": self.hit, "top_hit": self.top_hit,
                "spread": self.spread, "seconds": self.seconds, "own_seconds": self.own_seconds, "error": self.error}

    @staticmethod
    def from_json(d: dict) -> "MethodResult":
        return MethodResult(d["method"], tuple(d["top"]), d["hit"], d["top_hit"], d["seconds"], d["own_seconds"],
                            d["error"])


@dataclass(frozen=True, slots=True)
class ProblemRecord:
    """Everything a dataset run keeps of one problem.  ``error``: it could
    not be loaded (then ``results`` is empty); ``skipped``: the noisy
    observations dropped (``--noise skip``), as ``file:line: action``."""

    name: str
    domain: str
    level: str
    goals: int
    observations: int
    true_goal: int | None
    results: tuple[MethodResult, ...]
    skipped: tuple[str, ...] = ()
    error: str | None = None

    @property
    def group(self) -> str:
        return f"{self.domain}/{self.level}"

    def result(self, method: str) -> MethodResult | None:
        return next((r for r in self.results if r.method == method), None)

    def as_json(self) -> dict:
        return {"name": self.name, "domain": self.domain, "level": self.level, "goals": self.goals,
                "observations": self.observations, "true_goal": self.true_goal, "skipped": list(self.skipped),
                "error": self.error, "results": [r.as_json() for r in self.results]}

    @staticmethod
    def from_json(d: dict) -> "ProblemRecord":
        return ProblemRecord(d["name"], d["domain"], d["level"], d["goals"], d["observations"], d["true_goal"],
                             tuple(MethodResult.from_json(r) for r in d["results"]), tuple(d["skipped"]),
                             d["error"])


def score(method: str, top: tuple[int, ...], true_goal: int, seconds: float, own_seconds: float) -> MethodResult:
    hit = 1.0 / len(top) if true_goal in top else 0.0
    return MethodResult(method, top, hit, true_goal in top, seconds, own_seconds)


def solve_problem(configs: Sequence[MethodConfig], task: ProblemTask) -> ProblemRecord:
    """Run every method of ``configs`` on one problem (an engine task)."""
    src = task.source
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="agr-gr-") as tmp:
        try:
            rp = load_task(task, Path(tmp))
        except AgrError as e:
            return ProblemRecord(src.name, src.domain, src.level, 0, 0, None, (), (), str(e))
    load_seconds = time.perf_counter() - t0
    assert rp.true_goal is not None  # load_task always reads real_hyp.dat
    results, skipped, n_obs = [], (), len(rp.observations)
    try:
        t1 = time.perf_counter()
        task_ = ground(rp.problem)
        load_seconds += time.perf_counter() - t1
    except AgrError as e:
        return ProblemRecord(src.name, src.domain, src.level, len(rp.problem.goals), n_obs, rp.true_goal, (), (),
                             str(e))
    shared: dict = {}  # rg2010 and rg2009 plan once
    for cfg in configs:
        t2 = time.perf_counter()
        try:
            [out] = run_methods(rp, [cfg], task_, load_seconds, shared)
        except AgrError as e:
            own = time.perf_counter() - t2
            results.append(MethodResult(cfg.method, (), 0.0, False, load_seconds + own, own, str(e)))
            continue
        results.append(score(cfg.method, out.top, rp.true_goal, out.seconds, out.own_seconds))
        skipped = tuple(f"{o.loc}: {o}" for o in out.skipped)
        n_obs = out.n_observations
    return ProblemRecord(src.name, src.domain, src.level, len(rp.problem.goals), n_obs, rp.true_goal,
                         tuple(results), skipped)


@dataclass(frozen=True, slots=True)
class Summary:
    """A group of problems under one method (``mean_seconds`` per solved
    problem)."""

    problems: int = 0
    solved: int = 0
    failed: int = 0
    accuracy: float = 0.0  # mean hit, ties split
    top_hit_rate: float = 0.0  # ties counted as success
    mean_spread: float = 0.0
    mean_seconds: float = 0.0
    mean_own_seconds: float = 0.0  # the method alone, without reading and grounding
    total_seconds: float = 0.0

    @staticmethod
    def of(records: Sequence[ProblemRecord], method: str) -> "Summary":
        rs = [r.result(method) for r in records]
        ok = [r for r in rs if r is not None and r.error is None]
        n = len(ok)
        return Summary(len(records), n, len(records) - n,
                       sum(r.hit for r in ok) / n if n else 0.0,
                       sum(r.top_hit for r in ok) / n if n else 0.0,
                       sum(r.spread for r in ok) / n if n else 0.0,
                       sum(r.seconds for r in ok) / n if n else 0.0,
                       sum(r.own_seconds for r in ok) / n if n else 0.0,
                       sum(r.seconds for r in rs if r is not None))

    def as_json(self) -> dict:
        return {f: getattr(self, f) for f in self.__dataclass_fields__}


@dataclass
class DatasetResult:
    """The records of a run (sorted by name) and the methods run."""

    methods: tuple[str, ...]
    records: list[ProblemRecord] = field(default_factory=list)

    def summary(self, method: str) -> Summary:
        return Summary.of(self.records, method)

    def groups(self) -> dict[str, list[ProblemRecord]]:
        names = sorted({r.group for r in self.records}, key=natural_key)
        return {g: [r for r in self.records if r.group == g] for g in names}


class ProgressBar:
    """``[#####.....] 12/50 rg2010 0.917 landmarks-gc 0.833 1.3 s/problem``
    on one rewritten line."""

    def __init__(self, total: int, stream: TextIO | None = None, width: int = 30) -> None:
        self.total = total
        self.width = width
        self.line = ProgressLine(stream)

    def update(self, done: int, result: DatasetResult, current: str = "") -> None:
        filled = int(self.width * done / self.total) if self.total else self.width
        bar = "#" * filled + "." * (self.width - filled)
        accs, secs, failed = [], [], 0
        for m in result.methods:
            s = result.summary(m)
            failed = max(failed, s.failed)
            if s.solved:
                accs.append(f" {m} {s.accuracy:.3f}")
                secs.append(s.mean_seconds)
        tail = "".join(accs) + (f" {max(secs):.2f} s/problem" if secs else "")
        fails = f" {failed} failed" if failed else ""
        name = f"  {current}" if current else ""
        self.line.show(f"[{bar}] {done}/{self.total}{tail}{fails}{name}")

    def close(self) -> None:
        self.line.close()


def run_dataset(sources: Sequence[ProblemSource], configs: Sequence[MethodConfig], engine: Engine | None = None,
                progress: ProgressBar | None = None, done: Sequence[ProblemRecord] = (),
                on_record: Callable[[ProblemRecord], None] | None = None) -> DatasetResult:
    """Recognise every problem of ``sources`` not in ``done`` (records of an
    earlier run) on ``engine`` (default: this process); ``on_record`` is
    called with each new record as it finishes (completion order).  The
    result holds all records, sorted by name."""
    engine = engine if engine is not None else Engine(1)
    have = {r.name for r in done}
    todo = [s for s in sources if s.name not in have]
    result = DatasetResult(tuple(c.method for c in configs), list(r for r in done))
    count = len(result.records)
    if progress is not None:
        progress.update(count, result, todo[0].name if todo else "")
    try:
        for _, rec in engine.map(solve_problem, tuple(configs), [task_of(s) for s in todo]):
            result.records.append(rec)
            count += 1
            if on_record is not None:
                on_record(rec)
            if progress is not None:
                progress.update(count, result)
    finally:
        if progress is not None:
            progress.close()
    result.records.sort(key=lambda r: natural_key(r.name))
    return result

