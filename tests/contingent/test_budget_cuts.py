"""Precomputations that would pass the budget's soft deadline fall back to
cheap bounds that stay certified (docs/design.md §5, budgets).

The cuts are forced on small models (``SMALL_SECONDS`` below zero and a
budget whose soft deadline has passed from the start), and the bounds are
checked against plain expectimax (``brute_force``) and against what the
returned plan earns over every branch (``executor_value``).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from agr_plan.compile import compile_agr
from agr_plan.contingent.anytime import AnytimeSearch
from agr_plan.contingent.bounds import lower as lower_module
from agr_plan.contingent.bounds.lower import PointBasedLowerBound, crude_lower
from agr_plan.contingent.budget import Budget, SearchLimits
from agr_plan.contingent.plantree import build_plan_tree
from agr_plan.contingent.sparse import SparseModel
from tests.helpers import brute_force, compile_corridor, executor_value, load_bundled, load_files, map_generator

TOL = 1e-6


def late_budget(**limits) -> Budget:
    """A budget 70 % into a long time limit: past its soft deadline, far from spent."""
    return Budget(SearchLimits(time_limit=10_000.0, **limits), start=time.perf_counter() - 7_000.0)


def boltzmann_models(tmp_path):
    yield compile_corridor(tmp_path / "c", 2, horizon=6, target_model="boltzmann", target_parameters={"beta": 1.0})
    files = map_generator().map_files(3, 3, 2, 0)
    yield compile_agr(load_files(tmp_path / "m", files), horizon=6, target_model="boltzmann",
                      target_parameters={"beta": 1.0})


def test_the_soft_deadline_looks_ahead():
    b = Budget(SearchLimits(time_limit=10.0))
    assert not b.soft_spent() and not b.soft_spent(1.0)
    assert b.soft_spent(Budget.SOFT_SHARE * 10.0)  # work that long would pass it
    assert not Budget(SearchLimits()).soft_spent(1e9)  # no time limit: no deadline


def test_fill_cost_counts_only_the_rows_not_built(tmp_path):
    m = compile_corridor(tmp_path, 2, horizon=6, target_model="boltzmann", target_parameters={"beta": 1.0})
    sp = SparseModel(m)
    ids, _ = sp.vector(m.initial_belief())
    a = m.actions[0]
    assert sp.fill_cost(a, ids) == pytest.approx(len(ids) * sp.row_seconds)
    sp.gather(a, ids)
    assert sp.fill_cost(a, ids) == 0.0


@pytest.mark.parametrize("which", [0, 1])
def test_forced_cuts_keep_the_bounds_certified(tmp_path, monkeypatch, which):
    """Every evaluation past the deadline is cut: the lower bound is then
    made of crude values, yet brackets the exact value with the upper bound,
    and the plan returned earns at least it over every branch."""
    monkeypatch.setattr(lower_module, "SMALL_SECONDS", -1.0)
    m = list(boltzmann_models(tmp_path))[which]
    exact = brute_force(m)
    search = AnytimeSearch(m, late_budget(max_nodes=25))
    r = search.solve()
    assert sum(search.lower.crude_count) > 0
    assert r.lower <= exact + TOL <= r.upper + 2 * TOL
    assert np.isfinite(r.lower) and np.isfinite(r.upper)
    assert executor_value(m, build_plan_tree(search)) >= r.lower - TOL


def test_crude_lower_is_below_every_plans_value(tmp_path):
    """The crude bound at step 0 is below the worst plan's value: plain
    expectimax with min in place of max (every applicable action)."""
    for m in boltzmann_models(tmp_path):
        memo = {}

        def worst(t, b):
            if t >= m.horizon:
                return 0.0
            key = (t, tuple((g, s, round(p, 12)) for g, s, p in b.entries))
            if key not in memo:
                memo[key] = min(sum(o.probability * (o.reward + m.discount * worst(t + 1, o.belief))
                                    for o in m.outcomes(b, a)) for a in m.applicable(b))
            return memo[key]

        assert crude_lower(m)[0] <= worst(0, m.initial_belief()) + TOL
        assert crude_lower(m)[m.horizon] == 0.0


def test_the_own_task_programme_value_bounds_its_vector(tmp_path):
    """Where the own state evolves by itself, the own-task programme's value
    (plus the goal rewards at their worst) is below the own-task vector
    evaluated through the model at every hypothesis met; on the bundled map
    (the goal needs the observer's help, which the own task never gives)
    they are equal."""
    models = list(boltzmann_models(tmp_path))
    models.append(compile_agr(load_bundled("map"), horizon=12, target_model="boltzmann",
                              target_parameters={"beta": 1.0}))
    for k, m in enumerate(models):
        lb = PointBasedLowerBound(SparseModel(m))
        assert lb.own_task.own_closed
        sp = lb.sparse
        ids, probs = sp.vector(m.initial_belief())
        lb.best(0, sp.local(0, ids), probs)  # evaluates every vector down the horizon
        for t in range(m.horizon):
            loc = np.arange(sp.local_size(t))
            evaluated = lb.values(lb.base[t], loc)
            owns = [sp.owns[i] for i in sp.own_ids(sp.global_ids(t, loc)).tolist()]
            programme = np.array([lb.own_task.value(t, o) for o in owns]) + min(0.0, m.goal_reward)
            assert (programme <= evaluated + TOL).all()
            if k == len(models) - 1:
                assert programme == pytest.approx(evaluated, abs=TOL)


def test_the_memory_limit_keeps_room_for_the_largest_rise_seen(monkeypatch):
    """The limit is checked between pieces of work: it counts as reached once
    the peak is within the largest rise between two readings of it."""
    from agr_plan.contingent import budget as budget_module
    readings = iter([100.0, 500.0, 700.0, 700.0])
    monkeypatch.setattr(budget_module, "peak_memory_mb", lambda: next(readings))
    monkeypatch.setattr(Budget, "MEMORY_PERIOD", 0.0)
    b = Budget(SearchLimits(max_memory_mb=1000.0))
    assert not b.spent()  # 100: the first reading (what was there before) is no rise
    assert not b.spent()  # 500, a rise of 400: 900 < 1000
    assert b.spent() and b.stopped_by == "max-memory"  # 700 + 400 >= 1000, though 700 < 1000


def test_plan_extraction_stops_adding_detail_at_the_memory_limit(monkeypatch):
    """``overrun`` counts the memory as ``spent`` does (the peak within the
    largest rise of the limit): the plan extracted after a memory stop adds
    no node that would carry the peak past it."""
    from agr_plan.contingent import budget as budget_module
    readings = iter([100.0, 500.0, 550.0, 700.0])
    monkeypatch.setattr(budget_module, "peak_memory_mb", lambda: next(readings))
    monkeypatch.setattr(Budget, "MEMORY_PERIOD", 0.0)
    b = Budget(SearchLimits(max_memory_mb=1000.0))
    assert not b.overrun()  # 100
    assert not b.overrun()  # 500, a rise of 400: 900 < 1000
    assert not b.overrun()  # 550 + 400 < 1000
    assert b.overrun()  # 700 + 400 >= 1000
    assert not Budget(SearchLimits()).overrun()  # no limits: never


@pytest.mark.parametrize("which", [0, 1])
def test_past_the_time_limits_tolerance_even_small_evaluations_are_crude(tmp_path, which):
    """Many small evaluations in a row can take seconds (their estimate
    counts rows, not the target's policies they meet first), so past the
    time limit's tolerance every one is cut -- and the bounds and the plan
    stay certified."""
    m = list(boltzmann_models(tmp_path))[which]
    exact = brute_force(m)
    budget = Budget(SearchLimits(time_limit=1.0), start=time.perf_counter() - 100.0)
    assert budget.overrun()
    search = AnytimeSearch(m, budget)
    r = search.solve()
    assert sum(search.lower.crude_count) > 0
    assert r.lower <= exact + TOL <= r.upper + 2 * TOL
    assert executor_value(m, build_plan_tree(search)) >= r.lower - TOL
