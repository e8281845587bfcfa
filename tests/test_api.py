"""The public API (agr_plan.load / load_text / solve) and the application
layer under it (agr_plan.application): the same problem from files and from
strings, error locations of strings, option checks that name the parameter
before any work, the recursion limit raised and restored around a long
horizon, and the five-line corridor."""

from __future__ import annotations

import math
import sys

import pytest

import agr_plan
from agr_plan.application import pipeline as application
from agr_plan.application import MAX_HORIZON, SolveOptions
from agr_plan.errors import GoalsError, OptionError, PddlSemanticError, PddlSyntaxError
from agr_plan.generators.corridor import corridor_files
from tests.helpers import DOMAINS, CorridorSpec

CORRIDOR = [DOMAINS / "corridor" / f for f in ("domain.pddl", "observer.pddl", "goals.txt")]


def texts(n: int = 2) -> tuple[str, str, str]:
    f = corridor_files(n)
    return f["domain.pddl"], f["observer.pddl"], f["goals.txt"]


def test_five_lines_solve_the_bundled_corridor():
    problem = agr_plan.load(*CORRIDOR)
    solution = agr_plan.solve(problem)
    assert solution.exact and solution.lower == solution.value
    assert solution.upper == pytest.approx(solution.value, abs=1e-6)
    assert solution.plan.action == solution.policy().action() == "(work)"
    assert set(solution.timings) == {"ground", "compile", "search", "plan"}
    assert solution.stats.expanded > 0 and solution.model.n_goals == 21


def test_files_and_strings_give_the_same_problem_and_value(tmp_path):
    d, o, g = texts(2)
    for name, text in (("domain.pddl", d), ("observer.pddl", o), ("goals.txt", g)):
        (tmp_path / name).write_text(text)
    from_files = agr_plan.load(tmp_path / "domain.pddl", tmp_path / "observer.pddl", tmp_path / "goals.txt")
    from_text = agr_plan.load_text(d, o, g)
    assert from_text.files["target"] == "<domain>" and from_text.files["goals"] == "<goals>"
    assert from_files.goals == from_text.goals and from_files.init == from_text.init
    v = agr_plan.solve(from_text, horizon=8).value
    assert agr_plan.solve(from_files, horizon=8).value == v
    assert v == pytest.approx(CorridorSpec(2).value(8, 0.95), abs=1e-9)


def test_separate_problem_and_prior_texts():
    d, o, g = texts(1)
    domain_part, problem_part = d.split("(define (problem", 1)
    p = agr_plan.load_text(domain_part, o, g, target_problem_text="(define (problem" + problem_part,
                           prior_text="1\n0\n0\n")
    assert p.prior == (1.0, 0.0, 0.0) and p.files["target-problem"] == "<target-problem>"
    # the goal is known (m1, the target goes left): work until it reaches the door, then open it
    sol = agr_plan.solve(p, horizon=6)
    assert sol.plan.goal_marginal == (1.0, 0.0, 0.0)


@pytest.mark.parametrize("which, mutate, error, name", [
    (0, lambda t: t.replace("(:action move", "(:action move move", 1), PddlSyntaxError, "<domain>"),
    (1, lambda t: t.replace("(increase (reward) 10)", "(increase (rewrad) 10)", 1), PddlSemanticError,
     "<observer>"),
    (2, lambda t: "(passed p9)\n" + t, GoalsError, "<goals>"),
])
def test_string_inputs_name_their_role_in_error_locations(which, mutate, error, name):
    parts = list(texts(2))
    parts[which] = mutate(parts[which])
    with pytest.raises(error) as e:
        agr_plan.load_text(*parts)
    assert str(e.value).startswith(name + ":")
    assert e.value.location.file == name and e.value.location.line >= 1


def test_prior_text_errors_name_the_prior():
    with pytest.raises(GoalsError, match=r"^<prior>:2:1: expected a number"):
        agr_plan.load_text(*texts(1), prior_text="1\nx\n1\n")


@pytest.mark.parametrize("kwargs, parameter, message", [
    ({"horizon": -1}, "horizon", "integer from 0 to"),
    ({"horizon": MAX_HORIZON + 1}, "horizon", "integer from 0 to"),
    ({"horizon": 2.5}, "horizon", "integer"),
    ({"horizon": True}, "horizon", "integer"),
    ({"discount": 0.0}, "discount", r"\(0, 1\]"),
    ({"discount": math.nan}, "discount", "finite"),
    ({"discount": 1.5}, "discount", r"\(0, 1\]"),
    ({"variant": "lb"}, "variant", "one of agr, ub, lb-a, lb-t"),
    ({"target_model": "greedy"}, "target_model", "one of optimal, boltzmann"),
    ({"target_parameters": {"beta": 2.0}}, "beta", "only with `target_model` boltzmann"),
    ({"target_model": "boltzmann", "target_parameters": {"beta": -1.0}}, "beta", "at least 0"),
    ({"target_model": "boltzmann", "target_parameters": {"beta": math.inf}}, "beta", "finite"),
    ({"goal_reward": math.nan}, "goal_reward", "finite"),
    ({"goal_reward": -math.inf}, "goal_reward", "finite"),
    ({"time_limit": 0}, "time_limit", "positive"),
    ({"time_limit": math.nan}, "time_limit", "finite"),
    ({"max_nodes": 0}, "max_nodes", "positive"),
    ({"max_nodes": 2.0}, "max_nodes", "integer"),
    ({"max_memory_mb": math.inf}, "max_memory_mb", "finite"),
    ({"max_memory_mb": -5}, "max_memory_mb", "positive"),
    ({"plan_depth": -1}, "plan_depth", "at least 0"),
    ({"plan_depth": 1.5}, "plan_depth", "integer"),
])
def test_bad_options_name_the_parameter_before_any_work(monkeypatch, kwargs, parameter, message):
    problem = agr_plan.load_text(*texts(1))
    monkeypatch.setattr(application, "ground", lambda *a: pytest.fail("grounded before checking the options"))
    with pytest.raises(OptionError, match=message) as e:
        agr_plan.solve(problem, **kwargs)
    assert e.value.parameter == parameter
    assert str(e.value).startswith(parameter + " ")
    assert "--" not in str(e.value)  # library errors speak parameters, not flags


def test_goal_reward_overrides_the_file():
    problem = agr_plan.load_text(*texts(1))
    assert problem.goal_reward == 200
    # LB-A never opens a door: it works every step, whatever the goal reward
    sol = agr_plan.solve(problem, variant="lb-a", horizon=5, goal_reward=-50.0)
    assert sol.problem.goal_reward == -50.0 and problem.goal_reward == 200
    assert sol.value == pytest.approx(10 * (1 - 0.95 ** 5) / 0.05, abs=1e-9)
    assert agr_plan.solve(problem, horizon=5, goal_reward=0.0).value == pytest.approx(sol.value, abs=1e-9)


def test_boltzmann_beta_reaches_the_target_model():
    problem = agr_plan.load_text(*texts(1))
    for beta in (0.5, 2.0):
        sol = agr_plan.solve(problem, horizon=5, target_model="boltzmann", target_parameters={"beta": beta})
        assert sol.model.target.parameters == {"beta": beta}
        assert sol.value == pytest.approx(CorridorSpec(1, "agr", "boltzmann", beta).value(5, 0.95), abs=1e-9)
    assert SolveOptions(target_model="boltzmann").parameters == {"beta": 1.0}
    assert SolveOptions().target_parameters == {}


def test_a_long_horizon_solves_from_python_and_the_recursion_limit_is_restored():
    before = sys.getrecursionlimit()
    horizon = 3 * before  # deeper than the default limit allows
    sol = agr_plan.solve(agr_plan.load_text(*texts(0)), variant="lb-a", horizon=horizon, discount=1.0)
    assert sys.getrecursionlimit() == before
    assert sol.exact and sol.value == pytest.approx(10.0 * horizon)


def test_solution_policy_is_fresh_each_time():
    sol = agr_plan.solve(agr_plan.load_text(*texts(1)), horizon=4)
    a, b = sol.policy(), sol.policy()
    a.action()
    a.observe(["(at p0)"])
    assert a.time == 1 and b.time == 0


def test_from_unified_planning_without_the_package_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "unified_planning", None)
    monkeypatch.setitem(sys.modules, "unified_planning.model", None)
    with pytest.raises(agr_plan.errors.InputError, match="pip install unified-planning"):
        agr_plan.from_unified_planning(object(), object(), [])


@pytest.mark.parametrize("call, needle", [
    (lambda p: agr_plan.solve("x"), "problem must be an agr_plan.Problem"),
    (lambda p: agr_plan.solve(None), "problem must be an agr_plan.Problem"),
    (lambda p: agr_plan.solve(p, progress=5), "progress must be None or a function"),
    (lambda p: agr_plan.solve(p, options="fast"), "options must be a SolveOptions"),
    (lambda p: agr_plan.online("x", step_time=0.1), "problem must be an agr_plan.Problem"),
    (lambda p: agr_plan.evaluate(p, SolveOptions()), "options must be an EvalOptions"),
])
def test_the_api_checks_its_arguments_before_any_work(monkeypatch, call, needle):
    problem = agr_plan.load_text(*texts(1))
    monkeypatch.setattr(application, "ground", lambda *a: pytest.fail("grounded before checking the arguments"))
    with pytest.raises(TypeError, match=needle):
        call(problem)


@pytest.mark.parametrize("atoms", ["(at p1)", b"(at p1)", 5, [1]])
def test_observe_wants_an_iterable_of_atom_strings(atoms):
    policy = agr_plan.solve(agr_plan.load_text(*texts(1)), horizon=3).policy()
    policy.action()
    with pytest.raises(TypeError, match="atom"):
        policy.observe(atoms)
    assert policy.time == 0  # nothing was taken
