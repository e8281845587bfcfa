"""The online observer (issue #24): replanning from the current belief at
every step with the anytime search.  Its value is computed exactly, over
every branch of every hypothesis (the observer is copied at each branch),
and set against the exact solver: with time to think it is the optimum; with
little, it still earns at least the lower bound it reported -- the bounds
are honest because it acts on the lower-bound policy."""

from __future__ import annotations

import copy
import itertools
import math
import random
import re

import pytest

import agr_plan
from agr_plan.application import SolveOptions, build_model
from agr_plan.contingent.budget import Budget, SearchLimits
from agr_plan.contingent.replanning import ReplanningExecutor
from agr_plan.errors import AgrError, OptionError
from agr_plan.generators.corridor import corridor_files
from tests.helpers import brute_force, running_value

TOL = 1e-9


def corridor(n: int):
    f = corridor_files(n)
    return agr_plan.load_text(f["domain.pddl"], f["observer.pddl"], f["goals.txt"])


def online_value(model, executor) -> float:
    """The exact expected discounted return of running the observer from its current step."""
    return running_value(model, executor)


class Ticks:
    """A clock that advances one unit per reading: ``step_time = k`` then
    allows a fixed number of trials, whatever the machine's speed."""

    def __init__(self) -> None:
        self.now = itertools.count()

    def __call__(self) -> float:
        return float(next(self.now))


def executor(n: int, horizon: int, target_model: str, step_time: float, **kw) -> ReplanningExecutor:
    model, _ = build_model(corridor(n), SolveOptions(horizon=horizon, target_model=target_model))
    return ReplanningExecutor(model, Budget(SearchLimits()), step_time=step_time, **kw)


@pytest.mark.parametrize("n, horizon, target_model", [(1, 8, "optimal"), (2, 10, "optimal"), (2, 10, "boltzmann"),
                                                      (3, 8, "boltzmann")])
def test_with_time_to_think_the_online_observer_earns_the_optimum(n, horizon, target_model):
    ex = executor(n, horizon, target_model, step_time=30.0)
    exact = agr_plan.solve(corridor(n), horizon=horizon, target_model=target_model, solver="exact").value
    assert online_value(ex.model, ex) == pytest.approx(exact, abs=1e-6)
    lower, upper = ex.bounds  # the first step closed its subproblem: every later one answered at once
    assert lower == pytest.approx(exact, abs=1e-6) and upper == pytest.approx(exact, abs=1e-6)


@pytest.mark.parametrize("trials", [0, 1, 3, 10])
@pytest.mark.parametrize("target_model", ["optimal", "boltzmann"])
def test_with_little_time_it_still_earns_the_lower_bound_it_reports(trials, target_model):
    # a clock of ticks: each step runs about `trials` trials, on any machine
    ex = executor(2, 10, target_model, step_time=float(trials), clock=Ticks())
    exact = agr_plan.solve(corridor(2), horizon=10, target_model=target_model, solver="exact").value
    first = ex.action()
    lower, upper = ex.bounds
    assert lower <= exact + TOL <= upper + 2 * TOL
    fresh = copy.copy(ex)  # the same first decision, evaluated over every branch from here
    got = online_value(ex.model, fresh)
    assert lower - 1e-6 <= got <= exact + 1e-6, (lower, got, exact)
    assert first == fresh.action()


@pytest.mark.parametrize("target_model", ["optimal", "boltzmann"])
def test_with_no_setup_time_the_crude_first_bounds_stay_honest(monkeypatch, target_model):
    """No time for the first bounds and every precomputation cut (as on a
    model too large for them): the bounds are finite at every step, bracket
    the optimum, and the observer still earns its first lower bound."""
    from agr_plan.contingent.bounds import lower as lower_module
    monkeypatch.setattr(lower_module, "SMALL_SECONDS", -1.0)
    ex = executor(2, 10, target_model, step_time=2.0, clock=Ticks(), setup_time=0.0)
    assert sum(ex.search.lower.crude_count) > 0
    exact = agr_plan.solve(corridor(2), horizon=10, target_model=target_model, solver="exact").value
    ex.action()
    lower, upper = ex.bounds
    assert lower <= exact + TOL <= upper + 2 * TOL
    assert online_value(ex.model, copy.copy(ex)) >= lower - 1e-6
    while ex.time < ex.model.horizon:  # one episode: finite bounds at every step
        a = ex.action()
        assert all(map(math.isfinite, ex.bounds))
        outcome = ex.model.outcomes(ex.belief, ex.model.actions[a])[0]
        ex.update(a, outcome.observation)


def past_memory_limit(n: int, options: SolveOptions):
    """The corridor of ``n`` with an online observer whose memory limit,
    half this process's peak, is passed before it starts."""
    from agr_plan.contingent.budget import peak_memory_mb
    peak = peak_memory_mb()
    if peak <= 0:
        pytest.skip("this platform does not report peak memory")
    model, _ = build_model(corridor(n), options)
    return model, ReplanningExecutor(model, Budget(SearchLimits(max_memory_mb=peak / 2)), step_time=1.0)


@pytest.mark.parametrize("n, horizon, target_model", [(2, 8, "optimal"), (1, 6, "boltzmann")])
def test_past_the_memory_limit_it_follows_its_plan_and_builds_nothing(n, horizon, target_model):
    """A memory limit already passed: the observer follows the plan of its
    first node, builds no transition row, reports bounds that bracket the
    optimum of every belief it meets, and earns its first lower bound."""
    model, ex = past_memory_limit(n, SolveOptions(horizon=horizon, target_model=target_model))
    ex.action()
    assert ex.following is not None
    first_lower, _ = ex.bounds
    assert online_value(model, copy.copy(ex)) >= first_lower - 1e-6
    built = ex.search.sparse._filled
    while ex.time < model.horizon:
        lo, hi = ex.bounds
        exact = brute_force(model, ex.time, ex.belief)
        assert lo - 1e-6 <= exact <= hi + 1e-6
        a = ex.action()
        outcome = model.outcomes(ex.belief, model.actions[a])[-1]
        ex.update(a, outcome.observation)
        assert ex.belief == outcome.belief  # exact, by the model's step
    assert ex.search.sparse._filled == built


@pytest.mark.parametrize("n, horizon, target_model", [(2, 8, "optimal"), (1, 6, "boltzmann")])
def test_past_the_memory_limit_the_search_frees_its_tables(n, horizon, target_model):
    """Once it follows its plan, the observer frees the search's tables --
    nodes, upper bound, alpha-vector values, numbered hypotheses -- for the
    tracker's rows to grow into; a later episode follows from its first node
    at once, with the same bounds, and still earns them."""
    model, ex = past_memory_limit(n, SolveOptions(horizon=horizon, target_model=target_model))
    ex.action()
    s = ex.search
    assert ex.following is not None and s.released
    assert not s.memo and s.upper is None and s.sparse.size == 0 and s.root.choices is None
    first = ex.bounds
    for _ in range(2):
        ex.reset()
        assert ex.following is not None and ex.bounds == pytest.approx(first)
        assert online_value(model, copy.copy(ex)) >= first[0] - 1e-6
        assert brute_force(model, 0, model.initial_belief()) <= first[1] + 1e-6


@pytest.mark.parametrize("target_model", ["optimal", "boltzmann"])
def test_past_the_memory_limit_nothing_but_the_trackers_rows_grows(target_model):
    """Following its plan past the memory limit, the observer's belief is
    tracked in its own compact rows: the model's, the target model's and the
    search's per-state tables stay as they were, over a whole episode played
    by a separately compiled world, and the belief stays the exact posterior
    (its goal marginal a distribution, the true goal never ruled out)."""
    options = SolveOptions(horizon=12, target_model=target_model)
    model, ex = past_memory_limit(3, options)
    world, _ = build_model(corridor(3), options)
    ex.action()
    assert ex.following is not None

    def tables():
        factored = ex.search.sparse.factored
        return (len(model.target._policy), len(model.target._moves), len(factored._moves), ex.search.sparse.size,
                ex.search.sparse._filled)

    before = tables()
    rng = random.Random(0)
    for episode in range(3):
        ex.reset()
        goal, state, _ = rng.choice(world.initial_belief().entries)
        while ex.time < world.horizon:
            a = ex.action()
            moves = world.transitions(state, goal, world.actions[a])
            move = rng.choices(moves, weights=[m.probability for m in moves])[0]
            ex.update(a, move.observation)
            state = move.state
            marginal = ex.goal_marginal()
            assert sum(marginal) == pytest.approx(1.0) and marginal[goal] > 0
            assert all(map(math.isfinite, ex.bounds))
    assert ex._tracker is not None and ex._tracker._n_rows > 0
    assert tables() == before


def test_what_earlier_steps_learned_stays_across_steps_and_episodes():
    ex = executor(2, 10, "boltzmann", step_time=5.0, clock=Ticks())
    online_value(ex.model, ex)
    first_episode = ex.search.stats.trials
    ex.reset()
    assert ex.time == 0 and ex.belief == ex.model.initial_belief()
    online_value(ex.model, ex)
    # the second episode meets the same beliefs, already bounded: no more trials than the first
    assert ex.search.stats.trials - first_episode <= first_episode


def test_a_belief_on_one_goal_answers_at_once():
    ex = executor(2, 10, "optimal", step_time=1e6, clock=Ticks())
    while len({g for g, _, _ in ex.belief.entries}) > 1:
        a = ex.action()
        o = ex.model.outcomes(ex.belief, ex.model.actions[a])[-1]  # the branch of the last goals
        ex.update(a, o.observation)
        if ex.time >= ex.model.horizon:
            pytest.skip("the belief never collapses on this instance")
    before = ex.search.stats.trials
    ex.action()
    assert ex.search.stats.trials == before and ex.step_seconds[-1] <= 2.0  # two readings of the ticks


def test_the_api_observer_speaks_names_and_refuses_an_impossible_observation():
    obs = agr_plan.online(corridor(8), horizon=12, step_time=5.0)
    assert obs.time == 0 and not obs.done
    assert sum(obs.belief.values()) == pytest.approx(1.0)
    while obs.action() != "(observe)":
        obs.observe([])
    steps = obs.time + 1  # the target has moved this many times from p0: it cannot be further out
    assert steps + 2 <= 8
    far = f"(at p{steps + 2})"
    with pytest.raises(AgrError, match=r"impossible observation at t = \d+ .*" + re.escape(far)):
        obs.observe([far])
    # still usable: the same step, and a new episode
    assert obs.action() == "(observe)"
    obs.reset()
    assert obs.time == 0 and obs.action() in ("(work)", "(observe)")
    lower, upper = obs.bounds
    assert lower <= upper


def test_bad_online_options_name_the_parameter():
    with pytest.raises(OptionError) as info:
        agr_plan.online(corridor(1), step_time=-1.0)
    assert info.value.parameter == "step_time"
    with pytest.raises(OptionError) as info:
        agr_plan.online(corridor(1), step_time=0.1, gap=2.0)
    assert info.value.parameter == "gap"
    with pytest.raises(TypeError):
        agr_plan.online(corridor(1), step_time=0.1, no_such_option=1)
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(OptionError) as info:
            agr_plan.online(corridor(1), step_time=0.1, setup_time=bad)
        assert info.value.parameter == "setup_time"
    assert agr_plan.online(corridor(1), step_time=0.0, setup_time=0.0).executor.setup_time == 0.0


def test_on_the_bundled_corridor_replanning_earns_the_offline_optimum():
    # the paper's corridor, optimal target: over its 21 goals, exactly the exact plan's value
    d = "domains/corridor/"
    problem = agr_plan.load(d + "domain.pddl", d + "observer.pddl", d + "goals.txt")
    obs = agr_plan.online(problem, step_time=60.0)
    exact = agr_plan.solve(problem, solver="exact").value
    assert exact == pytest.approx(204.805, abs=1e-3)
    assert online_value(obs.model, obs.executor) == pytest.approx(exact, abs=1e-3)
