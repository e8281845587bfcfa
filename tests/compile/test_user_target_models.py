"""Target models registered from outside the package
(agr_plan.register_target_model, load_plugin, the entry-point group
``agr_plan.target_models``): a registered rule is compiled and solved like a
built-in one, gives exactly the built-in values when it computes the same
distributions, and a rule or a parameter value that is wrong is refused with
an error naming it, never a wrong answer."""

from __future__ import annotations

import math
import re
import sys

import pytest

from agr_plan.compile import compile_agr, target_models
from agr_plan.compile.target import TargetModel
from agr_plan.compile.target_models import (TARGET_MODELS, load_entry_point_models, load_plugin,
                                            register_target_model, unregister_target_model)
from agr_plan.contingent.budget import SearchLimits
from agr_plan.contingent.solver import solve_model
from agr_plan.errors import CompileError, OptionError
from agr_plan.options import Declaration, number
from tests.helpers import load_bundled, load_files, map_generator

PLUGIN = "tests.compile.plugin_models"


def epsilon_optimal(q, h, params):
    """Probability 1 - epsilon spread uniformly over the optimal moves
    (q = h), epsilon uniformly over every move that can still reach the
    goal (q < inf) -- the example of docs/api.md."""
    eps = params["epsilon"]
    best = [i for i, v in q if v <= h + 1e-9]
    live = [i for i, v in q if v < math.inf]
    p = {i: 0.0 for i in live}
    for i in best:
        p[i] += (1 - eps) / len(best)
    for i in live:
        p[i] += eps / len(live)
    return tuple((pr, i) for i, pr in p.items() if pr > 0)


def boltzmann_copy(q, h, params):
    """The built-in Boltzmann rule, written out again here."""
    beta = params["beta"]
    w = [(i, math.exp(-beta * (v - h))) for i, v in q if v < math.inf]
    z = sum(v for _, v in w)
    return tuple((v / z, i) for i, v in w if v > 0)


@pytest.fixture
def registry():
    """Register through ``register(...)``; every name registered during
    the test (and the plugin module) is removed after it."""
    before = set(TARGET_MODELS)
    yield register_target_model
    for name in set(TARGET_MODELS) - before:
        unregister_target_model(name)
    for module in (PLUGIN, "tests.compile.plugin_broken"):
        sys.modules.pop(module, None)


@pytest.fixture(scope="module")
def corridor():
    return load_bundled("corridor")


@pytest.fixture(scope="module")
def small_map(tmp_path_factory):
    return load_files(tmp_path_factory.mktemp("map"), map_generator().map_files(3, 3, 2, 0))


def explored_distributions(tm: TargetModel) -> dict:
    """Every (state, goal) -> distribution over the target's explored space."""
    return {(x, g): tm.action_distribution(x, g) for x in list(tm._succ) for g in range(len(tm.goals))}


@pytest.mark.parametrize("which,horizon", [("corridor", 8), ("small_map", 6)])
def test_epsilon_zero_gives_exactly_the_optimal_model(registry, request, which, horizon):
    problem = request.getfixturevalue(which)
    registry("eps-optimal", epsilon_optimal, parameters={"epsilon": 0.1}, spreads=True,
             description="1 - epsilon over the optimal moves, epsilon over the moves that can still reach the goal")
    mine = compile_agr(problem, horizon=horizon, target_model="eps-optimal",
                       target_parameters={"epsilon": 0.0})
    builtin = compile_agr(problem, horizon=horizon)
    assert mine.target.check_rule and not builtin.target.check_rule
    a, b = solve_model(mine, solver="exact"), solve_model(builtin, solver="exact")
    assert a.exact and b.exact
    assert (a.value, a.lower, a.upper) == (b.value, b.lower, b.upper)
    want = explored_distributions(builtin.target)
    assert {k: mine.target.action_distribution(*k) for k in want} == want
    assert len(want) > 20


def test_a_positive_epsilon_is_between_the_optimal_and_a_random_target(registry, corridor):
    registry("eps-optimal", epsilon_optimal, parameters={"epsilon": 0.1}, spreads=True)
    m = compile_agr(corridor, horizon=8, target_model="eps-optimal")  # the default, 0.1
    assert m.target.parameters == {"epsilon": 0.1}
    dist = dict((i, p) for p, i in m.target.action_distribution(m.task.init, 0))
    assert sum(dist.values()) == pytest.approx(1.0) and len(dist) >= 2
    assert solve_model(m, solver="exact").exact


@pytest.mark.parametrize("solver,budget", [("exact", None), ("anytime", 60)])
def test_a_copy_of_the_boltzmann_rule_gives_exactly_the_builtin_values(registry, corridor, solver, budget):
    registry("boltzmann-copy", boltzmann_copy, parameters={"beta": 1.0}, spreads=True)
    limits = SearchLimits(max_nodes=budget)
    for beta in (1.0, 0.5):
        mine = compile_agr(corridor, horizon=8, target_model="boltzmann-copy", target_parameters={"beta": beta})
        builtin = compile_agr(corridor, horizon=8, target_model="boltzmann", target_parameters={"beta": beta})
        a, b = solve_model(mine, limits, solver=solver), solve_model(builtin, limits, solver=solver)
        assert (a.value, a.lower, a.upper, a.exact) == (b.value, b.lower, b.upper, b.exact)
        want = explored_distributions(builtin.target)
        assert {k: mine.target.action_distribution(*k) for k in want} == want


@pytest.mark.parametrize("model", ["optimal", "boltzmann"])
def test_the_builtin_rules_pass_the_check_the_compiler_skips_for_them(corridor, small_map, model):
    for problem in (corridor, small_map):
        tm = TargetModel(compile_agr(problem, horizon=4).task, model, check_rule=True)
        tm.h(tm.task.init, 0)
        assert len(explored_distributions(tm)) > 10  # every one checked


BAD_RULES = {
    "negative": (lambda q, h, p: ((1.5, q[0][0]), (-0.5, q[-1][0])), "probability -0.5"),
    "short": (lambda q, h, p: tuple((0.9 / len(q), i) for i, _ in q), "summing to 0.9"),
    "unknown-index": (lambda q, h, p: ((1.0, 10_000),), "action index 10000, not among the options"),
    "empty": (lambda q, h, p: (), "summing to 0"),
    "not-pairs": (lambda q, h, p: 0.5, "not ((probability, action index), ...)"),
    "raises": (lambda q, h, p: p["missing"], "raised KeyError: 'missing'"),
    "generator": (lambda q, h, p: ((0.5, i) for i, _ in q), "summing to"),
}


@pytest.mark.parametrize("name", sorted(BAD_RULES))
def test_a_bad_rule_is_refused_naming_the_model_the_state_and_the_goal(registry, corridor, name):
    rule, what = BAD_RULES[name]
    registry(f"bad-{name}", rule)
    model = compile_agr(corridor, horizon=6, target_model=f"bad-{name}")
    with pytest.raises(CompileError) as e:
        solve_model(model, solver="exact")
    msg = str(e.value)
    assert f"target model 'bad-{name}'" in msg and what in msg and "\n" not in msg
    state, goal = re.search(r"^target model '[^']*', in the state (.*) for the goal (.*): the rule ", msg).groups()
    assert goal in model.task.goal_names
    assert set(state.split(") (")) and all(a in model.task.atoms for a in re.findall(r"\([^()]*\)", state))


def test_parameters_are_checked_against_the_declaration(registry, corridor):
    registry("eps-optimal", epsilon_optimal, parameters={"epsilon": 0.1}, spreads=True)
    registry("needs-k", epsilon_optimal, parameters={
        "epsilon": Declaration(name="epsilon", kind=float, default=None, check=number(minimum=0, maximum=1)),
        "k": 3})
    cases = [("eps-optimal", {"eps": 0.1}, "eps", "epsilon"),
             ("eps-optimal", {"epsilon": "0.1"}, "epsilon", "epsilon"),
             ("eps-optimal", {"epsilon": True}, "epsilon", "epsilon"),
             ("eps-optimal", {"epsilon": math.nan}, "epsilon", None),
             ("needs-k", {}, "epsilon", "epsilon, k"),
             ("needs-k", {"epsilon": 2.0}, "epsilon", None),
             ("needs-k", {"epsilon": 0.1, "k": 1.5}, "k", None),
             ("optimal", {"beta": 1.0}, "beta", "none"),
             ("boltzmann", {"beta": -1.0}, "beta", None)]
    for model, params, parameter, listed in cases:
        with pytest.raises(OptionError) as e:
            compile_agr(corridor, target_model=model, target_parameters=params)
        assert e.value.parameter == parameter, (model, params, str(e.value))
        if listed is not None:
            assert f"(its parameters: {listed})" in str(e.value), str(e.value)
    assert TARGET_MODELS["needs-k"].parameters["k"].kind is int
    with pytest.raises(OptionError, match="target_model must be one of optimal, boltzmann, .*eps-optimal, "
                                          ".*needs-k, got 'nope'"):
        compile_agr(corridor, target_model="nope")


def test_registration_is_checked(registry):
    registry("mine", epsilon_optimal, parameters={"epsilon": 0.1})
    for args, kw, match in [(("mine", epsilon_optimal), {}, "'mine' is already registered"),
                            (("optimal", epsilon_optimal), {"replace": True}, "a built-in model"),
                            (("my model", epsilon_optimal), {}, "must be a name"),
                            (("-x", epsilon_optimal), {}, "must be a name"),
                            (("x", "not callable"), {}, "must be callable"),
                            (("x", epsilon_optimal), {"parameters": {"1x": 0.1}}, "an identifier"),
                            (("x", epsilon_optimal), {"parameters": {"e": "0.1"}}, "finite number"),
                            (("x", epsilon_optimal), {"parameters": {"e": Declaration(name="f", kind=float)}},
                             "named 'f'")]:
        with pytest.raises(OptionError, match=match) as e:
            registry(*args, **kw)
        assert e.value.parameter in ("target_model", "rule", "parameters")
    assert "x" not in TARGET_MODELS
    spec = registry("mine", boltzmann_copy, parameters={"beta": 2.0}, replace=True)
    assert TARGET_MODELS["mine"] is spec and spec.defaults == {"beta": 2.0}
    with pytest.raises(OptionError, match="built-in"):
        unregister_target_model("boltzmann")
    with pytest.raises(OptionError, match="must be one of"):
        unregister_target_model("never-registered")


def test_a_plugin_module_registers_its_models(registry, corridor):
    assert "plugin-uniform" not in TARGET_MODELS
    load_plugin(PLUGIN)
    load_plugin(PLUGIN)  # once per process: no second registration
    sol = solve_model(compile_agr(corridor, horizon=5, target_model="plugin-uniform"), solver="exact")
    beta0 = solve_model(compile_agr(corridor, horizon=5, target_model="boltzmann", target_parameters={"beta": 0.0}),
                        solver="exact")
    assert sol.exact and sol.value == pytest.approx(beta0.value, abs=1e-12)


def test_a_failing_plugin_is_a_clean_option_error(registry):
    with pytest.raises(OptionError) as e:
        load_plugin("tests.compile.plugin_broken")
    assert e.value.parameter == "plugin"
    assert str(e.value) == ("plugin 'tests.compile.plugin_broken' failed to load: "
                            "RuntimeError: the plugin's data file is missing")
    with pytest.raises(OptionError, match="plugin 'no_such_module_xyz' failed to load: ModuleNotFoundError"):
        load_plugin("no_such_module_xyz")


class FakeEntryPoint:
    def __init__(self, name, value, obj):
        self.name, self.value, self._obj = name, value, obj

    def load(self):
        if isinstance(self._obj, Exception):
            raise self._obj
        return self._obj


def test_entry_points_load_sorted_once_each(registry, monkeypatch):
    calls = []

    def register_b():
        calls.append("b")
        registry("ep-b", epsilon_optimal, parameters={"epsilon": 0.2})

    def register_a():
        calls.append("a")
        registry("ep-a", boltzmann_copy, parameters={"beta": 1.0})

    eps = [FakeEntryPoint("b", "pkg.models:register_b", register_b),
           FakeEntryPoint("a", "pkg.models:register_a", register_a)]
    asked = []
    monkeypatch.setattr(target_models, "_LOADED_ENTRY_POINTS", set())
    monkeypatch.setattr(target_models.importlib.metadata, "entry_points",
                        lambda group: asked.append(group) or list(eps))
    assert load_entry_point_models() == ("a", "b")
    assert load_entry_point_models() == ()  # idempotent
    assert calls == ["a", "b"] and asked == ["agr_plan.target_models"] * 2
    assert list(TARGET_MODELS)[-2:] == ["ep-a", "ep-b"]
    eps.append(FakeEntryPoint("c", "pkg.broken:models", ImportError("No module named 'pkg.broken'")))
    with pytest.raises(OptionError) as e:
        load_entry_point_models()
    assert str(e.value) == ("plugin entry point 'c = pkg.broken:models' of group agr_plan.target_models failed: "
                            "ImportError: No module named 'pkg.broken'")


def test_command_line_parameter_texts_are_read_with_the_declared_kinds(registry):
    from agr_plan.compile.target_models import parse_target_parameters
    registry("kinds", epsilon_optimal, parameters={"epsilon": 0.1, "k": 3, "flag": Declaration(
        name="flag", kind=bool, default=False)})
    assert parse_target_parameters("kinds", ["epsilon=0.25", "k = 4", "flag=true"]) == {"epsilon": 0.25, "k": 4,
                                                                                       "flag": True}
    assert parse_target_parameters("kinds", []) == {"epsilon": 0.1, "k": 3, "flag": False}
    assert parse_target_parameters("boltzmann", ["beta=2"]) == {"beta": 2.0}
    for texts, parameter, detail in [(["epsilon"], "target_param", "must be NAME=VALUE"),
                                     (["k=1.5"], "k", "must be int, got '1.5'"),
                                     (["flag=yes"], "flag", "must be bool"),
                                     (["k=1", "k=2"], "k", "is given twice"),
                                     (["eps=0.1"], "eps", "(its parameters: epsilon, flag, k)"),
                                     (["epsilon=inf"], "epsilon", "finite")]:
        with pytest.raises(OptionError) as e:
            parse_target_parameters("kinds", texts)
        assert e.value.parameter == parameter and detail in str(e.value), str(e.value)
