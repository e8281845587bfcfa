"""Benchmark the flat POMDP path on the bundled map (and corridor) exports.

Stages, each timed (the least CPU time of ``--repeat`` runs): flattening the compiled
model, checking the flat model's rows, writing the ``.pomdp`` file, reading
it back, the exact optimal H-step value of the flat model (belief-tree
expectimax), the exact value of an alpha-vector policy (seeded synthetic
vectors: the same for every run, so runs compare), and alpha-vector action
queries on the beliefs that evaluation meets.  Both export modes:
stationary and time-indexed.

    python bench/bench_pomdp.py [--repeat 3] [--domains map,corridor]

Machines are shared and noisy: compare ratios within one run, or runs made
back to back.
"""

from __future__ import annotations

import argparse
import dataclasses
import random
import sys
import tempfile
import time
from pathlib import Path

from tables import Results

from agr_plan import application, load
from agr_plan.application import SolveOptions
from agr_plan.contingent.solver import recursion_headroom
from agr_plan.pomdp.cassandra import write_cassandra
from agr_plan.pomdp.evaluate import optimal_value, policy_value
from agr_plan.pomdp.flat import flatten
from agr_plan.pomdp.policy import AlphaVector, AlphaVectorPolicy
from agr_plan.pomdp.reader import read_pomdp

ROOT = Path(__file__).resolve().parents[1]


def best_of(repeat: int, fn):
    """(the least CPU time of ``repeat`` runs, the result): CPU time, not
    wall time, because the machine is shared."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def synthetic_policy(n_states: int, n_actions: int, n_vectors: int = 200) -> AlphaVectorPolicy:
    rng = random.Random(0)
    vectors = [AlphaVector(rng.randrange(n_actions), 0, tuple(rng.uniform(-10, 10) for _ in range(n_states)))
               for _ in range(n_vectors)]
    return AlphaVectorPolicy(vectors, n_states)


class CountingPolicy:
    """Wraps a policy; records the beliefs it is asked about."""

    def __init__(self, policy) -> None:
        self.policy = policy
        self.beliefs: list = []

    def __call__(self, belief, k):
        self.beliefs.append(belief)
        return self.policy(belief, k)


def run(domain: str, time_indexed: bool, repeat: int, tmp: Path) -> list[str]:
    d = ROOT / "domains" / domain
    problem = load(d / "domain.pddl", d / "observer.pddl", d / "goals.txt")
    options = SolveOptions()
    model, _ = application.build_model(problem, options)
    horizon = options.horizon
    t_flat, flat = best_of(repeat, lambda: flatten(model, time_indexed))
    t_check, _ = best_of(repeat, lambda: dataclasses.replace(flat).check())  # a copy: no cached arrays
    path = tmp / f"{domain}-{'ti' if time_indexed else 'st'}.pomdp"
    t_write, _ = best_of(repeat, lambda: write_cassandra(flat, path))
    t_read, back = best_of(repeat, lambda: read_pomdp(path))
    with recursion_headroom(horizon):
        t_opt, value = best_of(repeat, lambda: optimal_value(back, horizon))
        policy = synthetic_policy(len(flat.states), len(flat.actions))
        counting = CountingPolicy(policy)
        t_pol, pvalue = best_of(1, lambda: policy_value(back, horizon, counting))
        t_pol, _ = best_of(repeat, lambda: policy_value(back, horizon, policy))
    beliefs = counting.beliefs
    t_query, _ = best_of(repeat, lambda: [policy(b, 0) for b in beliefs])
    mode = "time-indexed" if time_indexed else "stationary"
    return [f"{domain} {mode}", str(len(flat.states)), str(len(flat.actions)), str(len(flat.observations)),
            f"{path.stat().st_size / 1e6:.2f}", f"{t_flat:.3f}", f"{t_check:.3f}", f"{t_write:.3f}",
            f"{t_read:.3f}", f"{t_opt:.3f}", f"{value:.4f}", f"{t_pol:.3f}", f"{pvalue:.3f}",
            f"{1e6 * t_query / max(1, len(beliefs)):.1f}"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per stage; the best is reported")
    ap.add_argument("--domains", default="map,corridor", help="bundled domains, comma-separated")
    ap.add_argument("--quick", action="store_true", help="the corridor only, one run per stage")
    args = ap.parse_args()
    if args.quick:
        args.repeat, args.domains = 1, "corridor"
    results = Results("pomdp", quick=args.quick)
    header = ("export", "states", "actions", "obs", "MB", "flatten s", "check s", "write s", "read s",
              "exact value s", "value", "policy value s", "policy value", "query us")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for domain in args.domains.split(","):
            for time_indexed in (False, True):
                rows.append(results.timed(run(domain.strip(), time_indexed, args.repeat, Path(tmp))))
                print(" ".join(rows[-1]), file=sys.stderr, flush=True)
    print(results.write(header, rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
