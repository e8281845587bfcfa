"""agr_plan.from_unified_planning: the paper's corridor built with
unified-planning's Python API (a Problem for the target, a
ContingentProblem with a SensingAction for the observer) gives the same
model and value as the bundled PDDL; goals as fluent expressions or strings;
rewards, costs, sensors and priors passed where UP has no construct."""

from __future__ import annotations

import pytest

up = pytest.importorskip("unified_planning")

from unified_planning.model.action import SensingAction  # noqa: E402
from unified_planning.model.contingent_problem import ContingentProblem  # noqa: E402
from unified_planning.shortcuts import (  # noqa: E402
    And, BoolType, Fluent, InstantaneousAction, MinimizeActionCosts, Not, Object, Problem, RealType, UserType,
)

import agr_plan  # noqa: E402
from agr_plan.errors import InputError  # noqa: E402
from agr_plan.generators.corridor import corridor_files, position_name  # noqa: E402
from agr_plan.interop.unified_planning import to_pddl_texts  # noqa: E402


def up_corridor(n: int, *, costs: bool = False):
    """The corridor of the paper (positions -n..n), written with UP."""
    Pos = UserType("pos")
    at = Fluent("at", BoolType(), p=Pos)
    adj = Fluent("adj", BoolType(), p=Pos, q=Pos)
    opened = Fluent("open", BoolType(), p=Pos)
    passed = Fluent("passed", BoolType(), p=Pos)
    names = [position_name(i) for i in range(-n, n + 1)]
    objs = [Object(x, Pos) for x in names]

    target = Problem("corridor-target")
    for f in (at, adj, opened, passed):
        target.add_fluent(f, default_initial_value=False)
    target.add_objects(objs)
    move = InstantaneousAction("move", src=Pos, dst=Pos)
    src, dst = move.parameters
    move.add_precondition(at(src))
    move.add_precondition(adj(src, dst))
    move.add_effect(at(src), False)
    move.add_effect(at(dst), True)
    pass_ = InstantaneousAction("pass", p=Pos)
    (p,) = pass_.parameters
    pass_.add_precondition(at(p))
    pass_.add_precondition(opened(p))
    pass_.add_effect(at(p), False)
    pass_.add_effect(passed(p), True)
    target.add_actions([move, pass_])
    target.set_initial_value(at(objs[n]), True)  # p0
    for a, b in zip(objs, objs[1:]):
        target.set_initial_value(adj(a, b), True)
        target.set_initial_value(adj(b, a), True)
    if costs:
        target.add_quality_metric(MinimizeActionCosts({move: 1, pass_: 1}))

    observer = ContingentProblem("corridor-observer")
    reward = Fluent("reward", RealType())
    observer.add_fluent(at, default_initial_value=False)
    observer.add_fluent(opened, default_initial_value=False)
    observer.add_fluent(reward, default_initial_value=0)
    observer.add_objects(objs)
    idle = InstantaneousAction("idle")
    work = InstantaneousAction("work")
    work.add_increase_effect(reward, 10)
    observe = SensingAction("observe")
    observe.add_decrease_effect(reward, 2)
    observe.add_observed_fluents([at(o) for o in objs])
    open_door = InstantaneousAction("open-door", p=Pos)
    (d,) = open_door.parameters
    open_door.add_effect(opened(d), True, condition=at(d))
    open_door.add_decrease_effect(reward, 100)
    observer.add_actions([idle, work, observe, open_door])
    goals = [passed(o) for o in objs]
    return target, observer, goals


def bundled_like(n: int):
    f = corridor_files(n)
    return agr_plan.load_text(f["domain.pddl"], f["observer.pddl"], f["goals.txt"])


@pytest.mark.parametrize("n, horizon, target_model", [(10, 30, "optimal"), (2, 10, "optimal"),
                                                      (1, 5, "boltzmann")])
def test_the_up_corridor_has_the_value_of_the_bundled_pddl(n, horizon, target_model):
    target, observer, goals = up_corridor(n)
    p = agr_plan.from_unified_planning(target, observer, goals, goal_reward=200)
    q = bundled_like(n)
    assert [str(g) for g in p.goals] == [str(g) for g in q.goals]
    assert set(map(str, p.init)) == set(map(str, q.init))
    assert p.observer_predicates == q.observer_predicates == frozenset()
    ours = agr_plan.solve(p, horizon=horizon, target_model=target_model)
    theirs = agr_plan.solve(q, horizon=horizon, target_model=target_model)
    assert ours.value == pytest.approx(theirs.value, abs=1e-9)
    assert sorted(a.name for a in ours.model.actions) == sorted(a.name for a in theirs.model.actions)
    assert ours.model.counts() == theirs.model.counts() == {"P": 2, "O": 1, "D": 2 * n + 1}


def test_goals_as_strings_lists_and_conjunctions():
    target, observer, goals = up_corridor(1)
    as_text = agr_plan.from_unified_planning(target, observer, ["(passed m1)", "(PASSED p0)", "(passed p1)"],
                                             goal_reward=200)
    assert [str(g) for g in as_text.goals] == ["(passed m1)", "(passed p0)", "(passed p1)"]
    both = agr_plan.from_unified_planning(target, observer, [And(goals[0], goals[2]), [goals[1]]])
    assert [str(g) for g in both.goals] == ["(passed m1), (passed p1)", "(passed p0)"]


def test_action_costs_rewards_and_prior_arguments():
    target, observer, goals = up_corridor(1, costs=True)
    p = agr_plan.from_unified_planning(target, observer, goals, goal_reward=200, prior=[1, 0, 0])
    assert p.target_uses_costs and p.prior == (1.0, 0.0, 0.0)
    f = corridor_files(1)
    q = agr_plan.load_text(f["domain.pddl"], f["observer.pddl"], f["goals.txt"], prior_text="1\n0\n0\n")
    # unit action costs are the default costs; the prior reaches the model
    assert agr_plan.solve(p, horizon=6).value == pytest.approx(agr_plan.solve(q, horizon=6).value, abs=1e-9)
    # idle worth 20 (more than work's 10): the LB-A observer idles every step
    rich = agr_plan.from_unified_planning(target, observer, goals, goal_reward=200, action_rewards={"idle": 20})
    sol = agr_plan.solve(rich, variant="lb-a", horizon=5)
    assert sol.plan.action == "(idle)" and sol.value == pytest.approx(20 * (1 - 0.95 ** 5) / 0.05, abs=1e-9)
    with pytest.raises(InputError, match="action_rewards names no observer action: dance"):
        agr_plan.from_unified_planning(target, observer, goals, action_rewards={"dance": 1})


def test_an_implicit_sensor_and_an_own_fluent():
    # the observer carries a lamp (its own fluent); with it on, it sees the
    # target's position after every step -- a sensor UP cannot express
    target, observer, goals = up_corridor(1)
    lamp = Fluent("lamp-on", BoolType())
    observer.add_fluent(lamp, default_initial_value=True)
    sensor = "(:sensor see :parameters (?p - pos) :condition (lamp-on) :sense (at ?p))"
    p = agr_plan.from_unified_planning(target, observer, goals, goal_reward=200, sensors=[sensor])
    assert p.observer_predicates == frozenset({"lamp-on"}) and [s.name for s in p.sensors] == ["see"]
    ub = agr_plan.solve(p, variant="ub", horizon=6).value
    assert agr_plan.solve(p, horizon=6).value == pytest.approx(ub, abs=1e-9)  # sensing everything is free already
    blind = agr_plan.from_unified_planning(target, observer, goals, goal_reward=200)
    assert agr_plan.solve(blind, horizon=6).value < ub - 1e-6  # without the sensor, information costs


def test_unsupported_constructs_are_named():
    target, observer, goals = up_corridor(1)
    jump = InstantaneousAction("jump")
    jump.add_increase_effect(observer.fluent("reward"), observer.fluent("reward"))
    observer.add_action(jump)
    with pytest.raises(InputError, match="must be a numeric constant"):
        agr_plan.from_unified_planning(target, observer, goals)
    with pytest.raises(InputError, match="a goal is a ground fluent expression"):
        agr_plan.from_unified_planning(*up_corridor(1)[:2], [42])


def test_errors_point_into_the_written_text():
    target, observer, goals = up_corridor(1)
    bad = InstantaneousAction("peek")
    bad.add_precondition(Not(target.fluent("at")(target.object("p0"))))  # a hidden fluent
    observer.add_action(bad)
    with pytest.raises(agr_plan.AgrError, match=r"^<up:observer>:\d+:\d+: observer action 'peek'"):
        agr_plan.solve(agr_plan.from_unified_planning(target, observer, goals))
    texts = to_pddl_texts(target, observer, goals)
    assert "(:action peek" in texts["observer.pddl"]
