"""The staged planner calls behind rg2010 and rg2009: c(G), then c(G, O),
then c(G, ¬O) only where c(G, O) = c(G); rg2009's ``compatibility`` need,
which settles only whether c(G, O) = c(G) and reports proven lower bounds
for the rest; A*'s cost bound.  Costs are checked against brute force
(:func:`tests.recognize.builders.brute_force_costs`, a search over the
original task's plans that checks the subsequence directly)."""

from __future__ import annotations

import importlib.util
import math
import random

import pytest

from agr_plan.recognize.astar import SearchBudgetError, astar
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


def test_rg2010_on_costs_settled_for_compatibility_only_answers_with_their_bounds(grid):
    """rg2009's lower bounds are bounds for rg2010 too: its top set holds
    the optimal costs' top goals, and their posterior lies within its
    bounds; here the bounds are too loose to settle it."""
    _, plan = dijkstra_plan(grid, grid.goals[0])
    rp = grid.load(grid.write_obs(plan, "all.dat"))
    compat = recognize(rp, make_planner("builtin", need="compatibility"), "rg2009")
    assert not all(c.exact for c in compat.costs)
    bounded = recognize(rp, make_planner("builtin"), "rg2010", costs=compat.costs)
    exact = recognize(rp, make_planner("builtin"), "rg2010")
    assert set(exact.top) < set(bounded.top) and not bounded.posterior.settled
    assert bounded.ranked[:len(bounded.top)] == tuple(bounded.goals[k] for k in bounded.top)
    for g, x in zip(bounded.goals, exact.goals):
        lo, hi = g.probability_bounds
        assert lo - 1e-12 <= x.probability <= hi + 1e-12


@pytest.mark.parametrize("name,nodes", [("grid", 10), ("blocks", 30)])
def test_searches_stopped_by_the_node_limit_rank_as_the_optimal_costs_do(request, name, nodes):
    """With a node limit that stops some c(G, O) / c(G, ¬O) searches (not
    c(G)), rg2010 ranks at their proven lower bounds: each at most the
    optimal cost, the posterior of the optimal costs within the reported
    bounds, the top set holding the optimal costs' top goals (and equal to
    them where it is settled)."""
    inst = request.getfixturevalue(name)
    stopped = 0
    for true, percent, obs, rp in _cases(inst, (50, 100)):
        exact = recognize(rp, make_planner("builtin"), "rg2010")
        assert all(c.exact for c in exact.costs)
        try:
            r = recognize(rp, make_planner("builtin", max_nodes=nodes), "rg2010")
        except SearchBudgetError as e:
            assert "without solving G for goal" in str(e)  # only a stopped c(G) search stops the recognition
            continue
        assert set(exact.top) <= set(r.top)
        if r.posterior.settled:
            assert r.top == exact.top
        for g, x in zip(r.goals, exact.goals):
            assert g.cost_with <= x.cost_with + 1e-9 and g.cost_without <= x.cost_without + 1e-9
            if g.with_exact:
                assert g.cost_with == x.cost_with
            if g.without_exact:
                assert g.cost_without == x.cost_without
            lo, hi = g.probability_bounds
            assert lo - 1e-12 <= x.probability <= hi + 1e-12
        stopped += sum(not c.exact for c in r.costs)
    assert stopped > 0  # the limit did stop searches, or this shows nothing


def test_posterior_bounds_hold_at_every_completion_of_the_cost_bounds():
    """Random costs, some only lower bounds: at completions of the bounds
    (the bound itself, larger values, inf) the exact posterior lies within
    each goal's bounds, its top goals are in the top set, and where that is
    settled they are the top set."""
    rng = random.Random(7)
    checked = settled = 0
    for _ in range(300):
        n = rng.randint(2, 5)
        plain = [float(rng.randint(3, 8)) for _ in range(n)]
        w = [c + rng.choice([0, 0, 1, 2, 6, 15]) for c in plain]
        wo = [c if w[k] > c else c + rng.choice([0, 1, 3, INF]) for k, c in enumerate(plain)]
        we = [rng.random() < 0.6 for _ in range(n)]
        woe = [rng.random() < 0.7 for _ in range(n)]
        prior = [1.0 / n] * n
        beta = rng.choice([0.5, 1.0, 2.0])
        for method in ("rg2010", "rg2009"):
            post = posterior(w, wo, prior, method, beta, we, woe)
            settled += post.settled
            for _ in range(20):
                cw = [x if e else x + rng.choice([0, 1, 4, 30, INF]) for x, e in zip(w, we)]
                cwo = [x if e else x + rng.choice([0, 1, 4, 30, INF]) for x, e in zip(wo, woe)]
                truth = posterior(cw, cwo, prior, method, beta)
                if not truth.explained:
                    continue
                for p, (lo, hi) in zip(truth.probability, post.bounds):
                    assert lo - 1e-12 <= p <= hi + 1e-12
                assert set(truth.top) <= set(post.top)
                if post.settled:
                    assert truth.top == post.top
                checked += 1
    assert checked > 1000 and settled > 50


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


def test_a_stopped_search_answers_with_its_last_f_layer_except_for_c_of_g():
    """Fast Downward's A* reports each new f-layer as it first expands it;
    the last one before a stop is the proven lower bound a stopped call of
    G+O or G+¬O answers with; c(G), which the staging reads as exact, and a
    stop before any layer still fail."""
    from agr_plan.recognize.planners import _last_f_layer, bounded_answer
    log = ("[t=0.01s, 9 KB] Initial heuristic value for lmcut: 20\n"
           "[t=0.01s, 9 KB] f = 20, 1 evaluated, 0 expanded\n"
           "[t=0.5s, 12 KB] f = 21, 3120 evaluated, 988 expanded\n"
           "f = 23 [45000 evaluated, 12000 expanded, t=19.9s, 20 KB]\n"
           "Time limit reached. Abort search.\n")
    assert _last_f_layer(log) == 23.0
    assert _last_f_layer("Initial heuristic value for lmcut: 20\n") is None
    stop = SearchBudgetError("out of time", lower=23.0)
    for kind in ("with", "without"):
        assert bounded_answer(Call(0, kind), stop) == Answer(23.0, exact=False)
    with pytest.raises(SearchBudgetError):
        bounded_answer(Call(0, "plain"), stop)
    with pytest.raises(SearchBudgetError):
        bounded_answer(Call(0, "with"), SearchBudgetError("out of time"))


def test_the_agreement_reference_set_is_left_open_where_a_bound_does_not_decide():
    """AGR's reference set R (c(G, O) <= c(G, ¬O)) from costs some of which
    are lower bounds: a bound decides membership where it cannot be crossed
    (c(G, O) >= 9 > c(G, ¬O) = 5: out; c(G, ¬O) >= 7 >= c(G, O) = 4: in), and
    leaves R open where it can."""
    from agr_plan.recognize.dataset import reference_set
    from agr_plan.recognize.methods import Outcome
    from agr_plan.recognize.recognizer import GoalResult, Recognition

    def ref(*goals):
        results = tuple(GoalResult(k, f"g{k}", 0.5, w, wo, 0.5, 0.5, 0, 0.0, we, woe)
                        for k, (w, we, wo, woe) in enumerate(goals))
        rec = Recognition("rg2010", 1.0, "builtin", results, None, None, None)
        return reference_set(Outcome("rg2010", (), (), (), 0, (), 0.0, 0.0, detail=rec))

    assert ref((4.0, True, 4.0, True), (9.0, True, 5.0, True)) == (0,)
    assert ref((4.0, True, 7.0, False), (9.0, False, 5.0, True)) == (0,)
    assert ref((5.0, False, 5.0, True), (9.0, True, 5.0, True)) is None  # c(G, O) >= 5 may exceed 5
    assert ref((9.0, True, 5.0, False), (4.0, True, 4.0, True)) is None  # c(G, not O) >= 5 may reach 9


@pytest.mark.parametrize("name,margin", [("grid", 1.0), ("blocks", 2.0)])
def test_rg2010_with_a_margin_stops_where_the_likelihood_is_within_its_bound(request, name, margin):
    """``margin``: a c(G, O) search stops once every plan costs more than
    c(G) + margin (so P(O | G) <= exp(-beta margin)), a c(G, ¬O) one past
    c(G, O) + margin; the optimal costs' posterior lies within the bounds
    reported, the top set holds their top goals, and is theirs where it is
    settled."""
    inst = request.getfixturevalue(name)
    cut = 0
    for true, percent, obs, rp in _cases(inst, (30, 100)):
        exact = recognize(rp, make_planner("builtin"), "rg2010")
        r = recognize(rp, make_planner("builtin", margin=margin), "rg2010")
        assert set(exact.top) <= set(r.top)
        if r.posterior.settled:
            assert r.top == exact.top
        for g, x in zip(r.goals, exact.goals):
            plain = min(x.cost_with, x.cost_without)
            if not g.with_exact:
                assert plain + margin < g.cost_with <= x.cost_with
                assert g.likelihood <= math.exp(-margin) + 1e-12
                cut += 1
            else:
                assert g.cost_with == x.cost_with
            if not g.without_exact:
                assert g.cost_with + margin < g.cost_without <= x.cost_without
                cut += 1
            lo, hi = g.probability_bounds
            assert lo - 1e-12 <= x.probability <= hi + 1e-12
    assert cut > 0


def test_a_margin_is_a_non_negative_cost():
    from agr_plan.errors import OptionError
    with pytest.raises(OptionError, match="non-negative") as e:
        make_planner("builtin", margin=-1.0)
    assert e.value.parameter == "margin"
    make_planner("builtin", margin=0.0)
