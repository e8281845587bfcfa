"""The application layer: one pipeline from a loaded problem to a plan.

:func:`solve` is the only place where the stages run in sequence -- the
command line, ``evaluate``, ``reproduce``, the public API
(:mod:`agr_plan.api`) and the benchmarks build a :class:`SolveOptions` and
call it:

1. every option is checked (:meth:`SolveOptions.check`) before any work;
   errors are :class:`~agr_plan.errors.OptionError` naming the *parameter*
   (``horizon``, ``beta``), which ``cli.py`` alone turns into a flag;
2. the problem is grounded (unless a grounding is passed in to be reused),
   compiled into P_AGR (docs/design.md §2-§4), solved under the budgets by
   the exact branch and bound or the anytime search
   (:func:`~agr_plan.contingent.solver.solve_model`, §5), and the plan tree is
   extracted; the budgets count from the start of the call (or from
   ``started``), so grounding and compiling spend them too;
3. the recursion limit is raised for the horizon around the work (the search
   and its bounds recurse once or twice per time step) and restored after,
   so no caller has to raise it.

The result is a :class:`Solution`: the root's bounds, the search statistics,
the plan tree and the compiled model, with per-stage timings; its
:meth:`Solution.policy` runs the plan online against any simulator.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Callable

from agr_plan.compile import compile_agr
from agr_plan.compile.model import AgrModel
from agr_plan.compile.target_models import TARGET_MODELS, models_taking, target_model_spec
from agr_plan.compile.variants import VARIANTS
from agr_plan.contingent.online import Policy
from agr_plan.contingent.budget import Budget, SearchLimits, default_memory_limit_mb
from agr_plan.contingent.plantree import PlanNode
from agr_plan.contingent.search import SearchStats
from agr_plan.contingent.solver import SOLVERS, Progress, recursion_headroom, solve_model
from agr_plan.contingent.trials import AnytimeStats, relative_gap
from agr_plan.errors import OptionError
from agr_plan.options import check_finite
from agr_plan.pddl.parser import MAX_NUMBER
from agr_plan.pddl.problem import AgrProblem
from agr_plan.task.ground import ground
from agr_plan.task.task import GroundTask

#: the longest horizon accepted: the search holds one stack frame chain and
#: one belief per step, so memory grows linearly (about 55 MB per 1000 steps
#: on the corridor); beyond this a run is a typo rather than a model
MAX_HORIZON = 10_000
#: the most processes one anytime search may use
MAX_WORKERS = 64


@dataclass(frozen=True, slots=True)
class SolveOptions:
    """The options of one solve.  ``beta`` is the Boltzmann target's
    rationality (None: its default, 1.0; refused with any other target
    model); ``goal_reward`` overrides the observer's ``(= (goal-reward) R)``;
    ``time_limit`` (seconds, from the start of the solve), ``max_nodes`` (OR
    nodes expanded) and ``max_memory_mb`` (peak memory of the process;
    None: half of the machine's memory) are the budgets; ``solver`` is
    ``auto``, ``exact`` or ``anytime`` and ``gap`` the certified relative
    gap at which the anytime search stops (None: only when the bounds meet
    or a budget is spent); ``workers`` the processes of the anytime search
    (:mod:`~agr_plan.contingent.parallel`; 1: this one only);
    ``plan_depth`` how many steps from the root the plan unrolls the
    anytime search's policy past the nodes it explored (None: up to 5000
    plan nodes; fewer make the plan quicker to extract, and its frontier
    nodes run the same policy)."""

    variant: str = "agr"
    horizon: int = 30
    discount: float = 0.95
    target_model: str = "optimal"
    beta: float | None = None
    goal_reward: float | None = None
    time_limit: float | None = None
    max_nodes: int | None = None
    max_memory_mb: float | None = None
    solver: str = "auto"
    gap: float | None = None
    workers: int = 1
    plan_depth: int | None = None

    def check(self) -> None:
        """Raise :class:`OptionError` (naming the parameter) on the first
        value outside its domain."""
        if self.variant not in VARIANTS:
            raise OptionError(f"must be one of {', '.join(VARIANTS)}, got {self.variant!r}", parameter="variant")
        if self.target_model not in TARGET_MODELS:
            raise OptionError(f"must be one of {', '.join(TARGET_MODELS)}, got {self.target_model!r}",
                              parameter="target_model")
        h = self.horizon
        if not isinstance(h, int) or isinstance(h, bool) or not 0 <= h <= MAX_HORIZON:
            raise OptionError(f"must be an integer from 0 to {MAX_HORIZON} (the longest horizon accepted), "
                              f"got {h!r}", parameter="horizon")
        check_finite("discount", self.discount)
        if not 0.0 < self.discount <= 1.0:
            raise OptionError(f"must lie in (0, 1], got {self.discount}", parameter="discount")
        spec = target_model_spec(self.target_model)
        if self.beta is not None:
            if not spec.takes("beta"):
                raise OptionError(f"applies only with `target_model` {' or '.join(models_taking('beta'))}, "
                                  f"not {self.target_model!r}", parameter="beta")
            check_finite("beta", self.beta, minimum=0.0)
        if self.goal_reward is not None:
            check_finite("goal_reward", self.goal_reward, minimum=-MAX_NUMBER, maximum=MAX_NUMBER)
        if self.time_limit is not None:
            check_finite("time_limit", self.time_limit, positive=True)
        if self.max_nodes is not None:
            check_finite("max_nodes", self.max_nodes, integer=True, positive=True)
        if self.max_memory_mb is not None:
            check_finite("max_memory_mb", self.max_memory_mb, positive=True)
        if self.solver not in SOLVERS:
            raise OptionError(f"must be one of {', '.join(SOLVERS)}, got {self.solver!r}", parameter="solver")
        if self.gap is not None:
            check_finite("gap", self.gap)
            if not 0.0 < self.gap < 1.0:
                raise OptionError(f"must lie strictly between 0 and 1, got {self.gap}", parameter="gap")
        check_finite("workers", self.workers, integer=True, minimum=1, maximum=MAX_WORKERS)
        if self.plan_depth is not None:
            check_finite("plan_depth", self.plan_depth, integer=True, minimum=0)

    @property
    def target_parameters(self) -> dict[str, float]:
        """The target model's parameters, defaults filled in."""
        params = dict(target_model_spec(self.target_model).defaults)
        if self.beta is not None and "beta" in params:
            params["beta"] = self.beta
        return params

    @property
    def limits(self) -> SearchLimits:
        memory = self.max_memory_mb if self.max_memory_mb is not None else default_memory_limit_mb()
        return SearchLimits(self.max_nodes, self.time_limit, memory, self.gap)


@dataclass(frozen=True, slots=True)
class Solution:
    """The result of :func:`solve`.

    ``value`` is what the returned plan earns in expectation from ``t = 0``
    (``== lower``); ``[lower, upper]`` brackets the optimum, with
    ``exact`` when they meet (else ``stopped_by`` says why the search
    stopped: a budget, or ``"gap"`` when the requested gap was reached);
    ``solver`` is the search that produced it and ``nodes`` the OR nodes it
    expanded.  ``plan`` is the root of the plan tree,
    ``model`` the compiled P_AGR, ``task`` its grounding, ``problem`` the
    lifted input it was solved for, ``timings`` the seconds per stage
    (ground, compile, search, plan)."""

    value: float
    lower: float
    upper: float
    exact: bool
    stats: SearchStats | AnytimeStats
    plan: PlanNode
    model: AgrModel
    task: GroundTask
    problem: AgrProblem
    options: SolveOptions
    timings: dict[str, float]
    solver: str = "exact"
    stopped_by: str | None = None
    nodes: int = 0

    @property
    def gap(self) -> float:
        """The certified relative gap ``(upper - lower) / max(|lower|, |upper|)``."""
        return relative_gap(self.lower, self.upper)

    @property
    def goal_names(self) -> tuple[str, ...]:
        return self.task.goal_names

    def policy(self) -> Policy:
        """A fresh online executor of the plan at ``t = 0`` (see
        :class:`~agr_plan.contingent.online.Policy`)."""
        return Policy(self.model, self.plan, self.problem.predicates, self.problem.objects)


def with_goal_reward(problem: AgrProblem, options: SolveOptions) -> AgrProblem:
    """``problem`` with the goal reward of ``options`` (when it sets one)."""
    if options.goal_reward is None:
        return problem
    return dataclasses.replace(problem, goal_reward=float(options.goal_reward))


def build_model(problem: AgrProblem, options: SolveOptions, task: GroundTask | None = None,
                timings: dict[str, float] | None = None) -> tuple[AgrModel, GroundTask]:
    """Check the options, ground (unless ``task`` is given: a grounding of
    the same problem to reuse) and compile.  Returns (model, task)."""
    options.check()
    timings = {} if timings is None else timings
    problem = with_goal_reward(problem, options)
    t0 = time.perf_counter()
    if task is None:
        task = ground(problem)
    t1 = time.perf_counter()
    model = compile_agr(problem, options.variant, options.horizon, options.discount, options.target_model,
                        task=task, target_parameters=options.target_parameters)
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
    options.check()
    budget = Budget(options.limits, start=started)
    timings: dict[str, float] = {}
    with recursion_headroom(options.horizon):
        model, task = build_model(problem, options, task, timings)
        for w in model.warnings if warn is not None else ():
            warn(w)
        t0 = time.perf_counter()
        result = solve_model(model, budget.limits, options.solver, progress, budget, workers=options.workers,
                             plan_depth=options.plan_depth)
        t1 = time.perf_counter()
    timings["search"], timings["plan"] = t1 - t0 - result.plan_seconds, result.plan_seconds
    return Solution(result.value, result.lower, result.upper, result.exact, result.stats, result.plan, model,
                    task, with_goal_reward(problem, options), options, timings, result.solver,
                    result.stopped_by, result.nodes)
