"""The flat export of P_AGR: what the bundled corridor's file contains (read
back with our own reader), names and index maps, time-indexed structure,
observer preconditions, the state limit, the probability checks, and the
.pomdpx file (read here with ElementTree, independently of our writer)."""

from __future__ import annotations

import dataclasses
import io
import xml.etree.ElementTree as ET

import pytest

from agr_plan.compile import compile_agr
from agr_plan.errors import ExportError
from agr_plan.pomdp.cassandra import format_number, write_cassandra
from agr_plan.pomdp.flat import END, flatten
from agr_plan.pomdp.pomdpx import write_pomdpx
from agr_plan.pomdp.reader import parse_pomdp
from tests.helpers import action_by_name, corridor_problem, load_bundled, load_files, positions
from tests.pomdp.pomdp_cases import GATED

N_POSITIONS = 21  # the bundled corridor: positions -10..10


@pytest.fixture(scope="module")
def corridor():
    return load_bundled("corridor")


@pytest.fixture(scope="module")
def exported(corridor):
    model = compile_agr(corridor, "agr")
    flat = flatten(model)
    buf = io.StringIO()
    maps = write_cassandra(flat, buf)
    return model, flat, maps, buf.getvalue()


def test_bundled_corridor_read_back_has_the_papers_actions_and_observations(exported):
    model, _, _, text = exported
    p = parse_pomdp(text, "corridor.pomdp")
    assert len(p.actions) == 24
    # 21 positions seen by observe, "passed" (every atom false), nothing sensed
    assert len(p.observations) == 23
    assert {f"o_at_{q}" for q in positions(10)} | {"o_nothing", "o_none"} == set(p.observations)
    assert p.discount == 0.95
    # the start: the target at p0, one hypothesis per goal door, uniform
    assert len(p.start) == N_POSITIONS
    assert sum(q for _, q in p.start) == pytest.approx(1.0)
    for s, q in p.start:
        assert q == pytest.approx(1 / N_POSITIONS)
        assert p.states[s].endswith("_at_p0")
    assert sorted(p.states[s].split("_")[0] for s, _ in p.start) == sorted(f"g{i}" for i in range(N_POSITIONS))
    # hypotheses reachable under any policy: per goal door d, the positions
    # between p0 and d, plus "passed" (the optimal target walks straight)
    assert len(p.states) == sum(abs(d) + 1 + 1 for d in range(-10, 11))
    assert sorted(p.actions) == sorted(a.name[1:-1].replace(" ", "_") for a in model.actions)


def test_index_maps_point_back_to_the_model(exported):
    model, flat, maps, _ = exported
    assert set(maps.actions) == {a.index for a in model.actions}
    for a in model.actions:
        assert flat.actions[maps.actions[a.index]] == a.name[1:-1].replace(" ", "_")
    for g, s, _ in model.initial_belief().entries:
        i = maps.states[(g, s)]
        assert flat.states[i] == f"g{g}_at_p0"
    # every observation of every transition has an index, with its name
    observe = action_by_name(model, "(observe)")
    g, s, _ = model.initial_belief().entries[0]
    (tr,) = model.transitions(s, g, observe)
    o = maps.observations[tr.observation]
    assert flat.observations[o] == "o_" + model.observation_label(tr.observation)[1:-1].replace(" ", "_")
    # names are unique and the state order follows the sorted keys
    assert len(set(flat.states)) == len(flat.states)
    assert list(flat.state_keys) == sorted(flat.state_keys)


def test_transitions_rewards_and_observations_of_one_hypothesis(exported):
    model, flat, maps, _ = exported
    goal = list(model.task.goal_names).index("(passed p1)")
    s0 = next(s for g, s, _ in model.initial_belief().entries if g == goal)
    work = maps.actions[action_by_name(model, "(work)").index]
    door = maps.actions[action_by_name(model, "(open-door p1)").index]
    observe = maps.actions[action_by_name(model, "(observe)").index]
    i = maps.states[(goal, s0)]
    ((j, q, r),) = flat.transitions[work][i]
    assert (flat.states[j], q, r) == (f"g{goal}_at_p1", 1.0, 10.0)
    # opening the goal door while the target stands there: -100 + 200
    ((k, q, r),) = flat.transitions[door][j]
    assert q == 1.0 and r == 100.0 and "goal-met" in flat.states[k]
    # observations depend on (action, next state) only
    assert flat.observations[flat.emissions[observe][j][0][0]] == "o_at_p1"
    assert flat.observations[flat.emissions[work][j][0][0]] == "o_none"
    assert flat.observations[flat.emissions[observe][k][0][0]] == "o_nothing"


def test_time_indexed_export_layers_states_and_ends_absorbing(corridor):
    model = compile_agr(corridor, "agr", horizon=5)
    flat = flatten(model, time_indexed=True)
    p = parse_pomdp(io_text(flat))
    end = p.states.index("end")
    assert flat.state_keys[end] == END and end == len(p.states) - 1
    assert all(name.startswith(f"t{k[0]}_") for name, k in zip(p.states, flat.state_keys) if k != END)
    # nothing sensed, all false, the positions within 4 steps of p0, end
    assert p.observations[-1] == "end" and len(p.observations) == 2 + 9 + 1
    for a in range(len(p.actions)):
        assert p.transitions[a][end] == ((end, 1.0, 0.0),)
        assert p.emissions[a][end] == ((len(p.observations) - 1, 1.0),)
        for s, k in enumerate(flat.state_keys):
            if k == END:
                continue
            for s2, _, _ in p.transitions[a][s]:
                k2 = flat.state_keys[s2]
                assert k2 == END if k[0] == 4 else k2[0] == k[0] + 1
    assert {flat.state_keys[s][0] for s, _ in p.start} == {0}
    # horizon 0: only the end state
    zero = flatten(compile_agr(corridor, "agr", horizon=0), time_indexed=True)
    assert zero.states == ("end",) and zero.start == ((0, 1.0),)


def io_text(flat) -> str:
    buf = io.StringIO()
    write_cassandra(flat, buf)
    return buf.getvalue()


def test_inapplicable_actions_are_penalised_self_loops(tmp_path):
    model = compile_agr(load_files(tmp_path / "gated", GATED), "agr", horizon=4)
    look = action_by_name(model, "(look)")
    prepare = action_by_name(model, "(prepare)")
    ready = model.task.index["(ready)"]
    for time_indexed in (False, True):
        flat = flatten(model, time_indexed)
        assert flat.inapplicable_reward is not None and flat.inapplicable_reward <= -1000.0
        assert any("precondition" in c for c in flat.comments)
        p = parse_pomdp(io_text(flat))  # every action defined in every state
        loops = 0
        for s, key in enumerate(flat.state_keys):
            if key == END:
                continue
            has_ready = bool(key[-1] >> ready & 1)
            blocked = prepare if has_ready else look
            (row,) = p.transitions[blocked.index][s]
            target = s if not time_indexed else p.states.index("end")
            assert row == (target, 1.0, flat.inapplicable_reward)
            loops += 1
        assert loops == len(flat.state_keys) - time_indexed
    # the corridor has no preconditions: no penalty in its exports
    assert flatten(compile_agr(load_bundled("corridor"), "agr")).inapplicable_reward is None


def test_state_limit_names_the_bound(corridor):
    model = compile_agr(corridor, "agr")
    with pytest.raises(ExportError, match="state limit of 100 flat states"):
        flatten(model, max_states=100)
    with pytest.raises(ExportError, match="time-indexed.*state limit of 1000"):
        flatten(model, time_indexed=True, max_states=1000)
    assert len(flatten(model, max_states=152).states) == 152


def test_writer_refuses_rows_that_do_not_sum_to_one(exported):
    _, flat, _, _ = exported
    rows = list(flat.transitions[0])
    (s2, q, r), = rows[3]
    rows[3] = ((s2, q * 0.9, r),)
    broken = dataclasses.replace(flat, transitions=(tuple(rows),) + flat.transitions[1:])
    with pytest.raises(ExportError, match=r"T\(idle, .*sum to 0.9"):
        write_cassandra(broken, io.StringIO())
    with pytest.raises(ExportError, match="sum to"):
        write_pomdpx(broken, io.StringIO())
    erows = list(flat.emissions[1])
    erows[0] = ((erows[0][0][0], 0.5), (erows[0][0][0] + 1, 0.25))
    broken = dataclasses.replace(flat, emissions=(flat.emissions[0], tuple(erows)) + flat.emissions[2:])
    with pytest.raises(ExportError, match=r"O\(observe, .*sum to 0.75"):
        write_cassandra(broken, io.StringIO())
    bad_name = dataclasses.replace(flat, actions=("idle", "T") + flat.actions[2:])
    with pytest.raises(ExportError, match="not a valid POMDP mnemonic"):
        write_cassandra(bad_name, io.StringIO())


def test_unwritable_paths_are_export_errors(exported, tmp_path):
    _, flat, _, _ = exported
    for writer in (write_cassandra, write_pomdpx):
        with pytest.raises(ExportError, match="cannot write"):
            writer(flat, tmp_path / "no" / "such" / "dir" / "x.pomdp")


def test_pomdpx_rewards_depending_on_the_next_state_are_their_expectations(tmp_path):
    # parents (action, state_0) only: SARSOP's POMDPX loader allocates a row
    # per (a, s, s') otherwise
    model = compile_agr(corridor_problem(tmp_path, 1), "agr", horizon=4, target_model="boltzmann")
    flat = flatten(model)
    assert any(len({r for _, p, r in row if p > 0}) > 1 for rows in flat.transitions for row in rows)
    buf = io.StringIO()
    write_pomdpx(flat, buf)
    func = ET.fromstring(buf.getvalue().encode("ISO-8859-1")).find("RewardFunction").find("Func")
    assert func.findtext("Parent").split() == ["action", "state_0"]
    S = {n: i for i, n in enumerate(flat.states)}
    A = {n: i for i, n in enumerate(flat.actions)}
    R = {(A[a], S[s]): float(e.findtext("ValueTable"))
         for e in func.iter("Entry") for a, s in [e.findtext("Instance").split()]}
    by_hand = {(a, s): sum(p * r for _, p, r in row)
               for a, rows in enumerate(flat.transitions) for s, row in enumerate(rows)}
    assert R.keys() == {k for k, v in by_hand.items() if v}
    for key, value in R.items():
        assert value == pytest.approx(by_hand[key], rel=1e-12)


def test_numbers_are_decimal_literals_that_read_back_exactly():
    for x in (1.0, 0.0, -2.0, 1 / 21, 1e-6, 2.5e-17, 1e16, -1000000.0, 0.1 + 0.2):
        s = format_number(x)
        assert "e" not in s and "." in s and float(s) == x


def test_pomdpx_holds_the_same_model(exported):
    _, flat, _, _ = exported
    buf = io.StringIO()
    maps = write_pomdpx(flat, buf)
    assert maps == flat.index_maps()
    root = ET.fromstring(buf.getvalue().encode("ISO-8859-1"))
    assert float(root.findtext("Discount")) == 0.95
    var = root.find("Variable")
    states = var.find("StateVar").findtext("ValueEnum").split()
    actions = var.find("ActionVar").findtext("ValueEnum").split()
    observations = var.find("ObsVar").findtext("ValueEnum").split()
    assert (tuple(states), tuple(actions), tuple(observations)) == (flat.states, flat.actions, flat.observations)
    start = [float(x) for x in root.find("InitialStateBelief").find("CondProb").find(".//ProbTable").text.split()]
    assert {i: q for i, q in enumerate(start) if q} == dict(flat.start)
    S = {n: i for i, n in enumerate(states)}
    A = {n: i for i, n in enumerate(actions)}
    O = {n: i for i, n in enumerate(observations)}

    def entries(section: str, tag: str):
        for e in root.find(section).iter("Entry"):
            yield e.findtext("Instance").split(), float(e.findtext(tag))

    T = {(A[a], S[s], S[s2]): q for (a, s, s2), q in entries("StateTransitionFunction", "ProbTable")}
    assert T == {(a, s, s2): q for a, rows in enumerate(flat.transitions) for s, row in enumerate(rows)
                 for s2, q, _ in row}
    Z = {(A[a], S[s2], O[o]): q for (a, s2, o), q in entries("ObsFunction", "ProbTable")}
    assert Z == {(a, s2, o): q for a, rows in enumerate(flat.emissions) for s2, row in enumerate(rows)
                 for o, q in row}
    # the corridor's rewards depend on (s, a) only: parents action state_0
    assert root.find("RewardFunction").find("Func").findtext("Parent").split() == ["action", "state_0"]
    R = {(A[a], S[s]): r for (a, s), r in entries("RewardFunction", "ValueTable")}
    expected = {(a, s): r for a, rows in enumerate(flat.expected_rewards()) for s, r in enumerate(rows) if r}
    assert R == expected


@pytest.mark.parametrize("time_indexed", [True, False])
def test_every_probability_is_one_at_most_and_rows_sum_to_one(time_indexed):
    """SARSOP refuses a file with a probability above 1 ("Bad probability").
    The kitchen with a Boltzmann target at horizon 5 sums the target's move
    probabilities into one `end` entry (time-indexed) and into states reached
    by several moves; a sum of floats may round above 1.  Every entry the
    writer emits lies in (0, 1], every row sums to 1 within 1e-12, and a row
    whose whole mass goes to `end` is exactly 1."""
    m = compile_agr(load_bundled("kitchen"), target_model="boltzmann", target_parameters={"beta": 1.0}, horizon=5)
    flat = flatten(m, time_indexed)
    buf = io.StringIO()
    write_cassandra(flat, buf)
    probs = [float(line.split()[-1]) for line in buf.getvalue().splitlines() if line[:2] in ("T:", "O:")]
    assert probs and all(0.0 < q <= 1.0 for q in probs)
    end = flat.states.index("end") if time_indexed else None
    for rows in flat.transitions:
        for row in rows:
            assert abs(sum(q for _, q, _ in row) - 1.0) <= 1e-12
            assert all(0.0 < q <= 1.0 for _, q, _ in row)
            if len(row) == 1 and row[0][0] == end:
                assert row[0][1] == 1.0
