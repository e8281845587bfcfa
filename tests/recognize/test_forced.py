"""The relaxed proof that every plan of G embeds O (forced.py), against
brute force: wherever it claims so, the simulators' Dijkstra over (state,
observations matched) finds no plan of G that avoids O."""

from __future__ import annotations

import math
import random

import pytest

from agr_plan.recognize.embed import embed_observations
from agr_plan.recognize.forced import every_plan_embeds
from agr_plan.recognize.noise import match_observations
from agr_plan.task.ground import ground
from tests.recognize.builders import brute_force_costs, dijkstra_plan, observed_subsequence, switches_instance


@pytest.fixture(scope="module")
def switches(tmp_path_factory):
    return switches_instance(tmp_path_factory.mktemp("switches"))


@pytest.mark.parametrize("which,fires", [("grid", False), ("blocks", True), ("switches", True)])
def test_every_plan_embeds_o_only_where_brute_force_finds_no_plan_avoiding_it(request, which, fires):
    inst = request.getfixturevalue(which)
    rng = random.Random(11)
    claims = checked = 0
    for true, goal in enumerate(inst.goals):
        _, plan = dijkstra_plan(inst, goal)
        sequences = [observed_subsequence(plan, p) for p in (10, 30, 50, 100)]
        sequences += [sorted(rng.sample(range(len(plan)), rng.randint(1, len(plan)))) for _ in range(4)]
        for n, obs in enumerate(sequences):
            if obs and isinstance(obs[0], int):
                obs = [plan[i] for i in obs]
            rp = inst.load(inst.write_obs(obs, f"forced-{true}-{n}.dat"))
            task = ground(rp.problem)
            etask = embed_observations(task, match_observations(task, rp.observations, "fail").kept)
            forced = every_plan_embeds(etask)
            for k, g in enumerate(inst.goals):
                checked += 1
                if forced(task.goals[k]):
                    claims += 1
                    assert brute_force_costs(inst, g, obs)[1] == math.inf, (true, obs, k)
    assert claims < checked
    if fires:  # the grid's cells have several ways in: nothing is forced there
        assert claims > 0
