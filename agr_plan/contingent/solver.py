"""Choosing and running a solver for P_AGR.

Two searches share one budget (:class:`~agr_plan.contingent.budget.Budget`):

* ``exact`` -- depth-first branch and bound (:mod:`~agr_plan.contingent.exact`):
  fastest when beliefs stay few (a deterministic target), exact when it
  finishes; with a budget its frontier follows the alpha-vector policy.
* ``anytime`` -- heuristic trials with certified bounds
  (:mod:`~agr_plan.contingent.anytime`): alpha vectors below, sawtooth above,
  stopping at a relative ``gap``; the tool for stochastic targets and large
  models.

With ``workers`` > 1 the anytime search forks helper processes that run
trials of their own and share their bounds
(:mod:`~agr_plan.contingent.parallel`).

``auto`` (the default) runs the exact search for a deterministic target and
the anytime search for a stochastic one.  With a time limit, a
deterministic target's exact search gets :data:`EXACT_SHARE` of the time
left once its fully observable bound is computed; when it has not finished
by then, the anytime search continues on the rest from the same sparse
model, fully observable corners and alpha vectors (on the 10^6-hypothesis
scaled map, 40x40 with 7 stations, the exact search alone keeps an 8 % gap
after 600 s; this way the gap is 1 % after 511 s).  (An earlier ``auto`` first tried
the exact search on a tenth of the budget: on the bundled corridor with a
Boltzmann target, beta 5, the anytime search alone closes the gap in 1 s
where the exact search does not finish in 60 s, so the try only cost time.)  A run with no limit at all gets
the default memory limit (:func:`~agr_plan.contingent.budget.default_memory_limit_mb`).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Callable, Iterator

from agr_plan.compile.model import AgrModel
from agr_plan.contingent.budget import Budget, SearchLimits
from agr_plan.contingent.parallel import ParallelTrials
from agr_plan.contingent.plantree import PlanNode, build_plan_tree
from agr_plan.contingent.exact import AndOrSearch, SearchStats
from agr_plan.contingent.anytime import AnytimeSearch, AnytimeStats, relative_gap
from agr_plan.errors import OptionError

SOLVERS = ("auto", "exact", "anytime")

#: with a time limit, the share of the time left after the fully observable
#: bound that ``auto`` gives the exact search of a deterministic target
#: before the anytime search takes over
EXACT_SHARE = 0.3


@dataclass(frozen=True, slots=True)
class Progress:
    """What a progress callback receives about once a second."""

    solver: str
    seconds: float
    nodes: int
    lower: float | None
    upper: float | None


@dataclass
class SolveResult:
    """The outcome of :func:`solve_model`: certified ``[lower, upper]`` on
    the optimal value, ``value == lower`` is what ``plan`` earns (exactly
    when ``exact``), ``solver`` the search that produced it."""

    value: float
    lower: float
    upper: float
    exact: bool
    solver: str
    stopped_by: str | None
    nodes: int
    seconds: float
    plan: PlanNode
    stats: SearchStats | AnytimeStats
    search: AndOrSearch | AnytimeSearch = dataclasses.field(repr=False)
    plan_seconds: float = 0.0  # of ``seconds``: extracting the plan

    @property
    def gap(self) -> float:
        return relative_gap(self.lower, self.upper)


@contextmanager
def recursion_headroom(horizon: int) -> Iterator[None]:
    """Raise the recursion limit for a search of ``horizon`` steps (the
    searches and their bounds recurse a few frames per step) and restore it."""
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, 8 * horizon + 1000))
    try:
        yield
    finally:
        sys.setrecursionlimit(old)


def _deterministic_target(model: AgrModel) -> bool:
    return not model.target.spec.spreads


def solve_model(model: AgrModel, limits: SearchLimits = SearchLimits(), solver: str = "auto",
                progress: Callable[[Progress], None] | None = None,
                budget: Budget | None = None, workers: int = 1, plan_depth: int | None = None) -> SolveResult:
    """Solve ``model`` from its initial belief within ``limits``.

    ``budget``: an account already running (e.g. started before parsing,
    so the limits count from the first second); otherwise one starts now.
    ``workers``: processes of the anytime search (helpers share their
    bounds, :mod:`~agr_plan.contingent.parallel`; the exact search runs in
    one).  ``plan_depth``: how many steps from the root the plan unrolls the
    anytime search's policy past the nodes it explored (None: up to
    :data:`~agr_plan.contingent.plantree.MAX_PLAN_NODES` plan nodes); below,
    its frontier nodes run the same policy when executed."""
    if solver not in SOLVERS:
        raise OptionError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
    if budget is None:
        budget = Budget(limits)
    limits = budget.limits
    with recursion_headroom(model.horizon):
        if solver == "auto" and _deterministic_target(model):
            if limits.time_limit is None:
                return _exact(model, budget, progress)
            return _exact_then_anytime(model, budget, progress, workers, plan_depth)
        if solver == "exact":
            return _exact(model, budget, progress)
        return _anytime(model, budget, progress, workers, plan_depth=plan_depth)


def _report(progress, solver: str, budget: Budget) -> Callable:
    if progress is None:
        return None

    def exact_cb(stats: SearchStats) -> None:
        progress(Progress(solver, budget.elapsed(), stats.expanded, None, None))

    def anytime_cb(stats: AnytimeStats) -> None:
        h = stats.history[-1] if stats.history else (0.0, None, None)
        progress(Progress(solver, budget.elapsed(), stats.expanded, h[1], h[2]))

    return exact_cb if solver == "exact" else anytime_cb


def _exact(model: AgrModel, budget: Budget, progress) -> SolveResult:
    search = AndOrSearch(model, progress=_report(progress, "exact", budget), budget=budget)
    return _exact_result(search, search.solve(), budget)


def _exact_result(search: AndOrSearch, r, budget: Budget) -> SolveResult:
    t0 = time.perf_counter()
    plan = build_plan_tree(search)
    return SolveResult(r.value, r.lower, r.upper, r.exact, "exact", r.stats.stopped_by,
                       r.stats.expanded, budget.elapsed(), plan, r.stats, search, time.perf_counter() - t0)


def _exact_then_anytime(model: AgrModel, budget: Budget, progress, workers: int,
                        plan_depth: int | None = None) -> SolveResult:
    """The exact search until :data:`EXACT_SHARE` of the time its fully
    observable bound leaves, then (when it has not finished and no budget
    is spent) the anytime search on the rest, from the exact search's sparse
    model, corners and alpha vectors; the exact search's nodes are let go
    (their memory is the anytime search's)."""
    search = AndOrSearch(model, progress=_report(progress, "exact", budget), budget=budget,
                         deadline_share=EXACT_SHARE)
    r = search.solve()
    if r.exact or r.stats.stopped_by != "deadline":
        return _exact_result(search, r, budget)
    lower, corners, nodes = search.frontier.lower, search.corners, r.stats.expanded
    del search, r
    return _anytime(model, budget, progress, workers, lower=lower, corners=corners,
                    exact=(budget.elapsed(), nodes), plan_depth=plan_depth)


def _anytime(model: AgrModel, budget: Budget, progress, workers: int = 1, lower=None, corners=None,
             exact: tuple[float, int] = (0.0, 0), plan_depth: int | None = None) -> SolveResult:
    search = AnytimeSearch(model, budget, gap=budget.limits.gap, progress=_report(progress, "anytime", budget),
                           lower=lower, corners=corners)
    search.stats.exact_seconds, search.stats.exact_nodes = exact
    helpers = ParallelTrials(search, workers)
    try:
        r = search.solve()
    finally:
        helpers.close()
    t0 = time.perf_counter()
    plan = build_plan_tree(search, unroll_depth=plan_depth)
    stopped = r.stats.stopped_by if r.stats.stopped_by not in ("exact",) else None
    return SolveResult(r.value, r.lower, r.upper, r.exact, "anytime", stopped,
                       r.stats.expanded + r.stats.helper_expanded + r.stats.exact_nodes, budget.elapsed(), plan,
                       r.stats, search, time.perf_counter() - t0)

