"""agr-plan: active goal recognition as contingent planning.

The public API (:mod:`agr_plan.api`, docs/api.md): :func:`load`,
:func:`load_text`, :func:`solve` -> :class:`Solution` (value, bounds, plan
tree, model; :meth:`Solution.policy` runs the plan online), :func:`online`
(the observer that replans at every step), :func:`evaluate`,
:func:`register_target_model`, :func:`register_solver`,
:func:`from_unified_planning`.  Errors derive from
:class:`agr_plan.errors.AgrError`.

Floors (docs/design.md §8, imports flow one way down them): ``pddl`` (read
and merge the inputs) → ``task`` (compact grounded task) → ``compile``
(P_AGR) → ``contingent`` (the solvers, plan trees) → ``pomdp`` /
``evaluate`` / ``recognize`` / ``viz`` → ``application`` (the pipelines,
their options declared once) → ``api`` / ``commands`` (the ``agr-plan``
command).
"""

from agr_plan.api import (
                          EvalOptions,
                          EvalResult,
                          OnlineObserver,
                          Policy,
                          Problem,
                          Solution,
                          SolveOptions,
                          evaluate,
                          from_unified_planning,
                          load,
                          load_text,
                          online,
                          register_solver,
                          register_target_model,
                          solve,
)
from agr_plan.errors import AgrError

__version__ = "0.1.0"

__all__ = ["AgrError", "EvalOptions", "EvalResult", "OnlineObserver", "Policy", "Problem", "Solution", "SolveOptions",
           "evaluate", "from_unified_planning", "load", "load_text", "online", "register_solver",
           "register_target_model", "solve", "__version__"]
