"""SARSOP as a solver of P_AGR, with its policy on AGR beliefs.

:func:`solve_with_sarsop` flattens the model, writes it as ``.pomdp`` into
a temporary folder, solves it with ``pomdpsol`` and wraps the alpha vectors
as a :class:`ModelPolicy`; its ``value`` is the exact H-step expected
return of SARSOP's policy on the model (None when its belief-tree
evaluation takes longer than ``eval_seconds``).  :class:`SarsopSolver` is
the ``sarsop`` entry of the solver registry (``solve --solver sarsop``,
``evaluate --policy sarsop``): the same protocol as the exact and anytime
searches, its policy returned as a plan tree.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Hashable, Mapping

from agr_plan.compile.model import AgrModel, Belief
from agr_plan.contingent.budget import Budget
from agr_plan.contingent.plantree import PlanStep, build_plan_tree
from agr_plan.contingent.solver import ProgressFn, SearchOptions, SolveResult
from agr_plan.errors import ExportError
from agr_plan.pomdp.cassandra import write_cassandra
from agr_plan.pomdp.evaluate import policy_value
from agr_plan.pomdp.flat import flatten
from agr_plan.pomdp.policy import ModelPolicy
from agr_plan.pomdp.sarsop import SarsopResult, find_pomdpsol, run_sarsop


@dataclass(frozen=True, slots=True)
class SarsopSolution:
    policy: ModelPolicy
    result: SarsopResult
    value: float | None


def solve_with_sarsop(model: AgrModel, time_indexed: bool = True, pomdpsol: str | None = None,
                      timeout: float | None = 60.0, precision: float | None = None,
                      eval_seconds: float = 30.0) -> SarsopSolution:
    exe = find_pomdpsol(pomdpsol)
    flat = flatten(model, time_indexed)
    with tempfile.TemporaryDirectory(prefix="agr-plan-sarsop-") as tmp:
        path = Path(tmp) / "model.pomdp"
        index = write_cassandra(flat, path)
        res = run_sarsop(path, Path(tmp) / "model.policy", exe, timeout=timeout, precision=precision)
    if res.policy.n_states != len(flat.states):
        raise ExportError(f"SARSOP's policy has {res.policy.n_states} states, the export {len(flat.states)}")
    try:
        value = policy_value(flat, model.horizon, res.policy, time_limit=eval_seconds)
    except ExportError:
        value = None
    return SarsopSolution(ModelPolicy(res.policy, index, time_indexed), res, value)


class SarsopFrontier:
    """SARSOP's alpha vectors as the plan's frontier policy
    (:class:`~agr_plan.contingent.plantree.FrontierPolicy`): the action and
    the value (SARSOP's lower bound) at a belief of step ``t``."""

    def __init__(self, policy: ModelPolicy) -> None:
        self.policy = policy

    def action(self, t: int, belief: Belief) -> int:
        return self.policy.action(belief, t)

    def value(self, t: int, belief: Belief) -> float:
        return self.policy.value(belief, t)


class SarsopPlan:
    """SARSOP's policy as a plan source
    (:class:`~agr_plan.contingent.plantree.PlanSource`): each node takes the
    alpha vectors' action at its belief, and its lower bound is their value
    there (what following them earns at least); only the root has an upper
    bound, SARSOP's own."""

    def __init__(self, model: AgrModel, solution: SarsopSolution) -> None:
        self.model = model
        self.frontier = SarsopFrontier(solution.policy)
        self._upper = solution.result.upper

    def plan_root(self) -> Hashable:
        return (0, self.model.initial_belief())

    def plan_step(self, key: Hashable, expand: bool) -> PlanStep:
        t, belief = key  # type: ignore[misc]
        if t >= self.model.horizon:
            return PlanStep(t, belief, None, 0.0, 0.0, "horizon")
        value = self.frontier.value(t, belief)
        upper = self._upper if t == 0 else math.inf
        if not expand:
            return PlanStep(t, belief, None, value, upper, "frontier")
        a = self.frontier.action(t, belief)
        children = tuple((o.observation, o.probability, o.reward, (t + 1, o.belief))
                         for o in self.model.outcomes(belief, self.model.actions[a]))
        return PlanStep(t, belief, a, value, upper, "bounded", children)


class SarsopSolver:
    """``sarsop``: SARSOP on the time-indexed export (exactly the H-step
    problem), run by :func:`solve_with_sarsop`; implements
    :class:`~agr_plan.contingent.solver.Solver`.

    Its settings are read from ``options.settings``: ``pomdpsol`` (the
    binary; None: the one on PATH), ``sarsop_timeout`` (seconds; the
    budget's time left caps it) and ``precision`` (SARSOP's target gap).
    ``value`` is the exact H-step value of SARSOP's policy on the model
    (belief-tree evaluation), ``exact`` whether SARSOP reached its target
    gap (``precision``) and that evaluation finished (else ``stopped_by``
    says which did not: SARSOP's own stop, or ``policy-evaluation``),
    ``[lower, upper]`` SARSOP's own bounds; the plan unrolls the policy
    ``options.plan_depth`` steps (the executor follows the alpha vectors
    from its frontier on)."""

    name = "sarsop"
    #: the solve options this solver reads from ``options.settings``
    reads = ("pomdpsol", "sarsop_timeout", "precision")

    def prepare(self, settings: Mapping[str, object]) -> None:
        """Fail before any work when ``pomdpsol`` cannot be run."""
        find_pomdpsol(settings.get("pomdpsol"))  # type: ignore[arg-type]

    def solve(self, model: AgrModel, options: SearchOptions, budget: Budget, *,
              progress: ProgressFn = None) -> SolveResult:
        settings = options.settings
        timeout = settings.get("sarsop_timeout", 60.0)
        left = budget.time_left()
        if left is not None:  # the run's time limit caps SARSOP's
            timeout = max(left, 1e-3) if timeout is None else min(timeout, max(left, 1e-3))
        sol = solve_with_sarsop(model, True, settings.get("pomdpsol"), timeout, settings.get("precision"))
        source = SarsopPlan(model, sol)
        t0 = time.perf_counter()
        plan = build_plan_tree(source, unroll_depth=options.plan_depth, deadline=budget.stage_deadline())
        value = sol.value if sol.value is not None else float("nan")
        # done as asked: SARSOP reached its target gap and its policy's value is known
        exact = sol.value is not None and sol.result.stopped_by == "precision"
        stopped_by = None if exact else (sol.result.stopped_by if sol.value is not None else "policy-evaluation")
        return SolveResult(value, sol.result.lower, sol.result.upper, exact, self.name, stopped_by, 0,
                           budget.elapsed(), plan, sol.result, source, time.perf_counter() - t0)
