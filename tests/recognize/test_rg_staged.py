"""The staged planner calls behind rg2010 and rg2009: c(G), then c(G, O),
then c(G, ¬O) only where c(G, O) = c(G); rg2009's ``compatibility`` need,
which settles only whether c(G, O) = c(G) and reports proven lower bounds
for the rest; A*'s cost bound.  Costs are checked against brute force
(:func:`tests.recognize.builders.brute_force_costs`, a search over the
original task's plans that checks the subsequence directly)."""

from __future__ import annotations

import importlib.util
import math

import pytest

from agr_plan.errors import OptionError
from agr_plan.recognize.astar import astar
from agr_plan.recognize.embed import embed_observations
from agr_plan.recognize.heuristics import make_heuristic
from agr_plan.recognize.methods import MethodConfig, run_methods
from agr_plan.recognize.noise import match_observations
from agr_plan.recognize.planners import Answer, Call, make_planner, plan_costs
from agr_plan.recognize.posterior import posterior
from agr_plan.recognize.recognizer import recognize
from agr_plan.task.ground import ground
from tests.recognize.builders import (
    brute_force_costs,
    dijkstra_plan,
    observed_subsequence,
)

INF = math.inf
HAVE_FD = importlib.util.find_spec("up_fast_downward") is not None


def _cases(inst, percents=(30, 100)):
    for true in range(len(inst.goals)):
        _, plan = dijkstra_plan(inst, inst.goals[true])
        for percent in percents:
            obs = observed_subsequence(plan, percent)
            yield true, percent, obs, inst.load(inst.write_obs(obs, f"staged-{true}-{percent}.dat"))


def _embedded(rp):
    task = ground(rp.problem)
    return task, embed_observations(task, match_observations(task, rp.observations, "fail").kept)


def _check_compatibility_costs(inst, rec, obs, context):
    """Every exact value is the brute-force optimum, every lower bound is at
    most it, and the verdict c(G, O) = c(G) is brute force's."""
    for k, g in enumerate(inst.goals):
        want_with, want_without = brute_force_costs(inst, g, obs)
        got = rec.goals[k]
        cost = min(want_with, want_without)
        for value, exact, want in ((got.cost_with, got.with_exact, want_with),
                                   (got.cost_without, got.without_exact, want_without)):
            if exact:
                assert value == pytest.approx(want), (context, k)
            else:
                assert value <= want + 1e-9, (context, k)
        assert got.cost == pytest.approx(cost), (context, k)
        compatible = want_with < INF and want_with <= cost + 1e-9
        assert (got.cost_with <= got.cost_without + 1e-6 and got.cost_with < INF) == compatible, (context, k)
        if not got.with_exact:
            assert got.cost_with > cost, (context, k)  # a bound that settles incompatibility


@pytest.mark.parametrize("which", ["grid", "blocks"])
def test_compatibility_need_settles_rg2009_as_brute_force_does(request, which):
    inst = request.getfixturevalue(which)
    bounded = 0
    for true, percent, obs, rp in _cases(inst):
        exact = recognize(rp, make_planner("builtin"), "rg2009")
        compat = recognize(rp, make_planner("builtin", need="compatibility"), "rg2009")
        _check_compatibility_costs(inst, compat, obs, (true, percent))
        assert compat.top == exact.top and compat.posterior.probability == exact.posterior.probability
        bounded += sum(not (g.with_exact and g.without_exact) for g in compat.goals)
    assert bounded > 0  # the need saved searches somewhere, or this test shows nothing


def test_exact_need_searches_g_without_o_only_where_c_g_o_equals_c_g(grid):
    inst = grid
    _, plan = dijkstra_plan(inst, inst.goals[1])
    obs = observed_subsequence(plan, 50)
    rp = inst.load(inst.write_obs(obs, "staged-calls.dat"))
    task, etask = _embedded(rp)
    want = [brute_force_costs(inst, g, obs) for g in inst.goals]
    made: list[Call] = []

    def run(calls):  # answers from brute force, recording what was asked
        made.extend(calls)
        out = []
        for c in calls:
            w, wo = want[c.goal]
            out.append(Answer({"plain": min(w, wo), "with": w, "without": wo}[c.kind]))
        return out

    got = plan_costs(etask, task.goals, "exact", run, lambda k: 0.0)
    assert [(c.cost_with, c.cost_without) for c in got] == [tuple(w) for w in want]
    ties = {k for k, (w, wo) in enumerate(want) if w < INF and w <= min(w, wo)}
    assert {c.goal for c in made if c.kind == "without"} == ties
    assert 1 in ties and len(ties) < len(inst.goals)  # the true goal, and not every goal


def test_astar_with_a_bound_below_the_optimum_proves_a_lower_bound(grid):
    task = ground(grid.load(grid.write_obs([], "none.dat")).problem)
    ops = list(task.target_operators)
    for goal in task.goals:
        h, _ = make_heuristic("lmcut", len(task.atoms), ops, goal)
        opt = astar(task.init, ops, goal, h, 100_000).cost
        if not 1 < opt < INF:
            continue
        below = astar(task.init, ops, goal, h, 100_000, bound=opt - 1)
        assert not below.exact and below.plan is None and opt - 1 < below.cost <= opt
        at = astar(task.init, ops, goal, h, 100_000, bound=opt)
        assert at.exact and at.cost == opt


def test_rg2010_refuses_costs_settled_for_compatibility_only(grid):
    _, plan = dijkstra_plan(grid, grid.goals[0])
    rp = grid.load(grid.write_obs(plan, "all.dat"))
    compat = recognize(rp, make_planner("builtin", need="compatibility"), "rg2009")
    assert not all(c.exact for c in compat.costs)
    with pytest.raises(OptionError, match="rg2010 needs the optimal"):
        recognize(rp, make_planner("builtin"), "rg2010", costs=compat.costs)


def test_rg2009_alone_plans_for_compatibility_and_reuses_exact_costs(grid):
    _, plan = dijkstra_plan(grid, grid.goals[2])
    rp = grid.load(grid.write_obs(plan, "all2.dat"))
    [alone] = run_methods(rp, [MethodConfig(method="rg2009")])
    assert not all(c.exact for c in alone.detail.costs)
    rg2010, reusing = run_methods(rp, [MethodConfig(method="rg2010"), MethodConfig(method="rg2009")])
    assert reusing.detail.costs == rg2010.detail.costs and all(c.exact for c in reusing.detail.costs)
    assert reusing.top == alone.top
    on_exact = posterior([c.cost_with for c in rg2010.detail.costs], [c.cost_without for c in rg2010.detail.costs],
                         rp.problem.prior, "rg2009")
    assert alone.detail.posterior.probability == on_exact.probability


@pytest.mark.skipif(not HAVE_FD, reason="up-fast-downward is not installed")
def test_fast_downward_compatibility_need_agrees_with_brute_force(grid):
    fd = make_planner("fast-downward", need="compatibility")
    for true, percent, obs, rp in _cases(grid, (100,)):
        rec = recognize(rp, fd, "rg2009")
        _check_compatibility_costs(grid, rec, obs, (true, percent))



@pytest.mark.skipif(not HAVE_FD, reason="up-fast-downward is not installed")
@pytest.mark.parametrize("which", ["grid", "blocks"])
def test_fast_downward_stops_at_the_first_f_layer_above_the_bound(request, which, tmp_path):
    """With a bound between LM-cut's estimate at the start and the optimum
    of c(G, O), Fast Downward's A* is stopped at its progress line for the
    first f above the bound: the answer is a lower bound above the bound
    and at most the brute-force optimum."""
    inst = request.getfixturevalue(which)
    planner = make_planner("fast-downward", need="compatibility")
    search = ["--search-options", "--search", "astar(lmcut())"]
    stopped = 0
    for true, percent, obs, rp in _cases(inst, (100,)):
        task, etask = _embedded(rp)
        for k, g in enumerate(task.goals):
            want, _ = brute_force_costs(inst, inst.goals[k], obs)
            h, _ = make_heuristic("lmcut", len(etask.atoms), etask.operators, etask.goal_with(g))
            h0 = h(etask.init)
            if want == INF or h0 + 1 > want - 1:
                continue  # no integer bound lies between the estimate and the optimum
            bound = want - 1
            workdir = tmp_path / f"{true}-{k}"
            got = planner._solve(etask, g, Call(k, "with", bound), workdir, search, "test")
            assert not got.exact and bound < got.cost <= want, (true, k)
            stopped += 1
            exact = planner._solve(etask, g, Call(k, "with"), tmp_path / f"{true}-{k}-exact", search, "test")
            assert exact.exact and exact.cost == pytest.approx(want), (true, k)
    assert stopped > 0  # a bound between the estimate and the optimum occurred, or this shows nothing
