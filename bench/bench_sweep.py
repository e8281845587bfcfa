"""Throughput of a 1000-episode sweep: one worker against a 2-worker local
Dask cluster (and the built-in 2-process pool).

The sweep: the bundled corridor and the paper's map, the four variants,
horizon 30, 125 episodes per cell (8 cells, 1000 episodes).  One worker
runs the cells in this process; the cluster's start-up is timed apart.
Every run must give the byte-identical table.  Target: >= 1.6x the
single-worker throughput with two workers.

    python bench/bench_sweep.py [--episodes 125] [--quick]

The machine is shared and noisy (2 cores shared with other jobs): run it
when it is quiet, and compare ratios within one run.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from tables import Results  # noqa: E402

from agr_plan.engine import Engine, have_dask, make_engine
from agr_plan.application.sweep import Cell, DomainSpec, SweepConfig, run_sweep, sweep_csv
from agr_plan.generators.corridor import corridor_files
from agr_plan.generators.map import paper_map_files

VARIANTS = ("agr", "ub", "lb-a", "lb-t")


def config(episodes: int) -> SweepConfig:
    domains = []
    for name, files in (("corridor", corridor_files(10)), ("map", paper_map_files())):
        domains.append(DomainSpec(name, {"domain": files["domain.pddl"], "observer": files["observer.pddl"],
                                         "goals": files["goals.txt"]}))
    cells = tuple(Cell(d.name, v, 30, 0.95, "optimal", (), None) for d in domains for v in VARIANTS)
    return SweepConfig(tuple(domains), cells, episodes, 0)


def timed(engine: Engine, cfg: SweepConfig) -> tuple[float, float, str]:
    """(start-up seconds, sweep seconds, the table)."""
    t0 = time.perf_counter()
    if engine.name == "dask":
        engine.client  # start the cluster
    t1 = time.perf_counter()
    csv = sweep_csv(run_sweep(cfg, engine))
    return t1 - t0, time.perf_counter() - t1, csv


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=125, help="episodes per cell (default 125: 1000 in all)")
    ap.add_argument("--quick", action="store_true", help="5 episodes per cell")
    args = ap.parse_args()
    if args.quick:
        args.episodes = 5
    results = Results("sweep", quick=args.quick)
    cfg = config(args.episodes)
    total = len(cfg.cells) * cfg.episodes
    runs = [("1 worker (this process)", Engine(1)), ("2-process pool", make_engine("processes", 2))]
    if have_dask():
        runs.append(("2-worker LocalCluster", make_engine("local", 2)))
    results.note(f"sweep: {len(cfg.cells)} cells x {cfg.episodes} episodes = {total} episodes")
    print(results.notes[-1])
    rows = []
    print(f"{'engine':<26} {'start s':>8} {'sweep s':>8} {'episodes/s':>11} {'vs 1 worker':>12}")
    base, table = None, None
    for name, engine in runs:
        results.mark()
        with engine:
            start, secs, csv = timed(engine, cfg)
        table = table or csv
        same = "" if csv == table else "  (TABLE DIFFERS!)"
        rate = total / secs
        base = base or rate
        print(f"{name:<26} {start:>8.2f} {secs:>8.2f} {rate:>11.1f} {rate / base:>11.2f}x{same}")
        rows.append(results.timed([name, f"{start:.2f}", f"{secs:.2f}", f"{rate:.1f}", f"{rate / base:.2f}x{same}"]))
    results.write(["engine", "start s", "sweep s", "episodes/s", "vs 1 worker"], rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
