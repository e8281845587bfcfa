"""``agr-plan evaluate``: simulate seeded episodes per variant; the returns
table and the goal-entropy plots."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from agr_plan import application
from agr_plan.application import EvalOptions
from agr_plan.application.evaluate import TRACES
from agr_plan.commands.common import (
    add_input,
    add_solve_options,
    input_paths,
    load_problem,
    print_warnings,
    solve_options,
)
from agr_plan.commands.exits import BUDGET, OK
from agr_plan.commands.flags import FlagNames, add_declared, declared_from
from agr_plan.engine import check_scheduler, make_engine
from agr_plan.errors import OptionError
from agr_plan.evaluate.report import RETURNS_FILES, returns_markdown
from agr_plan.evaluate.simulate import progress_bar
from agr_plan.jsonout import dumps
from agr_plan.outfiles import check_output_dir

NAME = "evaluate"
HELP = "simulate episodes per variant: returns table and entropy plots"
#: the observer's policies: our plan tree (the exact or anytime search's),
#: SARSOP's (the same as ``--solver sarsop``), or the online observer
#: (replanning at every step for ``--step-time`` seconds)
POLICIES = ("tree", "sarsop", "online")
SCHEDULER_HELP = ("where episodes run: local (a Dask LocalCluster, or the process pool without Dask; the default), "
                  "processes, or a Dask scheduler address")


def add_scheduler(p: argparse.ArgumentParser, what: str = "episodes") -> None:
    p.add_argument("--scheduler", default="local", metavar="local|processes|tcp://HOST:PORT",
                   help=SCHEDULER_HELP if what == "episodes" else
                   f"where {what} run (see agr-plan evaluate --help; default local)")


def add_parser(sub) -> None:
    e = sub.add_parser(NAME, help=HELP)
    add_input(e)
    add_solve_options(e)
    add_declared(e, EvalOptions, skip=("solve",))
    e.add_argument("--policy", default="tree", choices=POLICIES,
                   help="the observer's policy: our plan tree, SARSOP's (needs pomdpsol; the same as "
                        "--solver sarsop), or online: the online observer, replanning from the current belief for "
                        "--step-time seconds at every step")
    add_scheduler(e)
    e.add_argument("--out", default="agr-eval", help="output folder (default ./agr-eval)")
    e.add_argument("--json", action="store_true", help="print the returns table as JSON")
    e.add_argument("--format", default="png", choices=("png", "svg", "pdf"),
                   help="the returns figure's format (returns.png by default)")


def eval_options(args: argparse.Namespace) -> EvalOptions:
    """The :class:`EvalOptions` of the parsed flags, checked."""
    solve = solve_options(args, plan_depth=args.plan_depth)
    policy = getattr(args, "policy", "tree")
    if policy == "sarsop":
        solve = dataclasses.replace(solve, solver="sarsop")
    if (policy == "online") != (args.step_time is not None):
        raise OptionError("`policy` online and `step_time` go together: give both or neither")
    options = declared_from(EvalOptions, args, solve=solve)
    options.check()
    return options


def run(args: argparse.Namespace, names: FlagNames) -> int:
    options = eval_options(args)
    check_scheduler(args.scheduler)
    check_output_dir(args.out, option="--out", files=(*RETURNS_FILES, TRACES, f"returns.{args.format}"),
                     inputs=input_paths(args))
    problem = load_problem(args, application.stage_limit(options.solve))
    with make_engine(args.scheduler, options.workers) as engine:
        result = application.evaluate(problem, options, progress=lambda v: progress_bar(f"{v:5s}"), engine=engine)
    print_warnings(result.warnings, args)
    paths = application.write_outputs(result, Path(args.out), fmt=args.format)
    if args.json:
        print(dumps([r.as_dict() for r in result.rows]))
    else:
        print(returns_markdown(list(result.rows)), end="")
        print("wrote " + ", ".join(str(p) for p in paths))
    return OK if all(result.solved.values()) else BUDGET
