"""``agr-plan reproduce``: the paper's Table 1 and Figure 3 on the bundled
corridor and map."""

from __future__ import annotations

import argparse
from pathlib import Path

from agr_plan.application import EvalOptions
from agr_plan.application.reproduce import REPRODUCE_FILES, reproduce
from agr_plan.commands.common import add_solve_options, solve_options
from agr_plan.commands.exits import BUDGET, OK
from agr_plan.commands.flags import FlagNames, add_declared, declared_from
from agr_plan.evaluate.simulate import progress_bar
from agr_plan.outfiles import check_output_dir

NAME = "reproduce"
HELP = "the paper's Table 1 and Figure 3 on the bundled corridor and map"


def add_parser(sub) -> None:
    r = sub.add_parser(NAME, help=HELP)
    add_solve_options(r, skip=("variant",))
    add_declared(r, EvalOptions, skip=("solve", "variants", "step_time"))
    r.add_argument("--out", default="docs", help="folder for reproduction.md and figures (default docs)")


def run(args: argparse.Namespace, names: FlagNames) -> int:
    options = declared_from(EvalOptions, args, skip=("variants",), solve=solve_options(args, variant="agr"))
    options.check()
    check_output_dir(args.out, option="--out", files=REPRODUCE_FILES)
    path, solved = reproduce(Path(args.out), options, progress=lambda v: progress_bar(v))
    print(f"wrote {path}")
    return OK if solved else BUDGET
