"""The SAS+ writer behind the fast-downward planner: what it keeps and drops
(constants, backward relevance) on a task built by hand, the tasks it
refuses, and, when up-fast-downward is installed, the search binary on the
written file agrees with the driver and its translator on every cost."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

from agr_plan.recognize.embed import embed_observations
from agr_plan.recognize.noise import match_observations
from agr_plan.recognize.planners import Call, make_planner
from agr_plan.recognize.sas_writer import write_sas
from agr_plan.task.ground import ground
from agr_plan.task.task import TRUE, Condition, Effect, Operator
from tests.recognize.builders import blocks_instance, dijkstra_plan, grid_instance, observed_subsequence

HAVE_FD = importlib.util.find_spec("up_fast_downward") is not None
ATOMS = ("(a)", "(b)", "(c)", "(k)", "(never)", "(junk)")
A, B, C, K, NEVER, JUNK = (1 << i for i in range(6))


def op(name, pos=0, neg=0, add=0, delete=0, cost=1.0, condition=TRUE):
    return Operator(name, name, (), Condition(((pos, neg),)), (Effect(condition, add, delete),), (), cost, 0)


def _operators(text: str) -> list[str]:
    lines = text.splitlines()
    return [lines[i + 1] for i, x in enumerate(lines) if x == "begin_operator"]


def test_constants_and_irrelevant_operators_are_dropped():
    ops = [op("ab", pos=A | K, add=B, delete=A),  # k is a constant that holds: the precondition is dropped
           op("bc", pos=B, neg=C, add=C),
           op("stuck", pos=NEVER, add=C),  # needs a constant that never holds
           op("mess", pos=A, add=JUNK),  # changes only what nothing reads
           op("noop", pos=A, add=A)]  # changes nothing
    w = write_sas(ATOMS, A | K, ops, Condition(((C, 0),)))
    assert w is not None and w.decided is None
    assert _operators(w.text) == ["a0", "a1"] and w.actions == {"a0": 0, "a1": 1}
    lines = w.text.splitlines()
    assert lines[6] == "3"  # a, b, c: k and never are constants, junk is irrelevant
    state = lines[lines.index("begin_state") + 1:lines.index("end_state")]
    assert state == ["0", "1", "1"]  # a true, b and c false (value 0: true)
    goal = lines[lines.index("begin_goal") + 1:lines.index("end_goal")]
    assert goal == ["1", "2 0"]
    # ab: a true -> false and b false-or-anything -> true; bc: prevail b true, c false -> true
    i = lines.index("a0")
    assert lines[i + 1:i + 6] == ["0", "2", "0 0 0 1", "0 1 -1 0", "1"]
    i = lines.index("a1")
    assert lines[i + 1:i + 6] == ["1", "1 0", "1", "0 2 1 0", "1"]


def test_goals_decided_without_a_search():
    ops = [op("ab", pos=A, add=B)]
    assert write_sas(ATOMS, A | K, ops, Condition(((NEVER, 0),))).decided is False
    assert write_sas(ATOMS, A | K, ops, Condition(((K, NEVER),))).decided is True


def test_only_plain_strips_is_written():
    two = Operator("two", "two", (), Condition(((A, 0), (B, 0))), (Effect(TRUE, C, 0),), (), 1.0, 0)
    cond = op("cond", pos=A, add=C, condition=Condition(((B, 0),)))
    assert write_sas(ATOMS, A, [two], Condition(((C, 0),))) is None
    assert write_sas(ATOMS, A, [cond], Condition(((C, 0),))) is None
    assert write_sas(ATOMS, A, [op("ab", pos=A, add=B)], Condition(((B, 0), (C, 0)))) is None


def test_an_atom_added_and_deleted_ends_true():
    w = write_sas(ATOMS, A, [op("flip", pos=A, add=B, delete=B | A)], Condition(((B, 0),)))
    lines = w.text.splitlines()
    i = lines.index("a0")
    assert "0 1 -1 0" in lines[i + 1:i + 8]  # b set true, not false


@pytest.mark.skipif(not HAVE_FD, reason="up-fast-downward is not installed")
@pytest.mark.parametrize("builder,true", [(blocks_instance, 1), (grid_instance, 2)])
def test_the_search_binary_on_sas_agrees_with_the_translator(tmp_path, builder, true):
    inst = builder(tmp_path / "inst")
    _, plan = dijkstra_plan(inst, inst.goals[true])
    rp = inst.load(inst.write_obs(observed_subsequence(plan, 50)))
    task = ground(rp.problem)
    etask = embed_observations(task, match_observations(task, rp.observations, "fail").kept)
    direct, driver = make_planner("fast-downward"), make_planner("fast-downward")
    assert direct.search_binary is not None
    driver.search_binary = None
    search = ["--search-options", "--search", "astar(lmcut())"]
    seen = set()
    for k, g in enumerate(task.goals):
        for kind in ("plain", "with", "without"):
            c = Call(k, kind)
            a = direct._solve(etask, g, c, tmp_path / f"sas-{k}-{kind}", search, "test")
            b = driver._solve(etask, g, c, tmp_path / f"pddl-{k}-{kind}", search, "test")
            assert (a.cost, a.exact) == (b.cost, b.exact), (k, kind)  # the plans may differ, not their cost
            seen.add(a.cost < math.inf)
            assert not any(Path(tmp_path / f"sas-{k}-{kind}").glob("*.pddl"))  # no translator ran
    assert True in seen  # some goal is reachable: the comparison covered plans, not only dead ends
