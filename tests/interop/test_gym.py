"""P_AGR as a Gymnasium environment (issue #24); skipped without gymnasium."""

from __future__ import annotations

import pytest

gym = pytest.importorskip("gymnasium")

import numpy as np  # noqa: E402

import agr_plan  # noqa: E402
from agr_plan.generators.corridor import corridor_files  # noqa: E402
from agr_plan.interop.gym import AgrEnv  # noqa: E402


@pytest.fixture(scope="module")
def problem():
    f = corridor_files(2)
    return agr_plan.load_text(f["domain.pddl"], f["observer.pddl"], f["goals.txt"])


def test_it_passes_gymnasiums_checker(problem):
    from gymnasium.utils.env_checker import check_env
    env = AgrEnv(problem, horizon=6, target_model="boltzmann")
    check_env(env, skip_render_check=True)
    assert isinstance(env.action_space, gym.spaces.Discrete) and len(env.action_names) == env.action_space.n
    assert len(env.observation_atoms) == env.observation_space.n


def test_working_every_step_earns_the_closed_form_and_the_horizon_truncates(problem):
    env = AgrEnv(problem, horizon=8)
    env.reset(seed=3)
    work = env.action_names.index("(work)")
    total, truncated, steps = 0.0, False, 0
    while not truncated:
        _, reward, terminated, truncated, info = env.step(work)
        assert not terminated and info["action_mask"][work] == 1
        total += 0.95 ** steps * reward
        steps += 1
    assert steps == 8 and total == pytest.approx(sum(10 * 0.95 ** t for t in range(8)))


def test_the_goal_is_drawn_from_the_prior_and_the_seed_repeats_episodes(problem):
    env = AgrEnv(problem, horizon=6)
    observe = env.action_names.index("(observe)")
    goals = set()
    for seed in range(40):
        env.reset(seed=seed)
        goals.add(env._goal)  # noqa: SLF001 - the hidden goal, checked against the prior
    assert goals == set(range(5))

    def episode(seed):
        obs, _ = env.reset(seed=seed)
        seen = [obs.tolist()]
        for _ in range(6):
            obs, r, *_ = env.step(observe)
            seen.append(obs.tolist() + [r])
        return seen
    assert episode(7) == episode(7)


def test_observing_shows_the_target_where_the_model_says(problem):
    env = AgrEnv(problem, horizon=6)
    env.reset(seed=0)
    obs, _, _, _, info = env.step(env.action_names.index("(observe)"))
    shown = [a for a, v in zip(env.observation_atoms, obs) if v]
    assert len(shown) == 1 and shown[0].startswith("(at ") and shown[0] in info["sensed"]
    assert obs.dtype == np.int8
