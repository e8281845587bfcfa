"""Benchmark the contingent search: corridor sizes 10..160 and generated maps.

Prints a table: states (hypothesis states touched), OR nodes expanded,
search seconds, peak memory of the whole run (its own process), whether the
value is exact, and -- on the small instances, where it finishes within its
cap -- the naive memoised expectimax baseline's seconds and the speed-up
ratio (the baseline grows ~10x per corridor size: size 10 is out of reach).

Each instance runs in a fresh subprocess so that peak memory is its own.
Machines are shared and noisy: compare ratios within one run.

    python bench/bench_search.py [--quick] [--baseline-cap 60]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

from tables import Results

WORKER = r"""
import json, resource, sys, time
from agr_plan import application, load_text
from agr_plan.application import SolveOptions
from agr_plan.contingent.solver import recursion_headroom
from agr_plan.contingent.baseline import naive_value
from agr_plan.errors import SearchError
files, cap = json.loads(sys.stdin.read()), float(sys.argv[1])
p = load_text(files["domain.pddl"], files["observer.pddl"], files["goals.txt"])
options = SolveOptions()
sol = application.solve(p, options)
states, obs = sol.model.explored()
out = {"value": sol.value, "exact": sol.exact, "nodes": sol.stats.expanded, "seconds": sol.timings["search"],
       "states": states, "goals": sol.model.n_goals}
out["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
if cap > 0:
    m2, _ = application.build_model(p, options)
    t0 = time.perf_counter()
    try:
        with recursion_headroom(options.horizon):
            v, n = naive_value(m2, time_limit=cap)
        out["naive_seconds"] = time.perf_counter() - t0
        out["naive_value"] = v
    except SearchError:
        out["naive_seconds"] = None
print(json.dumps(out))
"""


def run(files: dict[str, str], cap: float) -> dict:
    proc = subprocess.run([sys.executable, "-c", WORKER, str(cap)], input=json.dumps(files),
                          capture_output=True, text=True, timeout=3600)
    if proc.returncode != 0:
        return {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr else str(proc.returncode)}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="corridor sizes 10, 20, 40 and one map only")
    ap.add_argument("--baseline-cap", type=float, default=60.0,
                    help="seconds the naive baseline may take per instance (0: skip it)")
    args = ap.parse_args()
    results = Results("search", quick=args.quick)
    from agr_plan.generators.corridor import corridor_files
    instances: list[tuple[str, dict[str, str]]] = []
    for n in ((2, 3, 10, 20, 40) if args.quick else (2, 3, 4, 10, 20, 40, 80, 160)):
        instances.append((f"corridor-{n}", corridor_files(n)))
    try:
        from agr_plan.generators.map import map_files, paper_map_files
        instances.append(("map-paper", paper_map_files()))
        for w, h, k in (((6, 6, 3),) if args.quick else ((6, 6, 3), (7, 7, 4), (9, 9, 4))):
            instances.append((f"map-{w}x{h}-k{k}", map_files(w, h, k, 0)))
    except ImportError:
        pass
    header = ("instance", "goals", "states", "nodes", "search s", "peak MB", "exact", "value",
              "naive s", "speed-up")
    rows = []
    results.mark()  # generating the instances is no row's time
    for name, files in instances:
        big = name.startswith("corridor-") and int(name.split("-")[1]) >= 10
        r = run(files, 0.0 if big else args.baseline_cap)
        if "error" in r:
            rows.append(results.timed((name, "-", "-", "-", "-", "-", "-", r["error"][:40], "-", "-")))
            continue
        naive = r.get("naive_seconds")
        rows.append(results.timed((name, str(r["goals"]), str(r["states"]), str(r["nodes"]), f"{r['seconds']:.3f}",
                     f"{r['peak_mb']:.0f}", "yes" if r["exact"] else "no", f"{r['value']:.3f}",
                     "-" if naive is None else f"{naive:.3f}",
                     "-" if naive is None else f"{naive / max(r['seconds'], 1e-9):.1f}x")))
        print(" ".join(rows[-1]), file=sys.stderr, flush=True)
    print(results.write(header, rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
