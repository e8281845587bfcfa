"""P_AGR of the corridor (docs/design.md §2–§4): sizes, observation classes, the
step semantics checked by hand, and every transition checked against an
independent hand-written corridor model (tests.helpers.CorridorSpec)."""

from __future__ import annotations

import math
from collections import deque

import pytest

from agr_plan.compile import compile_agr
from tests.helpers import (beta_parameters, CorridorSpec, action_by_name, compile_corridor, goal_index,
                           load_bundled, positions, state_of, true_atoms)


@pytest.fixture(scope="module")
def bundled():
    return load_bundled("corridor")


@pytest.fixture(scope="module")
def agr(bundled):
    return compile_agr(bundled)


def reachable_hypotheses(model):
    """Every (goal, state) reachable from the initial belief under any
    sequence of observer actions (BFS over model.transitions)."""
    start = [(g, s) for g, s, _ in model.initial_belief().entries]
    seen = set(start)
    todo = deque(start)
    observations = set()
    while todo:
        g, s = todo.popleft()
        for a in model.actions:
            for tr in model.transitions(s, g, a):
                observations.add(tr.observation)
                if (g, tr.state) not in seen:
                    seen.add((g, tr.state))
                    todo.append((g, tr.state))
    return seen, observations


def at_mask(task):
    return sum(1 << task.index[f"(at {p})"] for p in positions(10) if f"(at {p})" in task.index)


# --------------------------------------------------------------------------- sizes


def test_goals_and_action_kinds(agr):
    assert agr.n_goals == 21
    assert set(agr.task.goal_names) == {f"(passed {p})" for p in positions(10)}
    assert len(agr.actions) == 24
    kinds = {a.name: a.kind for a in agr.actions}
    assert sorted(kinds.values()).count("P") == 2
    assert sorted(kinds.values()).count("O") == 1
    assert sorted(kinds.values()).count("D") == 21
    assert kinds["(idle)"] == kinds["(work)"] == "P"
    assert kinds["(observe)"] == "O"
    assert all(kinds[f"(open-door {p})"] == "D" for p in positions(10))
    assert [a.index for a in agr.actions] == list(range(24))
    assert agr.counts() == {"P": 2, "O": 1, "D": 21}


def test_initial_belief_uniform_over_goals(agr):
    b = agr.initial_belief()
    assert len(b.entries) == 21
    assert sorted(g for g, _, _ in b.entries) == list(range(21))
    assert all(p == pytest.approx(1 / 21) for _, _, p in b.entries)
    for g, s, _ in b.entries:
        assert true_atoms(agr.task, s) == {"(at p0)"}
    assert sum(b.goal_marginal(21)) == pytest.approx(1.0)
    assert b.entropy(21) == pytest.approx(1.0)


def test_exactly_23_observation_classes(agr):
    hyps, observations = reachable_hypotheses(agr)
    mask = at_mask(agr.task)
    # hand derivation, optimal target: for goal g it visits |g| + 1 positions
    # on its way, then the passed state (door open): sum_g (|g| + 2)
    assert len({to_spec(agr, g, s, 10) for g, s in hyps}) == sum(abs(g) + 2 for g in range(-10, 11)) == 152
    assert len(observations) == 23
    # none, each of the 21 positions, and "passed" (every position false)
    assert {o.sensed for o in observations} == {0, mask}
    values = {o.values for o in observations if o.sensed}
    assert values == {0} | {1 << agr.task.index[f"(at {p})"] for p in positions(10)}
    assert all(o.own == 0 for o in observations)
    labels = {agr.observation_label(o) for o in observations}
    assert len(labels) == 23 and "none" in labels
    assert {f"(at {p})" for p in positions(10)} <= labels


def test_23_observations_under_boltzmann_too(bundled):
    m = compile_agr(bundled, target_model="boltzmann", target_parameters={"beta": 1.0})
    hyps, observations = reachable_hypotheses(m)
    # a Boltzmann target can be anywhere, with its door closed or (opened
    # while it stood there, then walked away) open; or it has passed
    assert len({to_spec(m, g, s, 10) for g, s in hyps}) == 21 * (21 * 2 + 1)
    assert len(observations) == 23


def test_observation_classes_by_belief_walk(tmp_path):
    """Breadth-first over beliefs (model.outcomes) on a corridor of size 2:
    the branches of every AND node carry distinct observations, and over
    four steps the observations are exactly none / 5 positions / passed."""
    m = compile_corridor(tmp_path, 2)
    frontier = {m.initial_belief()}
    seen_obs = set()
    for _ in range(4):
        nxt = set()
        for b in frontier:
            for a in m.applicable(b):
                outs = m.outcomes(b, a)
                obs = [o.observation for o in outs]
                assert len(set(obs)) == len(obs)
                assert sum(o.probability for o in outs) == pytest.approx(1.0)
                seen_obs.update(obs)
                nxt.update(o.belief for o in outs)
        frontier = nxt
    assert len(seen_obs) == 1 + 5 + 1


# --------------------------------------------------------------------------- one step, by hand


def test_target_walks_to_its_door_and_waits(agr):
    m, t = agr, agr.task
    g = goal_index(m, "(passed p3)")
    idle = action_by_name(m, "(idle)")
    s = next(s for gg, s, _ in m.initial_belief().entries if gg == g)
    trail = []
    for _ in range(6):
        trail.append((true_atoms(t, s), m.target.h(s, g)))
        (tr,) = m.transitions(s, g, idle)
        assert tr.probability == 1.0 and tr.reward == 0.0
        assert tr.observation.sensed == 0
        s = tr.state
    assert [a for a, _ in trail] == [{"(at p0)"}, {"(at p1)"}, {"(at p2)"}, {"(at p3)"}, {"(at p3)"}, {"(at p3)"}]
    assert [h for _, h in trail] == [4, 3, 2, 1, 1, 1]


def test_open_door_nets_plus_100_once(agr):
    m, t = agr, agr.task
    g = goal_index(m, "(passed p3)")
    s = state_of(t, ["(at p3)"])
    od = action_by_name(m, "(open-door p3)")
    (tr,) = m.transitions(s, g, od)
    assert tr.reward == -100 + 200
    assert true_atoms(t, tr.state) == {"(passed p3)", "(open p3)"}
    assert tr.state & m.goal_flag
    assert m.target.h(tr.state, g) == 0
    # again: the door is already open, the target is gone -- -100, no goal reward
    (tr2,) = m.transitions(tr.state, g, od)
    assert tr2.reward == -100
    assert tr2.state == tr.state
    # and working afterwards pays only the work
    (tr3,) = m.transitions(tr.state, g, action_by_name(m, "(work)"))
    assert tr3.reward == 10 and tr3.state == tr.state


def test_wrong_or_early_door(agr):
    m, t = agr, agr.task
    g = goal_index(m, "(passed p3)")
    # the wrong door, the target at its door: -100, it keeps waiting
    (tr,) = m.transitions(state_of(t, ["(at p3)"]), g, action_by_name(m, "(open-door p5)"))
    assert tr.reward == -100
    assert true_atoms(t, tr.state) == {"(at p3)"}
    # the right door a step early: (when (at p3) ...) does not fire; the target
    # arrives but does not pass
    (tr,) = m.transitions(state_of(t, ["(at p2)"]), g, action_by_name(m, "(open-door p3)"))
    assert tr.reward == -100
    assert true_atoms(t, tr.state) == {"(at p3)"}
    # the door of the cell the target stands on, not its goal: it walks on
    (tr,) = m.transitions(state_of(t, ["(at p1)"]), g, action_by_name(m, "(open-door p1)"))
    assert tr.reward == -100
    assert "(at p2)" in true_atoms(t, tr.state)
    # the goal door at the start (goal p0): passes at once
    g0 = goal_index(m, "(passed p0)")
    (tr,) = m.transitions(state_of(t, ["(at p0)"]), g0, action_by_name(m, "(open-door p0)"))
    assert tr.reward == 100 and "(passed p0)" in true_atoms(t, tr.state)


def test_initial_expected_rewards(agr):
    b = agr.initial_belief()
    (o,) = agr.outcomes(b, action_by_name(agr, "(open-door p0)"))
    assert o.reward == pytest.approx(-100 + 200 / 21)
    (o,) = agr.outcomes(b, action_by_name(agr, "(open-door p4)"))
    assert o.reward == pytest.approx(-100)
    (o,) = agr.outcomes(b, action_by_name(agr, "(work)"))
    assert o.reward == pytest.approx(10) and o.observation.sensed == 0


def test_observe_reveals_position_and_costs_2(agr):
    m, t = agr, agr.task
    obs = action_by_name(m, "(observe)")
    mask = at_mask(t)
    for gname, start, after in (("(passed p3)", "(at p0)", "(at p1)"), ("(passed m2)", "(at m1)", "(at m2)"),
                                ("(passed p0)", "(at p0)", "(at p0)")):
        g = goal_index(m, gname)
        (tr,) = m.transitions(state_of(t, [start]), g, obs)
        assert tr.reward == -2
        assert tr.observation.sensed == mask
        assert tr.observation.values == 1 << t.index[after]
        assert m.observation_label(tr.observation) == after
    # after passing: every (at p) is false
    g = goal_index(m, "(passed p3)")
    (tr,) = m.transitions(state_of(t, ["(passed p3)", "(open p3)"]) | m.goal_flag, g, obs)
    assert tr.observation.sensed == mask and tr.observation.values == 0
    # from the initial belief: 10 goals left, 10 right, one waiting at p0
    outs = m.outcomes(m.initial_belief(), obs)
    got = {m.observation_label(o.observation): (o.probability, len(o.belief.entries)) for o in outs}
    assert got.keys() == {"(at m1)", "(at p0)", "(at p1)"}
    assert got["(at m1)"][0] == pytest.approx(10 / 21) and got["(at m1)"][1] == 10
    assert got["(at p0)"][0] == pytest.approx(1 / 21) and got["(at p0)"][1] == 1
    assert all(o.reward == pytest.approx(-2) for o in outs)
    right = next(o for o in outs if m.observation_label(o.observation) == "(at p1)")
    assert {m.task.goal_names[g] for g, _, _ in right.belief.entries} == {f"(passed p{i})" for i in range(1, 11)}


# --------------------------------------------------------------------------- against the hand model


def to_spec(model, g: int, state: int, n: int):
    """Translate a model hypothesis into CorridorSpec's (g, pos, door_open)."""
    names = positions(n)
    gi = int(model.task.goal_names[g][len("(passed "):-1].replace("m", "-").replace("p", ""))
    gname = names[gi + n]
    atoms = true_atoms(model.task, state)
    at = [a for a in atoms if a.startswith("(at ")]
    # other doors may be open (opened while the target stood there) or be
    # abstracted away: they never matter, the target passes only its own
    extra = {a for a in atoms - set(at) - {f"(passed {gname})", f"(open {gname})"}
             if not a.startswith("(open ")}
    assert not extra, f"unexpected atoms in a hypothesis: {extra}"
    passed = f"(passed {gname})" in atoms
    assert len(at) == (0 if passed else 1)
    assert bool(state & model.goal_flag) == passed
    pos = None
    if at:
        p = at[0][4:-1]
        pos = int(p[1:]) * (1 if p[0] == "p" else -1)
    return gi, pos, f"(open {gname})" in atoms


def spec_obs(model, obs, n):
    if obs.sensed == 0:
        return None
    assert obs.sensed == at_mask(model.task)
    if obs.values == 0:
        return "passed"
    label = model.observation_label(obs)
    p = label[4:-1]
    return int(p[1:]) * (1 if p[0] == "p" else -1)


CASES = [(n, v, tm, beta) for n in (1, 2) for v in ("agr", "ub", "lb-a", "lb-t")
         for tm, beta in (("optimal", 1.0), ("boltzmann", 1.0), ("boltzmann", 0.5))]
CASES += [(10, "agr", "optimal", 1.0), (4, "lb-t", "boltzmann", 1.0)]


@pytest.mark.parametrize("n,variant,target_model,beta", CASES)
def test_every_transition_matches_the_hand_model(tmp_path, n, variant, target_model, beta):
    m = compile_corridor(tmp_path, n, variant=variant, target_model=target_model,
                         target_parameters=beta_parameters(target_model, beta))
    spec = CorridorSpec(n, variant, target_model, beta)
    hyps, _ = reachable_hypotheses(m)
    assert len(hyps) >= 2 * n + 1
    for g, s in hyps:
        h = to_spec(m, g, s, n)
        for a in m.actions:
            got = sorted((round(tr.probability, 12), to_spec(m, g, tr.state, n), tr.reward,
                          spec_obs(m, tr.observation, n)) for tr in m.transitions(s, g, a))
            want = sorted((round(p, 12), nh, r, o) for p, nh, r, o in spec.step(h, a.name))
            assert [x[1:] for x in got] == [x[1:] for x in want], (h, a.name)
            for x, y in zip(got, want):
                assert x[0] == pytest.approx(y[0], abs=1e-12)


def test_outcomes_are_bayes_updates_of_transitions(tmp_path):
    """model.outcomes(b, a) groups model.transitions by observation: branch
    probabilities, normalised beliefs and conditional expected rewards."""
    m = compile_corridor(tmp_path, 2, target_model="boltzmann", target_parameters={"beta": 1.0})
    frontier = [m.initial_belief()]
    for _ in range(3):
        nxt = []
        for b in frontier:
            for a in m.applicable(b):
                groups: dict = {}
                for g, s, p in b.entries:
                    for tr in m.transitions(s, g, a):
                        w, r, bucket = groups.setdefault(tr.observation, [0.0, 0.0, {}])
                        groups[tr.observation][0] += p * tr.probability
                        groups[tr.observation][1] += p * tr.probability * tr.reward
                        bucket[(g, tr.state)] = bucket.get((g, tr.state), 0.0) + p * tr.probability
                outs = m.outcomes(b, a)
                assert {o.observation for o in outs} == set(groups)
                for o in outs:
                    w, r, bucket = groups[o.observation]
                    assert o.probability == pytest.approx(w, abs=1e-12)
                    assert o.reward == pytest.approx(r / w, abs=1e-9)
                    got = {(g, s): p for g, s, p in o.belief.entries}
                    assert got.keys() == bucket.keys()
                    for k, v in bucket.items():
                        assert got[k] == pytest.approx(v / w, abs=1e-12)
                nxt.extend(o.belief for o in outs)
        frontier = nxt[:60]


# --------------------------------------------------------------------------- h*


def test_h_star_is_bfs_distance(bundled, agr):
    """h*((at p), g) against a BFS over a graph built from the PDDL adj
    facts (plus one 'pass' edge from the door to the passed node)."""
    from tests.helpers import DOMAINS, bfs_distances, facts
    text = (DOMAINS / "corridor" / "domain.pddl").read_text()
    adj: dict = {}
    for a, b in facts(text, "adj"):
        adj.setdefault(a, []).append(b)
    names = positions(10)
    assert len(facts(text, "adj")) == 40
    t = agr.task
    for gname in names:
        # reverse graph: distances to the node "passed" through door gname
        rev: dict = {"passed": [gname]}
        for a, bs in adj.items():
            for b in bs:
                rev.setdefault(b, []).append(a)
        dist = bfs_distances(rev, "passed")
        g = goal_index(agr, f"(passed {gname})")
        for i, p in enumerate(names):
            want = dist[p]
            assert want == abs(i - names.index(gname)) + 1
            assert agr.target.h(state_of(t, [f"(at {p})"]), g) == want
        assert agr.target.h(state_of(t, [f"(passed {gname})"]), g) == 0
        other = names[(names.index(gname) + 1) % len(names)]
        assert agr.target.h(state_of(t, [f"(passed {other})"]), g) == math.inf


def test_h_star_ignores_door_state(agr):
    t = agr.task
    g = goal_index(agr, "(passed m4)")
    for extra in ([], ["(open m4)"], ["(open p2)", "(open m4)"]):
        assert agr.target.h(state_of(t, ["(at p2)", *extra]), g) == 7


def test_a_goal_that_holds_at_the_start_is_never_paid(tmp_path):
    """docs/design.md §1: the goal reward is paid in the step in which the goal
    first holds; (at p0) holds before any step, so it is never paid, and
    the target, its goal reached, stays put."""
    from tests.helpers import load_files
    from agr_plan.generators.corridor import corridor_files
    files = dict(corridor_files(2))
    files["goals.txt"] = "(at p0)\n(passed p1)\n"
    m = compile_agr(load_files(tmp_path, files))
    g = goal_index(m, "(at p0)")
    (s,) = [s for gg, s, _ in m.initial_belief().entries if gg == g]
    assert s & m.goal_flag
    for a in m.actions:
        for tr in m.transitions(s, g, a):
            assert true_atoms(m.task, tr.state) >= {"(at p0)"}
            assert tr.reward == a.operator.reward(s)  # never + 200
    g1 = goal_index(m, "(passed p1)")
    (s1,) = [s for gg, s, _ in m.initial_belief().entries if gg == g1]
    assert not s1 & m.goal_flag
