"""The .pomdp reader on hand-written files (every shortcut of the format) and
the exact evaluator on the tiger problem, whose finite-horizon values are
worked out by hand below."""

from __future__ import annotations

import io
import re

import pytest

from agr_plan.pomdp import reader
from agr_plan.pomdp.cassandra import write_cassandra
from agr_plan.pomdp.evaluate import optimal_value, policy_value
from agr_plan.pomdp.flat import flatten
from agr_plan.pomdp.reader import PomdpFileError, parse_pomdp, read_pomdp
from tests.helpers import compile_corridor
from tests.pomdp.pomdp_cases import TIGER, TIGER_EXPLICIT

LISTEN, OPEN_LEFT, OPEN_RIGHT = 0, 1, 2
LEFT, RIGHT = 0, 1


def table(p):
    """(transitions with rewards, emissions) as plain dicts for comparison."""
    t = {(a, s, s2): (pytest.approx(q), pytest.approx(r))
         for a, rows in enumerate(p.transitions) for s, row in enumerate(rows) for s2, q, r in row}
    o = {(a, s2, z): pytest.approx(q)
         for a, rows in enumerate(p.emissions) for s2, row in enumerate(rows) for z, q in row}
    return t, o


def test_tiger_shortcuts_read_as_their_definition():
    p = parse_pomdp(TIGER, "tiger.pomdp")
    assert p.states == ("tiger-left", "tiger-right")
    assert p.actions == ("listen", "open-left", "open-right")
    assert p.observations == ("hear-left", "hear-right")
    assert p.discount == 0.95
    assert p.start == ((0, 0.5), (1, 0.5))
    # identity for listen, uniform reset after opening a door
    assert p.transitions[LISTEN] == (((0, 1.0, -1.0),), ((1, 1.0, -1.0),))
    for a in (OPEN_LEFT, OPEN_RIGHT):
        for s in (LEFT, RIGHT):
            assert [(s2, q) for s2, q, _ in p.transitions[a][s]] == [(0, 0.5), (1, 0.5)]
    assert p.emissions[LISTEN] == (((0, 0.85), (1, 0.15)), ((0, 0.15), (1, 0.85)))
    assert p.emissions[OPEN_LEFT] == p.emissions[OPEN_RIGHT] == (((0, 0.5), (1, 0.5)),) * 2
    # the later, more specific reward line overrides the wildcard one
    assert p.expected_rewards() == ((-1.0, -1.0), (-100.0, 10.0), (10.0, -100.0))


def test_explicit_tiger_with_indices_rows_matrices_and_cost_is_the_same_model():
    short, explicit = parse_pomdp(TIGER), parse_pomdp(TIGER_EXPLICIT)
    assert explicit.observations == ("0", "1")
    assert explicit.start == short.start
    assert table(explicit) == table(short)
    assert explicit.expected_rewards() == short.expected_rewards()


def v1(p_left: float) -> float:
    """Best one-step value of the tiger at P(tiger-left) = p_left."""
    return max(-1.0, -100 * p_left + 10 * (1 - p_left), 10 * p_left - 100 * (1 - p_left))


def test_tiger_values_for_one_two_and_three_steps_by_hand():
    p = parse_pomdp(TIGER)
    g = 0.95
    # H = 1: listening (-1) beats opening at even odds (-45)
    assert optimal_value(p, 1) == pytest.approx(-1.0)
    assert v1(0.5) == -1.0
    # H = 2: one observation never makes opening worth it (at 0.85: -6.5 < -1)
    assert optimal_value(p, 2) == pytest.approx(-1 - g)
    # H = 3: after hearing the same side twice (P = 0.745), open the other
    # door: 0.85^2 * 10 - 0.15^2 * 100 = 4.975; mixed signals (P = 0.255)
    # leave even odds, worth -1.  Listening twice first: -1 + g (-1 + g (...)).
    v2_at_085 = -1 + g * (0.85 ** 2 * 10 - 0.15 ** 2 * 100 + 2 * 0.85 * 0.15 * v1(0.5))
    assert optimal_value(p, 3) == pytest.approx(-1 + g * v2_at_085)
    assert optimal_value(p, 3) == pytest.approx(2.3098)
    for h in range(5):
        assert optimal_value(p, h, prune=False) == pytest.approx(optimal_value(p, h))
    # a fixed policy: always listen
    assert policy_value(p, 3, lambda b, k: LISTEN) == pytest.approx(-1 - g - g * g)
    # from a known state: open the other door at once
    assert optimal_value(p, 1, start=((LEFT, 1.0),)) == pytest.approx(10.0)


def test_written_back_and_read_again_it_is_the_same_model():
    p = parse_pomdp(TIGER)
    buf = io.StringIO()
    maps = write_cassandra(p, buf)
    assert maps.states == {"tiger-left": 0, "tiger-right": 1}
    again = parse_pomdp(buf.getvalue())
    assert (again.states, again.actions, again.observations) == (p.states, p.actions, p.observations)
    assert again.transitions == p.transitions and again.emissions == p.emissions and again.start == p.start


SMALL = """\
discount: 0.9
values: reward
states: s0 s1 s2
actions: a
observations: o
{start}
T: a identity
O: a : * : o 1.0
"""


@pytest.mark.parametrize("start, belief", [
    ("", {0: 1 / 3, 1: 1 / 3, 2: 1 / 3}),
    ("start: uniform", {0: 1 / 3, 1: 1 / 3, 2: 1 / 3}),
    ("start: 0.2 0.3 0.5", {0: 0.2, 1: 0.3, 2: 0.5}),
    ("start: 0 1 0", {1: 1.0}),
    ("start: s1", {1: 1.0}),
    ("start: 2", {2: 1.0}),
    ("start include: s0 s2", {0: 0.5, 2: 0.5}),
    ("start include: 0 1", {0: 0.5, 1: 0.5}),
    ("start exclude: s1", {0: 0.5, 2: 0.5}),
    ("start exclude: 0\n  2", {1: 1.0}),
])
def test_start_forms(start, belief):
    p = parse_pomdp(SMALL.format(start=start))
    assert dict(p.start) == pytest.approx(belief)


def test_count_form_names_and_comments_anywhere():
    text = "discount: 0.5 # half\nvalues: reward\nstates: 2\nactions: 1\nobservations: 1\n" \
           "T: 0 : * : 1 1.0 # always to 1\nO: * : * : * 1.0\nR: 0 : 0 : * : * 4\n"
    p = parse_pomdp(text)
    assert p.states == ("0", "1") and p.actions == ("0",)
    assert p.start == ((0, 0.5), (1, 0.5))
    assert optimal_value(p, 2) == pytest.approx(0.5 * 4)


def test_wildcard_entries_then_exceptions_last_wins():
    text = SMALL.format(start="start: s0") + "T: a : * : * 0.0\nT: a : * : s2 1.0\nT: a : s2 : s0 1.0\n" \
        "T: a : s2 : s2 0.0\nR: a : * : * : * 1\nR: a : s2 : s0 : o 7\n"
    p = parse_pomdp(text)
    assert [[(s2, q) for s2, q, _ in row] for row in p.transitions[0]] == [[(2, 1.0)], [(2, 1.0)], [(0, 1.0)]]
    assert p.expected_rewards() == ((1.0, 1.0, 7.0),)


@pytest.mark.parametrize("text, message, line", [
    (SMALL.format(start="") + "T: a : s9 : s0 1.0\n", "unknown state 's9'", 9),
    (SMALL.format(start="") + "T: a : s0 : s1 0.5\n", "sum to", None),
    (SMALL.format(start="") + "T: b : s0 : s1 0.5\n", "unknown action 'b'", 9),
    (SMALL.format(start="") + "T: 1 : s0 : s1 0.5\n", "action index 1 out of range", 9),
    (SMALL.format(start="") + "O: a\n1.0 1.0\n", "unexpected end of file", None),
    (SMALL.format(start="") + "discount: 0.5\n", "must come before", 9),
    (SMALL.format(start="") + "X: a\n", "expected T:, O: or R:", 9),
    (SMALL.format(start="start: 0.5 0.5 0.5"), "start belief", None),
    ("discount: 0.9\nvalues: reward\nstates: s0\nactions: a\n", "no 'observations:' line", None),
    ("discount: 0.9\nvalues: money\n", "expected reward or cost", 2),
    ("discount: 0.9\nstates: 1st\n", "not a mnemonic", 2),
])
def test_errors_name_the_problem_and_the_line(text, message, line):
    with pytest.raises(PomdpFileError) as e:
        parse_pomdp(text, "bad.pomdp")
    assert message in str(e.value)
    assert str(e.value).startswith("bad.pomdp")
    if line is not None:
        assert e.value.location.line == line


def test_unchecked_reading_keeps_a_broken_model(tmp_path):
    path = tmp_path / "broken.pomdp"
    path.write_text(SMALL.format(start="") + "T: a : s0 : s1 0.5\n")
    with pytest.raises(PomdpFileError):
        read_pomdp(path)
    p = read_pomdp(path, check=False)
    assert [s2 for s2, _, _ in p.transitions[0][0]] == [0, 1]
    with pytest.raises(PomdpFileError, match="cannot read"):
        read_pomdp(tmp_path / "missing.pomdp")


def same_model(a, b) -> None:
    for field in ("states", "actions", "observations", "discount", "start", "transitions", "emissions"):
        assert getattr(a, field) == getattr(b, field), field


@pytest.mark.parametrize("target", ["optimal", "boltzmann"])
@pytest.mark.parametrize("time_indexed", [False, True])
def test_the_vectorised_path_reads_exports_as_the_general_parser_does(monkeypatch, tmp_path, time_indexed, target):
    model = compile_corridor(tmp_path, 2, horizon=6, target_model=target)
    buf = io.StringIO()
    write_cassandra(flatten(model, time_indexed), buf)
    text = buf.getvalue()
    general = parse_pomdp(text, "x.pomdp", vectorised=False)
    # the vectorised path never calls the general body parser
    monkeypatch.setattr(reader._Reader, "_matrix_spec", lambda *a: pytest.fail("general path taken"))
    monkeypatch.setattr(reader._Reader, "_reward_spec", lambda *a: pytest.fail("general path taken"))
    same_model(parse_pomdp(text, "x.pomdp"), general)


OVERRIDES = """discount: 0.5
values: cost
states: a b
actions: go
observations: x y
start: 0.25 0.75
T: go : a : a 0.3
T: go : a : b 0.7
T: go : a : a 0.5   # overrides the first entry
T: go : a : b 0.5
T: go : b : b 1.0
T: go : b : a 0.0   # a zero entry is no entry
O: go : a : x 1.0
O: go : b : y 0.2
O: go : b : x 0.8
O: go : b : y 0.0
O: go : b : x 1.0
R: go : a : * : * 4.0
R: go : a : b : * 6.0  # later and more specific: wins for (a, b)
R: go : b : b : * 1.0
R: go : b : * : * 2.0  # later: wins over the explicit one
"""


def test_later_entries_override_earlier_ones_on_both_paths():
    fast, general = parse_pomdp(OVERRIDES), parse_pomdp(OVERRIDES, vectorised=False)
    same_model(fast, general)
    assert fast.transitions[0] == (((0, 0.5, -4.0), (1, 0.5, -6.0)), ((1, 1.0, -2.0),))
    assert fast.emissions[0] == (((0, 1.0),), ((0, 1.0),))


WILDCARD_REWARDS = """discount: 0.5
values: reward
states: a b c
actions: go stay
observations: x
T: go : a : b 0.5
T: go : a : c 0.5
T: go : b : c 1.0
T: go : c : c 1.0
T: stay : a : a 1.0
T: stay : b : b 1.0
T: stay : c : c 1.0
O: go : a : x 1.0
O: go : b : x 1.0
O: go : c : x 1.0
O: stay : a : x 1.0
O: stay : b : x 1.0
O: stay : c : x 1.0
R: * : * : * : * 1.0      # everything pays 1 ...
R: go : * : * : * 3.0     # ... go pays 3 (the action's default) ...
R: go : b : * : * 5.0     # ... except from b
R: go : c : * : * 0.0     # and nothing from c: a zero overrides too
R: * : a : c : * 7.0      # from a into c, under any action
R: stay : * : b : * 2.0   # stay into b
"""


def test_wildcard_reward_lines_take_the_vectorised_path_with_the_general_result(monkeypatch):
    general = parse_pomdp(WILDCARD_REWARDS, vectorised=False)
    monkeypatch.setattr(reader._Reader, "_reward_spec", lambda *a: pytest.fail("general path taken"))
    fast = parse_pomdp(WILDCARD_REWARDS)
    same_model(fast, general)
    go, stay = fast.transitions
    assert go == (((1, 0.5, 3.0), (2, 0.5, 7.0)), ((2, 1.0, 5.0),), ((2, 1.0, 0.0),))
    assert stay == (((0, 1.0, 1.0),), ((1, 1.0, 2.0),), ((2, 1.0, 1.0),))
    assert fast.expected_rewards() == ((5.0, 5.0, 0.0), (1.0, 2.0, 1.0))


@pytest.mark.parametrize("line", ["R: go : a : b : x 1.0", "R: go : a : * : x 1.0", "R: go : 0 : * : * 1.0"])
def test_reward_lines_naming_observations_or_indices_take_the_general_path(monkeypatch, line):
    text = OVERRIDES + line + "\n"
    general = parse_pomdp(text, vectorised=False)
    calls = []
    original = reader._Reader._reward_spec
    monkeypatch.setattr(reader._Reader, "_reward_spec", lambda *a: (calls.append(1), original(*a))[1])
    same_model(parse_pomdp(text), general)
    assert calls


@pytest.mark.parametrize("line", ["T: go : a : 1 1.0", "T: go : * : b 1.0", "T: go : a : b inf",
                                  "O: go : a : uniform", "T: go : a : c 1.0"])
def test_anything_else_takes_the_general_path(line):
    text = OVERRIDES + line + "\n"
    try:
        general = parse_pomdp(text, vectorised=False, check=False)
    except PomdpFileError as e:
        with pytest.raises(PomdpFileError, match=re.escape(e.message)):
            parse_pomdp(text, check=False)
        return
    same_model(parse_pomdp(text, check=False), general)


CHAIN = """discount: 1.0
values: reward
states: s
actions: stay
observations: o
T: stay : s : s 1.0
O: stay : s : o 1.0
R: stay : s : * : * 1.0
"""


def test_the_evaluators_need_no_recursion_at_long_horizons():
    import sys
    p = parse_pomdp(CHAIN)
    horizon = 5 * sys.getrecursionlimit()
    assert optimal_value(p, horizon) == pytest.approx(horizon)
    assert policy_value(p, horizon, lambda b, k: 0) == pytest.approx(horizon)
