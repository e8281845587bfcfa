"""Benchmark the frontend and the compact task.

1. Parse + ground a W x W grid navigation problem (target on a grid, a
   trivial observer) for W = 10, 20, 30: seconds per stage, atoms, operators.
2. Breadth-first search over the joint space of a two-agent grid problem
   (target and observer both walk an N x N grid; every operator of both
   agents is a move of the joint system): reachable states and expansions
   per second through :class:`~agr_plan.task.successors.SuccessorGenerator`.

    python bench/bench_task.py [--quick]

Machines are shared and noisy: compare ratios within one run.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import deque

from tables import Results

from agr_plan import load_text
from agr_plan.task.ground import ground
from agr_plan.task.successors import SuccessorGenerator


def grid_files(w: int, observer_walks: bool) -> dict[str, str]:
    cells = [f"c{x}_{y}" for y in range(w) for x in range(w)]
    adj = []
    for y in range(w):
        for x in range(w):
            for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                if 0 <= x + dx < w and 0 <= y + dy < w:
                    adj.append(f"(adj c{x}_{y} c{x + dx}_{y + dy})")
    domain = f"""(define (domain grid)
  (:requirements :strips :typing)
  (:types cell)
  (:predicates (at ?c - cell) (adj ?c ?d - cell))
  (:action move :parameters (?from ?to - cell)
    :precondition (and (at ?from) (adj ?from ?to))
    :effect (and (not (at ?from)) (at ?to))))
(define (problem grid-start) (:domain grid)
  (:objects {' '.join(cells)} - cell)
  (:init (at c0_0) {' '.join(adj)}))
"""
    walk = """
  (:action step :parameters (?from ?to - cell)
    :precondition (and (me ?from) (adj ?from ?to))
    :effect (and (not (me ?from)) (me ?to)))""" if observer_walks else ""
    observer = f"""(define (domain watcher)
  (:requirements :strips :typing)
  (:types cell)
  (:predicates (me ?c - cell) (adj ?c ?d - cell))
  (:action idle :parameters ()){walk})
(define (problem watcher-task) (:domain watcher)
  (:init (me c{w - 1}_{w - 1})))
"""
    return {"domain.pddl": domain, "observer.pddl": observer, "goals.txt": f"(at c{w - 1}_0)\n"}


def load(files: dict[str, str]):
    t0 = time.perf_counter()
    p = load_text(files["domain.pddl"], files["observer.pddl"], files["goals.txt"])
    t1 = time.perf_counter()
    task = ground(p)
    t2 = time.perf_counter()
    return task, t1 - t0, t2 - t1


def bfs(task) -> tuple[int, float]:
    ops = task.target_operators + task.observer_operators
    gen = SuccessorGenerator.for_operators(ops)
    seen = {task.init}
    queue = deque([task.init])
    t0 = time.perf_counter()
    while queue:
        s = queue.popleft()
        for i in gen.applicable(s):
            n = ops[i].apply(s)
            if n not in seen:
                seen.add(n)
                queue.append(n)
    return len(seen), time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the smallest grid of each table only")
    args = ap.parse_args()
    results = Results("task-ground", quick=args.quick)
    rows = []
    for w in ((10,) if args.quick else (10, 20, 30)):
        task, tp, tg = load(grid_files(w, False))
        rows.append(results.timed((f"grid {w}x{w}", f"{tp:.3f}", f"{tg:.3f}", str(len(task.atoms)),
                                   str(len(task.target_operators)))))
    print(results.write(("problem", "parse s", "ground s", "atoms", "target ops"), rows))
    print()
    results = Results("task-bfs", quick=args.quick)
    rows = []
    for n in ((12,) if args.quick else (12, 18)):
        task, _, _ = load(grid_files(n, True))
        states, secs = bfs(task)
        rows.append(results.timed((f"2 agents {n}x{n}", str(states), f"{secs:.3f}", f"{states / secs:,.0f}")))
    print(results.write(("problem", "reachable states", "BFS s", "expansions/s"), rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
