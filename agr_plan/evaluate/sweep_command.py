"""The ``agr-plan sweep CONFIG.toml`` subcommand (the grid and its output:
:mod:`agr_plan.evaluate.sweep`).  ``add_parser`` registers it, ``run``
executes it and returns the exit code; errors are raised as
:class:`~agr_plan.errors.AgrError` for ``cli.py`` to report."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from agr_plan.engine import check_scheduler, make_engine
from agr_plan.outfiles import check_output_dir
from agr_plan.evaluate.simulate import progress_bar
from agr_plan.evaluate.sweep import load_sweep, run_sweep, sweep_markdown, write_sweep

EXIT_OK, EXIT_BUDGET = 0, 3


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="evaluate a grid of domains, variants, beta, horizon, discount and "
                                            "goal rewards: one tidy table and plots",
                              description="Every cell of the grid in CONFIG.toml is one evaluate run (seeded), "
                                          "run on the engine (--scheduler).")
    p.add_argument("config", help="the sweep configuration (TOML; see the README)")
    p.add_argument("--out", default="agr-sweep", help="output folder (default ./agr-sweep)")
    p.add_argument("--workers", type=int, help="cells run in parallel (default: the cores, at most 8)")
    p.add_argument("--scheduler", default="local", metavar="local|processes|tcp://HOST:PORT",
                   help="where cells run (see agr-plan evaluate --help; default local)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")


def run(args: argparse.Namespace) -> int:
    check_scheduler(args.scheduler)
    out = Path(args.out)
    check_output_dir(out, option="--out", files=("sweep.csv", "sweep.md", "sweep.parquet", "sweep-variants.png"),
                     inputs=(args.config,))
    config = load_sweep(args.config)
    t0 = time.perf_counter()
    with make_engine(args.scheduler, args.workers) as engine:
        result = run_sweep(config, engine, progress_bar("cells"))
    seconds = time.perf_counter() - t0
    paths = write_sweep(result, out)
    if args.json:
        print(json.dumps(result.rows, indent=1))
    else:
        print(f"sweep {args.config}: {len(result.rows)} cells x {config.episodes} episodes in {seconds:.1f} s "
              f"({engine.name}, {engine.workers} worker{'s' * (engine.workers != 1)})", file=sys.stdout)
        print(sweep_markdown(result), end="")
        print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_OK if all(r["exact"] for r in result.rows) else EXIT_BUDGET
