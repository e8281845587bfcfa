"""The ``agr-plan recognize`` subcommand: passive goal recognition.

``agr-plan recognize domain.pddl template.pddl --goals hyps.dat --obs obs.dat``
ranks the candidate goals given the observed actions;
``agr-plan recognize --dataset DIR`` runs a folder of benchmark problems and
reports accuracy, spread and time.  ``add_parser`` registers the subcommand,
``run`` executes it and returns the exit code; errors are raised as
:class:`~agr_plan.errors.AgrError` for ``cli.py`` to report.
"""

from __future__ import annotations

import argparse
import math
import sys

from agr_plan.errors import OptionError
from agr_plan.jsonout import dumps
from agr_plan.recognize.dataset import ProgressBar, discover, run_dataset
from agr_plan.recognize.heuristics import HEURISTICS
from agr_plan.recognize.loader import load_recognition_problem
from agr_plan.recognize.planners import PLANNERS, make_planner
from agr_plan.recognize.posterior import METHODS, check_beta
from agr_plan.recognize.recognizer import Recognition, recognize

EXIT_OK = 0


def add_parser(subparsers) -> None:
    """Add ``recognize`` to an argparse subparsers object (its
    ``parser_class`` is used as given)."""
    p = subparsers.add_parser(
        "recognize", help="passive goal recognition as planning (Ramirez & Geffner) on benchmark files",
        description="Rank candidate goals given observed actions: c(G,O) and c(G,not O) by optimal planning "
                    "on the task with the observations compiled in, then P(G|O).")
    p.add_argument("domain", nargs="?", help="the acting agent's domain (domain.pddl)")
    p.add_argument("template", nargs="?",
                   help="its problem with the initial state (template.pddl; its :goal is ignored)")
    p.add_argument("--goals", help="candidate goals, one per line (hyps.dat)")
    p.add_argument("--obs", help="observed actions, one per line (obs.dat)")
    p.add_argument("--prior", help="goal prior: one weight per goal line (default uniform)")
    p.add_argument("--true-goal", help="the true goal (real_hyp.dat), marked in the output")
    p.add_argument("--method", default="rg2010", choices=METHODS,
                   help="rg2010: P(O|G) from the cost difference (default); rg2009: goals with an optimal "
                        "plan compatible with O")
    p.add_argument("--beta", type=float, default=1.0, help="rationality of rg2010's likelihood (default 1.0)")
    p.add_argument("--planner", default="builtin", choices=tuple(PLANNERS),
                   help="optimal planner: builtin A* or fast-downward (pip install up-fast-downward)")
    p.add_argument("--heuristic", default="lmcut", choices=HEURISTICS,
                   help="builtin A* heuristic (default lmcut; hmax is used when actions have "
                        "conditional effects)")
    p.add_argument("--max-nodes", type=int, default=200_000,
                   help="builtin A*: node expansions per search before giving up (default 200000)")
    p.add_argument("--time-limit", type=float, help="seconds per planner call")
    p.add_argument("--jobs", type=int, default=1, help="fast-downward calls run in parallel (default 1)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument("--dataset", metavar="DIR",
                   help="run every problem (a directory or .tar.bz2 with the five benchmark files) under DIR")
    p.add_argument("--limit", type=int, help="--dataset: run only the first N problems")
    p.add_argument("--no-progress", action="store_true", help="--dataset: no progress bar on stderr")


def _cost(x: float) -> str:
    if x == math.inf:
        return "inf"
    return str(int(x)) if float(x).is_integer() else f"{x:.4g}"


def _planner(args: argparse.Namespace):
    check_beta(args.beta)
    return make_planner(args.planner, heuristic=args.heuristic, max_nodes=args.max_nodes,
                        time_limit=args.time_limit, jobs=args.jobs)


def _planner_label(planner) -> str:
    if planner.name == "builtin":
        used = sorted(planner.used_heuristics) or [planner.heuristic]
        return f"builtin A* ({'/'.join(used)})"
    return "fast-downward"


def run(args: argparse.Namespace) -> int:
    """Execute ``agr-plan recognize`` (see the module docstring)."""
    if args.dataset is not None:
        given = [f for f, v in (("domain", args.domain), ("template", args.template), ("--goals", args.goals),
                                ("--obs", args.obs), ("--prior", args.prior), ("--true-goal", args.true_goal))
                 if v is not None]
        if given:
            raise OptionError(f"--dataset reads every problem's own files: do not give {', '.join(given)}")
        return _run_dataset(args)
    if args.limit is not None or args.no_progress:
        raise OptionError("--limit and --no-progress only apply with --dataset")
    missing = [f for f, v in (("domain.pddl", args.domain), ("--goals", args.goals), ("--obs", args.obs))
               if v is None]
    if missing:
        raise OptionError(f"recognize needs {', '.join(missing)} (or --dataset DIR)")
    planner = _planner(args)
    rp = load_recognition_problem(args.domain, args.template, args.goals, args.obs, prior_path=args.prior,
                                  true_goal_path=args.true_goal)
    rec = recognize(rp, planner, args.method, args.beta)
    if args.json:
        print(dumps(_json_goals(rec, rp.true_goal)))
    else:
        _print_text(rec, args, rp.true_goal, _planner_label(planner))
    return EXIT_OK


def _json_goals(rec: Recognition, true_goal: int | None) -> list[dict]:
    out = []
    for rank, g in enumerate(rec.ranked, start=1):
        d = g.as_json()
        d.update(rank=rank, top=g.index in rec.top)
        if true_goal is not None:
            d["true"] = g.index == true_goal
        out.append(d)
    return out


def _print_text(rec: Recognition, args: argparse.Namespace, true_goal: int | None, planner: str) -> None:
    files = args.domain + (f" + {args.template}" if args.template else "")
    beta = f", beta {args.beta:g}" if rec.method == "rg2010" else ""
    n_obs = rec.embedded.n_observations
    print(f"recognize: {files}: {len(rec.goals)} goals, {n_obs} observation{'s' * (n_obs != 1)}; "
          f"{rec.method}{beta}, planner {planner}")
    for i in rec.embedded.unmatched:
        o = rec.embedded.observations[i]
        print(f"  note: {o.loc}: {o} is never applicable from the initial state: no plan embeds O")
    if not rec.posterior.explained:
        print("  note: no goal explains the observations (every likelihood is 0): the posterior is the prior")
    print(f"  {'rank':>4}  {'P(G|O)':>8}  {'c(G,O)':>7}  {'c(G,-O)':>7}  goal")
    for rank, g in enumerate(rec.ranked, start=1):
        mark = " *" if g.index == true_goal else ""
        print(f"  {rank:>4}  {g.probability:8.4f}  {_cost(g.cost_with):>7}  {_cost(g.cost_without):>7}  "
              f"{g.goal}{mark}")
    top = rec.top
    print(f"  top-ranked: {len(top)} goal{'s' * (len(top) != 1)} ("
          + ", ".join(f"#{k + 1}" for k in top) + " in the goals file's order)")
    if true_goal is not None:
        where = "among the top-ranked" if true_goal in top else "not among the top-ranked"
        rank = rec.posterior.ranking.index(true_goal) + 1
        print(f"  true goal (*): rank {rank}, {where}")
    expanded = sum(g.expanded for g in rec.goals)
    nodes = f", {expanded} nodes expanded" if expanded else ""
    print("  time: " + ", ".join(f"{k} {v:.3f} s" for k, v in rec.timings.items()) + nodes)
    print("  c(G,-O): the optimal cost of a plan for G that does NOT embed the observations")


def _run_dataset(args: argparse.Namespace) -> int:
    if args.limit is not None and args.limit <= 0:
        raise OptionError(f"--limit must be positive, got {args.limit}")
    planner = _planner(args)
    sources = discover(args.dataset)
    if args.limit is not None:
        sources = sources[:args.limit]
    if not sources:
        raise OptionError(f"--dataset {args.dataset}: no problem found (directories or .tar.bz2 archives "
                          "holding domain.pddl, template.pddl, hyps.dat, obs.dat, real_hyp.dat)")
    progress = None if args.no_progress else ProgressBar(len(sources), sys.stderr)
    result = run_dataset(sources, planner, args.method, args.beta, progress)
    summary, groups = result.summary, result.groups()
    if args.json:
        print(dumps({"dataset": args.dataset, "method": args.method, "beta": args.beta,
                     "planner": args.planner, "summary": summary.as_json(),
                     "groups": {k: v.as_json() for k, v in groups.items()},
                     "problems": [s.as_json() for s in result.scores]}))
        return EXIT_OK
    beta = f", beta {args.beta:g}" if args.method == "rg2010" else ""
    print(f"recognize --dataset {args.dataset}: {len(sources)} problems; {args.method}{beta}, "
          f"planner {_planner_label(planner)}")
    print(f"  {'group':<12} {'problems':>8} {'failed':>6} {'accuracy':>8} {'top-hit':>7} {'spread':>6} "
          f"{'s/problem':>9}")
    rows = list(groups.items()) + ([("all", summary)] if len(groups) > 1 else [])
    for name, s in rows:
        print(f"  {name:<12} {s.problems:>8} {s.failed:>6} {s.accuracy:>8.3f} {s.top_hit_rate:>7.3f} "
              f"{s.mean_spread:>6.2f} {s.mean_seconds:>9.2f}")
    print("  accuracy: the true goal among the top-ranked goals, a tie of k goals counting 1/k; "
          "top-hit: any tie containing it counts 1;")
    print("  spread: the mean number of top-ranked goals; s/problem: wall time per solved problem")
    for s in result.scores:
        if s.error is not None:
            print(f"  failed: {s.name}: {s.error}")
    return EXIT_OK
