"""Fact landmarks of the relaxed planning graph (label propagation).

Checked three ways: against landmarks and orderings derived by hand on small
tasks; against brute force on the relaxation (q is a landmark of p iff p is
relaxed-unreachable once q is removed from the initial state and from every
add effect); and against the real state space (every plan passes q strictly
before p first holds: no path from the initial state reaches p through
states where q never held)."""

from __future__ import annotations

from collections import deque

import pytest

from agr_plan.recognize.landmarks import landmark_labels, relax
from agr_plan.task.ground import ground
from agr_plan.task.task import bits
from tests.recognize.builders import blocks_instance, grid_instance, keys_instance, line_instance


def task_of(inst, obs=()):
    rp = inst.load(inst.write_obs(list(obs)))
    return ground(rp.problem)


def names(task, mask):
    return {task.atoms[i] for i in bits(mask)}


def label(task, labels, atom):
    return names(task, labels.of(task.index[atom]))


def test_keys_landmarks_by_hand(tmp_path):
    # one key, in r1: entering r3 needs the door open, which needs the key, taken in r1
    task = task_of(keys_instance(tmp_path, {"k1": "r1"}, ["(at r3)"]))
    labels = landmark_labels(len(task.atoms), task.target_operators, task.init)
    assert label(task, labels, "(at r3)") == {"(at r3)", "(at r2)", "(at r1)", "(open)", "(have k1)",
                                             "(key-at k1 r1)"}
    assert label(task, labels, "(open)") == {"(open)", "(at r2)", "(at r1)", "(have k1)", "(key-at k1 r1)"}
    assert label(task, labels, "(at r2)") == {"(at r2)", "(at r1)"}
    assert label(task, labels, "(at r1)") == {"(at r1)"}  # initial facts are their own only landmark
    # orderings: have k1 before open before at r3, at r2 before open
    L = labels.of(task.index["(at r3)"])
    order = {(task.atoms[a], task.atoms[b]) for a, b in labels.orderings(L)}
    assert {("(have k1)", "(open)"), ("(open)", "(at r3)"), ("(at r2)", "(open)"),
            ("(have k1)", "(at r3)")} <= order
    assert ("(open)", "(have k1)") not in order and ("(at r3)", "(open)") not in order


def test_keys_two_keys_make_neither_a_landmark(tmp_path):
    # a key in r1 and a key in r2: the door needs one of them, so neither is a landmark
    task = task_of(keys_instance(tmp_path, {"k1": "r1", "k2": "r2"}, ["(at r3)"]))
    labels = landmark_labels(len(task.atoms), task.target_operators, task.init)
    assert label(task, labels, "(open)") == {"(open)", "(at r2)", "(at r1)"}
    assert label(task, labels, "(at r3)") == {"(at r3)", "(open)", "(at r2)", "(at r1)"}
    assert label(task, labels, "(have k2)") == {"(have k2)", "(at r2)", "(at r1)", "(key-at k2 r2)"}


def test_line_landmarks_by_hand(tmp_path):
    task = task_of(line_instance(tmp_path, 5, 2, ["(at c0)"]))
    labels = landmark_labels(len(task.atoms), task.target_operators, task.init)
    assert label(task, labels, "(at c4)") == {"(at c4)", "(at c3)", "(at c2)"}
    assert label(task, labels, "(at c3)") == {"(at c3)", "(at c2)"}  # c3 is also reached back from c4
    assert label(task, labels, "(visited c4)") == {"(visited c4)", "(at c3)", "(at c2)"}
    assert label(task, labels, "(at c0)") == {"(at c0)", "(at c1)", "(at c2)"}


def unreachable_without(task, q: int) -> set[int]:
    """Brute force on the relaxation: the atoms a relaxed plan reaches from
    the initial state minus q with q removed from every add effect."""
    ops = relax(task.target_operators)
    reached = task.init & ~(1 << q)
    changed = True
    while changed:
        changed = False
        for r in ops:
            if reached & r.pre == r.pre and (r.add & ~(1 << q)) & ~reached:
                reached |= r.add & ~(1 << q)
                changed = True
    every = (1 << len(task.atoms)) - 1
    return set(bits(every & ~reached))


def tasks(tmp_path):
    yield task_of(keys_instance(tmp_path / "k1", {"k1": "r1"}, ["(at r3)"]))
    yield task_of(keys_instance(tmp_path / "k2", {"k1": "r1", "k2": "r2"}, ["(at r3)"]))
    yield task_of(line_instance(tmp_path / "line", 6, 2, ["(at c0)"]))
    yield task_of(blocks_instance(tmp_path / "blocks"))
    yield task_of(grid_instance(tmp_path / "grid"))


def test_labels_are_exactly_the_relaxed_causal_landmarks(tmp_path):
    for task in tasks(tmp_path):
        labels = landmark_labels(len(task.atoms), task.target_operators, task.init)
        n = len(task.atoms)
        for q in range(n):
            lost = unreachable_without(task, q)
            for p in range(n):
                if p == q or not labels.reachable(p):
                    continue
                assert (labels.of(p) >> q & 1) == (p in lost), (task.atoms[q], task.atoms[p])


def real_successors(task, s: int):
    for op in task.target_operators:
        if op.precondition.holds(s):
            yield op.apply(s)


def test_natural_orderings_hold_on_every_real_plan(tmp_path):
    """q <_n p for q in L(p) - {p}: no path reaches a state with p from
    states that never had q (q true in the initial state satisfies it)."""
    for task in tasks(tmp_path):
        labels = landmark_labels(len(task.atoms), task.target_operators, task.init)
        for p in range(len(task.atoms)):
            if not labels.reachable(p) or task.init >> p & 1:
                continue
            for q in bits(labels.of(p) & ~(1 << p)):
                if task.init >> q & 1:
                    continue
                seen, todo = {task.init}, deque([task.init])
                while todo:
                    s = todo.popleft()
                    for t in real_successors(task, s):
                        assert not t >> p & 1, f"{task.atoms[p]} reached before {task.atoms[q]} was ever true"
                        if not t >> q & 1 and t not in seen:
                            seen.add(t)
                            todo.append(t)


def test_unreachable_atoms_have_no_label(tmp_path):
    # without the take actions no key is ever held: the door never opens
    task = task_of(keys_instance(tmp_path, {"k1": "r1"}, ["(at r3)"]))
    ops = [op for op in task.target_operators if op.schema != "take"]
    labels = landmark_labels(len(task.atoms), ops, task.init)
    for atom in ("(have k1)", "(open)", "(at r3)"):
        assert not labels.reachable(task.index[atom])
        with pytest.raises(ValueError):
            labels.of(task.index[atom])
    assert labels.of_goal([task.index["(at r3)"]]) is None
    assert label(task, labels, "(at r2)") == {"(at r2)", "(at r1)"}
