"""``agr-plan recognize``: passive goal recognition (Ramírez & Geffner;
landmarks; operator counting) on benchmark files, one problem or a dataset."""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from typing import Callable

from agr_plan.commands.exits import BUDGET, INPUT, OK
from agr_plan.commands.flags import FlagNames
from agr_plan.jsonout import dumps
from agr_plan.recognize.dataset import SMALL_ATOMS, DatasetResult
from agr_plan.recognize.heuristics import HEURISTICS
from agr_plan.recognize.landmark_recognizer import LandmarkScores
from agr_plan.recognize.methods import PARAMETERS, RECOGNITION_METHODS, MethodConfig, Outcome, method_names
from agr_plan.recognize.noise import NOISE_POLICIES
from agr_plan.recognize.operator_counting import LPScores
from agr_plan.recognize.planners import PLANNERS
from agr_plan.recognize.recognizer import Recognition
from agr_plan.recognize.report import FOOTNOTE, summary_json, summary_text
from agr_plan.recognize.run import RecognizeOptions, recognize_dataset, recognize_problem

NAME = "recognize"
HELP = "passive goal recognition (Ramirez & Geffner; landmarks; operator counting) on benchmark files"


def add_parser(sub) -> None:
    p = sub.add_parser(
        NAME, help=HELP,
        description="Rank candidate goals given observed actions: by optimal (or LAMA) planning on the task with "
                    "the observations compiled in (rg2010, rg2009, rg2010-lama), by landmarks (no planner), or by "
                    "operator-counting linear programs (lp, no planner).")
    p.add_argument("domain", nargs="?", help="the acting agent's domain (domain.pddl)")
    p.add_argument("template", nargs="?",
                   help="its problem with the initial state (template.pddl; its :goal is ignored)")
    p.add_argument("--goals", help="candidate goals, one per line (hyps.dat)")
    p.add_argument("--obs", help="observed actions, one per line (obs.dat)")
    p.add_argument("--prior", help="goal prior: one weight per goal line (default uniform)")
    p.add_argument("--true-goal", help="the true goal (real_hyp.dat), marked in the output")
    p.add_argument("--method", default="rg2010", metavar="|".join(method_names()),
                   help="; ".join(f"{m.name}: {m.description}" for m in RECOGNITION_METHODS.values())
                        + " (default rg2010).  With --dataset: several, comma-separated, or all")
    p.add_argument("--beta", type=float, default=1.0, help="rationality of rg2010's likelihood (default 1.0)")
    p.add_argument("--threshold", type=float, default=0.0,
                   help="landmark methods: recognise the goals scoring at least the best minus this (default 0)")
    for name in ("margin", "constraints", "score", "tolerance", "penalty"):
        d = PARAMETERS[name]
        p.add_argument(d.flag_name, type=d.kind, default=d.default, choices=d.choices() if d.choices else None,
                       help=f"{d.help} (default {d.default})")
    p.add_argument("--planner", choices=tuple(PLANNERS),
                   help="rg2010 / rg2009's optimal planner: builtin A* (the default, because it needs nothing "
                        "installed: exact, but slow beyond small tasks) or fast-downward "
                        "(pip install up-fast-downward; use it for benchmark runs)")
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
    p.add_argument("--max-atoms", type=int, metavar="N",
                   help="--dataset: only problems whose grounded task has at most N atoms (before --limit); "
                        f"{SMALL_ATOMS} keeps the benchmarks' small problems, the instance sizes of Ramirez & "
                        "Geffner's original sets")
    p.add_argument("--out", metavar="DIR",
                   help="--dataset: write results.jsonl (one line per problem as it finishes), run.json and "
                        "summary.md/json to DIR; a run into the same DIR resumes, skipping problems done")
    p.add_argument("--report", metavar="FILE.md", help="--dataset: write the Markdown report of the run")
    p.add_argument("--workers", type=int, help="--dataset: problems run in parallel (default: the cores, at most 8)")
    p.add_argument("--scheduler", default="local", metavar="local|processes|tcp://HOST:PORT",
                   help="--dataset: where problems run (see agr-plan evaluate --help; default local)")
    p.add_argument("--no-progress", action="store_true", help="--dataset: no progress bar on stderr")


def run(args: argparse.Namespace, names: FlagNames) -> int:
    options = RecognizeOptions(**{f.name: getattr(args, f.name) for f in dataclasses.fields(RecognizeOptions)})
    options.check()
    if options.dataset is not None:
        command_line = None
        if options.report is not None:
            command_line = " ".join(["agr-plan recognize"] + [f"{names.flag(k)} {v}"
                                                              for k, v in options.report_settings()])
        run = recognize_dataset(options, command_line=command_line)
        failed = _failed(run.result)
        records = run.result.records
        tally = f"{len(records) - len(failed)} of {len(records)} problems recognised" + (
            f"; {len(failed)} failed: " + ", ".join(failed[:5]) + (", ..." if len(failed) > 5 else "")
            if failed else "")
        if options.json:
            print(dumps({"dataset": run.dataset, "methods": [c.label for c in run.configs],
                         "summary": summary_json(run.result), "recognised": len(records) - len(failed),
                         "failed": failed, "problems": [r.as_json() for r in records]}))
        else:
            _print_summary(options, run.result, list(run.configs), run.resumed, names.name_flags)
            print(f"  {tally}")
        if records and len(failed) == len(records):  # nothing recognised
            print(f"agr-plan: error: recognize `dataset` {options.dataset}: {tally}", file=sys.stderr)
            # no problem could be read: the input is at fault; else methods ran and failed (a limit, mostly)
            return INPUT if all(r.error is not None for r in records) else BUDGET
        return OK
    one = recognize_problem(options)
    for note in one.skipped:
        print(names.name_flags(f"  note: {note}"), file=sys.stderr if options.json else sys.stdout)
    goal_names = list(one.goal_names)
    if options.json:
        print(dumps(_json_goals(one.outcome, goal_names, one.true_goal)))
    else:
        _print_text(one.outcome, goal_names, options, one.true_goal, one.config)
    return OK


def _failed(result: DatasetResult) -> list[str]:
    """Names of the problems no method recognised (unreadable, or every
    method failed on them), in the run's order."""
    return [r.name for r in result.records
            if r.error is not None or not r.results or all(m.error is not None for m in r.results)]


def _setting(value: object) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _cost(x: float, exact: bool = True) -> str:
    """A cost for the tables; ``>=`` marks a proven lower bound."""
    if x == math.inf:
        return "inf"
    text = str(int(x)) if float(x).is_integer() else f"{x:.4g}"
    return text if exact else f">={text}"


def _json_goals(out: Outcome, names: list[str], true_goal: int | None) -> list[dict]:
    rows = []
    for rank, k in enumerate(out.ranking, start=1):
        if isinstance(out.detail, Recognition):
            d = out.detail.goals[k].as_json()
        elif isinstance(out.detail, LPScores):
            sc = out.detail
            d = {"goal": names[k], "score": sc.scores[k], "h": sc.h[k], "h_obs": sc.h_obs[k],
                 "landmarks": sc.landmarks[k], "index": k}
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
    settings = "".join(f", {p} {_setting(getattr(config, p))}" for p in config.spec.parameters if p != "planner")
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
            print(f"  {rank:>4}  {g.probability:8.4f}  {_cost(g.cost_with, g.with_exact):>7}  "
                  f"{_cost(g.cost_without, g.without_exact):>7}  "
                  f"{g.goal}{mark}")
    elif isinstance(rec, LPScores):
        print(f"  {'rank':>4}  {rec.score:>8}  {'h_O':>8}  {'h':>8}  goal")
        for rank, k in enumerate(out.ranking, start=1):
            mark = " *" if k == true_goal else ""
            print(f"  {rank:>4}  {_cost(rec.scores[k]):>8}  {_cost(rec.h_obs[k]):>8}  {_cost(rec.h[k]):>8}  "
                  f"{names[k]}{mark}")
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
        if not all(g.with_exact and g.without_exact for g in rec.goals):
            print("  >=: a proven lower bound: rg2009 needs only whether c(G,O) = c(G), and stops planning "
                  "once that is settled; a search stopped by its time or node limit, or past rg2010's margin, "
                  "gives the f-layer its A* had reached")
            loose = [(rank, g) for rank, g in enumerate(rec.ranked, start=1)
                     if g.probability_bounds is not None and g.probability_bounds[0] != g.probability_bounds[1]]
            if loose:
                shown = [(rank, g.probability_bounds) for rank, g in loose if g.probability_bounds[1] >= 1e-4]
                rest = [g.probability_bounds[1] for _, g in loose if g.probability_bounds[1] < 1e-4]
                same = ("the top-ranked goals are the most probable at every cost they allow" if rec.posterior.settled
                        else "the top-ranked goals are those that may be the most probable at some cost they allow")
                print(f"  P(G|O) at those bounds; {same}, and P(G|O) lies in "
                      + ", ".join(f"[{lo:.4f}, {hi:.4f}] (rank {rank})" for rank, (lo, hi) in shown)
                      + (f", at most {max(rest):.1e} for the other {len(rest)}" if rest else ""))
    elif isinstance(rec, LPScores):
        print(f"  time: {out.seconds:.3f} s; h_O, h: the operator-counting LP's optimum with and without the "
              "observation constraints (admissible cost estimates; inf: unreachable, or the observations "
              "infeasible)")
    else:
        print(f"  time: {out.seconds:.3f} s; achieved: the goal's fact landmarks the observations show achieved")


def _print_summary(options: RecognizeOptions, result: DatasetResult, configs: list[MethodConfig],
                   resumed: int, name_flags: Callable[[str], str]) -> None:
    again = f" ({resumed} from an earlier run in {options.out})" if resumed else ""
    print(name_flags(f"recognize `dataset` {options.dataset}: {len(result.records)} problems{again}; ")
          + ", ".join(c.label for c in configs) + (f"; noise {options.noise}" if options.noise != "fail" else ""))
    for line in summary_text(result):
        print(line)
    print("  " + FOOTNOTE.replace("; ", ";\n  "))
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
