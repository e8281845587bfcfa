"""Run recognition over a folder of benchmark problems and score it.

A problem is a directory holding ``domain.pddl``, ``template.pddl``,
``hyps.dat``, ``obs.dat`` and ``real_hyp.dat``, or a ``.tar.bz2`` archive
with those five files (at its root or in one folder).  The folder is searched
recursively; problems are run in natural order of their paths.  A problem's
*level* is the name of the folder holding it and its *domain* the name of
the folder above that (``blocks-world/30/p.tar.bz2``: domain
``blocks-world``, observability level ``30``); results are grouped by
``domain/level``.  :func:`select` filters by domain and level and samples
``limit`` problems per group, evenly spaced in natural order;
:func:`within_size` keeps the problems whose grounded task has at most a
number of atoms (the *small* problems: :data:`SMALL_ATOMS`).

Each problem is one task for an :mod:`agr_plan.engine`: the task carries the
problem's file contents (so workers need no shared file system), the worker
runs every method on it (:func:`agr_plan.recognize.methods.run_methods`) and
returns a :class:`ProblemRecord`.  Scores per problem and method, in the
literature's terms (Pereira, Oren & Meneguzzi 2020; Santos et al. 2021):
the top-ranked set T; ``top_hit`` = 1 if the true goal is in T (ACC,
*accuracy*, is its mean); ``spread`` = |T| (SPR); ``first``, the goal
ranked first with ties broken in file order (the top-1 hit rate is the
mean of ``first`` being the true goal); ``hit`` = 1/|T| if the true goal
is in T, else 0 (*expected precision*, its mean: the chance that a goal
drawn from T is the true one); the *agreement* AGR, the Jaccard index
|T ∩ R| / |T ∪ R| of T and the problem's reference set R, the goals whose
optimal cost with the observations equals their optimal cost (an optimal
plan for them is compatible with O), taken from the first method of the
run with optimal costs (rg2009 or rg2010 on an optimal planner) where
it finished.  Seconds are wall and CPU (this process and the planners it
waited for), reading and grounding included.
A problem that fails (bad input, a planner budget) is recorded
with its error and the run goes on.
"""

from __future__ import annotations

import hashlib
import math
import os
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
from agr_plan.recognize.methods import MethodConfig, Outcome, run_methods
from agr_plan.recognize.recognizer import Recognition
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
        # the names as the folders are called here (a domain folder may be a
        # link to one named otherwise); the root itself by its full path
        parent = (p.resolve() if p == root else p).parent
        found.append(ProblemSource(p, str(p.relative_to(root)) if p != root else p.name, parent.parent.name,
                                   parent.name))

    if all((root / f).is_file() for f in FILES):
        add(root)
    for p in sorted(_tree(root), key=lambda x: natural_key(str(x.relative_to(root)))):
        if p.is_file() and p.name.endswith(ARCHIVE):
            add(p)
        elif p.is_dir() and all((p / f).is_file() for f in FILES):
            add(p)
    return found


def _tree(root: Path) -> list[Path]:
    """Every file and folder below ``root``, following links to folders
    (a dataset assembled from links to the public dataset's domains) but
    entering each real folder once, so that a link to a parent ends."""
    out: list[Path] = []
    seen: set[str] = set()
    for top, dirs, files in os.walk(root, followlinks=True):
        real = os.path.realpath(top)
        if real in seen:
            dirs[:] = []
            continue
        seen.add(real)
        dirs.sort()
        out += [Path(top, d) for d in dirs] + [Path(top, f) for f in files]
    return out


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


#: the benchmarks' *small* problems have at most this many ground atoms: the
#: largest instance of Ramírez & Geffner's (2009) original sets (easy-ipc-grid
#: p5-10-10) has 130; the larger instances Pereira, Oren & Meneguzzi (2017)
#: added to the public dataset start at 131 (blocks-world p04)
SMALL_ATOMS = 130


def within_size(sources: Sequence[ProblemSource], max_atoms: int) -> list[ProblemSource]:
    """The problems whose grounded task has at most ``max_atoms`` atoms (in
    order).  Problems of one instance (the same domain, template and goals
    files) are grounded once; a problem that cannot be read or grounded is
    kept, so that its run records the error."""
    sizes: dict[bytes, int | None] = {}
    keep = []
    for src in sources:
        task = task_of(src)
        if task.error is not None:
            keep.append(src)
            continue
        key = hashlib.sha256(b"\0".join(task.files[f] for f in ("domain.pddl", "template.pddl", "hyps.dat"))).digest()
        if key not in sizes:
            with tempfile.TemporaryDirectory(prefix="agr-gr-") as tmp:
                try:
                    sizes[key] = len(ground(load_task(task, Path(tmp)).problem).atoms)
                except AgrError:
                    sizes[key] = None
        n = sizes[key]
        if n is None or n <= max_atoms:
            keep.append(src)
    return keep


# ----------------------------------------------------------------------------- results

def cpu_now() -> float:
    """User + system seconds of this process and of the children it waited for."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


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
    first: int | None = None  # the goal ranked first (ties in file order)
    cpu_seconds: float | None = None  # reading and grounding included

    @property
    def spread(self) -> int:
        return len(self.top)

    def as_json(self) -> dict:
        return {"method": self.method, "top": list(self.top), "hit": self.hit, "top_hit": self.top_hit,
                "spread": self.spread, "first": self.first, "seconds": self.seconds,
                "cpu_seconds": self.cpu_seconds, "own_seconds": self.own_seconds, "error": self.error}

    @staticmethod
    def from_json(d: dict) -> "MethodResult":
        return MethodResult(d["method"], tuple(d["top"]), d["hit"], d["top_hit"], d["seconds"], d["own_seconds"],
                            d["error"], d.get("first"), d.get("cpu_seconds"))


@dataclass(frozen=True, slots=True)
class ProblemRecord:
    """Everything a dataset run keeps of one problem.  ``error``: it could
    not be loaded (then ``results`` is empty); ``skipped``: the noisy
    observations dropped (``--noise skip``), as ``file:line: action``;
    ``reference``: the reference set R of the agreement (module
    docstring), None when no method with optimal costs finished."""

    name: str
    domain: str
    level: str
    goals: int
    observations: int
    true_goal: int | None
    results: tuple[MethodResult, ...]
    skipped: tuple[str, ...] = ()
    error: str | None = None
    reference: tuple[int, ...] | None = None

    @property
    def group(self) -> str:
        return f"{self.domain}/{self.level}"

    def result(self, method: str) -> MethodResult | None:
        return next((r for r in self.results if r.method == method), None)

    def agreement(self, method: str) -> float | None:
        """The Jaccard index of ``method``'s top set and the reference set."""
        r = self.result(method)
        if r is None or r.error is not None or self.reference is None:
            return None
        t, ref = set(r.top), set(self.reference)
        return len(t & ref) / len(t | ref) if t | ref else 1.0

    def as_json(self) -> dict:
        return {"name": self.name, "domain": self.domain, "level": self.level, "goals": self.goals,
                "observations": self.observations, "true_goal": self.true_goal, "skipped": list(self.skipped),
                "error": self.error, "reference": None if self.reference is None else list(self.reference),
                "results": [r.as_json() for r in self.results]}

    @staticmethod
    def from_json(d: dict) -> "ProblemRecord":
        ref = d.get("reference")
        return ProblemRecord(d["name"], d["domain"], d["level"], d["goals"], d["observations"], d["true_goal"],
                             tuple(MethodResult.from_json(r) for r in d["results"]), tuple(d["skipped"]),
                             d["error"], None if ref is None else tuple(ref))


def score(method: str, out: Outcome, true_goal: int, cpu_seconds: float | None = None) -> MethodResult:
    """The scores of one method's answer ``out`` given the true goal."""
    top = out.top
    hit = 1.0 / len(top) if true_goal in top else 0.0
    return MethodResult(method, top, hit, true_goal in top, out.seconds, out.own_seconds,
                        first=out.ranking[0] if out.ranking else None, cpu_seconds=cpu_seconds)


def reference_set(out: Outcome) -> tuple[int, ...] | None:
    """The goals whose cost with the observations is their optimal cost,
    c(G, O) <= c(G, ¬O) (finite), from an answer with optimal costs; None
    when a cost known only as a lower bound leaves a goal's membership open
    (c(G, O) >= w decides only when w > c(G, ¬O), c(G, ¬O) >= w' only when
    c(G, O) <= w')."""
    assert isinstance(out.detail, Recognition)
    members = []
    for k, g in enumerate(out.detail.goals):
        tol = 1e-9 * max(1.0, g.cost_with) if g.cost_with < math.inf else 0.0
        below = g.cost_with < math.inf and g.cost_with <= g.cost_without + tol  # at the costs as given
        if below and not g.with_exact:
            return None  # c(G, O) only bounded below, by a value that does not exceed c(G, ¬O)
        if not below and not g.without_exact:
            return None  # c(G, ¬O) only bounded below, by a value under c(G, O)
        if below:
            members.append(k)
    return tuple(members)


def solve_problem(configs: Sequence[MethodConfig], task: ProblemTask) -> ProblemRecord:
    """Run every method of ``configs`` on one problem (an engine task)."""
    src = task.source
    t0, c0 = time.perf_counter(), cpu_now()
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
    load_cpu = cpu_now() - c0
    shared: dict = {}  # rg2010 and rg2009 plan once
    cpu_planned: dict = {}  # the CPU seconds of each planner setting's planning, charged to every method using it
    reference = None
    for cfg in configs:
        t2, c2 = time.perf_counter(), cpu_now()
        try:
            [out] = run_methods(rp, [cfg], task_, load_seconds, shared)
        except AgrError as e:
            own = time.perf_counter() - t2
            results.append(MethodResult(cfg.method, (), 0.0, False, load_seconds + own, own, str(e),
                                        cpu_seconds=load_cpu + cpu_now() - c2))
            continue
        cpu = cpu_now() - c2
        if cfg.uses_planner:  # a method reusing another's costs is charged their planning, as its seconds are
            key = next((k for k in cfg.cost_keys if k in cpu_planned), None)
            if key is not None:
                cpu += cpu_planned[key]
            else:
                cpu_planned[cfg.planner_key] = cpu
        results.append(score(cfg.method, out, rp.true_goal, load_cpu + cpu))
        if reference is None and cfg.spec.costs == "optimal" and isinstance(out.detail, Recognition):
            reference = reference_set(out)
        skipped = tuple(f"{o.loc}: {o}" for o in out.skipped)
        n_obs = out.n_observations
    return ProblemRecord(src.name, src.domain, src.level, len(rp.problem.goals), n_obs, rp.true_goal,
                         tuple(results), skipped, reference=reference)


def _mean(values: list[float]) -> float:
    return sum(values) / len(values) if values else 0.0


@dataclass(frozen=True, slots=True)
class Summary:
    """A group of problems under one method, the module docstring's
    metrics averaged over the problems it solved: ``accuracy`` (ACC),
    ``mean_spread`` (SPR), ``top1_rate``, ``expected_precision``,
    ``agreement`` (AGR, over the ``agreement_problems`` with a reference
    set; None without any), wall and CPU seconds per problem, and the
    wall seconds of the longest solved problem (``max_seconds``)."""

    problems: int = 0
    solved: int = 0
    failed: int = 0
    accuracy: float = 0.0  # ACC: the true goal in the top set
    mean_spread: float = 0.0  # SPR
    top1_rate: float = 0.0  # the goal ranked first (ties in file order) is the true goal
    expected_precision: float = 0.0  # mean hit, ties split
    agreement: float | None = None  # AGR
    agreement_problems: int = 0
    mean_seconds: float = 0.0
    mean_cpu_seconds: float | None = None
    mean_own_seconds: float = 0.0  # the method alone, without reading and grounding
    total_seconds: float = 0.0
    max_seconds: float = 0.0

    @staticmethod
    def of(records: Sequence[ProblemRecord], method: str) -> "Summary":
        pairs = [(rec, rec.result(method)) for rec in records]
        rs = [r for _, r in pairs]
        ok = [(rec, r) for rec, r in pairs if r is not None and r.error is None]
        n = len(ok)
        agree = [a for a in (rec.agreement(method) for rec, _ in ok) if a is not None]
        cpus = [r.cpu_seconds for _, r in ok if r.cpu_seconds is not None]
        return Summary(len(records), n, len(records) - n,
                       _mean([float(r.top_hit) for _, r in ok]),
                       _mean([float(r.spread) for _, r in ok]),
                       _mean([float(r.first is not None and r.first == rec.true_goal) for rec, r in ok]),
                       _mean([r.hit for _, r in ok]),
                       _mean(agree) if agree else None, len(agree),
                       _mean([r.seconds for _, r in ok]),
                       _mean(cpus) if cpus and len(cpus) == n else None,
                       _mean([r.own_seconds for _, r in ok]),
                       sum(r.seconds for r in rs if r is not None),
                       max((r.seconds for _, r in ok), default=0.0))

    @staticmethod
    def mean(parts: Sequence["Summary"]) -> "Summary":
        """The unweighted mean of the groups' summaries ``parts`` (e.g. one
        per domain): each metric averaged over the groups that solved a
        problem, each group counting once however many problems it has --
        the average over datasets of a results table, beside the average
        over problems of :meth:`of` (the two differ where one domain has
        most of the problems).  Counts and totals are summed, the longest
        problem is the longest of all."""
        ok = [s for s in parts if s.solved]
        agree = [s.agreement for s in ok if s.agreement is not None]
        cpus = [s.mean_cpu_seconds for s in ok if s.mean_cpu_seconds is not None]
        return Summary(sum(s.problems for s in parts), sum(s.solved for s in parts), sum(s.failed for s in parts),
                       _mean([s.accuracy for s in ok]), _mean([s.mean_spread for s in ok]),
                       _mean([s.top1_rate for s in ok]), _mean([s.expected_precision for s in ok]),
                       _mean(agree) if agree else None, sum(s.agreement_problems for s in ok),
                       _mean([s.mean_seconds for s in ok]), _mean(cpus) if cpus and len(cpus) == len(ok) else None,
                       _mean([s.mean_own_seconds for s in ok]), sum(s.total_seconds for s in parts),
                       max((s.max_seconds for s in ok), default=0.0))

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

