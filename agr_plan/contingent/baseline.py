"""A naive reference solver: memoised expectimax over every applicable
action, with no bounds, no pruning and no action merging.  Exact, and the
baseline the benchmark compares the branch-and-bound search against."""

from __future__ import annotations

import time

from agr_plan.compile.model import AgrModel, Belief
from agr_plan.errors import SearchError


def naive_value(model: AgrModel, time_limit: float | None = None) -> tuple[float, int]:
    """(optimal value, OR nodes expanded) from the initial belief."""
    memo: dict[tuple[int, Belief], float] = {}
    start = time.perf_counter()
    gamma = model.discount

    def v(t: int, b: Belief) -> float:
        if t >= model.horizon:
            return 0.0
        key = (t, b)
        if key in memo:
            return memo[key]
        if time_limit is not None and time.perf_counter() - start > time_limit:
            raise SearchError(f"naive baseline exceeded {time_limit} s after {len(memo)} nodes")
        best = -float("inf")
        for a in model.applicable(b):
            q = sum(o.probability * (o.reward + gamma * v(t + 1, o.belief)) for o in model.outcomes(b, a))
            best = max(best, q)
        memo[key] = best
        return best

    value = v(0, model.initial_belief())
    return value, len(memo)
