"""Operator-counting recognition (``lp``) against closed forms, brute force
and theory.

* On a line, the state equation is flow conservation of the agent's
  position, whose LP is integral: h(at ck) from c0 is k, and an observed
  step away from the goal forces a return (h_O = h + 2).
* Everywhere: h(G) <= c*(G) and h_O(G) <= c(G, O) (brute-force Dijkstra of
  the simulators in builders.py: the LPs are relaxations), h_O >= h (more
  constraints), and h >= LM-cut's value (the LP holds LM-cut's cuts, whose
  optimal cost partitioning dominates LM-cut; Bonet & Helmert 2010).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from agr_plan.errors import OptionError
from agr_plan.recognize import operator_counting
from agr_plan.recognize.heuristics import RelaxedTask
from agr_plan.recognize.methods import MethodConfig, run_methods
from agr_plan.recognize.noise import match_observations
from agr_plan.recognize.operator_counting import (
    CountingTask,
    goal_program,
    lp_scores,
    parse_constraints,
    solve_program,
    solve_programs,
)
from agr_plan.task.ground import ground
from tests.recognize.builders import (
    blocks_instance,
    brute_force_costs,
    dijkstra_plan,
    grid_instance,
    keys_instance,
    line_instance,
    observed_subsequence,
)


def scored(inst, obs, name="obs.dat", **kw):
    rp = inst.load(inst.write_obs(obs, name))
    task = ground(rp.problem)
    m = match_observations(task, rp.observations, "fail")
    return task, lp_scores(task, m.operators, **kw)


LINE_GOALS = [f"(at c{k})" for k in range(6)]


def test_line_costs_are_the_distances(tmp_path):
    _, sc = scored(line_instance(tmp_path, 6, 0, LINE_GOALS), [])
    assert sc.h == pytest.approx(tuple(float(k) for k in range(6)))
    assert sc.h_obs == pytest.approx(sc.h)
    assert sc.top == tuple(range(6))  # no observation: every delta is 0


def test_a_step_away_from_the_goal_costs_the_way_back(tmp_path):
    _, sc = scored(line_instance(tmp_path, 6, 0, LINE_GOALS), [("move", "c0", "c1")])
    assert sc.h_obs == pytest.approx((2.0, 1.0, 2.0, 3.0, 4.0, 5.0))
    assert sc.scores == pytest.approx((2.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    assert sc.top == (1, 2, 3, 4, 5)
    _, hobs = scored(line_instance(tmp_path, 6, 0, LINE_GOALS), [("move", "c0", "c1")], score="hobs")
    assert hobs.top == (1,) and hobs.ranking[:2] == (1, 0)  # h_O 1, then h_O 2 (c0 before c2 by h_O, file order)


@pytest.mark.parametrize("penalty,expected", [(0.5, 0.5), (1.5, 1.5), (3.0, 2.0), (math.inf, 2.0)])
def test_soft_observation_constraints_cost_at_most_the_penalty(tmp_path, penalty, expected):
    _, sc = scored(line_instance(tmp_path, 6, 0, LINE_GOALS), [("move", "c0", "c1")], penalty=penalty)
    assert sc.h_obs[0] == pytest.approx(expected)  # going there and back costs 2; missing it costs the penalty
    assert sc.h_obs[1] == pytest.approx(1.0)  # the observation is on the way: no penalty


def test_an_observation_no_plan_can_hold_is_infeasible_unless_soft(tmp_path):
    goals = ["(key-at k1 r1)", "(have k1)"]
    inst = keys_instance(tmp_path, {"k1": "r1"}, goals)
    _, hard = scored(inst, [("take", "k1", "r1")])
    assert hard.h == pytest.approx((0.0, 1.0))
    assert hard.h_obs[0] == math.inf and hard.scores[0] == math.inf  # taking the key undoes the goal for good
    assert hard.top == (1,) and hard.ranking == (1, 0)
    _, soft = scored(inst, [("take", "k1", "r1")], penalty=3.0)
    assert soft.h_obs == pytest.approx((3.0, 1.0))


def test_an_unreachable_goal_ranks_last(tmp_path):
    inst = line_instance(tmp_path, 4, 0, ["(at c2)", "(adj c0 c3)"])
    _, sc = scored(inst, [("move", "c0", "c1")])
    assert sc.h[1] == math.inf and sc.ranking[-1] == 1 and sc.top == (0,)


@pytest.mark.parametrize("batch", [operator_counting.BATCH_NONZEROS, 1, 40])
@pytest.mark.parametrize("penalty", [math.inf, 3.0])
def test_the_goals_solved_side_by_side_are_the_goals_solved_one_by_one(tmp_path, monkeypatch, batch, penalty):
    """One block-diagonal LP per batch gives each goal its own LP's optimum:
    with hard observation constraints that make one goal's block (and so
    the batch) infeasible, soft ones, an unreachable goal, and batches of
    every size (``batch``: the nonzeros a batch may hold; 1: one goal each)."""
    monkeypatch.setattr(operator_counting, "BATCH_NONZEROS", batch)
    keys = keys_instance(tmp_path / "keys", {"k1": "r1", "k2": "r2"},
                         ["(key-at k1 r1)", "(have k1)", "(have k2)", "(key-at k2 r1)"])
    cases = [(keys, [("take", "k1", "r1")]), (blocks_instance(tmp_path / "blocks"), []),
             (line_instance(tmp_path / "line", 5, 0, ["(at c2)", "(adj c0 c3)", "(at c4)"]), [("move", "c0", "c1")])]
    for inst, obs in cases:
        rp = inst.load(inst.write_obs(obs, "obs.dat"))
        task = ground(rp.problem)
        observed = {}
        for j in match_observations(task, rp.observations, "fail").operators:
            observed[j] = observed.get(j, 0) + 1
        ct = CountingTask.of(task)
        gps = [goal_program(ct, task, g, ("seq", "lmcut")) for g in task.goals]
        for obs_of in ({}, observed):
            one_by_one = [solve_program(ct, gp, obs_of, penalty) for gp in gps]
            assert solve_programs(ct, gps, obs_of, penalty) == pytest.approx(one_by_one)
            if inst is keys and obs_of and penalty == math.inf:
                # taking k1 undoes the first goal for good: its block makes the batch infeasible, the others are not
                assert one_by_one[0] == math.inf and one_by_one[1] < math.inf and one_by_one[2] < math.inf


def _lmcut(task, k):
    return RelaxedTask(len(task.atoms), task.target_operators, task.goals[k]).lmcut(task.init)


@pytest.mark.parametrize("build,exact", [(grid_instance, True), (blocks_instance, False)])
@pytest.mark.parametrize("percent", [30, 70, 100])
def test_bounds_against_brute_force(tmp_path, build, exact, percent):
    inst = build(tmp_path)
    for true in range(len(inst.goals)):
        _, plan = dijkstra_plan(inst, inst.goals[true])
        obs = observed_subsequence(plan, percent)
        task, sc = scored(inst, obs, name=f"obs{true}.dat")
        for k, goal in enumerate(inst.goals):
            c_star, _ = dijkstra_plan(inst, goal)
            c_with, _ = brute_force_costs(inst, goal, obs)
            assert sc.h[k] <= c_star + 1e-6
            assert sc.h_obs[k] <= c_with + 1e-6
            assert sc.h_obs[k] >= sc.h[k] - 1e-6
            assert sc.h[k] >= _lmcut(task, k) - 1e-6
            if exact:  # navigation: the state equation is a flow LP, integral
                assert sc.h[k] == pytest.approx(c_star)
        if exact:  # the true goal's optimal plan meets its observation constraints: delta 0, the least
            assert sc.scores[true] == pytest.approx(0.0) and true in sc.top


def test_each_family_alone_is_a_weaker_bound(tmp_path):
    inst = blocks_instance(tmp_path)
    _, both = scored(inst, [])
    _, seq = scored(inst, [], constraints=("seq",))
    _, lm = scored(inst, [], constraints=("lmcut",))
    for k in range(len(inst.goals)):
        assert both.h[k] >= max(seq.h[k], lm.h[k]) - 1e-6


def test_tolerance_widens_the_top_set(tmp_path):
    inst = blocks_instance(tmp_path)
    _, plan = dijkstra_plan(inst, inst.goals[0])
    obs = observed_subsequence(plan, 50)
    _, strict = scored(inst, obs)
    _, loose = scored(inst, obs, tolerance=1.0)
    assert set(strict.top) <= set(loose.top)
    best = min(loose.scores)
    assert set(loose.top) == {k for k, s in enumerate(loose.scores) if s <= best + 1.0 + 1e-6}


@pytest.mark.parametrize("text", ["", "seq,foo", "hmax"])
def test_bad_constraint_families(text):
    with pytest.raises(OptionError, match="constraints must be a comma-separated choice of seq, lmcut"):
        parse_constraints(text)


@pytest.mark.parametrize("field,value,message", [("score", "best", "score must be one of"),
                                                 ("tolerance", -1.0, "tolerance must be"),
                                                 ("penalty", 0.0, "penalty must be a number > 0"),
                                                 ("constraints", "none", "constraints must be")])
def test_bad_settings_are_refused_before_anything_runs(field, value, message):
    with pytest.raises(OptionError, match=message):
        MethodConfig(method="lp", **{field: value}).check()


def test_lp_through_the_registry_names_its_settings(tmp_path):
    inst = line_instance(tmp_path, 6, 0, LINE_GOALS)
    rp = inst.load(inst.write_obs([("move", "c0", "c1")]))
    cfg = MethodConfig(method="lp", score="hobs", penalty=4.0)
    [out] = run_methods(rp, [cfg])
    assert out.top == (1,) and out.ranking[0] == 1
    assert cfg.label == "lp (score hobs, penalty 4)" and MethodConfig(method="lp").label == "lp"


def test_the_command_prints_and_refuses(tmp_path):
    inst = line_instance(tmp_path, 6, 0, LINE_GOALS)
    obs = inst.write_obs([("move", "c0", "c1"), ("move", "c1", "c2")])
    base = [sys.executable, "-m", "agr_plan", "recognize", str(inst.domain), str(inst.template), "--goals",
            str(inst.hyps), "--obs", str(obs), "--method", "lp"]
    out = subprocess.run(base + ["--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)
    top = [r["goal"] for r in rows if r["top"]]
    assert top == ["(at c2)", "(at c3)", "(at c4)", "(at c5)"]
    assert {r["goal"]: r["h_obs"] for r in rows}["(at c0)"] == pytest.approx(4.0)
    bad = subprocess.run(base + ["--constraints", "seq,lm"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--constraints must be a comma-separated choice" in bad.stderr
    assert "Traceback" not in bad.stderr and bad.stdout == ""
    other = subprocess.run(base[:-1] + ["rg2010", "--score", "hobs"], capture_output=True, text=True)
    assert other.returncode == 2 and "--score applies to lp only" in other.stderr


def test_a_relaxation_retargeted_is_the_one_built_for_the_goal(tmp_path):
    # with_goal from a relaxation built for another goal: the same LM-cut value and cuts as a fresh build
    inst = blocks_instance(tmp_path)
    task = ground(inst.load(inst.write_obs([])).problem)
    for first in range(len(task.goals)):
        base = RelaxedTask(len(task.atoms), task.target_operators, task.goals[first])
        for k, goal in enumerate(task.goals):
            fresh = RelaxedTask(len(task.atoms), task.target_operators, goal)
            assert base.with_goal(goal).lmcut_landmarks(task.init) == fresh.lmcut_landmarks(task.init), (first, k)
