"""P_AGR: the joint observer/target model (docs/design.md §2-§4).

Entry point :func:`compile_agr`.  The variants and target models it knows
are registered in :mod:`agr_plan.compile.variants` and
:mod:`agr_plan.compile.target_models`.
"""

from __future__ import annotations

from typing import Mapping

from agr_plan.compile.checks import check_observer
from agr_plan.compile.model import AgrModel, Belief, ObserverAction, Observation, Outcome, Transition
from agr_plan.compile.sanity import check_model
from agr_plan.compile.target import TargetModel
from agr_plan.compile.target_models import TARGET_MODELS
from agr_plan.compile.variants import PENALTY, VARIANTS
from agr_plan.errors import OptionError
from agr_plan.pddl.problem import AgrProblem
from agr_plan.task.ground import ground
from agr_plan.task.task import GroundTask

__all__ = ["AgrModel", "Belief", "ObserverAction", "Observation", "Outcome", "Transition",
           "TargetModel", "compile_agr", "VARIANTS", "TARGET_MODELS", "PENALTY"]


def compile_agr(problem: AgrProblem, variant: str = "agr", horizon: int = 30, discount: float = 0.95,
                target_model: str = "optimal", beta: float = 1.0, task: GroundTask | None = None,
                target_parameters: Mapping[str, float] | None = None) -> AgrModel:
    """Compile the merged input into P_AGR.

    ``task`` may be passed to reuse a grounding (it must come from
    ``ground(problem)``).  ``target_parameters`` override the target
    model's parameters (``beta`` is the Boltzmann model's).  The options
    are checked by :meth:`agr_plan.application.SolveOptions.check`; here
    only the names are (an unknown one raises :class:`OptionError`).  The
    model is checked before it is returned (:mod:`agr_plan.compile.sanity`):
    a degenerate one raises :class:`~agr_plan.errors.DegenerateModelError`,
    and what is worth a warning is in ``model.warnings``."""
    if variant not in VARIANTS:
        raise OptionError(f"must be one of {', '.join(VARIANTS)}, got {variant!r}", parameter="variant")
    if target_model not in TARGET_MODELS:
        raise OptionError(f"must be one of {', '.join(TARGET_MODELS)}, got {target_model!r}",
                          parameter="target_model")
    check_observer(problem)
    task = task if task is not None else ground(problem)
    target = TargetModel(task, target_model, beta, parameters=target_parameters)
    observe_schemas = frozenset(a.name for a in problem.observer_actions if a.observes)
    model = AgrModel(task, target, variant, horizon, discount, problem.goal_reward,
                     problem.observer_goal_reward, problem.prior, observe_schemas)
    model.warnings = check_model(problem, task, model)
    return model
