"""Values of the variants, their ordering (docs/design.md §4), the paper's numbers
(docs/design.md §10) and the anytime bounds of a budgeted search (docs/design.md §5)."""

from __future__ import annotations

import math

import pytest

from agr_plan.compile import compile_agr
from agr_plan.contingent.exact import AndOrSearch, SearchLimits
from agr_plan.contingent.plantree import build_plan_tree
from tests.helpers import beta_parameters, compile_corridor, executor_value, load_bundled, load_files, map_generator

GAMMA = 0.95
H = 30


def value(model, **limits):
    search = AndOrSearch(model, SearchLimits(**limits))
    result = search.solve()
    result.search = search  # for plan_value
    return result


@pytest.fixture(scope="module")
def corridor():
    return load_bundled("corridor")


@pytest.fixture(scope="module")
def corridor_values(corridor):
    out = {}
    for v in ("agr", "ub", "lb-a", "lb-t"):
        r = value(compile_agr(corridor, variant=v))
        assert r.exact, v
        out[v] = r.value
    return out


def test_lb_a_is_work_every_step(corridor_values):
    assert corridor_values["lb-a"] == pytest.approx(200 * (1 - GAMMA ** H), abs=1e-3)
    assert corridor_values["lb-a"] == pytest.approx(10 * sum(GAMMA ** t for t in range(H)), abs=1e-9)


def test_bundled_corridor_order(corridor_values):
    v = corridor_values
    assert v["lb-a"] <= v["agr"] + 1e-9
    assert v["lb-t"] <= v["agr"] + 1e-9
    assert v["agr"] <= v["ub"] + 1e-9
    # and strictly: information is worth something here, and so is work
    assert v["agr"] < v["ub"] - 1 and v["lb-t"] < v["agr"] - 1 and v["lb-a"] < v["agr"] - 1


# mean, sd over 1000 episodes (the paper, SARSOP)
PAPER = {"agr": (205.3, 7.9), "ub": (223.1, 9.8), "lb-t": (68.1, 11.9)}


@pytest.mark.parametrize("variant", sorted(PAPER))
def test_bundled_corridor_matches_the_paper(corridor_values, variant):
    mean, sd = PAPER[variant]
    se = sd / math.sqrt(1000)
    assert abs(corridor_values[variant] - mean) <= 3 * se, (variant, corridor_values[variant], mean, 3 * se)


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_variant_order_on_small_corridors(tmp_path, n):
    v = {var: value(compile_corridor(tmp_path, n, variant=var)) for var in ("agr", "ub", "lb-a", "lb-t")}
    assert all(r.exact for r in v.values())
    assert v["lb-a"].value <= v["agr"].value + 1e-9
    assert v["lb-t"].value <= v["agr"].value + 1e-9
    assert v["agr"].value <= v["ub"].value + 1e-9
    assert v["lb-a"].value == pytest.approx(200 * (1 - GAMMA ** H), abs=1e-6)
    # a smaller corridor is easier: fewer doors to guess among
    assert v["agr"].value > v["lb-a"].value


def test_value_decreases_with_corridor_size(tmp_path):
    vals = [value(compile_corridor(tmp_path, n)).value for n in (1, 2, 3, 4)]
    assert all(a > b for a, b in zip(vals, vals[1:]))


@pytest.mark.parametrize("n,horizon,beta", [(1, 8, 1.0), (2, 6, 0.5), (3, 6, 1.0)])
def test_variant_order_boltzmann(tmp_path, n, horizon, beta):
    v = {var: value(compile_corridor(tmp_path, n, variant=var, horizon=horizon,
                                     target_model="boltzmann", target_parameters={"beta": beta})).value
         for var in ("agr", "ub", "lb-a", "lb-t")}
    assert v["lb-a"] <= v["agr"] + 1e-9 and v["lb-t"] <= v["agr"] + 1e-9 and v["agr"] <= v["ub"] + 1e-9


def test_variant_order_on_the_paper_map():
    mod = map_generator()
    import tempfile
    from pathlib import Path
    with tempfile.TemporaryDirectory() as d:
        p = load_files(Path(d), mod.paper_map_files())
        v = {var: value(compile_agr(p, variant=var)) for var in ("agr", "ub", "lb-a", "lb-t")}
    assert all(r.exact for r in v.values())
    assert v["lb-a"].value <= v["agr"].value + 1e-9
    assert v["lb-t"].value <= v["agr"].value + 1e-9
    assert v["agr"].value <= v["ub"].value + 1e-9
    # docs/design.md §10: one move to the work station, then work
    assert v["lb-a"].value == pytest.approx(-1 + 5 * sum(GAMMA ** t for t in range(1, H)), abs=1e-9)
    assert v["lb-a"].value == pytest.approx(72.54, abs=0.01)


# --------------------------------------------------------------------------- budgets


@pytest.fixture(scope="module")
def agr_model(corridor):
    return compile_agr(corridor)


@pytest.mark.parametrize("budget", [1, 5, 50, 200])
def test_budget_bounds_contain_the_exact_value(corridor, corridor_values, budget):
    exact = corridor_values["agr"]
    r = value(compile_agr(corridor), max_nodes=budget)
    assert r.exact is False
    assert r.stats.stopped_by == "max-nodes"
    assert r.stats.expanded <= budget
    assert r.lower <= exact + 1e-9 <= r.upper + 2e-9
    assert r.value == r.lower
    assert r.upper - r.lower > 1e-6


def test_budget_50(corridor, corridor_values):
    r = value(compile_agr(corridor), max_nodes=50)
    assert r.lower <= corridor_values["agr"] <= r.upper
    assert r.exact is False


def test_zero_budget_gives_the_root_bounds_by_hand(corridor, corridor_values):
    """No expansion: lower = open-loop greedy (work every step, 157.07),
    upper = the fully observable value, by hand: knowing the goal, work
    every step but open the door at step |g| (+100 instead of +10)."""
    r = value(compile_agr(corridor), max_nodes=0)
    work = 10 * sum(GAMMA ** t for t in range(H))
    fo = work + sum(90 * GAMMA ** abs(g) for g in range(-10, 11)) / 21
    assert r.lower == pytest.approx(work, abs=1e-9)
    assert r.upper == pytest.approx(fo, abs=1e-9)
    assert r.exact is False
    assert corridor_values["ub"] <= r.upper + 1e-9


def test_time_limit_zero_is_anytime(corridor, corridor_values):
    r = value(compile_agr(corridor), time_limit=0.0)
    assert r.exact is False and r.stats.stopped_by == "time-limit"
    assert r.lower <= corridor_values["agr"] <= r.upper


def test_unlimited_search_is_exact_and_repeatable(corridor, corridor_values):
    a = value(compile_agr(corridor))
    b = value(compile_agr(corridor))
    assert a.exact and b.exact and a.value == b.value == corridor_values["agr"]
    assert a.stats.stopped_by is None


# --------------------------------------------------------------------------- the plan behind the value


def plan_value(model, result) -> float:
    """The exact value of the plan a search returns: its plan tree run by
    the executor over every branch (memoised, expanded nodes take their
    recorded action; frontier nodes continue with the alpha-vector policy,
    as the search's docstring says)."""
    return executor_value(model, build_plan_tree(result.search))


def test_the_exact_plan_achieves_the_value(agr_model, corridor_values):
    r = value(agr_model)
    assert plan_value(agr_model, r) == pytest.approx(corridor_values["agr"], abs=1e-6)


@pytest.mark.parametrize("budget", [5, 50, 200])
def test_a_budgeted_plan_achieves_its_lower_bound(corridor, corridor_values, budget):
    m = compile_agr(corridor)
    r = value(m, max_nodes=budget)
    pv = plan_value(m, r)
    assert r.lower - 1e-6 <= pv <= corridor_values["agr"] + 1e-9


@pytest.mark.parametrize("n,variant,target_model", [(2, "agr", "optimal"), (3, "lb-t", "optimal"),
                                                    (2, "agr", "boltzmann")])
def test_small_plans_achieve_their_value(tmp_path, n, variant, target_model):
    m = compile_corridor(tmp_path, n, variant=variant, horizon=8 if target_model == "optimal" else 5,
                         target_model=target_model)
    r = value(m)
    assert plan_value(m, r) == pytest.approx(r.value, abs=1e-6)


@pytest.mark.parametrize("budget", [0, 3, 30, 300])
@pytest.mark.parametrize("n,horizon,target_model,beta", [(2, 8, "optimal", 1.0), (2, 6, "boltzmann", 1.0),
                                                         (1, 8, "boltzmann", 0.5)])
def test_small_budgets_bracket_the_exact_value(tmp_path, budget, n, horizon, target_model, beta):
    m = compile_corridor(tmp_path, n, horizon=horizon, target_model=target_model,
                         target_parameters=beta_parameters(target_model, beta))
    exact = value(compile_corridor(tmp_path, n, horizon=horizon, target_model=target_model,
                                   target_parameters=beta_parameters(target_model, beta)))
    assert exact.exact
    r = value(m, max_nodes=budget)
    assert r.lower <= exact.value + 1e-9
    assert exact.value <= r.upper + 1e-9
    if not r.exact:
        assert r.stats.stopped_by == "max-nodes"
    else:
        assert r.value == pytest.approx(exact.value, abs=1e-6)
    assert r.lower - 1e-6 <= plan_value(m, r) <= exact.value + 1e-9
