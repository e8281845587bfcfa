"""The bundled kitchen: values against closed forms and the theory's order,
and a plan that recognises the recipe and unlocks the right store."""

from __future__ import annotations

import pytest

from agr_plan.compile import compile_agr
from agr_plan.contingent.solver import solve_model
from agr_plan.contingent.budget import SearchLimits
from tests.helpers import executor_value, load_bundled

GAMMA = 0.95


@pytest.fixture(scope="module")
def kitchen():
    return load_bundled("kitchen")


@pytest.fixture(scope="module")
def values(kitchen):
    return {v: solve_model(compile_agr(kitchen, v)) for v in ("agr", "ub", "lb-a", "lb-t")}


def test_the_variants_keep_their_order(values):
    v = {k: r.value for k, r in values.items()}
    assert all(r.exact for r in values.values())
    assert v["lb-a"] <= v["agr"] <= v["ub"] and v["lb-t"] <= v["agr"]
    # ignoring the cook, the robot cleans every step
    assert v["lb-a"] == pytest.approx(5 * sum(GAMMA ** t for t in range(30)), abs=1e-9)
    # helping pays: the recipe's +100 is worth more than the peeks and unlocks
    assert v["agr"] > v["lb-a"] + 10


def test_the_plan_peeks_and_unlocks_the_store_the_cook_waits_at(kitchen, values):
    m = compile_agr(kitchen)
    plan = values["agr"].plan
    assert executor_value(m, plan) == pytest.approx(values["agr"].value, abs=1e-6)
    unlocks = {}
    for n in plan.walk():
        if n.action and n.action.startswith("(unlock"):
            store = n.action[len("(unlock "):-1]
            recipes = {g for g, p in n.goals().items() if p > 1e-9}
            unlocks.setdefault(store, set()).update(recipes)
    needs = {"cellar": {"soup"}, "fridge": {"omelette", "cake"}, "pantry": {"cake", "bread"}}
    names = {"(on-counter water), (on-counter veg)": "soup", "(on-counter eggs), (on-counter water)": "omelette",
             "(on-counter flour), (on-counter eggs)": "cake", "(on-counter flour), (on-counter water)": "bread"}
    assert set(unlocks) == set(needs)
    for store, recipes in unlocks.items():
        # a store is unlocked only while every recipe still believed possible needs it
        assert {names[r] for r in recipes} <= needs[store]
    assert any(n.action == "(peek)" for n in plan.walk())


def test_boltzmann_bounds_bracket_the_exact_value_at_a_short_horizon(kitchen):
    exact = solve_model(compile_agr(kitchen, horizon=10, target_model="boltzmann"), solver="exact")
    assert exact.exact
    r = solve_model(compile_agr(kitchen, horizon=10, target_model="boltzmann"), SearchLimits(max_nodes=60),
                    solver="anytime")
    assert r.lower - 1e-6 <= exact.value <= r.upper + 1e-6
