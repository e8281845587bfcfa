"""The ``agr-plan sweep CONFIG.toml`` subcommand (the grid and its output:
:mod:`agr_plan.evaluate.sweep`).  :class:`SweepOptions` holds the options
(``cli.py`` builds it from its flags); ``run(options)`` executes the sweep
and returns the exit code.  Errors are raised as
:class:`~agr_plan.errors.AgrError` naming parameters, for ``cli.py`` to
report with its flags."""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from agr_plan.engine import check_scheduler, make_engine
from agr_plan.outfiles import check_output_dir
from agr_plan.evaluate.simulate import progress_bar
from agr_plan.evaluate.sweep import load_sweep, run_sweep, sweep_markdown, write_sweep

EXIT_OK, EXIT_BUDGET = 0, 3
#: the files a sweep writes into its output folder
SWEEP_FILES = ("sweep.csv", "sweep.md", "sweep.parquet", "sweep-variants.png")


@dataclass(frozen=True, slots=True)
class SweepOptions:
    """``config``: the sweep configuration (TOML; see
    :mod:`agr_plan.evaluate.sweep`); ``out``: the output folder; the cells
    run on ``workers`` processes of ``scheduler`` (see
    :mod:`agr_plan.engine`; None: the cores, at most 8); ``json``: print the
    rows as JSON instead of the table."""

    config: str
    out: str = "agr-sweep"
    workers: int | None = None
    scheduler: str = "local"
    json: bool = False


def run(options: SweepOptions) -> int:
    """Run every cell of the configuration and write the outputs; exit code
    3 when a cell's search stopped at a budget, else 0."""
    check_scheduler(options.scheduler)
    out = Path(options.out)
    check_output_dir(out, option="`out`", files=SWEEP_FILES, inputs=(options.config,))
    config = load_sweep(options.config)
    t0 = time.perf_counter()
    with make_engine(options.scheduler, options.workers) as engine:
        result = run_sweep(config, engine, progress_bar("cells"))
    seconds = time.perf_counter() - t0
    paths = write_sweep(result, out)
    if options.json:
        print(json.dumps(result.rows, indent=1))
    else:
        print(f"sweep {options.config}: {len(result.rows)} cells x {config.episodes} episodes in {seconds:.1f} s "
              f"({engine.name}, {engine.workers} worker{'s' * (engine.workers != 1)})", file=sys.stdout)
        print(sweep_markdown(result), end="")
        print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_OK if all(r["exact"] for r in result.rows) else EXIT_BUDGET
