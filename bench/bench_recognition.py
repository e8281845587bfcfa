"""Landmark recognizers against rg2010 with Fast Downward, per problem.

For every problem of the blocks-world and easy-ipc-grid folders of a
goal-recognition benchmark dataset (``--limit N`` per domain and level):
the accuracy, spread and seconds per problem of ``rg2010`` (Fast Downward,
A* with LM-cut) and of ``landmarks-gc`` / ``landmarks-uniq`` on the same
problems, and the speed-up per problem (reading and grounding included, as a
user waits) and of the methods alone (after reading and grounding, which
every method shares).  Target: landmarks >= 100x faster.

    python bench/bench_recognition.py DATASETS [--limit 4] [--workers 2] [--out DIR] [--quick]

``--out DIR`` keeps the per-problem results (resumable, see ``agr-plan
recognize --out``).  The machine is shared and noisy: compare ratios within
one run.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from tables import Results  # noqa: E402

from agr_plan.engine import make_engine
from agr_plan.recognize.batch import ResultsLog, run_settings
from agr_plan.recognize.dataset import Summary, discover, run_dataset, select
from agr_plan.recognize.methods import MethodConfig
from agr_plan.recognize.report import speedup

DOMAINS = ("blocks-world", "easy-ipc-grid")
METHODS = ("rg2010", "landmarks-gc", "landmarks-uniq")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("datasets", help="the benchmark folder holding blocks-world/ and easy-ipc-grid/")
    ap.add_argument("--limit", type=int, default=4, help="problems per domain and level (default 4)")
    ap.add_argument("--levels", default="10,30,50,70,100")
    ap.add_argument("--workers", type=int, default=1, help="problems in parallel (default 1: timings undisturbed)")
    ap.add_argument("--time-limit", type=float, default=60.0, help="seconds per Fast Downward call")
    ap.add_argument("--out", help="keep per-problem results here (resumable)")
    ap.add_argument("--quick", action="store_true", help="one problem per domain at level 10")
    args = ap.parse_args()
    if args.quick:
        args.limit, args.levels = 1, "10"
    results = Results("recognition", quick=args.quick)
    configs = [MethodConfig(method=m, planner="fast-downward", time_limit=args.time_limit) for m in METHODS]
    sources = select(discover(args.datasets), args.limit, args.levels.split(","), DOMAINS)
    log = ResultsLog(args.out, run_settings(args.datasets, configs)) if args.out else None
    t0 = time.perf_counter()
    with make_engine("local", args.workers) as engine:
        result = run_dataset(sources, configs, engine, done=log.records if log else (),
                             on_record=log.append if log else None)
    wall = time.perf_counter() - t0
    if log:
        log.close()
    results.note(f"{len(result.records)} problems ({', '.join(DOMAINS)}; levels {args.levels}; "
                 f"{args.limit} per level), {wall:.0f} s wall, {args.workers} worker(s)")
    print(results.notes[-1])
    rows = []
    print(f"{'domain':<14} {'method':<15} {'n':>3} {'fail':>4} {'acc':>6} {'spread':>6} {'s/problem':>10} "
          f"{'method s':>9} {'speed-up':>9} {'(alone)':>9}")
    for d in DOMAINS:
        recs = [r for r in result.records if r.domain == d and r.error is None]
        for m in METHODS:
            s = Summary.of(recs, m)
            up, alone = speedup(recs, m), speedup(recs, m, own=True)
            print(f"{d:<14} {m:<15} {s.problems:>3} {s.failed:>4} {s.accuracy:>6.3f} {s.mean_spread:>6.2f} "
                  f"{s.mean_seconds:>10.3f} {s.mean_own_seconds:>9.4f} "
                  f"{'--' if m == 'rg2010' or up is None else f'{up:,.0f}x':>9} "
                  f"{'--' if m == 'rg2010' or alone is None else f'{alone:,.0f}x':>9}")
            rows.append(results.untimed([d, m, str(s.problems), str(s.failed), f"{s.accuracy:.3f}",
                                         f"{s.mean_spread:.2f}", f"{s.mean_seconds:.3f}",
                                         f"{s.mean_own_seconds:.4f}",
                                         "--" if m == "rg2010" or up is None else f"{up:,.0f}x",
                                         "--" if m == "rg2010" or alone is None else f"{alone:,.0f}x"]))
    results.write(["domain", "method", "n", "fail", "acc", "spread", "s/problem", "method s", "speed-up",
                   "(alone)"], rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
