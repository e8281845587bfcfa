"""The vectorised belief tracker (agr_plan/contingent/tracking.py): along
seeded walks of every observer action and of observations drawn from the
model's own outcomes, its posterior is the one ``AgrModel.outcomes``
computes, hypothesis for hypothesis; an impossible observation raises and
leaves the belief as it was."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from agr_plan.compile import compile_agr
from agr_plan.compile.model import Observation
from agr_plan.contingent.factored import FactoredSteps
from agr_plan.contingent.sparse import Grow
from agr_plan.contingent.tracking import BeliefTracker
from agr_plan.generators.scale import scaled_map
from tests.helpers import load_bundled, load_files

STEPS = 14


def models(tmp_path):
    for target in ("optimal", "boltzmann"):
        params = {"beta": 1.0} if target == "boltzmann" else None
        for name in ("corridor", "map", "kitchen"):
            yield f"{name}/{target}", compile_agr(load_bundled(name), horizon=STEPS + 2, target_model=target,
                                                  target_parameters=params)
        inst = scaled_map(8, 8, 3, 0)
        yield f"scaled 8x8/{target}", compile_agr(load_files(tmp_path / target, inst.files), horizon=inst.horizon,
                                                  target_model=target, target_parameters=params)


def assert_same(tracker: BeliefTracker, v, belief, n_goals: int) -> None:
    v._belief = None  # rebuilt from the vectors
    got = tracker.belief(v)
    assert [(g, s) for g, s, _ in got.entries] == [(g, s) for g, s, _ in belief.entries]
    np.testing.assert_allclose([p for _, _, p in got.entries], [p for _, _, p in belief.entries], rtol=1e-12,
                               atol=1e-15)
    assert got == belief
    np.testing.assert_allclose(tracker.goal_marginal(v), belief.goal_marginal(n_goals), atol=1e-12)
    assert tracker.some_state(v) & tracker.model.own_mask == belief.some_state & tracker.model.own_mask


def test_the_trackers_posterior_is_the_models(tmp_path):
    factored_steps = 0
    for name, m in models(tmp_path):
        rng = random.Random(f"tracking:{name}")
        belief = m.initial_belief()
        tracker = BeliefTracker(m, FactoredSteps(m))
        v = tracker.vectors(belief)
        assert_same(tracker, v, belief, m.n_goals)
        for t in range(STEPS):
            a = rng.choice(m.applicable(belief))
            outcomes = m.outcomes(belief, a)
            if not outcomes:
                break
            o = rng.choices(outcomes, weights=[o.probability for o in outcomes])[0]
            factored_steps += tracker.factored.factors[a.index]
            v = tracker.update(v, a, o.observation)
            belief = o.belief
            assert_same(tracker, v, belief, m.n_goals)
    assert factored_steps > 0


def test_an_impossible_observation_raises_and_changes_nothing():
    m = compile_agr(load_bundled("corridor"), horizon=10, target_model="boltzmann", target_parameters={"beta": 1.0})
    tracker = BeliefTracker(m, FactoredSteps(m))
    before = m.initial_belief()
    v = tracker.vectors(before)
    factored = [a for a in m.actions if tracker.factored.factors[a.index]]
    assert factored
    for a in (factored[0], next(a for a in m.actions if not tracker.factored.factors[a.index])):
        real = m.outcomes(before, a)[0].observation
        # the same own part and sensed atoms, every sensed atom false: no hypothesis agrees
        for wrong in (Observation(real.own, real.sensed, real.values ^ real.sensed),
                      Observation(real.own ^ 1, real.sensed, real.values)):
            if any(o.observation == wrong for o in m.outcomes(before, a)):
                continue
            with pytest.raises(KeyError, match="impossible"):
                tracker.update(v, a, wrong)
            v._belief = None
            assert tracker.belief(v) == before


def test_per_hypothesis_values_are_computed_once_per_hidden_part():
    m = compile_agr(load_bundled("map"), horizon=10, target_model="boltzmann", target_parameters={"beta": 1.0})
    tracker = BeliefTracker(m, FactoredSteps(m))
    v = tracker.vectors(m.initial_belief())
    calls = []

    def value(g, hidden):
        calls.append((g, hidden))
        return float(g) + (hidden % 7)

    table = [Grow(np.float64, math.nan) for _ in range(m.n_goals)]
    got = tracker.per_hypothesis(v, table, value)
    want = [g + ((s ^ v.own) % 7) for g, s, _ in tracker.belief(v).entries]
    np.testing.assert_array_equal(np.sort(got), np.sort(want))
    n = len(calls)
    tracker.per_hypothesis(v, table, value)
    assert len(calls) == n == len(set(calls))
