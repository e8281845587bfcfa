"""``agr-plan sweep CONFIG.toml``: evaluate a grid of domains, variants,
target models and their parameters, horizons, discounts and goal rewards
(the grid: :mod:`agr_plan.application.sweep`)."""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import sys
import time
from collections.abc import Mapping
from pathlib import Path

from agr_plan.application.options import EvalOptions
from agr_plan.application.sweep import (
    CELL_FIELDS,
    TRACES_DIR,
    load_sweep,
    run_sweep,
    sweep_markdown,
    write_cell_traces,
    write_sweep,
)
from agr_plan.commands.common import add_solve_options, solve_options
from agr_plan.commands.evaluate import add_scheduler
from agr_plan.commands.exits import BUDGET, OK
from agr_plan.commands.flags import FlagNames, add_declared
from agr_plan.engine import check_scheduler, make_engine
from agr_plan.errors import OptionError
from agr_plan.evaluate.simulate import progress_bar
from agr_plan.jsonout import clean
from agr_plan.options import declarations
from agr_plan.outfiles import JsonLinesLog, check_output_dir

NAME = "sweep"
HELP = "evaluate a grid of domains, variants, target models and their parameters, horizon, discount and goal " \
       "rewards: one tidy table and plots"
#: the files a sweep writes into its output folder
SWEEP_FILES = ("sweep.csv", "sweep.md", "sweep.parquet", "sweep-variants.png")
#: each finished cell, one JSON line as it finishes (what --resume reads), and the run's settings
CELLS, SETTINGS = "cells.jsonl", "sweep-run.json"
#: the largest grid run without --max-cells
MAX_CELLS = 10_000


def add_parser(sub) -> None:
    p = sub.add_parser(NAME, help=HELP, description="Every cell of the grid in CONFIG.toml is one evaluate run "
                                                    "(seeded), run on the engine (--scheduler).")
    p.add_argument("config", help="the sweep configuration (TOML; see the README)")
    p.add_argument("--out", default="agr-sweep", help="output folder (default ./agr-sweep)")
    p.add_argument("--workers", type=int, help="cells run in parallel (default: the cores, at most 8)")
    add_scheduler(p, "cells")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    p.add_argument("--max-cells", type=int, default=MAX_CELLS, metavar="N",
                   help=f"refuse a grid of more cells than this before any work (default {MAX_CELLS})")
    p.add_argument("--resume", action="store_true",
                   help=f"continue the sweep in --out: the cells in its {CELLS} are not run again")
    add_declared(p, EvalOptions, skip=[d.name for d in declarations(EvalOptions) if d.name != "no_traces"])
    g = p.add_argument_group("solve options of every cell (the configuration's top level and grid override them)")
    add_solve_options(g, skip=CELL_FIELDS)


def _plain(value: object) -> object:
    """An option's value as JSON can hold it (mappings as sorted dicts)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in sorted(value.items())}
    return value


def run(args: argparse.Namespace, names: FlagNames) -> int:
    """Run every cell of the configuration and write the outputs; exit code
    3 when a cell's search stopped at a budget (not at the requested gap),
    else 0."""
    base = solve_options(args)
    check_scheduler(args.scheduler)
    out = Path(args.out)
    check_output_dir(out, option="`out`", files=SWEEP_FILES + (CELLS, SETTINGS), inputs=(args.config,))
    if isinstance(args.max_cells, bool) or args.max_cells < 1:
        raise OptionError(f"must be a positive integer, got {args.max_cells}", parameter="max_cells")
    config = load_sweep(args.config, base)
    cells = len(config.cells)
    if cells > args.max_cells:
        raise OptionError(f"the grid of {args.config} has {cells} cells, more than {args.max_cells}: raise "
                          f"{names.flag('max_cells')} to run it", parameter="max_cells")
    if not args.resume:  # a new sweep: an earlier one's cells, settings and traces go, as its tables do
        for name in (CELLS, SETTINGS):
            if (out / name).is_file():
                (out / name).unlink()
        for old in sorted((out / TRACES_DIR).glob("cell-*.jsonl")) if (out / TRACES_DIR).is_dir() else ():
            old.unlink()
    print(f"sweep {args.config}: {cells} cells x {config.episodes} episodes", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    settings = {"format": 1, "config": hashlib.sha256(Path(args.config).read_bytes()).hexdigest(),
                "options": clean({k: _plain(v) for k, v in dataclasses.asdict(base).items()})}
    with JsonLinesLog(out, settings, results_file=CELLS, settings_file=SETTINGS, what="a finished cell",
                      same="the same configuration and options") as log:
        done = {line["key"]: line["row"] for line in log.lines if "key" in line and "row" in line}
        with make_engine(args.scheduler, args.workers) as engine:
            result = run_sweep(config, engine, progress_bar("cells"), done=done,
                               record=lambda key, row: log.append({"key": key, "row": row}),
                               traces=None if args.no_traces else
                               lambda i, lines: write_cell_traces(out, i, cells, lines))
    seconds = time.perf_counter() - t0
    paths = write_sweep(result, out)
    if args.json:
        print(json.dumps(clean(result.rows), indent=1, allow_nan=False))  # in column order, as written
    else:
        print(f"sweep {args.config}: {len(result.rows)} cells x {config.episodes} episodes in {seconds:.1f} s "
              f"({engine.name}, {engine.workers} worker{'s' * (engine.workers != 1)})")
        print(sweep_markdown(result), end="")
        print("wrote " + ", ".join(str(p) for p in paths) +
              ("" if args.no_traces else f" and the episodes' traces in {out / TRACES_DIR}/"))
    return OK if all(result.solved) else BUDGET
