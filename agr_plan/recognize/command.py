"""The ``agr-plan recognize`` subcommand: passive goal recognition.

``agr-plan recognize domain.pddl template.pddl --goals hyps.dat --obs obs.dat``
ranks the candidate goals given the observed actions;
``agr-plan recognize --dataset DIR`` runs a folder of benchmark problems as a
batch job (per-problem results as they finish, resumable ``--out DIR``,
filters, a progress bar, a summary table, optionally the Markdown report
``--report FILE``) on an :mod:`agr_plan.engine`.  ``add_parser`` registers
the subcommand, ``run`` executes it and returns the exit code; errors are
raised as :class:`~agr_plan.errors.AgrError` for ``cli.py`` to report.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from agr_plan.engine import check_scheduler, make_engine
from agr_plan.errors import OptionError
from agr_plan.jsonout import dumps
from agr_plan.outfiles import check_output_path, write_text
from agr_plan.recognize.batch import ResultsLog, run_settings
from agr_plan.recognize.dataset import DatasetResult, ProgressBar, discover, run_dataset, select
from agr_plan.recognize.heuristics import HEURISTICS
from agr_plan.recognize.landmark_recognizer import LANDMARK_METHODS, LandmarkScores
from agr_plan.recognize.loader import load_recognition_problem
from agr_plan.recognize.methods import METHODS, PLANNER_METHODS, MethodConfig, Outcome, parse_methods, run_methods
from agr_plan.recognize.noise import NOISE_POLICIES
from agr_plan.recognize.planners import PLANNERS
from agr_plan.recognize.recognizer import Recognition
from agr_plan.recognize.report import FOOTNOTE, report_markdown, summary_json, summary_text

EXIT_OK = 0


def add_parser(subparsers) -> None:
    """Add ``recognize`` to an argparse subparsers object (its
    ``parser_class`` is used as given)."""
    p = subparsers.add_parser(
        "recognize", help="passive goal recognition (Ramirez & Geffner; landmarks) on benchmark files",
        description="Rank candidate goals given observed actions: by optimal (or LAMA) planning on the task with "
                    "the observations compiled in (rg2010, rg2009, rg2010-lama), or by landmarks (no planner).")
    p.add_argument("domain", nargs="?", help="the acting agent's domain (domain.pddl)")
    p.add_argument("template", nargs="?",
                   help="its problem with the initial state (template.pddl; its :goal is ignored)")
    p.add_argument("--goals", help="candidate goals, one per line (hyps.dat)")
    p.add_argument("--obs", help="observed actions, one per line (obs.dat)")
    p.add_argument("--prior", help="goal prior: one weight per goal line (default uniform)")
    p.add_argument("--true-goal", help="the true goal (real_hyp.dat), marked in the output")
    p.add_argument("--method", default="rg2010", metavar="|".join(METHODS),
                   help="rg2010: P(O|G) from the cost difference (default); rg2009: goals with an optimal plan "
                        "compatible with O; rg2010-lama: rg2010 on LAMA's costs (approximate); landmarks-gc / "
                        "landmarks-uniq: goal completion / landmark uniqueness.  With --dataset: several, "
                        "comma-separated, or all")
    p.add_argument("--beta", type=float, default=1.0, help="rationality of rg2010's likelihood (default 1.0)")
    p.add_argument("--threshold", type=float, default=0.0,
                   help="landmark methods: recognise the goals scoring at least the best minus this (default 0)")
    p.add_argument("--planner", choices=tuple(PLANNERS),
                   help="rg2010 / rg2009's optimal planner: builtin A* (default) or fast-downward "
                        "(pip install up-fast-downward)")
    p.add_argument("--heuristic", default="lmcut", choices=HEURISTICS,
                   help="builtin A* heuristic (default lmcut; hmax is used when actions have "
                        "conditional effects)")
    p.add_argument("--max-nodes", type=int, default=200_000,
                   help="builtin A*: node expansions per search before giving up (default 200000)")
    p.add_argument("--time-limit", type=float, help="seconds per planner call")
    p.add_argument("--jobs", type=int, default=1, help="fast-downward calls run in parallel (default 1)")
    p.add_argument("--noise", default="fail", choices=NOISE_POLICIES,
                   help="an observation that matches no ground operator: fail (an error, the default) or "
                        "skip (drop it, and say so)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument("--dataset", metavar="DIR",
                   help="run every problem (a directory or .tar.bz2 with the five benchmark files) under DIR")
    p.add_argument("--limit", type=int,
                   help="--dataset: at most N problems per domain and level, evenly spaced in natural order")
    p.add_argument("--levels", help="--dataset: only these levels (folders holding the problems), e.g. 30,100")
    p.add_argument("--domains", help="--dataset: only these domains (folders above the levels), comma-separated")
    p.add_argument("--out", metavar="DIR",
                   help="--dataset: write results.jsonl (one line per problem as it finishes), run.json and "
                        "summary.md/json to DIR; a run into the same DIR resumes, skipping problems done")
    p.add_argument("--report", metavar="FILE.md", help="--dataset: write the Markdown report of the run")
    p.add_argument("--workers", type=int, help="--dataset: problems run in parallel (default: the cores, at most 8)")
    p.add_argument("--scheduler", default="local", metavar="local|processes|tcp://HOST:PORT",
                   help="--dataset: where problems run (see agr-plan evaluate --help; default local)")
    p.add_argument("--no-progress", action="store_true", help="--dataset: no progress bar on stderr")


def _cost(x: float) -> str:
    if x == math.inf:
        return "inf"
    return str(int(x)) if float(x).is_integer() else f"{x:.4g}"


def _configs(args: argparse.Namespace, methods: tuple[str, ...]) -> list[MethodConfig]:
    if args.planner is not None and not set(methods) & set(PLANNER_METHODS):
        raise OptionError(f"--planner applies to {' and '.join(PLANNER_METHODS)} only "
                          f"({'rg2010-lama always runs Fast Downward; ' if 'rg2010-lama' in methods else ''}"
                          "the landmark methods run no planner)")
    if args.threshold != 0 and not set(methods) & set(LANDMARK_METHODS):
        raise OptionError(f"--threshold applies to {' and '.join(LANDMARK_METHODS)} only")
    if args.beta != 1.0 and not set(methods) & {"rg2010", "rg2010-lama"}:
        raise OptionError("--beta applies to rg2010 and rg2010-lama only")
    configs = [MethodConfig(m, args.beta, args.threshold, args.planner or "builtin", args.heuristic, args.max_nodes,
                            args.time_limit, args.jobs, args.noise) for m in methods]
    for c in configs:
        c.check()
    return configs


def run(args: argparse.Namespace) -> int:
    """Execute ``agr-plan recognize`` (see the module docstring)."""
    if args.dataset is not None:
        given = [f for f, v in (("domain", args.domain), ("template", args.template), ("--goals", args.goals),
                                ("--obs", args.obs), ("--prior", args.prior), ("--true-goal", args.true_goal))
                 if v is not None]
        if given:
            raise OptionError(f"--dataset reads every problem's own files: do not give {', '.join(given)}")
        return _run_dataset(args)
    dataset_only = [f for f, v in (("--limit", args.limit), ("--levels", args.levels), ("--domains", args.domains),
                                   ("--out", args.out), ("--report", args.report), ("--workers", args.workers))
                    if v is not None] + (["--no-progress"] if args.no_progress else [])
    if dataset_only:
        raise OptionError(f"{', '.join(dataset_only)} only apply with --dataset")
    missing = [f for f, v in (("domain.pddl", args.domain), ("--goals", args.goals), ("--obs", args.obs))
               if v is None]
    if missing:
        raise OptionError(f"recognize needs {', '.join(missing)} (or --dataset DIR)")
    methods = parse_methods(args.method)
    if len(methods) != 1:
        raise OptionError("one --method for a single problem (several only with --dataset)")
    [config] = _configs(args, methods)
    rp = load_recognition_problem(args.domain, args.template, args.goals, args.obs, prior_path=args.prior,
                                  true_goal_path=args.true_goal)
    [out] = run_methods(rp, [config])
    for o in out.skipped:
        print(f"  note: {o.loc}: {o} matches no ground operator: skipped (--noise skip)",
              file=sys.stderr if args.json else sys.stdout)
    names = [str(g) for g in rp.problem.goals]
    if args.json:
        print(dumps(_json_goals(out, names, rp.true_goal)))
    else:
        _print_text(out, names, args, rp.true_goal, config)
    return EXIT_OK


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
    if config.method == "rg2010-lama":
        return "fast-downward (lama-first)"
    if rec.planner == "builtin":
        used = sorted({"hmax" if rec.embedded.has_conditional_effects else config.heuristic})
        return f"builtin A* ({'/'.join(used)})"
    return "fast-downward"


def _print_text(out: Outcome, names: list[str], args: argparse.Namespace, true_goal: int | None,
                config: MethodConfig) -> None:
    files = args.domain + (f" + {args.template}" if args.template else "")
    n_obs = out.n_observations
    rec = out.detail
    if isinstance(rec, Recognition):
        beta = f", beta {args.beta:g}" if config.method in ("rg2010", "rg2010-lama") else ""
        how = f"{config.method}{beta}, planner {_planner_label(rec, config)}"
    else:
        how = f"{config.method}, threshold {config.threshold:g}"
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
              + (" (LAMA's first plans: upper bounds)" if config.method == "rg2010-lama" else " (optimal)"))
    else:
        print(f"  time: {out.seconds:.3f} s; achieved: the goal's fact landmarks the observations show achieved")


def _names(text: str | None, option: str) -> tuple[str, ...] | None:
    if text is None:
        return None
    names = tuple(dict.fromkeys(t.strip() for t in text.split(",") if t.strip()))
    if not names:
        raise OptionError(f"{option}: give one or more names, comma-separated")
    return names


def _command_line(args: argparse.Namespace, methods: tuple[str, ...]) -> str:
    """The command as the report shows it (the dataset folder by name only)."""
    parts = ["agr-plan recognize", f"--dataset {Path(args.dataset).resolve().name}",
             f"--method {','.join(methods) if len(methods) < len(METHODS) else 'all'}"]
    for flag, v in (("--planner", args.planner), ("--time-limit", args.time_limit), ("--limit", args.limit),
                    ("--levels", args.levels), ("--domains", args.domains), ("--noise", args.noise),
                    ("--workers", args.workers), ("--report", args.report)):
        if v is not None and not (flag == "--noise" and v == "fail"):
            parts.append(f"{flag} {v:g}" if isinstance(v, float) else f"{flag} {v}")
    return " ".join(parts)


def _run_dataset(args: argparse.Namespace) -> int:
    if args.limit is not None and args.limit <= 0:
        raise OptionError(f"--limit must be positive, got {args.limit}")
    check_scheduler(args.scheduler)
    methods = parse_methods(args.method)
    configs = _configs(args, methods)
    if args.report is not None:
        check_output_path(args.report, option="--report", formats=(".md",))
    levels, domains = _names(args.levels, "--levels"), _names(args.domains, "--domains")
    sources = select(discover(args.dataset), args.limit, levels, domains)
    if not sources:
        what = " matching --levels/--domains" if levels or domains else ""
        raise OptionError(f"--dataset {args.dataset}: no problem found{what} (directories or .tar.bz2 archives "
                          "holding domain.pddl, template.pddl, hyps.dat, obs.dat, real_hyp.dat)")
    log = ResultsLog(args.out, run_settings(args.dataset, configs)) if args.out else None
    try:
        names = {s.name for s in sources}
        done = [r for r in log.records if r.name in names] if log else []
        progress = None if args.no_progress else ProgressBar(len(sources), sys.stderr)
        with make_engine(args.scheduler, args.workers) as engine:
            result = run_dataset(sources, configs, engine, progress, done, log.append if log else None)
    finally:
        if log is not None:
            log.close()
    if args.out:
        out = Path(args.out)
        write_text(out / "summary.json", dumps(summary_json(result)) + "\n")
        write_text(out / "summary.md", "\n".join(["```"] + summary_text(result) + ["```", "", FOOTNOTE, ""]))
    if args.report:
        write_text(args.report, report_markdown(result, configs, _command_line(args, methods),
                                                "Measured on a shared 2-core machine: seconds are wall time and "
                                                "noisy.") + "\n")
    if args.json:
        print(dumps({"dataset": args.dataset, "methods": [c.label for c in configs],
                     "summary": summary_json(result), "problems": [r.as_json() for r in result.records]}))
        return EXIT_OK
    _print_summary(args, result, configs, len(done))
    return EXIT_OK


def _print_summary(args: argparse.Namespace, result: DatasetResult, configs: list[MethodConfig],
                   resumed: int) -> None:
    again = f" ({resumed} from an earlier run in {args.out})" if resumed else ""
    print(f"recognize --dataset {args.dataset}: {len(result.records)} problems{again}; "
          + ", ".join(c.label for c in configs) + (f"; noise {args.noise}" if args.noise != "fail" else ""))
    for line in summary_text(result):
        print(line)
    print("  " + FOOTNOTE.replace("; top-hit", ";\n  top-hit"))
    for r in result.records:
        if r.error is not None:
            print(f"  failed: {r.name}: {r.error}")
        for m in r.results:
            if m.error is not None:
                print(f"  failed: {r.name} ({m.method}): {m.error}")
        if r.skipped:
            print(f"  skipped observations: {r.name}: " + "; ".join(r.skipped))
    if args.out:
        print(f"  results: {args.out}/results.jsonl, {args.out}/summary.md")
    if args.report:
        print(f"  report: {args.report}")
