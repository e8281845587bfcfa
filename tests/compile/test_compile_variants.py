"""The variants of P_AGR (docs/design.md §4): UB senses everything after every
step; LB-A penalises exactly the decision actions, LB-T exactly the
own-task actions with a positive reward; nothing else changes."""

from __future__ import annotations

from collections import deque

import pytest

from agr_plan.compile import compile_agr
from tests.helpers import action_by_name, goal_index, load_bundled, load_files, map_generator, state_of

PENALTY = 1e6


@pytest.fixture(scope="module")
def corridor():
    return load_bundled("corridor")


@pytest.fixture(scope="module")
def paper_map(tmp_path_factory):
    mod = map_generator()
    return load_files(tmp_path_factory.mktemp("map"), mod.paper_map_files())


def reachable(model, limit=None):
    start = [(g, s) for g, s, _ in model.initial_belief().entries]
    seen = set(start)
    todo = deque(start)
    while todo:
        g, s = todo.popleft()
        for a in model.actions:
            for tr in model.transitions(s, g, a):
                if (g, tr.state) not in seen:
                    seen.add((g, tr.state))
                    todo.append((g, tr.state))
        if limit and len(seen) > limit:
            break
    return sorted(seen)


def at_bits(task):
    return sum(1 << i for i, a in enumerate(task.atoms) if a.startswith("(at "))


# --------------------------------------------------------------------------- UB


@pytest.mark.parametrize("target_model", ["optimal", "boltzmann"])
def test_ub_senses_every_position_after_every_step(corridor, target_model):
    m = compile_agr(corridor, variant="ub", target_model=target_model)
    mask = at_bits(m.task)
    assert m.sensable == mask
    hyps = reachable(m)
    for g, s in hyps:
        for a in m.actions:
            for tr in m.transitions(s, g, a):
                assert tr.observation.sensed == mask, a.name
                assert tr.observation.values == tr.state & mask
    # the belief after any first step is split by the target's position
    b = m.initial_belief()
    for a in m.actions:
        outs = m.outcomes(b, a)
        assert len(outs) == 3  # the target moved to m1 or p1, or (goal p0) waits at or passes p0
        for o in outs:
            assert len({s & mask for _, s, _ in o.belief.entries}) == 1


def test_ub_on_the_map_senses_every_cell(paper_map):
    m = compile_agr(paper_map, variant="ub")
    mask = at_bits(m.task)
    assert m.sensable == mask
    for g, s in reachable(m, limit=3000)[:400]:
        for a in m.actions:
            for tr in m.transitions(s, g, a):
                assert tr.observation.sensed == mask
                assert tr.observation.values == tr.state & mask


def test_agr_observations_depend_on_the_action(corridor):
    m = compile_agr(corridor)
    b = m.initial_belief()
    assert {o.observation.sensed for o in m.outcomes(b, action_by_name(m, "(work)"))} == {0}
    assert {o.observation.sensed for o in m.outcomes(b, action_by_name(m, "(observe)"))} == {at_bits(m.task)}


# --------------------------------------------------------------------------- LB-A, LB-T


def test_corridor_penalties(corridor):
    agr = compile_agr(corridor)
    lba = compile_agr(corridor, variant="lb-a")
    lbt = compile_agr(corridor, variant="lb-t")
    assert all(a.penalty == 0 for a in agr.actions)
    for a in lba.actions:
        assert a.penalty == (-PENALTY if a.name.startswith("(open-door ") else 0), a.name
        assert (a.penalty != 0) == (a.kind == "D")
    for a in lbt.actions:
        assert a.penalty == (-PENALTY if a.name == "(work)" else 0), a.name
    assert [(a.name, a.kind) for a in agr.actions] == [(a.name, a.kind) for a in lba.actions] \
        == [(a.name, a.kind) for a in lbt.actions]


@pytest.mark.parametrize("variant", ["lb-a", "lb-t", "ub"])
def test_rewards_differ_from_agr_by_the_penalty_only(corridor, variant):
    agr = compile_agr(corridor)
    other = compile_agr(corridor, variant=variant)
    want = {"lb-a": lambda a: -PENALTY if a.kind == "D" else 0.0,
            "lb-t": lambda a: -PENALTY if a.name == "(work)" else 0.0,
            "ub": lambda a: 0.0}[variant]
    for g, s in reachable(agr):
        for a, b in zip(agr.actions, other.actions):
            ta, tb = agr.transitions(s, g, a), other.transitions(s, g, b)
            assert [(x.probability, x.state) for x in ta] == [(y.probability, y.state) for y in tb]
            for x, y in zip(ta, tb):
                assert y.reward - x.reward == pytest.approx(want(a)), (variant, a.name)


def test_lb_a_open_door_reward_by_hand(corridor):
    m = compile_agr(corridor, variant="lb-a")
    g = goal_index(m, "(passed p3)")
    (tr,) = m.transitions(state_of(m.task, ["(at p3)"]), g, action_by_name(m, "(open-door p3)"))
    assert tr.reward == -100 - PENALTY + 200
    (tr,) = m.transitions(state_of(m.task, ["(at p3)"]), g, action_by_name(m, "(work)"))
    assert tr.reward == 10
    lbt = compile_agr(corridor, variant="lb-t")
    (tr,) = lbt.transitions(state_of(m.task, ["(at p3)"]), g, action_by_name(lbt, "(work)"))
    assert tr.reward == 10 - PENALTY
    (tr,) = lbt.transitions(state_of(m.task, ["(at p3)"]), g, action_by_name(lbt, "(observe)"))
    assert tr.reward == -2


def test_map_kinds_and_penalties(paper_map):
    agr = compile_agr(paper_map)
    kinds = {a.name: a.kind for a in agr.actions}
    assert kinds == {"(idle)": "P", "(work)": "P", "(help)": "D", "(move-left)": "P",
                     "(move-right)": "P", "(move-up)": "P", "(move-down)": "P"}
    lba = compile_agr(paper_map, variant="lb-a")
    lbt = compile_agr(paper_map, variant="lb-t")
    assert {a.name for a in lba.actions if a.penalty} == {"(help)"}
    assert {a.name for a in lbt.actions if a.penalty} == {"(work)"}  # +5 at the work station
    assert all(a.penalty in (0, -PENALTY) for a in lba.actions + lbt.actions)
    # map rewards by hand: work +5 on the work station, -10 elsewhere; moves -1; help -100
    t = agr.task
    s_ws, s_start = state_of(t, ["(obs-at c2_3)", "(at c2_0)"]), state_of(t, ["(obs-at c2_2)", "(at c2_0)"])
    ops = {a.name: a.operator for a in agr.actions}
    assert ops["(work)"].reward(s_ws) == 5 and ops["(work)"].reward(s_start) == -10
    assert ops["(move-down)"].reward(s_start) == -1 and ops["(help)"].reward(s_start) == -100
    assert ops["(move-down)"].apply(s_start) == s_ws
    assert ops["(move-up)"].apply(s_start) == s_start  # into the wall: stay
    # the observer's cell is its own, always known
    own = {a for i, a in enumerate(t.atoms) if t.observer_mask >> i & 1}
    assert own == {a for a in t.atoms if a.startswith("(obs-at ")}
    assert len(own) == 13
    assert not any(a.startswith("(at ") for a in own)
