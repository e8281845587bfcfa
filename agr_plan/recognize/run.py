"""Passive goal recognition as a run: one problem, or a dataset as a batch
job (the ``agr-plan recognize`` command renders what these return).

:class:`RecognizeOptions` holds the options; :func:`recognize_problem`
ranks the candidate goals of one problem given the observed actions and
returns a :class:`ProblemRun`; :func:`recognize_dataset` runs a folder of
benchmark problems on an :mod:`agr_plan.engine` (per-problem results as
they finish, a resumable ``out`` folder, filters, optionally the Markdown
report ``report``) and returns a :class:`DatasetRun`.  Errors are raised as
:class:`~agr_plan.errors.AgrError` naming parameters
(:class:`~agr_plan.errors.OptionError`'s ``parameter``, or the parameter in
backticks), for the command layer to report with its flags.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from agr_plan.engine import check_scheduler, make_engine
from agr_plan.errors import OptionError
from agr_plan.jsonout import dumps
from agr_plan.outfiles import check_output_path, write_text
from agr_plan.recognize.batch import ResultsLog, run_settings
from agr_plan.recognize.dataset import DatasetResult, ProgressBar, discover, run_dataset, select, within_size
from agr_plan.recognize.loader import load_recognition_problem
from agr_plan.recognize.methods import (
    PARAMETERS,
    MethodConfig,
    Outcome,
    check_applicable,
    method_names,
    parse_methods,
    run_methods,
)
from agr_plan.recognize.report import FOOTNOTE, report_markdown, summary_json, summary_text


@dataclass(frozen=True, slots=True, kw_only=True)
class RecognizeOptions:
    """The options of one ``recognize`` run.

    One problem: ``domain`` (the acting agent's domain file), ``template``
    (its problem with the initial state; its ``:goal`` is ignored), ``goals``
    (hyps.dat), ``obs`` (obs.dat), optionally ``prior`` (one weight per goal
    line) and ``true_goal`` (real_hyp.dat, marked in the output).  Or a
    batch: ``dataset`` (a folder of problems, each a directory or .tar.bz2
    with the five files), filtered by ``limit`` (problems per domain and
    level), ``levels`` and ``domains`` (comma-separated names) and
    ``max_atoms`` (only problems whose grounded task has at most that many
    atoms; :data:`~agr_plan.recognize.dataset.SMALL_ATOMS` keeps the
    benchmarks' small problems), with results
    in the folder ``out`` (resumable), the Markdown report ``report``, on
    ``workers`` processes of ``scheduler`` (see :mod:`agr_plan.engine`) and a
    progress bar on stderr unless ``no_progress``.

    The methods: ``method`` (one of the registered methods,
    :func:`~agr_plan.recognize.methods.method_names`; with ``dataset``
    several, comma-separated, or ``all``), with the settings the methods
    declare (:data:`~agr_plan.recognize.methods.PARAMETERS`: ``beta``,
    rg2010's rationality, and ``margin``, how far above c(G) its searches
    need to go; ``threshold``, the landmark methods'; ``planner``,
    rg2010 / rg2009's optimal planner, None: ``builtin``; lp's
    ``constraints``, ``score``, ``tolerance`` and ``penalty``; a setting given
    to no method that reads it is refused), ``heuristic``, ``max_nodes`` and
    ``time_limit`` (per planner call) for the builtin A*, ``jobs`` (parallel
    Fast Downward calls) and ``noise`` (``fail`` or ``skip`` an observation
    that matches no ground operator).  ``json``: print JSON instead of text."""

    domain: str | None = None
    template: str | None = None
    goals: str | None = None
    obs: str | None = None
    prior: str | None = None
    true_goal: str | None = None
    method: str = "rg2010"
    beta: float = 1.0
    margin: float = math.inf
    threshold: float = 0.0
    planner: str | None = None
    constraints: str = "seq,lmcut"
    score: str = "delta"
    tolerance: float = 0.0
    penalty: float = math.inf
    heuristic: str = "lmcut"
    max_nodes: int = 200_000
    time_limit: float | None = None
    jobs: int = 1
    noise: str = "fail"
    json: bool = False
    dataset: str | None = None
    limit: int | None = None
    levels: str | None = None
    domains: str | None = None
    max_atoms: int | None = None
    out: str | None = None
    report: str | None = None
    workers: int | None = None
    scheduler: str = "local"
    no_progress: bool = False

    @property
    def methods(self) -> tuple[str, ...]:
        """The methods ``method`` names (checked)."""
        return parse_methods(self.method)

    def configs(self) -> list[MethodConfig]:
        """One checked :class:`MethodConfig` per method; :class:`OptionError`
        for a setting none of the methods reads."""
        methods = self.methods
        unset = {f.name: f.default for f in dataclasses.fields(self)}
        check_applicable(methods, [p for p in PARAMETERS if getattr(self, p) != unset[p]])
        configs = [MethodConfig(method=m, beta=self.beta, margin=self.margin, threshold=self.threshold,
                                planner=self.planner or "builtin",
                                constraints=self.constraints, score=self.score, tolerance=self.tolerance,
                                penalty=self.penalty, heuristic=self.heuristic, max_nodes=self.max_nodes, time_limit=self.time_limit,
                                jobs=self.jobs, noise=self.noise) for m in methods]
        for c in configs:
            c.check()
        return configs

    def check(self) -> None:
        """Raise :class:`OptionError` (naming the parameter) on the first
        option outside its domain or not applying to this run."""
        if self.dataset is not None:
            given = [f for f, v in (("domain", self.domain), ("template", self.template), ("`goals`", self.goals),
                                    ("`obs`", self.obs), ("`prior`", self.prior), ("`true_goal`", self.true_goal))
                     if v is not None]
            if given:
                raise OptionError(f"reads every problem's own files: do not give {', '.join(given)}",
                                  parameter="dataset")
            if self.limit is not None and self.limit <= 0:
                raise OptionError(f"must be positive, got {self.limit}", parameter="limit")
            if self.max_atoms is not None and self.max_atoms <= 0:
                raise OptionError(f"must be positive, got {self.max_atoms}", parameter="max_atoms")
            check_scheduler(self.scheduler)
        else:
            dataset_only = [f"`{f}`" for f in ("limit", "levels", "domains", "max_atoms", "out", "report", "workers")
                            if getattr(self, f) is not None] + (["`no_progress`"] if self.no_progress else [])
            if dataset_only:
                raise OptionError(f"{', '.join(dataset_only)} only apply with `dataset`")
            missing = [f for f, v in (("domain.pddl", self.domain), ("`goals`", self.goals), ("`obs`", self.obs))
                       if v is None]
            if missing:
                raise OptionError(f"recognize needs {', '.join(missing)} (or `dataset` DIR)")
            if len(self.methods) != 1:
                raise OptionError("one `method` for a single problem (several only with `dataset`)")
        self.configs()

    def report_settings(self) -> list[tuple[str, str]]:
        """The settings the dataset report names, as (parameter, value)
        pairs: the dataset folder by name only, the methods, and the other
        options that were given."""
        methods = self.methods
        out = [("dataset", Path(self.dataset or ".").resolve().name),
               ("method", ",".join(methods) if len(methods) < len(method_names()) else "all")]
        for name in ("planner", "time_limit", "limit", "levels", "domains", "max_atoms", "noise", "workers", "report"):
            v = getattr(self, name)
            if v is not None and not (name == "noise" and v == "fail"):
                out.append((name, f"{v:g}" if isinstance(v, float) else str(v)))
        return out


@dataclass(frozen=True, slots=True)
class ProblemRun:
    """The recognition of one problem: the method's outcome, the goals'
    texts, the true goal's index (None: not given), the method's settings,
    and the observations skipped as noise (with their locations)."""

    outcome: Outcome
    goal_names: tuple[str, ...]
    true_goal: int | None
    config: MethodConfig
    skipped: tuple[str, ...]


def recognize_problem(options: RecognizeOptions) -> ProblemRun:
    """Rank the goals of the one problem ``options`` name (checked first)."""
    options.check()
    if options.dataset is not None:
        raise OptionError("names a dataset: use recognize_dataset", parameter="dataset")
    [config] = options.configs()
    rp = load_recognition_problem(options.domain, options.template, options.goals, options.obs,
                                  prior_path=options.prior, true_goal_path=options.true_goal)
    [out] = run_methods(rp, [config])
    skipped = tuple(f"{o.loc}: {o} matches no ground operator: skipped (`noise` skip)" for o in out.skipped)
    return ProblemRun(out, tuple(str(g) for g in rp.problem.goals), rp.true_goal, config, skipped)


def _names(text: str | None, parameter: str) -> tuple[str, ...] | None:
    if text is None:
        return None
    names = tuple(dict.fromkeys(t.strip() for t in text.split(",") if t.strip()))
    if not names:
        raise OptionError(f"`{parameter}`: give one or more names, comma-separated")
    return names


@dataclass(frozen=True, slots=True)
class DatasetRun:
    """A dataset's recognition: the per-problem results, the methods' settings,
    how many problems an earlier run into the same ``out`` had done, and the
    dataset's path as given."""

    result: DatasetResult
    configs: tuple[MethodConfig, ...]
    resumed: int
    dataset: str


def recognize_dataset(options: RecognizeOptions, *, command_line: str | None = None,
                      progress: bool | None = None) -> DatasetRun:
    """Run every problem of ``options.dataset`` (checked first), writing
    ``out`` and ``report`` as asked.  ``command_line`` is the command the
    report names (default: the :meth:`~RecognizeOptions.report_settings`,
    as ``parameter=value``); a progress bar goes to stderr unless
    ``no_progress`` (or ``progress`` is False)."""
    options.check()
    if options.dataset is None:
        raise OptionError("names no dataset: use recognize_problem", parameter="dataset")
    configs = options.configs()
    if options.report is not None:
        check_output_path(options.report, option="`report`", formats=(".md",))
    levels, domains = _names(options.levels, "levels"), _names(options.domains, "domains")
    dataset = str(options.dataset)
    sources = select(discover(dataset), None, levels, domains)
    if options.max_atoms is not None:
        sources = within_size(sources, options.max_atoms)
    sources = select(sources, options.limit)
    if not sources:
        what = " matching `levels`/`domains`/`max_atoms`" if levels or domains or options.max_atoms else ""
        raise OptionError(f"`dataset` {dataset}: no problem found{what} (directories or .tar.bz2 archives "
                          "holding domain.pddl, template.pddl, hyps.dat, obs.dat, real_hyp.dat)")
    log = ResultsLog(options.out, run_settings(dataset, configs)) if options.out else None
    try:
        names = {s.name for s in sources}
        done = [r for r in log.records if r.name in names] if log else []
        show = not options.no_progress if progress is None else progress
        bar = ProgressBar(len(sources), sys.stderr) if show else None
        with make_engine(options.scheduler, options.workers) as engine:
            result = run_dataset(sources, configs, engine, bar, done, log.append if log else None)
    finally:
        if log is not None:
            log.close()
    if options.out:
        out = Path(options.out)
        write_text(out / "summary.json", dumps(summary_json(result)) + "\n")
        write_text(out / "summary.md", "\n".join(["```"] + summary_text(result) + ["```", "", FOOTNOTE, ""]))
    if options.report:
        if command_line is None:
            command_line = "recognize " + " ".join(f"{k}={v}" for k, v in options.report_settings())
        write_text(options.report, report_markdown(result, configs, command_line,
                                                   "Measured on a shared 2-core machine: seconds are wall time "
                                                   "and noisy.") + "\n")
    return DatasetRun(result, tuple(configs), len(done), dataset)


