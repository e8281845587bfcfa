"""The online observer as a pipeline: compile once, then replan from the
current belief at every step (:mod:`agr_plan.contingent.replanning`).

:func:`online` takes a problem and every solve option
(:class:`~agr_plan.application.SolveOptions`; its ``solver`` is the anytime
search, whatever it names) plus ``step_time``, the seconds of trials per
step, and returns an :class:`OnlineObserver`: the interface of
:class:`~agr_plan.contingent.online.Policy` (``action()``,
``observe(atoms)``, ``belief``, ``time``, ``done``, ``reset()``) and
``bounds``, the certified (lower, upper) value from the current belief over
the remaining horizon.  The options' budgets bound the whole episode
(``max_memory_mb`` above all); ``gap`` lets a step stop thinking early.
"""

from __future__ import annotations

from agr_plan.application.options import SolveOptions
from agr_plan.application.pipeline import build_model, check_call, stage_limit, with_goal_reward
from agr_plan.contingent.budget import Budget
from agr_plan.contingent.online import Policy
from agr_plan.contingent.replanning import ReplanningExecutor
from agr_plan.contingent.solver import recursion_headroom
from agr_plan.options import check_finite
from agr_plan.pddl.problem import AgrProblem


class OnlineObserver(Policy):
    """A :class:`~agr_plan.contingent.online.Policy` whose every action is
    replanned from the current belief (see :func:`online`)."""

    def __init__(self, executor: ReplanningExecutor, problem: AgrProblem) -> None:
        super().__init__(executor.model, executor, problem.predicates, problem.objects)
        self.executor = executor

    @property
    def bounds(self) -> tuple[float, float]:
        """Certified (lower, upper) on the value from the current belief over
        the remaining horizon; acting on this observer earns at least the
        lower one in expectation."""
        return self.executor.bounds

    @property
    def step_seconds(self) -> list[float]:
        """The seconds each step spent planning, in order (over episodes)."""
        return self.executor.step_seconds

    def action(self) -> str:
        with recursion_headroom(self.model.horizon):
            return super().action()


def online(problem: AgrProblem, options: SolveOptions | None = None, *, step_time: float, seed: int = 0,
           setup_time: float | None = None, **settings: object) -> OnlineObserver:
    """The online observer of ``problem`` (module docstring): ``options``
    or the solve options by keyword, ``step_time`` seconds of trials per
    step (wall clock, around the trials only; 0: act on the bounds at
    hand), ``seed`` the trials' generator, ``setup_time`` the seconds the
    first bounds may take before they fall back to crude ones (None:
    :func:`~agr_plan.contingent.replanning.default_setup_time`).  Options
    are checked before any work, as in :func:`~agr_plan.application.solve`."""
    if options is not None and settings:
        raise TypeError("give either `options` or settings by keyword, not both")
    if options is not None and not isinstance(options, SolveOptions):
        raise TypeError(f"options must be a SolveOptions, got {type(options).__name__}")
    options = options if options is not None else SolveOptions(**settings)  # type: ignore[arg-type]
    check_call(problem, options)
    options.check()
    check_finite("step_time", step_time, minimum=0.0)
    check_finite("seed", seed, integer=True)
    if setup_time is not None:
        check_finite("setup_time", setup_time, minimum=0.0)
    budget = Budget(options.limits)
    with recursion_headroom(options.horizon):
        model, _ = build_model(problem, options, check=stage_limit(options, budget.start))
        executor = ReplanningExecutor(model, budget, step_time=float(step_time), gap=options.gap, seed=seed,
                                      setup_time=None if setup_time is None else float(setup_time))
    return OnlineObserver(executor, with_goal_reward(problem, options))
