"""``agr-plan sweep CONFIG.toml``: evaluate a grid of domains, variants,
target models and their parameters, horizons, discounts and goal rewards
(the grid: :mod:`agr_plan.application.sweep`)."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from agr_plan.application.sweep import CELL_FIELDS, load_sweep, run_sweep, sweep_markdown, write_sweep
from agr_plan.commands.common import add_solve_options, solve_options
from agr_plan.commands.evaluate import add_scheduler
from agr_plan.commands.exits import BUDGET, OK
from agr_plan.commands.flags import FlagNames
from agr_plan.engine import check_scheduler, make_engine
from agr_plan.evaluate.simulate import progress_bar
from agr_plan.jsonout import clean
from agr_plan.outfiles import check_output_dir

NAME = "sweep"
HELP = "evaluate a grid of domains, variants, target models and their parameters, horizon, discount and goal " \
       "rewards: one tidy table and plots"
#: the files a sweep writes into its output folder
SWEEP_FILES = ("sweep.csv", "sweep.md", "sweep.parquet", "sweep-variants.png")


def add_parser(sub) -> None:
    p = sub.add_parser(NAME, help=HELP, description="Every cell of the grid in CONFIG.toml is one evaluate run "
                                                    "(seeded), run on the engine (--scheduler).")
    p.add_argument("config", help="the sweep configuration (TOML; see the README)")
    p.add_argument("--out", default="agr-sweep", help="output folder (default ./agr-sweep)")
    p.add_argument("--workers", type=int, help="cells run in parallel (default: the cores, at most 8)")
    add_scheduler(p, "cells")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    g = p.add_argument_group("solve options of every cell (the configuration's top level and grid override them)")
    add_solve_options(g, skip=CELL_FIELDS)


def run(args: argparse.Namespace, names: FlagNames) -> int:
    """Run every cell of the configuration and write the outputs; exit code
    3 when a cell's search stopped at a budget (not at the requested gap),
    else 0."""
    base = solve_options(args)
    check_scheduler(args.scheduler)
    out = Path(args.out)
    check_output_dir(out, option="`out`", files=SWEEP_FILES, inputs=(args.config,))
    config = load_sweep(args.config, base)
    t0 = time.perf_counter()
    with make_engine(args.scheduler, args.workers) as engine:
        result = run_sweep(config, engine, progress_bar("cells"))
    seconds = time.perf_counter() - t0
    paths = write_sweep(result, out)
    if args.json:
        print(json.dumps(clean(result.rows), indent=1, allow_nan=False))  # in column order, as written
    else:
        print(f"sweep {args.config}: {len(result.rows)} cells x {config.episodes} episodes in {seconds:.1f} s "
              f"({engine.name}, {engine.workers} worker{'s' * (engine.workers != 1)})")
        print(sweep_markdown(result), end="")
        print("wrote " + ", ".join(str(p) for p in paths))
    return OK if all(result.solved) else BUDGET
