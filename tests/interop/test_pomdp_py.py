"""P_AGR for pomdp-py, and the online observer as a pomdp-py planner (issue
#24); skipped without pomdp-py."""

from __future__ import annotations

import random

import pytest

pomdp_py = pytest.importorskip("pomdp_py")

import agr_plan  # noqa: E402
from agr_plan.application import SolveOptions, build_model  # noqa: E402
from agr_plan.contingent.budget import Budget, SearchLimits  # noqa: E402
from agr_plan.generators.corridor import corridor_files  # noqa: E402
from agr_plan.interop.pomdp_py import (AgrAction, AgrObservation, AgrState, OnlinePlanner,  # noqa: E402
                                       agent_and_environment, update_belief)


def model_of(target_model: str, horizon: int = 8):
    f = corridor_files(2)
    problem = agr_plan.load_text(f["domain.pddl"], f["observer.pddl"], f["goals.txt"])
    model, _ = build_model(problem, SolveOptions(horizon=horizon, target_model=target_model))
    return problem, model


def episode(model, planner_of, goal: int, seed: int) -> float:
    random.seed(seed)
    agent, env = agent_and_environment(model, goal=goal)
    planner = planner_of(agent)
    total, scale = 0.0, 1.0
    for _ in range(model.horizon):
        action = planner.plan(agent)
        assert action in agent.policy_model.get_all_actions(env.state)
        reward = env.state_transition(action, execute=True)
        observation = agent.observation_model.sample(env.state, action)
        total += scale * reward
        scale *= model.discount
        planner.update(agent, action, observation)
        agent.set_belief(update_belief(model, agent.cur_belief, action, observation))
        assert agent.cur_belief[env.state] > 0  # the true hypothesis stays possible
    return total


def test_the_models_are_the_compiled_step():
    _, model = model_of("boltzmann")
    agent, env = agent_and_environment(model, goal=1)
    s = env.state
    for a in agent.policy_model.get_all_actions(s):
        moves = model.transitions(s.bits, s.goal, model.actions[a.index])
        nexts = {AgrState(s.goal, t.state, 1) for t in moves}
        assert sum(agent.transition_model.probability(n, s, a) for n in nexts) == pytest.approx(1.0)
        for t in moves:
            n = AgrState(s.goal, t.state, 1)
            assert agent.observation_model.probability(AgrObservation(t.observation), n, a) == 1.0
            assert agent.reward_model.sample(s, a, n) == pytest.approx(t.reward)


def test_the_belief_update_is_the_models_posterior():
    _, model = model_of("boltzmann")
    agent, env = agent_and_environment(model, goal=3)
    observe = AgrAction(next(a.index for a in model.actions if a.name == "(observe)"), "(observe)")
    env.state_transition(observe, execute=True)
    o = agent.observation_model.sample(env.state, observe)
    posterior = update_belief(model, agent.cur_belief, observe, o)
    [want] = [x.belief for x in model.outcomes(model.initial_belief(), model.actions[observe.index])
              if x.observation == o.observation]
    assert {(g, s): p for g, s, p in want.entries} == pytest.approx(
        {(h.goal, h.bits): posterior[h] for h in posterior})


@pytest.mark.parametrize("rollout", ["random", "task"])
def test_pouct_runs_on_our_model(rollout):
    _, model = model_of("boltzmann", horizon=5)

    def pouct(agent):
        return pomdp_py.POUCT(max_depth=5, discount_factor=model.discount, num_sims=200,
                              rollout_policy=agent.policy_model)
    random.seed(0)
    agent, _ = agent_and_environment(model, goal=0, rollout=rollout)
    if rollout == "task":
        assert model.actions[agent.policy_model.rollout(agent.cur_belief.random()).index].name == "(work)"
    ret = episode(model, pouct, goal=0, seed=0)
    assert 0.0 <= ret <= 200.0


def test_our_online_observer_as_a_pomdp_py_planner_earns_the_optimum():
    problem, model = model_of("optimal")
    exact = agr_plan.solve(problem, horizon=8, solver="exact").value

    def ours(agent):
        return OnlinePlanner(model, Budget(SearchLimits()), step_time=30.0)
    # the optimal target is deterministic: one episode per goal, weighted by the prior, is the expectation
    mean = sum(model.prior[g] * episode(model, ours, g, seed=0) for g in range(model.n_goals))
    assert mean == pytest.approx(exact, abs=1e-6)


def test_states_a_grid_world_tells_apart_hash_apart():
    """Python hashes an int as its value mod 2^61 - 1, so bits 3 and 64 hash
    alike: states of a grid world that differ only by where the target
    stands collide unless the state's hash spreads them (a 40x40 map's
    beliefs, as histograms, then collide by the hundred)."""
    assert hash(1 << 3) == hash(1 << 64)
    states = [AgrState(0, (1 << p) | (1 << 200), 5) for p in range(3, 3 + 61 * 20, 61)]
    assert len({hash(s) for s in states}) == len(states)
    assert len(set(states)) == len(states) and AgrState(0, 1 << 64, 5) == AgrState(0, 1 << 64, 5)
