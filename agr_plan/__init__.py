"""agr-plan: active goal recognition as contingent planning.

The public API (:mod:`agr_plan.api`, docs/api.md): :func:`load`,
:func:`load_text`, :func:`solve` -> :class:`Solution` (value, bounds, plan
tree, model; :meth:`Solution.policy` runs the plan online),
:func:`from_unified_planning`.  Errors derive from
:class:`agr_plan.errors.AgrError`.

Pipeline (docs/design.md §8, imports flow one way down this list): ``pddl``
(read and merge the inputs) → ``task`` (compact grounded task) → ``compile``
(P_AGR) → ``contingent`` (AND-OR search, plan trees) → ``application`` (the
one pipeline with its option checks) → ``pomdp`` / ``evaluate`` / ``viz`` →
``api`` → ``cli``.
"""

from agr_plan.api import Policy, Problem, Solution, SolveOptions, from_unified_planning, load, load_text, solve
from agr_plan.api import register_target_model
from agr_plan.errors import AgrError

__version__ = "0.1.0"

__all__ = ["AgrError", "Policy", "Problem", "Solution", "SolveOptions", "from_unified_planning", "load",
           "load_text", "register_target_model", "solve", "__version__"]
