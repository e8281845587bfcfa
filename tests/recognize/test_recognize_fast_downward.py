"""The fast-downward planner (the binary of the PyPI package up-fast-downward,
run as a subprocess on PDDL the project writes) agrees with the built-in A*
on every cost.  Skipped when the package is not installed."""

from __future__ import annotations

import importlib.util

import pytest

from agr_plan.errors import OptionError
from agr_plan.recognize import planners
from agr_plan.recognize.embed import embed_observations
from agr_plan.recognize.planners import make_planner
from agr_plan.recognize.pddl_writer import write_pddl
from agr_plan.recognize.recognizer import recognize
from agr_plan.task.ground import ground
from tests.recognize.builders import blocks_instance, dijkstra_plan, grid_instance, observed_subsequence

HAVE_FD = importlib.util.find_spec("up_fast_downward") is not None
needs_fd = pytest.mark.skipif(not HAVE_FD, reason="up-fast-downward is not installed")


def costs(rec):
    return [(g.cost_with, g.cost_without) for g in rec.goals]


@pytest.mark.slow
@needs_fd
@pytest.mark.parametrize("builder,true,percent", [(blocks_instance, 0, 50), (grid_instance, 1, 30)])
def test_builtin_and_fast_downward_agree_on_every_cost(tmp_path, builder, true, percent):
    inst = builder(tmp_path)
    _, plan = dijkstra_plan(inst, inst.goals[true])
    rp = inst.load(inst.write_obs(observed_subsequence(plan, percent)))
    builtin = recognize(rp, make_planner("builtin"))
    fd = recognize(rp, make_planner("fast-downward", jobs=2))
    assert costs(fd) == costs(builtin)
    assert [g.probability for g in fd.goals] == pytest.approx([g.probability for g in builtin.goals])


@needs_fd
@pytest.mark.slow
@pytest.mark.parametrize("builder", [blocks_instance, grid_instance])
def test_agreement_for_every_goal_and_observability(tmp_path, builder):
    inst = builder(tmp_path)
    fd_planner = make_planner("fast-downward", jobs=2)
    for true in range(len(inst.goals)):
        _, plan = dijkstra_plan(inst, inst.goals[true])
        for percent in (30, 100):
            rp = inst.load(inst.write_obs(observed_subsequence(plan, percent), f"o{true}-{percent}.dat"))
            assert costs(recognize(rp, fd_planner)) == costs(recognize(rp, make_planner("builtin")))


@needs_fd
def test_fast_downward_reports_unsolvable_as_infinite(tmp_path):
    inst = blocks_instance(tmp_path)
    rp = inst.load(inst.write_obs([("pick-up", "c")]))
    task = ground(rp.problem)
    et = embed_observations(task, rp.observations)
    fd = make_planner("fast-downward")
    # a goal false in the task: (holding d) and (handempty) at once is impossible
    goal = type(task.goals[0])(((task.mask_of(["(holding d)", "(handempty)"]), 0),))
    assert fd.costs(et, [goal], ["impossible"])[0].cost_with == float("inf")
    assert make_planner("builtin").costs(et, [goal], ["impossible"])[0].cost_with == float("inf")


def test_written_pddl_is_deterministic_and_ground(tmp_path):
    inst = grid_instance(tmp_path)
    rp = inst.load(inst.write_obs([("move", "c0-0", "c1-0")]))
    task = ground(rp.problem)
    et = embed_observations(task, rp.observations)
    a = write_pddl(et.atoms, et.init, et.operators, et.goal_with(task.goals[0]))
    b = write_pddl(et.atoms, et.init, et.operators, et.goal_with(task.goals[0]))
    assert a == b
    assert ":parameters ()" in a.domain and "?" not in a.domain
    assert "(not (f" in a.domain  # the staying copy's negative precondition
    assert len(a.actions) == len(et.operators)


def test_missing_package_gives_a_clear_error(monkeypatch):
    monkeypatch.setattr(planners.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(OptionError, match=r"pip install up-fast-downward"):
        make_planner("fast-downward")
