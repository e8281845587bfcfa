"""The ``R:`` lines of the ``.pomdp`` export: one per (action, state) at
most, holding the expected immediate reward ``sum_s' T(s, a, s') R(s, a, s')``
after a per-action default; what they hold is checked against sums computed
here from the flat model's rows, the file read back has the flat model's
exact values, the line count has its bound, and -- with the real
``pomdpsol`` -- SARSOP's bounds bracket the exact value of such a file
(and of its ``.pomdpx`` twin, whose rewards are the same expectations)."""

from __future__ import annotations

import io
import shutil
from collections import Counter

import pytest

from agr_plan.compile import compile_agr
from agr_plan.pomdp.cassandra import write_cassandra
from agr_plan.pomdp.evaluate import optimal_value, policy_value
from agr_plan.pomdp.flat import flatten
from agr_plan.pomdp.pomdpx import write_pomdpx
from agr_plan.pomdp.reader import parse_pomdp
from agr_plan.pomdp.sarsop import run_sarsop
from tests.helpers import beta_parameters, corridor_problem

needs_pomdpsol = pytest.mark.skipif(shutil.which("pomdpsol") is None, reason="SARSOP's pomdpsol is not on PATH")

#: (corridor size, target model, horizon, time-indexed)
CASES = [(1, "optimal", 6, False), (2, "optimal", 8, True), (1, "boltzmann", 4, False),
         (1, "boltzmann", 8, True), (2, "boltzmann", 6, False), (2, "boltzmann", 6, True)]


@pytest.fixture(scope="module")
def corridors(tmp_path_factory):
    cache = {}

    def get(n: int):
        if n not in cache:
            cache[n] = corridor_problem(tmp_path_factory.mktemp("c"), n)
        return cache[n]
    return get


def export(corridors, n, target, horizon, time_indexed):
    model = compile_agr(corridors(n), "agr", horizon=horizon, target_model=target,
                        target_parameters=beta_parameters(target, 1.0))
    flat = flatten(model, time_indexed)
    buf = io.StringIO()
    write_cassandra(flat, buf)
    return flat, buf.getvalue()


def file_rewards(text: str, flat) -> dict[tuple[int, int], float]:
    """R(a, s) as the R: lines of ``text`` define it, read here line by line
    (only the two forms the writer uses; a later line overrides)."""
    S = {n: i for i, n in enumerate(flat.states)}
    A = {n: i for i, n in enumerate(flat.actions)}
    r = {(a, s): 0.0 for a in range(len(A)) for s in range(len(S))}
    for line in text.splitlines():
        if not line.startswith("R:"):
            continue
        fields = [f.strip() for f in line[2:].split(":")]
        a, s, s2 = fields[0], fields[1], fields[2]
        o, value = fields[3].split()
        assert (s2, o) == ("*", "*"), line
        for si in (range(len(S)) if s == "*" else [S[s]]):
            r[(A[a], si)] = float(value)
    return r


def expected_by_hand(flat) -> dict[tuple[int, int], float]:
    """sum_s' T(s, a, s') R(s, a, s') from the flat model's rows."""
    return {(a, s): sum(p * r for _, p, r in row)
            for a, rows in enumerate(flat.transitions) for s, row in enumerate(rows)}


@pytest.mark.parametrize("n, target, horizon, time_indexed", CASES)
def test_r_lines_hold_the_expected_reward_over_next_states(corridors, n, target, horizon, time_indexed):
    flat, text = export(corridors, n, target, horizon, time_indexed)
    from_file = file_rewards(text, flat)
    by_hand = expected_by_hand(flat)
    assert from_file.keys() == by_hand.keys()
    for key, value in by_hand.items():
        assert from_file[key] == pytest.approx(value, rel=1e-12, abs=1e-12), key
    # and our reader sees the same numbers (exactly: they are the file's)
    back = parse_pomdp(text)
    assert {(a, s): r for a, row in enumerate(back.expected_rewards()) for s, r in enumerate(row)} == from_file


def test_the_boltzmann_target_makes_rewards_depend_on_the_next_state(corridors):
    # what makes the expectation matter: some rows pay different rewards
    # for different next states, and the file pays their mean
    flat, text = export(corridors, 1, "boltzmann", 8, True)
    mixed = [(a, s) for a, rows in enumerate(flat.transitions) for s, row in enumerate(rows)
             if len({r for _, p, r in row if p > 0}) > 1]
    assert mixed
    rewards, by_hand = file_rewards(text, flat), expected_by_hand(flat)
    for a, s in mixed:
        row = flat.transitions[a][s]
        assert min(r for _, _, r in row) < rewards[(a, s)] < max(r for _, _, r in row)
        assert rewards[(a, s)] == pytest.approx(by_hand[(a, s)], rel=1e-12)


@pytest.mark.parametrize("n, target, horizon, time_indexed", CASES)
def test_at_most_one_default_per_action_then_the_states_that_differ(corridors, n, target, horizon, time_indexed):
    flat, text = export(corridors, n, target, horizon, time_indexed)
    lines = [[f.strip() for f in line[2:].split(":")] for line in text.splitlines() if line.startswith("R:")]
    na, ns = len(flat.actions), len(flat.states)
    rewards = file_rewards(text, flat)
    # per action: the wildcard line (if any) first, then each state once
    by_action: dict[str, list[str]] = {}
    for action, state, *_ in lines:
        assert action not in by_action or list(by_action)[-1] == action, "an action's lines are together"
        states = by_action.setdefault(action, [])
        assert state != "*" or not states, "the default comes first"
        assert state not in states
        states.append(state)
    total = 0
    for a, name in enumerate(flat.actions):
        written = by_action.get(name, [])
        default = next((float(v.split()[1]) for act, st, _, v in lines if act == name and st == "*"), 0.0)
        counts = Counter(rewards[(a, s)] for s in range(ns))
        top = max(counts.values())
        # the default is the most frequent value (ties: 0.0, else the smallest)
        tied = sorted(v for v, c in counts.items() if c == top)
        assert default == (0.0 if 0.0 in tied else tied[0])
        # ... written unless 0.0, and then exactly the states that differ
        assert ("*" in written) == (default != 0.0)
        differ = [flat.states[s] for s in range(ns) if rewards[(a, s)] != default]
        assert [st for st in written if st != "*"] == differ
        total += ns - top
    assert len(lines) <= na + total
    # a stochastic export is far below one line per (a, s, s')
    if target == "boltzmann":
        transitions = sum(1 for rows in flat.transitions for row in rows for _, _, r in row if r)
        assert len(lines) < transitions / 2


@pytest.mark.parametrize("n, target, horizon, time_indexed", CASES)
def test_read_back_has_the_flat_models_values(corridors, n, target, horizon, time_indexed):
    flat, text = export(corridors, n, target, horizon, time_indexed)
    back = parse_pomdp(text)
    general = parse_pomdp(text, vectorised=False)
    assert back.transitions == general.transitions and back.emissions == general.emissions
    assert back.expected_rewards() == flat.expected_rewards()
    for h in range(1, horizon + 1):
        assert optimal_value(back, h) == pytest.approx(optimal_value(flat, h), rel=1e-12, abs=1e-9), h
    # a fixed policy that moves through every kind of reward: cycle the actions
    cycle = lambda b, k: k % len(flat.actions)  # noqa: E731
    assert policy_value(back, horizon, cycle) == pytest.approx(policy_value(flat, horizon, cycle),
                                                               rel=1e-12, abs=1e-9)


@needs_pomdpsol
@pytest.mark.parametrize("suffix", [".pomdp", ".pomdpx"])
def test_sarsop_brackets_the_exact_value_of_a_boltzmann_export(tmp_path, corridors, suffix):
    model = compile_agr(corridors(1), "agr", horizon=8, target_model="boltzmann", target_parameters={"beta": 1.0})
    flat = flatten(model, time_indexed=True)
    path = tmp_path / f"boltzmann{suffix}"
    (write_cassandra if suffix == ".pomdp" else write_pomdpx)(flat, path)
    exact = optimal_value(flat, 8)
    if suffix == ".pomdp":  # what our reader makes of the file has the same value
        assert optimal_value(parse_pomdp(path.read_text()), 8) == pytest.approx(exact, rel=1e-12)
    res = run_sarsop(path, timeout=60)
    tol = 1e-5 * abs(exact) + 1e-3  # pomdpsol prints 6 significant digits
    assert res.lower - tol <= exact <= res.upper + tol
    assert res.upper - res.lower <= 1e-2
