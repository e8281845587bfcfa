"""Landmark-based recognition (goal completion h_gc, uniqueness h_uniq)
against hand computations, and the methods registry end to end.

The line c0 - c1 - c2 - c3 - c4, the agent at c2 (visited), moving visits
the cell entered.  By hand: L(at c0) = {at c0, at c1, at c2},
L(at c3) = {at c3, at c2}, L(at c4) = {at c4, at c3, at c2},
L(visited c4) = {visited c4, at c3, at c2}, L(visited c0) = {visited c0,
at c1, at c2}.  Goals: G0 = at c0, G1 = at c3, G2 = at c4,
G3 = visited c4 ∧ visited c0.
"""

from __future__ import annotations

import importlib.util

import pytest

from agr_plan.errors import GoalsError
from agr_plan.recognize.landmark_recognizer import landmark_scores
from agr_plan.recognize.methods import METHODS, MethodConfig, run_methods
from agr_plan.recognize.noise import match_observations
from agr_plan.task.ground import ground
from tests.recognize.builders import blocks_instance, dijkstra_plan, line_instance, observed_subsequence

GOALS = ["(at c0)", "(at c3)", "(at c4)", "(visited c4), (visited c0)"]
HAVE_FD = importlib.util.find_spec("up_fast_downward") is not None


@pytest.fixture
def line(tmp_path):
    return line_instance(tmp_path, 5, 2, GOALS)


def scores(inst, obs, method, threshold=0.0, name="obs.dat"):
    rp = inst.load(inst.write_obs(obs, name))
    task = ground(rp.problem)
    m = match_observations(task, rp.observations, "fail")
    return landmark_scores(task, rp.problem.goals, m.operators, method, threshold)


def test_goal_completion_by_hand(line):
    sc = scores(line, [("move", "c2", "c3")], "landmarks-gc")
    # achieved: at c2 (initial), at c3 (added by the observed move) and its landmark at c2
    assert sc.scores == pytest.approx((1 / 3, 1.0, 2 / 3, (2 / 3 + 1 / 3) / 2))
    assert sc.landmarks == (3, 2, 3, 5) and sc.achieved == (1, 2, 2, 2)
    assert sc.top == (1,)
    # a threshold of 0.4 also recognises G2 (2/3 >= 1 - 0.4), not G3 (1/2)
    assert scores(line, [("move", "c2", "c3")], "landmarks-gc", 0.4, "b.dat").top == (1, 2)


def test_uniqueness_by_hand(line):
    sc = scores(line, [("move", "c2", "c3")], "landmarks-uniq")
    # U = 1 / (goals having the landmark): at c2 1/4, at c3 1/3, at c1 1/2, the rest 1
    u2, u3, u1 = 1 / 4, 1 / 3, 1 / 2
    assert sc.scores == pytest.approx((u2 / (1 + u1 + u2), 1.0, (u2 + u3) / (1 + u3 + u2),
                                       (u2 + u3) / (1 + u3 + u2 + 1 + u1)))
    assert sc.top == (1,)


def test_nothing_observed_counts_the_initial_landmarks(line):
    sc = scores(line, [], "landmarks-gc")
    assert sc.scores == pytest.approx((1 / 3, 1 / 2, 1 / 3, 1 / 3))


def test_observing_a_landmark_implies_its_predecessors(line):
    # seeing (move c3 c4) -- at c3 and at c4 true -- implies at c2 came before (it is in their labels);
    # for G3, visited c4 was added too
    sc = scores(line, [("move", "c3", "c4")], "landmarks-gc")
    assert sc.scores == pytest.approx((1 / 3, 1.0, 1.0, (1.0 + 1 / 3) / 2))
    assert sc.top == (1, 2)


def test_every_method_runs_and_ranks_the_true_goal_first(tmp_path):
    inst = blocks_instance(tmp_path)
    _, plan = dijkstra_plan(inst, inst.goals[0])
    rp = inst.load(inst.write_obs(plan))
    methods = [m for m in METHODS if HAVE_FD or m != "rg2010-lama"]
    outs = run_methods(rp, [MethodConfig(method=m) for m in methods])
    assert [o.method for o in outs] == methods
    for o in outs:
        assert 0 in o.top, o.method
        assert o.seconds > 0 and o.n_observations == len(plan)
    # rg2010 and rg2009 share the planner's costs: the same calls, asked once
    by = {o.method: o for o in outs}
    assert by["rg2009"].detail.costs == by["rg2010"].detail.costs


def test_noise_policy_applies_to_landmark_methods(tmp_path, line):
    rp = line.load(line.write_obs([("move", "c2", "c3"), ("move", "c0", "c4")], "noisy.dat"))
    with pytest.raises(GoalsError, match="noisy.dat:2:1: observation \\(move c0 c4\\) matches no ground operator"):
        run_methods(rp, [MethodConfig(method="landmarks-gc")])
    [o] = run_methods(rp, [MethodConfig(method="landmarks-gc", noise="skip")])
    assert [str(x) for x in o.skipped] == ["(move c0 c4)"] and o.n_observations == 1
    assert o.scores == pytest.approx((1 / 3, 1.0, 2 / 3, 1 / 2))


@pytest.mark.skipif(not HAVE_FD, reason="up-fast-downward is not installed")
def test_lama_costs_bound_the_optimal_costs_from_above(tmp_path):
    inst = blocks_instance(tmp_path)
    _, plan = dijkstra_plan(inst, inst.goals[1])
    rp = inst.load(inst.write_obs(observed_subsequence(plan, 50)))
    opt, lama = run_methods(rp, [MethodConfig(method="rg2010"), MethodConfig(method="rg2010-lama")])
    for a, b in zip(opt.detail.goals, lama.detail.goals):
        assert b.cost_with >= a.cost_with and b.cost_without >= a.cost_without
        assert (a.cost_with == float("inf")) == (b.cost_with == float("inf"))
    assert 1 in lama.top
