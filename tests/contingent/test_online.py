"""Solution.policy(), the online executor, driven by a simulator that is not
the compiled model: ``CorridorSpec`` (tests/helpers.py) is the corridor
written out by hand.  Every goal and every outcome of every step is
enumerated, the discounted returns are weighted by their probabilities, and
the expected return must equal the solution's value (to 1e-9) -- for both
target models, every variant, and after a budgeted search (frontier nodes,
where the executor follows the greedy policy the value was computed for).
"""

from __future__ import annotations

import re

import pytest

import agr_plan
from agr_plan.errors import ExecutionError
from agr_plan.generators.corridor import corridor_files, position_name
from tests.helpers import CorridorSpec, DOMAINS


def corridor(n: int):
    f = corridor_files(n)
    return agr_plan.load_text(f["domain.pddl"], f["observer.pddl"], f["goals.txt"])


def world_atoms(hyp: tuple) -> list[str]:
    """Every atom that holds in the simulator's state (g, pos, door_open):
    the policy must pick out what the observer senses by itself."""
    g, pos, door_open = hyp
    atoms = [f"(passed {position_name(g)})" if pos is None else f"(at {position_name(pos)})"]
    if door_open:
        atoms.append(f"(open {position_name(g)})")
    return atoms


def expected_return(solution, spec: CorridorSpec) -> tuple[float, int]:
    """Σ over goals and outcome branches of probability × discounted return
    while following ``solution.policy()``; also the number of branches."""
    horizon, gamma = solution.options.horizon, solution.options.discount
    policy = solution.policy()
    leaves = [0]

    def replay(history: list[list[str]]) -> None:
        policy.reset()
        for atoms in history:
            policy.action()
            policy.observe(atoms)

    def run(t: int, hyp: tuple, history: list[list[str]]) -> float:
        replay(history)
        if t == horizon:
            leaves[0] += 1
            assert policy.done
            return 0.0
        action = policy.action()
        total = 0.0
        for p, nxt, r, _ in spec.step(hyp, action):
            total += p * (r + gamma * run(t + 1, nxt, history + [world_atoms(nxt)]))
        return total

    value = 0.0
    for hyp, prior in spec.initial_belief().items():
        value += prior * run(0, hyp, [])
    return value, leaves[0]


CASES = (
    [(1, 8, "optimal", v, None) for v in ("agr", "ub", "lb-a", "lb-t")]
    + [(2, 8, "optimal", "agr", None), (2, 8, "optimal", "agr", 12)]
    + [(1, 5, "boltzmann", "agr", None), (1, 5, "boltzmann", "ub", None), (1, 5, "boltzmann", "agr", 6),
       (2, 4, "boltzmann", "agr", None)]
)


@pytest.mark.parametrize("n, horizon, target_model, variant, max_nodes", CASES)
def test_following_the_policy_earns_exactly_the_value(n, horizon, target_model, variant, max_nodes):
    beta = 1.0 if target_model == "boltzmann" else None
    sol = agr_plan.solve(corridor(n), variant=variant, horizon=horizon, target_model=target_model,
                         target_parameters={} if beta is None else {"beta": beta},
                         max_nodes=max_nodes)
    assert sol.exact == (max_nodes is None)
    spec = CorridorSpec(n, variant, target_model, beta or 1.0)
    got, leaves = expected_return(sol, spec)
    assert leaves > 1
    assert got == pytest.approx(sol.value, abs=1e-9, rel=1e-12)
    if sol.exact:  # and the value is the optimum of the hand-written model
        assert sol.value == pytest.approx(spec.value(horizon, 0.95), abs=1e-9)


def test_a_budgeted_plan_has_frontier_nodes_the_enumeration_crossed():
    sol = agr_plan.solve(corridor(2), horizon=8, max_nodes=12)
    assert not sol.exact and sol.lower < sol.upper
    assert any(n.status == "frontier" for n in sol.plan.walk())


def bundled_solution(**kw):
    d = DOMAINS / "corridor"
    return agr_plan.solve(agr_plan.load(d / "domain.pddl", d / "observer.pddl", d / "goals.txt"), **kw)


@pytest.fixture(scope="module")
def bundled():
    return bundled_solution()


def test_actions_and_belief_follow_the_printed_plan(bundled):
    policy = bundled.policy()
    node = bundled.plan
    assert policy.action() == node.action == "(work)"
    assert set(policy.belief) == set(bundled.goal_names)
    assert sum(policy.belief.values()) == pytest.approx(1.0)
    # walk the plan: work until it observes, then see the target at p3
    while policy.action() != "(observe)":
        policy.observe(["(at p0)", "(adj p0 p1)"])  # unsensed and static atoms are ignored
        node = node.children[0].child
        assert policy.action() == node.action
    t = policy.time
    policy.observe(["(at P3)"])  # case-insensitive
    assert policy.belief["(passed p3)"] == pytest.approx(1.0)
    assert policy.action() == "(open-door p3)"
    assert policy.time == t + 1


def test_an_impossible_observation_names_the_atoms(bundled):
    policy = bundled.policy()
    while policy.action() != "(observe)":
        policy.observe([])
    steps = policy.time + 1  # the target has moved this many times from p0
    far = f"(at p{steps + 2})"
    with pytest.raises(ExecutionError, match=r"impossible observation .*after \(observe\).*" + re.escape(far)):
        policy.observe([far])


def test_unknown_atoms_are_refused_not_ignored(bundled):
    policy = bundled.policy()
    with pytest.raises(ExecutionError, match=r"unknown atom \(att p3\): no predicate 'att'"):
        policy.observe(["(att p3)"])
    with pytest.raises(ExecutionError, match=r"no object 'p99'"):
        policy.observe(["(at p99)"])
    with pytest.raises(ExecutionError, match="not an atom"):
        policy.observe(["((at p3)"])


def test_reset_and_the_horizon():
    sol = agr_plan.solve(corridor(1), horizon=2)
    policy = sol.policy()
    for _ in range(2):
        policy.action()
        policy.observe(["(at p0)"])  # the target waits at its door p0
    assert policy.done
    with pytest.raises(ExecutionError, match="horizon"):
        policy.action()
    policy.reset()
    assert policy.time == 0 and not policy.done and policy.action() == sol.plan.action

