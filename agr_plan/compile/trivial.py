"""The certified bounds that exist before the model does.

When a budget stops the compiler (the target's exploration, its distances),
no belief has a bound yet, but the grounded task already fixes two numbers
between which the optimal value V* of P_AGR over the horizon H with
discount γ must lie (docs/design.md §5, "Budgets"):

* above: every step pays at most r⁺, the largest sum of the positive reward
  terms of one observer operator, and each goal reward is paid at most
  once, so V* ≤ Σ_{k<H} γ^k r⁺ + max(0, R) + max(0, R_O);
  (a variant's penalty rule, §4, adds its extra reward where positive);
* below: an operator without precondition, effects or sensing (``idle``)
  applies in every state and is an own-task action (kind ``"P"``), so
  repeating it is a policy of P_AGR, worth at least
  Σ_{k<H} γ^k (r⁻ + p) + min(0, R) + min(0, R_O), r⁻ the sum of its
  negative and its unconditional reward terms and p the variant's penalty
  for it (the built-in variants penalise decisions and rewarded task
  actions only: p = 0 for an unrewarded ``idle``); V* is at least the best
  such.  Without such an
  operator there is no lower bound of this kind (None).
"""

from __future__ import annotations

from agr_plan.compile.variants import variant_spec
from agr_plan.task.task import GroundTask


def trivial_bounds(task: GroundTask, variant: str, horizon: int, discount: float, goal_reward: float,
                   observer_goal_reward: float) -> tuple[float | None, float]:
    """(lower, upper) on the optimal value of ``variant`` from the grounded
    task alone (module docstring); lower is None without an
    always-applicable operator without effects or sensing."""
    spec = variant_spec(variant)
    weight = sum(discount ** k for k in range(horizon))
    best = 0.0
    for op in task.observer_operators:
        extra = max(0.0, *(spec.penalty_of(kind, op) for kind in "POD"))
        best = max(best, sum(r.amount for r in op.rewards if r.amount > 0) + extra)
    upper = weight * best + max(0.0, goal_reward) + max(0.0, observer_goal_reward)
    lower = None
    for op in task.observer_operators:
        if op.precondition.is_true and not op.effects and not op.observes:
            worst = sum(r.amount for r in op.rewards if r.amount < 0 or r.condition.is_true) \
                + spec.penalty_of("P", op)
            lower = weight * worst if lower is None else max(lower, weight * worst)
    if lower is not None:
        lower += min(0.0, goal_reward) + min(0.0, observer_goal_reward)
    return lower, upper
