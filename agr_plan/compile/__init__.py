"""P_AGR: the joint observer/target model (DESIGN §2–4).

Entry point :func:`compile_agr`.
"""

from __future__ import annotations

import math

from agr_plan.compile.checks import check_observer
from agr_plan.compile.model import PENALTY, VARIANTS, AgrModel, Belief, ObserverAction, Observation, Outcome, Transition
from agr_plan.compile.sanity import check_model
from agr_plan.compile.target import TARGET_MODELS, TargetModel
from agr_plan.errors import OptionError
from agr_plan.pddl.problem import AgrProblem
from agr_plan.task.ground import ground
from agr_plan.task.task import GroundTask

__all__ = ["AgrModel", "Belief", "ObserverAction", "Observation", "Outcome", "Transition",
           "TargetModel", "compile_agr", "check_options", "VARIANTS", "TARGET_MODELS", "PENALTY"]


def check_options(horizon: int, discount: float, target_model: str, beta: float) -> None:
    """Validate the numeric options (raises :class:`OptionError`)."""
    if not isinstance(horizon, int) or horizon < 0:
        raise OptionError(f"--horizon must be a non-negative integer, got {horizon}")
    if not (isinstance(discount, (int, float)) and 0.0 < discount <= 1.0):
        raise OptionError(f"--discount must lie in (0, 1], got {discount}")
    if target_model not in TARGET_MODELS:
        raise OptionError(f"--target-model must be one of {', '.join(TARGET_MODELS)}, got {target_model!r}")
    if not (math.isfinite(beta) and beta >= 0.0):
        raise OptionError(f"--beta must be a finite non-negative number, got {beta}")


def compile_agr(problem: AgrProblem, variant: str = "agr", horizon: int = 30, discount: float = 0.95,
                target_model: str = "optimal", beta: float = 1.0, task: GroundTask | None = None) -> AgrModel:
    """Compile the merged input into P_AGR.

    ``task`` may be passed to reuse a grounding (it must come from
    ``ground(problem)``).  The model is checked before it is returned
    (:mod:`agr_plan.compile.sanity`): a degenerate one raises
    :class:`~agr_plan.errors.DegenerateModelError`, and what is worth a
    warning is in ``model.warnings``."""
    check_options(horizon, discount, target_model, beta)
    if variant not in VARIANTS:
        raise OptionError(f"--variant must be one of {', '.join(VARIANTS)}, got {variant!r}")
    check_observer(problem)
    task = task if task is not None else ground(problem)
    target = TargetModel(task, target_model, beta)
    observe_schemas = frozenset(a.name for a in problem.observer_actions if a.observes)
    model = AgrModel(task, target, variant, horizon, discount, problem.goal_reward,
                     problem.observer_goal_reward, problem.prior, observe_schemas)
    model.warnings = check_model(problem, task, model)
    return model
