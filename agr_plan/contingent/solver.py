"""Solvers of P_AGR: the :class:`Solver` protocol, its implementations and their registry.

A solver turns a compiled model into a :class:`SolveResult` -- certified
``[lower, upper]`` on the optimal value and a plan that earns ``lower`` --
within one :class:`~agr_plan.contingent.budget.Budget`.  The built-in ones,
by name (:data:`SOLVERS`, the order ``--solver`` lists them in):

* ``exact`` (:class:`ExactSolver`) -- depth-first branch and bound
  (:mod:`~agr_plan.contingent.exact`): fastest when beliefs stay few (a
  deterministic target), exact when it finishes; with a budget its frontier
  follows the alpha-vector policy.
* ``anytime`` (:class:`AnytimeSolver`) -- heuristic trials with certified
  bounds (:mod:`~agr_plan.contingent.anytime`): alpha vectors below,
  sawtooth above, stopping at a relative ``gap``; the tool for stochastic
  targets and large models.  With ``workers`` > 1 it forks helper processes
  that run trials of their own and share their bounds
  (:mod:`~agr_plan.contingent.parallel`).
* ``auto`` (:class:`AutoSolver`, the default) -- the exact search for a
  deterministic target and the anytime search for a stochastic one.  With a
  time limit, a deterministic target's exact search gets :data:`EXACT_SHARE`
  of the time left once its fully observable bound is computed; when it has
  not finished by then, the anytime search continues on the rest from the
  same sparse model, fully observable corners and alpha vectors.  The
  reason: depth-first branch and bound certifies nothing at the root until
  a whole subtree closes, so on a large map its gap stays where it started
  while the trials close theirs; where it does finish it is the faster of
  the two, hence it goes first (docs/design.md §5).  Trying the exact search
  first on a stochastic target would only cost time: there every
  observation history is a belief of its own and only the anytime search's
  bounds prune them.

The application gives a run without a memory limit the default one
(:func:`~agr_plan.contingent.budget.default_memory_limit_mb`).  Other solvers (SARSOP over the exported POMDP, an online
observer) implement the same protocol and join with :func:`register_solver`.
"""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Mapping, Protocol, runtime_checkable

from agr_plan.compile.model import AgrModel
from agr_plan.contingent.anytime import AnytimeSearch, AnytimeStats, relative_gap
from agr_plan.contingent.bounds import CornerBound, LowerBound
from agr_plan.contingent.budget import Budget, SearchLimits
from agr_plan.contingent.exact import AndOrSearch, SearchResult, SearchStats
from agr_plan.contingent.parallel import ParallelTrials
from agr_plan.contingent.plantree import PlanNode, PlanSource, build_plan_tree
from agr_plan.registry import Registry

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


#: a progress callback (None: no reports)
ProgressFn = Callable[[Progress], None] | None


@dataclass(frozen=True, slots=True, kw_only=True)
class SearchOptions:
    """What a solve needs beyond its budget.

    ``workers``: processes of the anytime search (helpers share their
    bounds, :mod:`~agr_plan.contingent.parallel`; the exact search runs in
    one).  ``plan_depth``: how many steps from the root the plan unrolls the
    anytime search's policy past the nodes it explored (None: up to
    :data:`~agr_plan.contingent.plantree.MAX_PLAN_NODES` plan nodes); below,
    its frontier nodes run the same policy when executed."""

    workers: int = 1
    plan_depth: int | None = None
    #: settings of a particular solver by name, e.g. SARSOP's ``pomdpsol``;
    #: the application passes every solve option here, and a solver reads
    #: the ones it declares
    settings: Mapping[str, object] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class SolveResult:
    """The outcome of a solve: certified ``[lower, upper]`` on the optimal
    value, ``value == lower`` is what ``plan`` earns (exactly when
    ``exact``), ``solver`` the name of the search that produced it,
    ``stopped_by`` the budget that stopped it (None: it finished), ``nodes``
    the OR nodes expanded, ``seconds`` on the budget's clock."""

    value: float
    lower: float
    upper: float
    exact: bool
    solver: str
    stopped_by: str | None
    nodes: int
    seconds: float
    plan: PlanNode
    stats: SearchStats | AnytimeStats | Any  # another solver's own statistics
    search: PlanSource = field(repr=False)  # what the plan was extracted from
    plan_seconds: float = 0.0  # of ``seconds``: extracting the plan

    @property
    def gap(self) -> float:
        return relative_gap(self.lower, self.upper)


@runtime_checkable
class Solver(Protocol):
    """A way to solve P_AGR from the model's initial belief.

    :meth:`solve` stops within ``budget`` (its limits, and its ``gap`` where
    the solver certifies one) and returns bounds that hold: ``lower`` is
    what the returned plan earns in expectation, ``upper`` is at least the
    optimal value.  ``progress`` is called about once a second during long
    solves.  ``name`` is what ``--solver`` and :data:`SOLVERS` call it."""

    name: str

    def solve(self, model: AgrModel, options: SearchOptions, budget: Budget, *,
              progress: ProgressFn = None) -> SolveResult: ...


def prepare_solver(name: str, settings: Mapping[str, object]) -> Solver:
    """The solver ``name``, its own checks of ``settings`` run first: a
    solver may declare ``reads`` (the solve options it takes from
    ``settings``) and ``prepare(settings)`` (raise before any work, e.g.
    when an external program is missing)."""
    solver = solver_named(name)
    prepare = getattr(solver, "prepare", None)
    if prepare is not None:
        prepare(settings)
    return solver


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


def _report(progress: ProgressFn, solver: str, budget: Budget) -> Callable | None:
    if progress is None:
        return None

    def exact_cb(stats: SearchStats) -> None:
        progress(Progress(solver, budget.elapsed(), stats.expanded, None, None))

    def anytime_cb(stats: AnytimeStats) -> None:
        h = stats.history[-1] if stats.history else (0.0, None, None)
        progress(Progress(solver, budget.elapsed(), stats.expanded, h[1], h[2]))

    return exact_cb if solver == "exact" else anytime_cb


class ExactSolver:
    """``exact``: the depth-first branch and bound of
    :class:`~agr_plan.contingent.exact.AndOrSearch`; ``options`` are not
    consulted (one process, and its plan is the whole memo)."""

    name = "exact"

    def solve(self, model: AgrModel, options: SearchOptions, budget: Budget, *,
              progress: ProgressFn = None) -> SolveResult:
        with recursion_headroom(model.horizon):
            search = AndOrSearch(model, progress=_report(progress, "exact", budget), budget=budget)
            return self.result(search, search.solve(), budget)

    @staticmethod
    def result(search: AndOrSearch, r: SearchResult, budget: Budget) -> SolveResult:
        """The solve result of a finished (or stopped) exact search, its plan extracted."""
        t0 = time.perf_counter()
        plan = build_plan_tree(search, deadline=budget.stage_deadline())
        return SolveResult(r.value, r.lower, r.upper, r.exact, "exact", r.stats.stopped_by,
                           r.stats.expanded, budget.elapsed(), plan, r.stats, search, time.perf_counter() - t0)


@dataclass(frozen=True, slots=True)
class WarmStart:
    """What an earlier search hands the anytime search: its alpha vectors
    and corners (over one sparse model), and the seconds and nodes it spent."""

    lower: LowerBound
    corners: CornerBound
    seconds: float
    nodes: int


class AnytimeSolver:
    """``anytime``: the trials of :class:`~agr_plan.contingent.anytime.AnytimeSearch`,
    with ``options.workers`` processes (:mod:`~agr_plan.contingent.parallel`)
    and its plan unrolled ``options.plan_depth`` steps."""

    name = "anytime"

    def solve(self, model: AgrModel, options: SearchOptions, budget: Budget, *,
              progress: ProgressFn = None, start: WarmStart | None = None) -> SolveResult:
        """As :meth:`Solver.solve`; ``start``: bounds to begin from instead of new ones."""
        with recursion_headroom(model.horizon):
            search = AnytimeSearch(model, budget, gap=budget.limits.gap, progress=_report(progress, "anytime", budget),
                                   lower=None if start is None else start.lower,
                                   corners=None if start is None else start.corners)
            if start is not None:
                search.stats.exact_seconds, search.stats.exact_nodes = start.seconds, start.nodes
            helpers = ParallelTrials(search, options.workers)
            try:
                r = search.solve()
            finally:
                helpers.close()
            t0 = time.perf_counter()
            plan = build_plan_tree(search, unroll_depth=options.plan_depth, deadline=budget.stage_deadline())
            stopped = r.stats.stopped_by if r.stats.stopped_by not in ("exact",) else None
            return SolveResult(r.value, r.lower, r.upper, r.exact, "anytime", stopped,
                               r.stats.expanded + r.stats.helper_expanded + r.stats.exact_nodes, budget.elapsed(),
                               plan, r.stats, search, time.perf_counter() - t0)


class AutoSolver:
    """``auto``: :class:`ExactSolver` for a deterministic target without a
    time limit; with one, the exact search for :data:`EXACT_SHARE` of the
    time its fully observable bound leaves, then (when it has not finished
    and no budget is spent) :class:`AnytimeSolver` on the rest from its
    bounds; the anytime search for a stochastic target (module docstring)."""

    name = "auto"

    def __init__(self, exact: ExactSolver, anytime: AnytimeSolver) -> None:
        self.exact = exact
        self.anytime = anytime

    def solve(self, model: AgrModel, options: SearchOptions, budget: Budget, *,
              progress: ProgressFn = None) -> SolveResult:
        if not _deterministic_target(model):
            return self.anytime.solve(model, options, budget, progress=progress)
        if budget.limits.time_limit is None:
            return self.exact.solve(model, options, budget, progress=progress)
        return self._exact_then_anytime(model, options, budget, progress)

    def _exact_then_anytime(self, model: AgrModel, options: SearchOptions, budget: Budget,
                            progress: ProgressFn) -> SolveResult:
        """The exact search's nodes are let go before the anytime search
        starts (their memory is the anytime search's)."""
        with recursion_headroom(model.horizon):
            search = AndOrSearch(model, progress=_report(progress, "exact", budget), budget=budget,
                                 deadline_share=EXACT_SHARE)
            r = search.solve()
            if r.exact or r.stats.stopped_by != "deadline":
                return self.exact.result(search, r, budget)
            lower, corners, nodes = search.frontier.lower, search.corners, r.stats.expanded
            del search, r
            start = WarmStart(lower, corners, budget.elapsed(), nodes)
            return self.anytime.solve(model, options, budget, progress=progress, start=start)


_EXACT, _ANYTIME = ExactSolver(), AnytimeSolver()
#: the solvers by name, in the order they are offered (the first is the
#: default); the three searches are built in, others join with :func:`register_solver`
SOLVERS: Registry[Solver] = Registry("solver", "solver", (AutoSolver(_EXACT, _ANYTIME), _EXACT, _ANYTIME))


def register_solver(solver: Solver) -> Solver:
    """Add ``solver`` to :data:`SOLVERS` under its name; a name already
    taken is refused (OptionError naming ``solver``)."""
    return SOLVERS.add(solver)


def solver_named(name: str) -> Solver:
    """The registered solver called ``name``; an unknown name is an
    OptionError naming ``solver`` and listing the known ones."""
    return SOLVERS.spec(name)



def solve_model(model: AgrModel, limits: SearchLimits = SearchLimits(), solver: str = "auto",
                progress: ProgressFn = None, budget: Budget | None = None, workers: int = 1,
                plan_depth: int | None = None, settings: Mapping[str, object] | None = None) -> SolveResult:
    """Solve ``model`` from its initial belief within ``limits`` with the
    solver registered as ``solver`` (:func:`solver_named`).

    ``budget``: an account already running (e.g. started before parsing,
    so the limits count from the first second); otherwise one starts now
    (and ``limits`` are its limits).  ``workers``, ``plan_depth``,
    ``settings``: the :class:`SearchOptions`."""
    chosen = solver_named(solver)
    if budget is None:
        budget = Budget(limits)
    options = SearchOptions(workers=workers, plan_depth=plan_depth, settings=dict(settings or {}))
    return chosen.solve(model, options, budget, progress=progress)
