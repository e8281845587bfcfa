"""Every recognition method on the goal-recognition benchmark datasets, in the literature's metrics.

For the problems of every domain found under each dataset folder given
(the layout ``<domain>/<level>/<problem>.tar.bz2`` of the public datasets,
noisy variants included; ``--limit N`` problems per domain and level,
evenly spaced): per domain and observability level, and per level and
overall twice -- pooled over the problems (``all``), and as the mean of the
domains' figures, each domain counting once (``mean of domains``: most
problems are blocks-world's, so the two differ) --, each method's ACC (the true goal in the top set), SPR (the top set's mean
size), top-1 hit rate, expected precision (a tie of k counting 1/k), AGR
(the Jaccard index of the top set and the goals with an optimal plan
compatible with the observations, from rg2009/rg2010 on an optimal
planner in the same run) and wall and CPU seconds per problem (reading
and grounding included), with the published figures beside them.

    python bench/bench_recognition.py DATASET [DATASET ...] [--limit 2] [--workers 2]
        [--methods lp,landmarks-gc,landmarks-uniq,rg2009,rg2010] [--planner fast-downward] [--quick]

The published figures (rows marked *published*) are those of Santos,
Meneguzzi, Pereira & Pereira, "An LP-Based Approach for Goal Recognition
as Planning" (AAAI-21; arXiv 1905.04210), averaged over their benchmark
(partial observations): their best operator-counting recogniser Γ^LP and
Ramírez & Geffner's.  Their problems are a superset of these datasets' and
their machine is not ours: compare the shape, not the third digit.  The
machine is shared and noisy: compare ratios within one run.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from tables import Results  # noqa: E402

from agr_plan.engine import make_engine
from agr_plan.recognize.batch import ResultsLog, run_settings
from agr_plan.recognize.dataset import (
    SMALL_ATOMS,
    ProblemRecord,
    Summary,
    discover,
    natural_key,
    run_dataset,
    select,
    within_size,
)
from agr_plan.recognize.methods import MethodConfig, parse_methods

METHODS = "lp,landmarks-gc,landmarks-uniq,rg2009,rg2010"
#: (method, ACC, SPR, seconds per problem) as Santos et al. (AAAI-21) report them
PUBLISHED = (("Γ^LP (Santos et al. 2021)", "0.94", "1.79", "0.12"),
             ("R&G (as reported there)", "0.95", "2.39", "-"))
HEADER = ["dataset", "domain", "level", "method", "n", "fail", "ACC", "SPR", "top-1", "exp-prec", "AGR",
          "wall s/problem", "CPU s/problem", "longest wall s"]


def row(dataset: str, domain: str, level: str, label: str, s: Summary) -> list[str]:
    agr = "-" if s.agreement is None else f"{s.agreement:.3f}"
    cpu = "-" if s.mean_cpu_seconds is None else f"{s.mean_cpu_seconds:.3f}"
    return [dataset, domain, level, label, str(s.problems), str(s.failed), f"{s.accuracy:.3f}",
            f"{s.mean_spread:.2f}", f"{s.top1_rate:.3f}", f"{s.expected_precision:.3f}", agr,
            f"{s.mean_seconds:.3f}", cpu, f"{s.max_seconds:.2f}" if s.solved else "-"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("datasets", nargs="+", help="dataset folders (<domain>/<level>/<problem>)")
    ap.add_argument("--methods", default=METHODS, help=f"comma-separated (default {METHODS})")
    ap.add_argument("--planner", choices=("builtin", "fast-downward"),
                    help="rg2009/rg2010's optimal planner (default fast-downward when installed, else builtin)")
    ap.add_argument("--limit", type=int, default=2, help="problems per domain and level (default 2)")
    ap.add_argument("--levels", help="only these levels, comma-separated (default all)")
    ap.add_argument("--domains", help="only these domains, comma-separated (default all)")
    ap.add_argument("--max-atoms", type=int, metavar="N",
                    help=f"only problems whose grounded task has at most N atoms, before --limit ({SMALL_ATOMS}: "
                         "the small problems, Ramirez & Geffner's instance sizes)")
    ap.add_argument("--workers", type=int, default=1, help="problems in parallel (default 1: timings undisturbed)")
    ap.add_argument("--time-limit", type=float, default=20.0, help="seconds per planner call (default 20)")
    ap.add_argument("--noise", choices=("fail", "skip"), default="fail",
                    help="an observation no ground operator matches (the noisy variants): the problem fails "
                         "(default), or it is dropped")
    ap.add_argument("--penalty", type=float, default=math.inf,
                    help="lp: the cost of an unmet observation (soft observation constraints; default inf: hard)")
    ap.add_argument("--tolerance", type=float, default=0.0,
                    help="lp: recognise the goals scoring at most the best plus this (cost units; default 0)")
    ap.add_argument("--margin", type=float, default=math.inf,
                    help="rg2010: stop a search once its costs are known to be this far above the one it is "
                         "compared with (cost units; default inf: optimal costs)")
    ap.add_argument("--out", help="keep per-problem results here (resumable; one dataset only)")
    ap.add_argument("--name", default="recognition", help="the results' file name (default recognition)")
    ap.add_argument("--quick", action="store_true", help="one problem per domain at level 10")
    args = ap.parse_args()
    if args.quick:
        args.limit, args.levels = 1, "10"
    planner = args.planner or ("fast-downward" if importlib.util.find_spec("up_fast_downward") else "builtin")
    methods = parse_methods(args.methods)
    def config(m: str) -> MethodConfig:
        spec = MethodConfig(method=m).spec
        extra = {"planner": planner} if spec.takes("planner") else {}
        if spec.takes("penalty"):
            extra["penalty"] = args.penalty
        if spec.takes("tolerance"):
            extra["tolerance"] = args.tolerance
        if spec.takes("margin"):
            extra["margin"] = args.margin
        return MethodConfig(method=m, time_limit=args.time_limit, noise=args.noise, **extra)

    configs = [config(m) for m in methods]
    for c in configs:
        c.check()
    labels = {c.method: c.label for c in configs}
    results = Results(args.name, quick=args.quick)
    rows: list[list[str]] = []
    everything: list[ProblemRecord] = []
    per_domain: dict[tuple[str, str], list[ProblemRecord]] = {}  # (dataset, domain) -> its records
    levels = args.levels.split(",") if args.levels else None
    domains = args.domains.split(",") if args.domains else None
    for folder in args.datasets:
        name = Path(folder).resolve().name
        sources = select(discover(folder), None, levels, domains)
        if args.max_atoms is not None:
            sources = within_size(sources, args.max_atoms)
        sources = select(sources, args.limit)
        log = ResultsLog(args.out, run_settings(folder, configs)) if args.out else None
        t0 = time.perf_counter()
        with make_engine("local", args.workers) as engine:
            result = run_dataset(sources, configs, engine, done=log.records if log else (),
                                 on_record=log.append if log else None)
        if log:
            log.close()
        wall = time.perf_counter() - t0
        recs = [r for r in result.records if r.error is None]
        unread = len(result.records) - len(recs)
        everything += recs
        results.note(f"{name}: {len(result.records)} problems ({unread} not read), {wall:.0f} s wall, "
                     f"{args.workers} worker(s)")
        print(results.notes[-1], flush=True)
        for d in sorted({r.domain for r in recs}, key=natural_key):
            drecs = per_domain[(name, d)] = [r for r in recs if r.domain == d]
            for lv in sorted({r.level for r in drecs}, key=natural_key) + ["all"]:
                lrecs = drecs if lv == "all" else [r for r in drecs if r.level == lv]
                for m in methods:
                    rows.append(results.untimed(row(name, d, lv, labels[m], Summary.of(lrecs, m))))
    for lv in sorted({r.level for r in everything}, key=natural_key) + ["all"]:
        lrecs = everything if lv == "all" else [r for r in everything if r.level == lv]
        for m in methods:
            rows.append(results.untimed(row("all", "all", lv, labels[m], Summary.of(lrecs, m))))
    for lv in sorted({r.level for r in everything}, key=natural_key) + ["all"]:
        for m in methods:
            parts = [Summary.of(recs if lv == "all" else [r for r in recs if r.level == lv], m)
                     for recs in per_domain.values()]
            rows.append(results.untimed(row("all", "mean of domains", lv, labels[m],
                                            Summary.mean([s for s in parts if s.problems]))))
    for label, acc, spr, secs in PUBLISHED:
        rows.append(results.untimed(["published", "-", "-", label, "-", "-", acc, spr, "-", "-", "-", secs, "-", "-"]))
    results.note(f"methods: {', '.join(labels[m] for m in methods)}; planner calls limited to "
                 f"{args.time_limit:g} s; {args.limit} problem(s) per domain and level"
                 + ("" if args.max_atoms is None else f", of those with at most {args.max_atoms} ground atoms")
                 + ("; unmatched observations dropped" if args.noise == "skip" else ""))
    print(results.write(HEADER, rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
