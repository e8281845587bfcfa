"""The application layer: one pipeline from a loaded problem to a plan.

:func:`solve` is the only place where the stages run in sequence -- the
command line, ``evaluate``, ``reproduce``, the public API
(:mod:`agr_plan.api`) and the benchmarks build a :class:`SolveOptions` and
call it:

1. every option is checked (:meth:`SolveOptions.check`) before any work;
   errors are :class:`~agr_plan.errors.OptionError` naming the *parameter*
   (``horizon``, ``target_model``), which the command layer alone turns into a flag;
2. the problem is grounded (unless a grounding is passed in to be reused),
   compiled into P_AGR (docs/design.md §2-§4), solved under the budgets by
   the exact branch and bound or the anytime search
   (:func:`~agr_plan.contingent.solver.solve_model`, §5), and the plan tree is
   extracted; the budgets count from the start of the call (or from
   ``started``), so grounding and compiling spend them too -- past the
   slack of :mod:`agr_plan.limits` they stop with a
   :class:`~agr_plan.errors.BudgetError` (no bound from a belief exists
   before the model does; a stop while compiling carries the grounded
   task's trivial bounds, :mod:`agr_plan.compile.trivial`);
3. the recursion limit is raised for the horizon around the work (the search
   and its bounds recurse once or twice per time step) and restored after,
   so no caller has to raise it.

The result is a :class:`Solution`: the root's bounds, the search statistics,
the plan tree and the compiled model, with per-stage timings; its
:meth:`Solution.policy` runs the plan online against any simulator.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass
from typing import Callable

from agr_plan.application.options import SolveOptions
from agr_plan.compile import compile_agr
from agr_plan.compile.model import AgrModel
from agr_plan.compile.trivial import trivial_bounds
from agr_plan.contingent.anytime import AnytimeStats, relative_gap
from agr_plan.contingent.budget import Budget
from agr_plan.contingent.exact import SearchStats
from agr_plan.contingent.online import Policy
from agr_plan.contingent.plantree import PlanExecutor, PlanNode
from agr_plan.contingent.solver import (
    SOLVERS,
    Progress,
    prepare_solver,
    recursion_headroom,
    register_solver,
    solve_model,
)
from agr_plan.errors import BudgetError
from agr_plan.limits import StageLimit
from agr_plan.options import declarations
from agr_plan.pddl.problem import AgrProblem
from agr_plan.pomdp.bridge import SarsopSolver
from agr_plan.task.ground import ground
from agr_plan.task.task import GroundTask


@dataclass(frozen=True, slots=True)
class Solution:
    """The result of :func:`solve`.

    ``value`` is what the returned plan earns in expectation from ``t = 0``
    (``== lower``); ``[lower, upper]`` brackets the optimum, with
    ``exact`` when they meet (else ``stopped_by`` says why the search
    stopped: a budget, or ``"gap"`` when the requested gap was reached);
    ``solver`` is the search that produced it and ``nodes`` the OR nodes it
    expanded.  ``plan`` is the root of the plan tree (for SARSOP, its
    alpha-vector policy unrolled; then ``value`` is that policy's exact
    H-step value, ``exact`` says whether it could be evaluated, and
    ``[lower, upper]`` are SARSOP's own bounds),
    ``model`` the compiled P_AGR, ``task`` its grounding, ``problem`` the
    lifted input it was solved for, ``timings`` the seconds per stage
    (ground, compile, search, plan)."""

    value: float
    lower: float
    upper: float
    exact: bool
    stats: SearchStats | AnytimeStats | object
    plan: PlanNode
    model: AgrModel
    task: GroundTask
    problem: AgrProblem
    options: SolveOptions
    timings: dict[str, float]
    solver: str = "exact"
    stopped_by: str | None = None
    nodes: int = 0
    #: the search object itself (its memo and bounds), for inspection and benchmarks
    search: object | None = dataclasses.field(default=None, repr=False, compare=False)

    @property
    def gap(self) -> float:
        """The certified relative gap ``(upper - lower) / max(|lower|, |upper|)``."""
        return relative_gap(self.lower, self.upper)

    @property
    def solved(self) -> bool:
        """Whether the run did what was asked: solved exactly, or stopped
        within the requested gap (not by a budget)."""
        return self.exact or self.stopped_by == "gap"

    @property
    def goal_names(self) -> tuple[str, ...]:
        return self.task.goal_names

    def policy(self) -> Policy:
        """A fresh online executor of the plan at ``t = 0`` (see
        :class:`~agr_plan.contingent.online.Policy`)."""
        return Policy(self.model, self.plan, self.problem.predicates, self.problem.objects)

    def executor_factory(self) -> Callable[[], PlanExecutor]:
        """A picklable function that makes a fresh executor of the plan on
        model indices at ``t = 0``, as the simulator drives it
        (``action()``, ``update(action, observation)``).  It carries the
        model and the plan only, so it travels cheaply to worker processes."""
        return functools.partial(PlanExecutor, self.model, self.plan)


def check_call(problem: object, options: object, **callbacks: object) -> None:
    """The arguments of a pipeline, checked at the boundary: ``problem`` an
    :class:`AgrProblem`, ``options`` a :class:`SolveOptions`, every callback
    None or callable -- a ``TypeError`` naming the parameter otherwise,
    before any work."""
    if not isinstance(problem, AgrProblem):
        raise TypeError(f"problem must be an agr_plan.Problem (from agr_plan.load or agr_plan.load_text), "
                        f"got {type(problem).__name__}")
    if not isinstance(options, SolveOptions):
        raise TypeError(f"options must be a SolveOptions, got {type(options).__name__}")
    for name, fn in callbacks.items():
        if fn is not None and not callable(fn):
            raise TypeError(f"{name} must be None or a function, got {type(fn).__name__}")


# the solvers of the application: the searches of agr_plan.contingent and
# SARSOP on the export (the one solver that needs the POMDP layer)
if SarsopSolver.name not in SOLVERS:
    register_solver(SarsopSolver())


def with_goal_reward(problem: AgrProblem, options: SolveOptions) -> AgrProblem:
    """``problem`` with the goal reward of ``options`` (when it sets one)."""
    if options.goal_reward is None:
        return problem
    return dataclasses.replace(problem, goal_reward=float(options.goal_reward))


def stage_limit(options: SolveOptions, started: float | None = None) -> StageLimit:
    """The limit the stages before the search check (:mod:`agr_plan.limits`):
    the options' time and memory limits, counted from ``started`` (default:
    now)."""
    limits = options.limits
    return StageLimit(time_limit=limits.time_limit, max_memory_mb=limits.max_memory_mb, start=started)


def build_model(problem: AgrProblem, options: SolveOptions, task: GroundTask | None = None,
                timings: dict[str, float] | None = None,
                check: StageLimit | None = None) -> tuple[AgrModel, GroundTask]:
    """Check the options, ground (unless ``task`` is given: a grounding of
    the same problem to reuse) and compile.  Returns (model, task).
    ``check``: the stage limit (:func:`stage_limit`); past it grounding or
    compiling stops with :class:`~agr_plan.errors.BudgetError`."""
    options.check()
    timings = {} if timings is None else timings
    problem = with_goal_reward(problem, options)
    t0 = time.perf_counter()
    if task is None:
        task = ground(problem, check)
    t1 = time.perf_counter()
    try:
        model = compile_agr(problem, options.variant, options.horizon, options.discount, options.target_model,
                            task=task, target_parameters=options.parameters, check=check)
    except BudgetError as e:  # the grounded task already bounds the value
        e.lower, e.upper = trivial_bounds(task, options.variant, options.horizon, options.discount,
                                          problem.goal_reward, problem.observer_goal_reward)
        raise
    t2 = time.perf_counter()
    timings["ground"], timings["compile"] = t1 - t0, t2 - t1
    return model, task


def solve(problem: AgrProblem, options: SolveOptions = SolveOptions(), *, task: GroundTask | None = None,
          progress: Callable[[Progress], None] | None = None,
          warn: Callable[[str], None] | None = None, started: float | None = None) -> Solution:
    """Ground, compile, search and extract the plan (see the module
    docstring).  ``progress`` is called about once a second during long
    searches; ``warn`` with each of the model checks' warnings
    (``model.warnings``) as soon as the model is compiled, before the
    search.  ``started`` (a ``time.perf_counter()`` reading) is when the
    budgets started counting (default: now)."""
    check_call(problem, options, progress=progress, warn=warn)
    options.check()
    settings = {d.name: getattr(options, d.name) for d in declarations(options)}
    prepare_solver(options.solver, settings)  # e.g. SARSOP's binary, before any work
    budget = Budget(options.limits, start=started)
    timings: dict[str, float] = {}
    with recursion_headroom(options.horizon):
        model, task = build_model(problem, options, task, timings, stage_limit(options, budget.start))
        for w in model.warnings if warn is not None else ():
            warn(w)
        t0 = time.perf_counter()
        result = solve_model(model, budget.limits, options.solver, progress, budget, workers=options.workers,
                             plan_depth=options.plan_depth, settings=settings)
        t1 = time.perf_counter()
    timings["search"], timings["plan"] = t1 - t0 - result.plan_seconds, result.plan_seconds
    return Solution(result.value, result.lower, result.upper, result.exact, result.stats, result.plan, model,
                    task, with_goal_reward(problem, options), options, timings, result.solver,
                    result.stopped_by, result.nodes, search=result.search)

