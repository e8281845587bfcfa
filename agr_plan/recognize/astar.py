"""A* on the compact task, with a node limit.

States are ints (bitsets); the heuristic is a function of the state and must
be admissible (it need not be consistent: a state reached again more cheaply
is reopened).  Ties on f are broken towards the lower h (deeper nodes), then
towards the most recently generated node, which keeps A* from wandering
through plateaus of equal f.  Heuristic values are cached per state.

With a cost ``bound`` the search stops as soon as the smallest f on the
open list exceeds it: every node expanded had the smallest f then, and with
an admissible heuristic some node on an optimal path is always open with
f at most the optimal cost, so that f is a proven lower bound on the
optimal cost (the result is then not ``exact``).
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

from agr_plan.errors import SearchError
from agr_plan.task.task import Condition, Operator

INF = math.inf
EPS = 1e-9


class SearchBudgetError(SearchError):
    """A search stopped by its node or time limit without an answer (a budget,
    not a bug: exit code 3).  ``lower``: a proven lower bound on the optimal
    cost when it stopped (the smallest f on its open list, as for a cost
    bound: module docstring), None when it has none."""

    exit_code = 3

    def __init__(self, message: str, lower: float | None = None) -> None:
        super().__init__(message)
        self.lower = lower


@dataclass(frozen=True, slots=True)
class SearchResult:
    """``cost`` is inf when no plan exists; ``plan`` lists operator indices
    (into the operator sequence given to :func:`astar`).  Not ``exact``:
    the search stopped at its cost bound, and ``cost`` is a lower bound on
    the optimal cost, above the bound (``plan`` is None)."""

    cost: float
    plan: tuple[int, ...] | None
    expanded: int
    evaluated: int
    seconds: float
    exact: bool = True


class Successors:
    """Applicable operators of a state, indexed by one positive precondition
    atom of each single-clause operator."""

    def __init__(self, operators: Sequence[Operator]) -> None:
        self.operators = operators
        self.by_atom: dict[int, list[int]] = {}
        self.free: list[int] = []
        for i, op in enumerate(operators):
            clauses = op.precondition.clauses
            if len(clauses) == 1 and clauses[0][0]:
                pos = clauses[0][0]
                self.by_atom.setdefault((pos & -pos).bit_length() - 1, []).append(i)
            else:
                self.free.append(i)

    def __call__(self, state: int) -> list[int]:
        ops = self.operators
        out = [i for i in self.free if ops[i].precondition.holds(state)]
        s = state
        by_atom = self.by_atom
        while s:
            low = s & -s
            cands = by_atom.get(low.bit_length() - 1)
            if cands:
                for i in cands:
                    pre = ops[i].precondition.clauses[0]
                    if state & pre[0] == pre[0] and not state & pre[1]:
                        out.append(i)
            s ^= low
        return out


def astar(init: int, operators: Sequence[Operator], goal: Condition, heuristic: Callable[[int], float],
          max_nodes: int, what: str = "the task", successors: Successors | None = None,
          time_limit: float | None = None, bound: float = INF) -> SearchResult:
    """Optimal cost (and plan) from ``init`` to a state satisfying ``goal``;
    with a finite ``bound``, only whether it is at most ``bound`` (module
    docstring: otherwise a lower bound above it, not ``exact``).

    Raises :class:`SearchBudgetError` after ``max_nodes`` expansions or
    ``time_limit`` seconds."""
    t0 = time.perf_counter()
    deadline = t0 + time_limit if time_limit is not None else INF
    succ = successors or Successors(operators)
    hcache: dict[int, float] = {}

    def h_of(s: int) -> float:
        v = hcache.get(s)
        if v is None:
            v = hcache[s] = heuristic(s)
        return v

    h0 = h_of(init)
    if h0 == INF:
        return SearchResult(INF, None, 0, len(hcache), time.perf_counter() - t0)
    cutoff = bound + EPS * max(1.0, abs(bound))
    best = {init: 0.0}
    parent: dict[int, tuple[int, int]] = {}
    counter = 0
    heap = [(h0, h0, 0, 0.0, init)]
    expanded = 0
    pop, push = heapq.heappop, heapq.heappush
    while heap:
        f, _, _, g, s = pop(heap)
        if g > best[s] + EPS:
            continue  # a stale entry: s was reached more cheaply since
        if f > cutoff:
            return SearchResult(f, None, expanded, len(hcache), time.perf_counter() - t0, exact=False)
        if goal.holds(s):
            plan = []
            while s != init:
                s, i = parent[s]
                plan.append(i)
            plan.reverse()
            return SearchResult(g, tuple(plan), expanded, len(hcache), time.perf_counter() - t0)
        expanded += 1
        if expanded > max_nodes:
            raise SearchBudgetError(
                f"A* expanded its node limit of {max_nodes} nodes without solving {what} "
                f"({len(best)} states reached; raise `max_nodes` or use `planner` fast-downward)", lower=f)
        if not expanded & 1023 and time.perf_counter() > deadline:
            raise SearchBudgetError(
                f"A* ran out of its time limit of {time_limit:g} s without solving {what} "
                f"({expanded} nodes expanded; raise `time_limit`)", lower=f)
        for i in succ(s):
            op = operators[i]
            t = op.apply(s)
            ng = g + op.cost
            if ng < best.get(t, INF) - EPS:
                ht = h_of(t)
                if ht == INF:
                    continue
                best[t] = ng
                parent[t] = (s, i)
                counter -= 1
                push(heap, (ng + ht, ht, counter, ng, t))
    return SearchResult(INF, None, expanded, len(hcache), time.perf_counter() - t0)
