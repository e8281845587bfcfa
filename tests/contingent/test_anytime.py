"""The anytime search (docs/design.md §5): certified bounds against
independent values, plans that earn their lower bound, monotone bounds,
solver selection.

References: ``CorridorSpec`` solves the corridor from its description
alone (no project code); ``brute_force`` is plain expectimax over the
compiled model (no bounds, no pruning, every applicable action);
``executor_value`` runs a plan's executor over every observation branch.
"""

from __future__ import annotations

import time

import math

import numpy as np
import pytest

from agr_plan.compile import compile_agr
from agr_plan.contingent.anytime import AnytimeSearch, relative_gap
from agr_plan.contingent.budget import Budget, SearchLimits
from agr_plan.contingent.plantree import build_plan_tree
from agr_plan.contingent.solver import solve_model
from agr_plan.errors import OptionError
from tests.helpers import (CorridorSpec, brute_force, compile_corridor, executor_value, load_bundled, load_files,
                           map_generator)

TOL = 1e-6

CORRIDOR_CASES = [(0, 6, 1.0), (1, 7, 0.5), (1, 6, 3.0), (2, 6, 1.0), (3, 5, 0.5), (4, 4, 2.0)]


def anytime(model, **limits):
    search = AnytimeSearch(model, Budget(SearchLimits(**limits)), gap=limits.get("gap"))
    return search, search.solve()


@pytest.mark.parametrize("n,horizon,beta", CORRIDOR_CASES)
def test_unlimited_anytime_equals_the_hand_written_corridor(tmp_path, n, horizon, beta):
    """Run to the end, the bounds meet at the value of the corridor solved
    from its description alone."""
    m = compile_corridor(tmp_path, n, horizon=horizon, target_model="boltzmann", target_parameters={"beta": beta})
    _, r = anytime(m)
    want = CorridorSpec(n, "agr", "boltzmann", beta).value(horizon, 0.95)
    assert r.exact
    assert r.lower == pytest.approx(want, abs=TOL) and r.upper == pytest.approx(want, abs=TOL)


@pytest.mark.parametrize("variant", ["agr", "ub", "lb-a", "lb-t"])
@pytest.mark.parametrize("n,horizon,beta", [(1, 6, 1.0), (2, 5, 0.5), (3, 4, 2.0)])
@pytest.mark.parametrize("budget", [1, 6, 30])
def test_budgeted_bounds_bracket_the_brute_force_value(tmp_path, variant, n, horizon, beta, budget):
    m = compile_corridor(tmp_path, n, variant=variant, horizon=horizon, target_model="boltzmann",
                         target_parameters={"beta": beta})
    _, r = anytime(m, max_nodes=budget)
    v = brute_force(m)
    assert r.lower <= v + TOL and v <= r.upper + TOL
    assert r.lower <= r.upper + TOL


@pytest.mark.parametrize("dense_cells", [None, 0])
def test_new_nodes_bounds_in_one_pass_equal_one_belief_at_a_time(monkeypatch, dense_cells):
    """A branch's new children get their corners, action values, best
    vector and sawtooth in one pass over their beliefs laid end to end
    (dense, or belief by belief when too wide); each must equal the bound
    computed for that belief alone."""
    from agr_plan.contingent.bounds import upper as upper_module
    if dense_cells is not None:
        monkeypatch.setattr(upper_module, "DENSE_CELLS", dense_cells)
    model = compile_agr(load_bundled("kitchen"), horizon=12, target_model="boltzmann", target_parameters={"beta": 1.0})
    search, _ = anytime(model, max_nodes=400)
    up, low = search.upper, search.lower
    by_step: dict[int, list] = {}
    for n in search.memo.values():
        if n.t < model.horizon:
            by_step.setdefault(n.t, []).append(n)
    checked = 0
    for t, nodes in sorted(by_step.items()):
        nodes = nodes[:9]
        loc = np.concatenate([n.loc for n in nodes])
        probs = np.concatenate([n.probs for n in nodes])
        lengths = np.array([len(n.loc) for n in nodes])
        starts = np.cumsum(lengths) - lengths
        corners, q, sigs = up.belief_bounds(t, loc, probs, starts)
        lbs, rows = low.best_many(t, loc, probs, starts)
        owner = np.repeat(np.arange(len(nodes)), lengths)
        ubs, _ = up.refine_many(t, loc, probs, owner, corners, corners.copy(), sigs, q)
        for k, n in enumerate(nodes):
            assert corners[k] == pytest.approx(up.corner_value(t, n.loc, n.probs), abs=1e-9)
            assert sigs[k] == up.signature(n.loc)
            assert q[k] == pytest.approx(up.action_values(t, n.loc, n.probs), abs=1e-9)
            v, row = low.best(t, n.loc, n.probs)
            assert lbs[k] == pytest.approx(v, abs=1e-9)
            assert low.values(low.vector(t, int(rows[k])), n.loc) @ n.probs == pytest.approx(v, abs=1e-9)
            alone = up.refine(t, n.loc, n.probs, float(corners[k]), float(corners[k]), 0, sigs[k], q[k])[0]
            assert ubs[k] == pytest.approx(alone, abs=1e-9)
            checked += ubs[k] < corners[k] - 1e-9  # the sawtooth did cut here
    assert checked > 0


def test_retiring_a_nodes_superseded_points_changes_no_bound(monkeypatch):
    """A node backed up again records a new sawtooth point at the same
    belief and retires its previous one (``replaces``): the search must go
    exactly as it does when every point is kept and scanned."""
    from agr_plan.contingent.bounds import upper as upper_module
    model = compile_agr(load_bundled("kitchen"), horizon=12, target_model="boltzmann", target_parameters={"beta": 1.0})

    def run():
        search, r = anytime(model, max_nodes=600)
        nodes = sorted((n.t, n.ids.tobytes(), n.probs.tobytes(), n.lb, n.ub) for n in search.memo.values())
        return search, r, nodes

    retiring, r1, nodes1 = run()
    retired = sum(int((up.view() == upper_module._RETIRED).sum()) for up in retiring.upper._sigs)
    keep_all = upper_module.SawtoothUpperBound.add_point
    monkeypatch.setattr(upper_module.SawtoothUpperBound, "add_point",
                        lambda self, *args, replaces=None, **kw: keep_all(self, *args, **kw))
    kept, r2, nodes2 = run()
    assert retired > 0  # backups recorded points at beliefs that had one, or this shows nothing
    assert retiring.upper.size == kept.upper.size  # retired points stay in the tables, skipped
    steps = lambda r: [(lo, hi) for _, lo, hi in r.stats.history]  # noqa: E731 (the times differ)
    assert (r1.lower, r1.upper, steps(r1)) == (r2.lower, r2.upper, steps(r2))
    assert nodes1 == nodes2


@pytest.mark.parametrize("layout,horizon,beta", [((3, 3, 2, 0), 6, 1.0), ((3, 3, 2, 3), 6, 0.5),
                                                 ((4, 3, 2, 1), 5, 2.0)])
def test_tiny_maps_brute_force(tmp_path, layout, horizon, beta):
    files = map_generator().map_files(*layout)
    m = compile_agr(load_files(tmp_path, files), horizon=horizon, target_model="boltzmann",
                    target_parameters={"beta": beta})
    v = brute_force(m)
    for budget in (2, 8, None):
        _, r = anytime(m, max_nodes=budget)
        assert r.lower <= v + TOL <= r.upper + 2 * TOL
    assert r.exact and r.lower == pytest.approx(v, abs=TOL)


@pytest.mark.parametrize("n,horizon,beta", [(2, 6, 1.0), (3, 5, 0.5)])
def test_bounds_tighten_monotonically_with_the_budget(tmp_path, n, horizon, beta):
    """The search is deterministic: a larger node budget continues the same
    run, so the lower bound never falls and the upper bound never rises."""
    m = compile_corridor(tmp_path, n, horizon=horizon, target_model="boltzmann", target_parameters={"beta": beta})
    last_lo, last_hi = -math.inf, math.inf
    for budget in (0, 1, 2, 4, 8, 16, 32, 64, None):
        _, r = anytime(compile_corridor(tmp_path, n, horizon=horizon, target_model="boltzmann",
                                        target_parameters={"beta": beta}),
                       max_nodes=budget)
        assert r.lower >= last_lo - 1e-9 and r.upper <= last_hi + 1e-9
        assert r.lower <= r.upper + 1e-9
        last_lo, last_hi = r.lower, r.upper
    assert last_lo == pytest.approx(brute_force(m), abs=TOL)


@pytest.mark.parametrize("solver", ["anytime", "exact", "auto"])
@pytest.mark.parametrize("n,horizon,beta,budget", [(2, 6, 1.0, 3), (3, 5, 0.5, 12), (3, 5, 2.0, 30)])
def test_budgeted_plans_earn_their_lower_bound(tmp_path, solver, n, horizon, beta, budget):
    """The plan returned, run by its executor over every branch (frontier
    nodes continue with the alpha-vector policy), earns at least the
    reported lower bound -- and never more than the optimum."""
    m = compile_corridor(tmp_path, n, horizon=horizon, target_model="boltzmann", target_parameters={"beta": beta})
    r = solve_model(m, SearchLimits(max_nodes=budget), solver=solver)
    earned = executor_value(m, r.plan)
    assert earned >= r.lower - TOL
    assert earned <= brute_force(m) + TOL


def test_a_plan_unrolled_to_a_depth_runs_the_same_policy(tmp_path):
    """A search stopped by its gap unrolls its alpha-vector policy past the
    nodes it explored; with ``unroll_depth`` only that many steps from the
    root.  The cut plan is smaller, every decision it makes is the full
    plan's, and its executor (the same policy from its frontier nodes)
    earns exactly what the full plan earns -- at least the lower bound."""
    m = compile_corridor(tmp_path, 3, horizon=8, target_model="boltzmann", target_parameters={"beta": 1.0})
    r = solve_model(m, SearchLimits(gap=0.05), solver="anytime")
    assert r.stopped_by == "gap"
    full = r.plan
    earned = executor_value(m, full)
    assert earned >= r.lower - TOL
    for depth in (0, 2):
        cut = build_plan_tree(r.search, unroll_depth=depth)
        assert len(list(cut.walk())) < len(list(full.walk()))
        pairs = [(cut, full)]
        while pairs:
            c, f = pairs.pop()
            assert c.time == f.time and c.belief == f.belief
            if c.action is None:
                assert c.status in ("frontier", "horizon")
                continue
            assert c.action == f.action
            theirs = {e.observation: e.child for e in f.children}
            pairs.extend((e.child, theirs[e.observation]) for e in c.children)
        assert executor_value(m, cut) == pytest.approx(earned, abs=TOL)


@pytest.mark.slow
def test_the_bundled_corridor_plan_observes_and_helps_under_a_budget():
    """Boltzmann target, horizon 30: a budgeted anytime run returns a plan
    that observes and opens doors and earns more than working alone
    (10 * sum 0.95^t = 157.07), with valid bounds around the optimum."""
    m = compile_agr(load_bundled("corridor"), target_model="boltzmann", target_parameters={"beta": 1.0})
    r = solve_model(m, SearchLimits(max_nodes=3000), solver="anytime")
    work_only = 10 * sum(0.95 ** t for t in range(30))
    assert r.lower > work_only + 1.0
    actions = {n.action for n in r.plan.walk() if n.action}
    assert "(observe)" in actions and any(a.startswith("(open-door") for a in actions)
    assert r.upper < 217.9  # below the fully observable bound at the root


def test_optimal_corridor_anytime_agrees_with_the_exact_search():
    m = compile_agr(load_bundled("corridor"))
    exact = solve_model(m, solver="exact")
    any_ = solve_model(compile_agr(load_bundled("corridor")), solver="anytime")
    assert exact.exact and any_.exact
    assert any_.value == pytest.approx(exact.value, abs=TOL)


def test_auto_picks_the_search(tmp_path):
    det = solve_model(compile_corridor(tmp_path, 2, horizon=6))
    assert det.solver == "exact" and det.exact
    small = solve_model(compile_corridor(tmp_path, 2, horizon=5, target_model="boltzmann"))
    assert small.solver == "anytime" and small.exact  # the bounds met
    assert small.value == pytest.approx(solve_model(compile_corridor(tmp_path, 2, horizon=5, target_model="boltzmann"),
                                                    solver="exact").value, abs=TOL)
    big = solve_model(compile_agr(load_bundled("corridor"), target_model="boltzmann"), SearchLimits(max_nodes=50))
    assert big.solver == "anytime" and not big.exact


def test_auto_hands_a_deterministic_target_over_to_the_anytime_search(tmp_path, monkeypatch):
    """With a time limit, the exact search of a deterministic target gets a
    share of it; when it has not finished by then (here: a share of 0, so it
    stops at once), the anytime search continues from its corners and
    alpha vectors.  The result is the optimum (brute force), the plan earns
    its lower bound, and the stats say who ran."""
    import agr_plan.contingent.solver as solver_module
    small = compile_corridor(tmp_path, 2, horizon=6)
    quick = solve_model(small, SearchLimits(time_limit=60.0))
    assert quick.solver == "exact" and quick.exact  # finished within its share
    monkeypatch.setattr(solver_module, "EXACT_SHARE", 0.0)
    for m in (compile_corridor(tmp_path, 2, horizon=6),
              compile_agr(load_files(tmp_path, map_generator().map_files(3, 3, 2, 0)), horizon=6)):
        r = solve_model(m, SearchLimits(time_limit=60.0))
        assert r.solver == "anytime" and r.exact
        assert r.stats.exact_seconds > 0 and r.stats.corners == "fully observable"
        assert r.search.upper.corner_bound.sparse is r.search.sparse
        assert r.value == pytest.approx(brute_force(m), abs=TOL)
        assert executor_value(m, r.plan) >= r.lower - TOL
    unlimited = solve_model(compile_corridor(tmp_path, 2, horizon=6))
    assert unlimited.solver == "exact"  # no time limit: no share, no handover


def test_gap_stops_the_search_when_the_certified_gap_is_reached():
    m = compile_agr(load_bundled("corridor"), target_model="boltzmann", horizon=12)
    r = solve_model(m, SearchLimits(gap=0.05), solver="anytime")
    assert r.stopped_by == "gap" or r.exact
    assert relative_gap(r.lower, r.upper) <= 0.05 + 1e-12
    exact = solve_model(compile_agr(load_bundled("corridor"), target_model="boltzmann", horizon=8),
                        solver="exact").value  # branch and bound, held to brute force elsewhere
    r8 = solve_model(compile_agr(load_bundled("corridor"), target_model="boltzmann", horizon=8),
                     SearchLimits(gap=0.01), solver="anytime")
    assert r8.lower <= exact + TOL <= r8.upper + 2 * TOL


@pytest.mark.parametrize("gap", [0.0, 1.0, -0.1, 1.5, float("nan"), float("inf")])
def test_bad_gaps_are_refused(gap):
    with pytest.raises(OptionError):
        SearchLimits(gap=gap)


def test_memory_is_read_on_the_first_check_and_softens_precomputations():
    """The peak memory is read at once (not only every 64 checks: a few
    expansions of a large model take gigabytes), a limit below it stops the
    budget, and past SOFT_SHARE of it precomputations fall back."""
    from agr_plan.contingent.budget import peak_memory_mb
    peak = peak_memory_mb()
    if peak <= 0:
        pytest.skip("this platform does not report peak memory")
    assert Budget(SearchLimits(max_memory_mb=peak / 2)).spent()
    soft = Budget(SearchLimits(max_memory_mb=peak / Budget.SOFT_SHARE * 0.99))
    assert soft.soft_spent() and not soft.spent()
    roomy = Budget(SearchLimits(max_memory_mb=peak * 10))
    assert not roomy.soft_spent() and not roomy.spent()


def test_a_plan_extracted_past_its_deadline_leaves_the_rest_to_the_frontier(tmp_path):
    """Plan extraction checks the run's time limit (issue #26): past the
    deadline no node is unrolled beyond what the search explored, the
    root's bounds are the search's, and running the cut plan (its frontier
    policy below) still earns at least its lower bound, exactly."""
    m = compile_corridor(tmp_path, 2, horizon=7, target_model="boltzmann", target_parameters={"beta": 1.0})
    search, r = anytime(m, gap=0.2)  # ended by the gap: the plan is unrolled past the explored nodes
    full = build_plan_tree(search, unroll_depth=m.horizon)
    cut = build_plan_tree(search, unroll_depth=m.horizon, deadline=time.perf_counter() - 1.0)
    assert (cut.lower, cut.upper) == (full.lower, full.upper) == (r.lower, r.upper)
    n_full, n_cut = sum(1 for _ in full.walk()), sum(1 for _ in cut.walk())
    assert n_cut < n_full
    assert any(n.status == "frontier" for n in cut.walk())
    assert executor_value(m, cut) >= cut.lower - TOL
