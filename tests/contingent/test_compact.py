"""Compact policy graphs: executing the compact graph chooses the plan's
action on every observation history (bundled corridor and map, random
generated corridors and maps, budgeted plans with frontier nodes); its node
count equals an independent brute-force count of distinct futures; every
decision of the corridor's plan is still shown."""

from __future__ import annotations

from collections import defaultdict

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from agr_plan.compile import VARIANTS
from agr_plan.contingent.compact import PolicyRunner, compact_policy, full_policy, policy_graph
from agr_plan.generators.corridor import corridor_files
from agr_plan.generators.map import map_files
from tests.helpers import load_bundled, load_files, solve_plan


def plan_of(problem, variant="agr", horizon=30, max_nodes=None):
    return solve_plan(problem, variant, horizon, max_nodes)[2]


@pytest.fixture(scope="module")
def bundled():
    return {name: plan_of(load_bundled(name)) for name in ("corridor", "map")}


# ----------------------------------------------------------------------------- brute force


def histories(root):
    """Every root-to-leaf path of the plan, expanded as a tree: the
    observations and the actions chosen along it (ending with the leaf's)."""
    out = []
    stack = [(root, (), ())]
    while stack:
        n, obs, acts = stack.pop()
        acts = acts + (n.action,)
        if not n.children:
            out.append((obs, acts))
        for e in n.children:
            stack.append((e.child, obs + (e.observation,), acts))
    return out


def future(n) -> str:
    """The node's future written out in full (no sharing, no hashing)."""
    if not n.children:
        return f"[{n.status} t={n.time}" + (f" #{n.id}]" if n.status == "frontier" else "]")
    return f"{n.action}{{" + ", ".join(sorted(f"{tuple(e.observation)}: {future(e.child)}"
                                             for e in n.children)) + "}"


def brute_force_state_count(root) -> tuple[int, int]:
    """(distinct futures, states after collapsing runs), counted over every
    tree path of the plan: a future is absorbed into its parent's run when
    it is reached by exactly one (parent future, observation) pair, that
    parent has a single observation and both do the same action."""
    fut, action = {}, {}
    in_edges: dict[str, set] = defaultdict(set)
    out_edges: dict[str, set] = defaultdict(set)
    stack = [root]
    while stack:
        n = stack.pop()
        f = fut.setdefault(n.id, future(n))
        action[f] = n.action
        for e in n.children:
            c = fut.setdefault(e.child.id, future(e.child))
            in_edges[c].add((f, e.observation))
            out_edges[f].add(e.observation)
            stack.append(e.child)
    futures = set(fut.values())
    absorbed = 0
    for f in futures:
        if len(in_edges[f]) == 1:
            (p, _), = in_edges[f]
            if len(out_edges[p]) == 1 and action[p] is not None and action[p] == action[f]:
                absorbed += 1
    return len(futures), len(futures) - absorbed


def assert_same_actions(root, graph):
    """The policy graph, run on each of the plan's observation histories,
    chooses the plan's actions and ends at a leaf."""
    runner = PolicyRunner(graph)
    paths = histories(root)
    assert paths
    for obs, acts in paths:
        runner.reset()
        for k, o in enumerate(obs):
            assert runner.action() == acts[k]
            runner.update(o)
        assert runner.action() is None and acts[-1] is None
        assert runner.state.is_leaf and runner.step == runner.state.steps - 1


# ----------------------------------------------------------------------------- tests


@pytest.mark.parametrize("name", ["corridor", "map"])
def test_compact_and_full_graphs_choose_the_plans_actions(bundled, name):
    root = bundled[name]
    assert_same_actions(root, compact_policy(root))
    assert_same_actions(root, full_policy(root))


@pytest.mark.parametrize("name", ["corridor", "map"])
def test_state_count_equals_brute_force_count(bundled, name):
    root = bundled[name]
    g = compact_policy(root)
    classes, states = brute_force_state_count(root)
    assert len(g.states) == states
    assert sum(s.steps for s in g.states) == classes  # every distinct future is one step of one state
    assert g.plan_nodes == len(list(root.walk()))
    assert len(full_policy(root).states) == len(list(root.walk()))


def test_corridor_compact_graph_is_small_and_shows_every_decision(bundled):
    """The corridor's plan (README): work, observe, open the door the
    target is seen at or keep working.  Each of the 21 doors is opened in
    exactly one state, at the time the plan opens it; every (t, action) of
    the plan lies in a state covering it."""
    root = bundled["corridor"]
    g = compact_policy(root)
    assert len(g.states) <= 60
    doors = [s.action for s in g.states if s.action and s.action.startswith("(open-door")]
    plan_doors = {n.action for n in root.walk() if n.action and n.action.startswith("(open-door")}
    assert sorted(doors) == sorted(plan_doors) and len(plan_doors) == 21
    covered = {(t, s.action) for s in g.states for t in range(s.t, s.t_last + 1)}
    assert {(n.time, n.action) for n in root.walk()} == covered | {(30, None)}
    # the 22-step work tail after every door opened at t=7 or t=10 is shared
    tails = [s for s in g.states if s.action == "(work)" and s.t_last == 29]
    assert len(tails) == 1 and tails[0].t == 11 and len(tails[0].nodes) == 21


def test_merged_state_keeps_every_occurrence_first_first(bundled):
    for root in bundled.values():
        g = compact_policy(root)
        ids = [n.id for s in g.states for n in s.nodes]
        assert len(ids) == len(set(ids))
        for s in g.states:
            assert [n.id for n in s.nodes] == sorted(n.id for n in s.nodes)
            assert all(n.time == s.t and n.action == s.action for n in s.nodes)
            lo, hi = s.value_range
            assert lo <= s.first.value <= hi
            for e in s.edges:
                assert 0 < e.p_min <= e.p_max <= 1 + 1e-12


def test_runner_refuses_an_observation_without_branch(bundled):
    g = compact_policy(bundled["corridor"])
    runner = PolicyRunner(g)
    observe = next(s for s in g.states if s.action == "(observe)")
    bogus = observe.edges[0].observation._replace(values=-1)
    for _ in range(observe.t):
        runner.update(runner.state.run[runner.step] if runner.step < runner.state.steps - 1
                      else runner.state.edges[0].observation)
    assert runner.state is observe
    with pytest.raises(KeyError):
        runner.update(bogus)


def test_frontier_nodes_are_never_merged(tmp_path):
    """A budgeted plan: frontier leaves keep their own state each (their
    continuation depends on their belief)."""
    problem = load_files(tmp_path / "c", corridor_files(3))
    root = plan_of(problem, horizon=12, max_nodes=15)
    frontier = [n for n in root.walk() if n.status == "frontier"]
    assert frontier
    g = compact_policy(root)
    fs = [s for s in g.states if s.status == "frontier"]
    assert len(fs) == len(frontier) and all(len(s.nodes) == 1 for s in fs)
    assert_same_actions(root, g)


def test_unknown_style_is_refused(bundled):
    with pytest.raises(ValueError, match="compact"):
        policy_graph(bundled["map"], "tiny")


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from(["corridor", "map"]), size=st.integers(0, 4), width=st.integers(3, 4),
       height=st.integers(3, 4), stations=st.integers(2, 3), seed=st.integers(0, 40),
       variant=st.sampled_from(tuple(VARIANTS)), horizon=st.integers(4, 12),
       budget=st.one_of(st.none(), st.integers(3, 40)))
def test_random_domains_compact_graph_runs_like_the_plan(tmp_path_factory, kind, size, width, height,
                                                        stations, seed, variant, horizon, budget):
    files = corridor_files(size) if kind == "corridor" else map_files(width, height, stations, seed)
    problem = load_files(tmp_path_factory.mktemp(kind), files)
    root = plan_of(problem, variant, horizon, budget)
    g = compact_policy(root)
    assert_same_actions(root, g)
    assert len(g.states) == brute_force_state_count(root)[1]
