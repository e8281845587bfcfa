"""How close do the beliefs of a stochastic target come?  The measurement
behind not merging beliefs within an L1 distance epsilon (issue: belief
explosion under a Boltzmann target).

A certified merge of a belief ``b`` into a near one ``b'`` of the same step
must pay for the difference, by one of two bounds:

* the *ratio* bound (what the sawtooth upper bound uses): ``b = c b' + (1-c) r``
  with ``c = min_h b(h) / b'(h)``, so ``V(b) <= C·b + c (V(b') - C·b')``: the
  merge loses ``(1 - c)`` of ``b'``'s margin below the corners;
* the *Lipschitz* bound: ``|V(b) - V(b')| <= span(V_t) ||b - b'||_1 / 2``, and
  with span about 200 (the corridor) over 30 steps a 1 % budget leaves
  ``epsilon`` of about 6e-4.

After an anytime run of the given seconds this prints, per step, the nodes
the search made, how many have another node with ``c >= 0.99 / 0.95 / 0.9``
(support inside theirs), and the median L1 distance to the nearest node of
the same support.  Few near neighbours means merging would save little
search and cost bound.

    python bench/bench_merge.py [--seconds 15] [--domain corridor] [--beta 1]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from tables import Results

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from agr_plan import load_text  # noqa: E402
from agr_plan.application import SolveOptions, solve  # noqa: E402


def ratio_neighbours(nodes) -> np.ndarray:
    """Per node, the largest ``c = min_h b(h) / b'(h)`` over the other nodes
    ``b'`` whose support lies inside its own."""
    sigs = np.array([n.sig for n in nodes], dtype=np.uint64)
    best = np.zeros(len(nodes))
    for i, n in enumerate(nodes):
        dense = dict(zip(n.loc.tolist(), n.probs.tolist()))
        for j in np.flatnonzero((sigs & ~n.sig) == 0).tolist():
            if j == i:
                continue
            m = nodes[j]
            c = min((dense.get(h, 0.0) / p for h, p in zip(m.loc.tolist(), m.probs.tolist())), default=0.0)
            best[i] = max(best[i], c)
    return best


def nearest_l1(nodes) -> list[float]:
    """Per node with another node of the same support, the L1 distance to
    the nearest such node."""
    groups: dict[bytes, list] = {}
    for n in nodes:
        groups.setdefault(n.loc.tobytes(), []).append(n)
    out = []
    for group in groups.values():
        if len(group) < 2:
            continue
        order = [np.argsort(n.loc) for n in group]
        probs = np.array([n.probs[o] for n, o in zip(group, order)])
        for i in range(len(group)):
            d = np.abs(probs - probs[i]).sum(axis=1)
            d[i] = np.inf
            out.append(float(d.min()))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--domain", default="corridor", help="a bundled domain (corridor, kitchen, map)")
    ap.add_argument("--beta", type=float, default=1.0)
    ap.add_argument("--quick", action="store_true", help="a 2 s search")
    args = ap.parse_args()
    if args.quick:
        args.seconds = 2.0
    results = Results("merge", quick=args.quick)
    d = ROOT / "domains" / args.domain
    problem = load_text(*((d / f).read_text() for f in ("domain.pddl", "observer.pddl", "goals.txt")))
    r = solve(problem, SolveOptions(target_model="boltzmann", target_parameters={"beta": args.beta},
                                    solver="anytime", time_limit=args.seconds))
    model, search = r.model, r.search
    results.note(f"{args.domain}, beta {args.beta:g}, {args.seconds:g} s: bounds [{r.lower:.3f}, {r.upper:.3f}], "
                 f"{len(search.memo)} nodes; the search's CPU and wall seconds are the first row's")
    print(results.notes[-1] + "\n")
    header = ["step", "nodes", "c >= 0.99", "c >= 0.95", "c >= 0.9", "median L1 to the nearest (same support)"]
    rows = []
    by_step: dict[int, list] = {}
    for (t, _), n in sorted(search.memo.items(), key=lambda kv: (kv[0][0], kv[1].loc.tobytes(), kv[0][1])):
        if t < model.horizon:
            by_step.setdefault(t, []).append(n)
    for t in sorted(by_step):
        if t % 3 and t != max(by_step):
            continue
        nodes = by_step[t]
        c = ratio_neighbours(nodes)
        l1 = nearest_l1(nodes)
        rows.append(results.timed([str(t), str(len(nodes))]
                                  + [f"{100 * float((c >= x).mean()):.1f} %" for x in (0.99, 0.95, 0.9)]
                                  + ["-" if not l1 else f"{float(np.median(l1)):.4f}"]))
    print(results.write(header, rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
