"""Optimal plans as certificates for the other R&G cost (reorder.py), against
brute force: subsequences by enumerating positions, relocations by replaying
every one of them, costs by the simulators' Dijkstra."""

from __future__ import annotations

import importlib.util
import itertools
import random

import pytest

from agr_plan.recognize import planners
from agr_plan.recognize.planners import make_planner
from agr_plan.recognize.recognizer import recognize
from agr_plan.recognize.reorder import embeds, reordered
from agr_plan.task.ground import ground
from tests.recognize.builders import (
    brute_force_costs,
    dijkstra_plan,
    observed_subsequence,
    switches_instance,
)

HAVE_FD = importlib.util.find_spec("up_fast_downward") is not None


def _is_subsequence(plan, observed) -> bool:
    return any(tuple(plan[i] for i in idx) == tuple(observed)
               for idx in itertools.combinations(range(len(plan)), len(observed)))


def test_embedding_is_the_subsequence_relation():
    rng = random.Random(7)
    for _ in range(2000):
        plan = [rng.randrange(3) for _ in range(rng.randrange(8))]
        observed = [rng.randrange(3) for _ in range(rng.randrange(5))]
        assert embeds(plan, observed) == _is_subsequence(plan, observed), (plan, observed)


@pytest.fixture(scope="module")
def switches(tmp_path_factory):
    return switches_instance(tmp_path_factory.mktemp("switches"))


def _replay(ops, init, plan):
    """The final state, None if some step is not applicable."""
    s = init
    for i in plan:
        if not ops[i].precondition.holds(s):
            return None
        s = ops[i].apply(s)
    return s


def _relocations(plan):
    n = len(plan)
    for i in range(n):
        rest = plan[:i] + plan[i + 1:]
        for j in range(n):
            if j != i:
                yield rest[:j] + (plan[i],) + rest[j:]


def test_a_reordering_is_found_where_some_relocation_of_the_plan_has_the_wanted_embedding(switches):
    rp = switches.load(switches.write_obs([("flip", "s1")]))
    task = ground(rp.problem)
    ops, init = task.target_operators, task.init
    index = {op.name: i for i, op in enumerate(ops)}
    rng = random.Random(3)
    found = {True: 0, False: 0}
    for goal in switches.goals:
        _, actions = dijkstra_plan(switches, goal)
        plan = tuple(index[f"({' '.join(a)})"] for a in actions)
        end = _replay(ops, init, plan)
        for _ in range(40):
            observed = [rng.choice(plan) if rng.random() < 0.8 else rng.randrange(len(ops))
                        for _ in range(rng.randrange(1, 4))]
            for embedding in (True, False):
                got = reordered(ops, init, plan, observed, embedding)
                others = [p for p in _relocations(plan) if _replay(ops, init, p) == end]
                want = (_is_subsequence(plan, observed) == embedding
                        or any(_is_subsequence(p, observed) == embedding for p in others))
                assert (got is not None) == want, (plan, observed, embedding)
                if got is not None:
                    assert sorted(got) == sorted(plan) and _replay(ops, init, got) == end
                    assert _is_subsequence(got, observed) == embedding
                    found[embedding] += got != plan
    assert found[True] and found[False]  # both directions needed a reordering somewhere


def _costs_and_searches(rp, name, monkeypatch, certify: bool):
    """Every goal's costs and exactness, and the number of searches made."""
    calls = []
    real = planners.plan_costs

    def spy(etask, goals, need, run, lower_bound, margin=float("inf")):
        return real(etask, goals, need, lambda cs: calls.extend(cs) or run(cs), lower_bound, margin)

    with monkeypatch.context() as m:
        m.setattr(planners, "plan_costs", spy)
        if not certify:
            m.setattr(planners, "reordered", lambda *a: None)
        rec = recognize(rp, make_planner(name), "rg2010")
    return [(g.cost_with, g.cost_without, g.with_exact, g.without_exact) for g in rec.goals], len(calls)


@pytest.mark.parametrize("name", ["builtin", pytest.param("fast-downward", marks=pytest.mark.skipif(
    not HAVE_FD, reason="up-fast-downward is not installed"))])
def test_certificates_save_searches_and_change_no_cost(switches, monkeypatch, name):
    saved = 0
    for true, goal in enumerate(switches.goals):
        _, plan = dijkstra_plan(switches, goal)
        for percent in (30, 60, 100):
            obs = observed_subsequence(plan, percent)
            rp = switches.load(switches.write_obs(obs, f"cert-{true}-{percent}.dat"))
            with_cert, n_with = _costs_and_searches(rp, name, monkeypatch, True)
            without_cert, n_without = _costs_and_searches(rp, name, monkeypatch, False)
            assert with_cert == without_cert, (true, percent)
            for k, g in enumerate(switches.goals):
                assert with_cert[k][:2] == pytest.approx(brute_force_costs(switches, g, obs)), (true, percent, k)
            assert n_with <= n_without
            saved += n_without - n_with
    assert saved > 0
