"""The ``agr-plan recognize`` subcommand: passive goal recognition.

``agr-plan recognize domain.pddl template.pddl --goals hyps.dat --obs obs.dat``
ranks the candidate goals given the observed actions;
``agr-plan recognize --dataset DIR`` runs a folder of benchmark problems as a
batch job (per-problem results as they finish, a resumable ``out`` folder,
filters, a progress bar, a summary table, optionally the Markdown report
``report``) on an :mod:`agr_plan.engine`.

:class:`RecognizeOptions` holds the options (``cli.py`` builds it from its
flags); ``run(options)`` executes the command and returns the exit code.
Errors are raised as :class:`~agr_plan.errors.AgrError` naming parameters
(:class:`~agr_plan.errors.OptionError`'s ``parameter``, or the parameter in
backticks), for ``cli.py`` to report with its flags.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from agr_plan.engine import check_scheduler, make_engine
from agr_plan.errors import OptionError
from agr_plan.jsonout import dumps
from agr_plan.outfiles import check_output_path, write_text
from agr_plan.recognize.batch import ResultsLog, run_settings
from agr_plan.recognize.dataset import DatasetResult, ProgressBar, discover, run_dataset, select
from agr_plan.recognize.landmark_recognizer import LandmarkScores
from agr_plan.recognize.loader import load_recognition_problem
from agr_plan.recognize.methods import (PARAMETERS, MethodConfig, Outcome, check_applicable, method_names,
                                        parse_methods, run_methods)
from agr_plan.recognize.recognizer import Recognition
from agr_plan.recognize.report import FOOTNOTE, report_markdown, summary_json, summary_text

EXIT_OK = 0


def _unchanged(text: str) -> str:
    return text


@dataclass(frozen=True, slots=True)
class RecognizeOptions:
    """The options of one ``recognize`` run.

    One problem: ``domain`` (the acting agent's domain file), ``template``
    (its problem with the initial state; its ``:goal`` is ignored), ``goals``
    (hyps.dat), ``obs`` (obs.dat), optionally ``prior`` (one weight per goal
    line) and ``true_goal`` (real_hyp.dat, marked in the output).  Or a
    batch: ``dataset`` (a folder of problems, each a directory or .tar.bz2
    with the five files), filtered by ``limit`` (problems per domain and
    level), ``levels`` and ``domains`` (comma-separated names), with results
    in the folder ``out`` (resumable), the Markdown report ``report``, on
    ``workers`` processes of ``scheduler`` (see :mod:`agr_plan.engine`) and a
    progress bar on stderr unless ``no_progress``.

    The methods: ``method`` (one of the registered methods,
    :func:`~agr_plan.recognize.methods.method_names`; with ``dataset``
    several, comma-separated, or ``all``), with the settings the methods
    declare (:data:`~agr_plan.recognize.methods.PARAMETERS`: ``beta``,
    rg2010's rationality; ``threshold``, the landmark methods'; ``planner``,
    rg2010 / rg2009's optimal planner, None: ``builtin``; a setting given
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
    threshold: float = 0.0
    planner: str | None = None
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
        configs = [MethodConfig(m, self.beta, self.threshold, self.planner or "builtin", self.heuristic,
                                self.max_nodes, self.time_limit, self.jobs, self.noise) for m in methods]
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
            check_scheduler(self.scheduler)
        else:
            dataset_only = [f"`{f}`" for f in ("limit", "levels", "domains", "out", "report", "workers")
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
        for name in ("planner", "time_limit", "limit", "levels", "domains", "noise", "workers", "report"):
            v = getattr(self, name)
            if v is not None and not (name == "noise" and v == "fail"):
                out.append((name, f"{v:g}" if isinstance(v, float) else str(v)))
        return out


def run(options: RecognizeOptions, *, name_flags: Callable[[str], str] = _unchanged,
        command_line: str | None = None) -> int:
    """Execute ``agr-plan recognize`` (see the module docstring).
    ``name_flags`` rewrites the parameters a printed note or a recorded
    failure quotes in backticks (``cli.py`` passes the one that names its
    flags); ``command_line`` is the command the dataset report names
    (default: the :meth:`~RecognizeOptions.report_settings`, as
    ``parameter=value``)."""
    options.check()
    if options.dataset is not None:
        return _run_dataset(options, name_flags, command_line)
    [config] = options.configs()
    rp = load_recognition_problem(options.domain, options.template, options.goals, options.obs,
                                  prior_path=options.prior, true_goal_path=options.true_goal)
    [out] = run_methods(rp, [config])
    for o in out.skipped:
        print(name_flags(f"  note: {o.loc}: {o} matches no ground operator: skipped (`noise` skip)"),
              file=sys.stderr if options.json else sys.stdout)
    names = [str(g) for g in rp.problem.goals]
    if options.json:
        print(dumps(_json_goals(out, names, rp.true_goal)))
    else:
        _print_text(out, names, options, rp.true_goal, config)
    return EXIT_OK


def _cost(x: float) -> str:
    if x == math.inf:
        return "inf"
    return str(int(x)) if float(x).is_integer() else f"{x:.4g}"


def _json_goals(out: Outcome, names: list[str], true_goal: int | None) -> list[dict]:
    rows = []
    for rank, k in enumerate(out.ranking, start=1):
        if isinstance(out.detail, Recognition):
            d = out.detail.goals[k].as_json()
        else:
            sc = out.detail
            assert isinstance(sc, LandmarkScores)
            d = {"goal": names[k], "score": sc.scores[k], "landmarks": sc.landmarks[k], "achieved": sc.achieved[k],
                 "reachable": sc.reachable[k], "index": k}
        d.update(rank=rank, top=k in out.top)
        if true_goal is not None:
            d["true"] = k == true_goal
        rows.append(d)
    return rows


def _planner_label(rec: Recognition, config: MethodConfig) -> str:
    fixed = config.spec.fixed_planner
    if fixed is not None:
        return f"{fixed['planner']} ({fixed['search']})" if "search" in fixed else str(fixed["planner"])
    if rec.planner == "builtin":
        used = sorted({"hmax" if rec.embedded.has_conditional_effects else config.heuristic})
        return f"builtin A* ({'/'.join(used)})"
    return "fast-downward"


def _print_text(out: Outcome, names: list[str], options: RecognizeOptions, true_goal: int | None,
                config: MethodConfig) -> None:
    files = f"{options.domain}" + (f" + {options.template}" if options.template else "")
    n_obs = out.n_observations
    rec = out.detail
    settings = "".join(f", {p} {getattr(config, p):g}" for p in config.spec.parameters if p != "planner")
    how = config.method + settings
    if isinstance(rec, Recognition):
        how += f", planner {_planner_label(rec, config)}"
    print(f"recognize: {files}: {len(names)} goals, {n_obs} observation{'s' * (n_obs != 1)}; {how}")
    if isinstance(rec, Recognition):
        if not rec.posterior.explained:
            print("  note: no goal explains the observations (every likelihood is 0): the posterior is the prior")
        print(f"  {'rank':>4}  {'P(G|O)':>8}  {'c(G,O)':>7}  {'c(G,-O)':>7}  goal")
        for rank, g in enumerate(rec.ranked, start=1):
            mark = " *" if g.index == true_goal else ""
            print(f"  {rank:>4}  {g.probability:8.4f}  {_cost(g.cost_with):>7}  {_cost(g.cost_without):>7}  "
                  f"{g.goal}{mark}")
    else:
        assert isinstance(rec, LandmarkScores)
        print(f"  {'rank':>4}  {'score':>8}  {'achieved':>9}  goal")
        for rank, k in enumerate(out.ranking, start=1):
            mark = " *" if k == true_goal else ""
            got = f"{rec.achieved[k]}/{rec.landmarks[k]}" if rec.reachable[k] else "unreachable"
            print(f"  {rank:>4}  {rec.scores[k]:8.4f}  {got:>9}  {names[k]}{mark}")
    top = out.top
    print(f"  top-ranked: {len(top)} goal{'s' * (len(top) != 1)} ("
          + ", ".join(f"#{k + 1}" for k in top) + " in the goals file's order)")
    if true_goal is not None:
        where = "among the top-ranked" if true_goal in top else "not among the top-ranked"
        print(f"  true goal (*): rank {out.ranking.index(true_goal) + 1}, {where}")
    if isinstance(rec, Recognition):
        expanded = sum(g.expanded for g in rec.goals)
        nodes = f", {expanded} nodes expanded" if expanded else ""
        print("  time: " + ", ".join(f"{k} {v:.3f} s" for k, v in rec.timings.items()) + nodes)
        print("  c(G,-O): the cost of a plan for G that does NOT embed the observations"
              + f" ({config.spec.costs})")
    else:
        print(f"  time: {out.seconds:.3f} s; achieved: the goal's fact landmarks the observations show achieved")


def _names(text: str | None, parameter: str) -> tuple[str, ...] | None:
    if text is None:
        return None
    names = tuple(dict.fromkeys(t.strip() for t in text.split(",") if t.strip()))
    if not names:
        raise OptionError(f"`{parameter}`: give one or more names, comma-separated")
    return names


def _run_dataset(options: RecognizeOptions, name_flags: Callable[[str], str], command_line: str | None) -> int:
    configs = options.configs()
    if options.report is not None:
        check_output_path(options.report, option="`report`", formats=(".md",))
    levels, domains = _names(options.levels, "levels"), _names(options.domains, "domains")
    dataset = str(options.dataset)
    sources = select(discover(dataset), options.limit, levels, domains)
    if not sources:
        what = " matching `levels`/`domains`" if levels or domains else ""
        raise OptionError(f"`dataset` {dataset}: no problem found{what} (directories or .tar.bz2 archives "
                          "holding domain.pddl, template.pddl, hyps.dat, obs.dat, real_hyp.dat)")
    log = ResultsLog(options.out, run_settings(dataset, configs)) if options.out else None
    try:
        names = {s.name for s in sources}
        done = [r for r in log.records if r.name in names] if log else []
        progress = None if options.no_progress else ProgressBar(len(sources), sys.stderr)
        with make_engine(options.scheduler, options.workers) as engine:
            result = run_dataset(sources, configs, engine, progress, done, log.append if log else None)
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
    if options.json:
        print(dumps({"dataset": dataset, "methods": [c.label for c in configs],
                     "summary": summary_json(result), "problems": [r.as_json() for r in result.records]}))
        return EXIT_OK
    _print_summary(options, result, configs, len(done), name_flags)
    return EXIT_OK


def _print_summary(options: RecognizeOptions, result: DatasetResult, configs: list[MethodConfig],
                   resumed: int, name_flags: Callable[[str], str]) -> None:
    again = f" ({resumed} from an earlier run in {options.out})" if resumed else ""
    print(name_flags(f"recognize `dataset` {options.dataset}: {len(result.records)} problems{again}; ")
          + ", ".join(c.label for c in configs) + (f"; noise {options.noise}" if options.noise != "fail" else ""))
    for line in summary_text(result):
        print(line)
    print("  " + FOOTNOTE.replace("; top-hit", ";\n  top-hit"))
    for r in result.records:
        if r.error is not None:
            print(f"  failed: {r.name}: {name_flags(r.error)}")
        for m in r.results:
            if m.error is not None:
                print(f"  failed: {r.name} ({m.method}): {name_flags(m.error)}")
        if r.skipped:
            print(f"  skipped observations: {r.name}: " + "; ".join(r.skipped))
    if options.out:
        print(f"  results: {options.out}/results.jsonl, {options.out}/summary.md")
    if options.report:
        print(f"  report: {options.report}")
