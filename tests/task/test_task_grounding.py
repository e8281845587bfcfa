"""Grounding into the compact task (agr_plan.task).

Expected atoms and operator counts are derived by hand from the domain
definitions (corridor: 2n+1 positions; grid: 4-neighbour edges), never read
back from the grounder.
"""

from __future__ import annotations

import random

import pytest

from agr_plan.task.ground import ground
from agr_plan.task.task import bits
from tests.helpers import (bfs_distances, corridor_atoms, corridor_problem, grid_files, load_bundled,
                           load_files, positions, state_of, true_atoms)


# --------------------------------------------------------------------------- corridor


@pytest.mark.parametrize("n", [0, 1, 2, 3, 10])
def test_corridor_atoms_are_exactly_at_open_passed(tmp_path, n):
    task = ground(corridor_problem(tmp_path, n))
    assert len(task.atoms) == 3 * (2 * n + 1)
    assert set(task.atoms) == corridor_atoms(n)
    assert not any(a.startswith("(adj") for a in task.atoms), "adj is static: compiled away"
    # bit positions and names agree
    assert {name: i for i, name in enumerate(task.atoms)} == task.index
    # the target starts at 0 and nothing else holds
    assert true_atoms(task, task.init) == {"(at p0)"}


@pytest.mark.parametrize("n", [0, 1, 2, 3, 10])
def test_corridor_operator_counts(tmp_path, n):
    task = ground(corridor_problem(tmp_path, n))
    k = 2 * n + 1
    # move: one per directed edge of the path graph (2 * (k - 1)); pass: one per door
    names = sorted(op.name for op in task.target_operators)
    pos = positions(n)
    want_moves = {f"(move {pos[i]} {pos[i + 1]})" for i in range(k - 1)} | \
                 {f"(move {pos[i + 1]} {pos[i]})" for i in range(k - 1)}
    want_pass = {f"(pass {p})" for p in pos}
    assert len(task.target_operators) == 2 * (k - 1) + k
    assert set(names) == want_moves | want_pass
    # observer: idle, work, observe, open-door x k
    obs = sorted(op.name for op in task.observer_operators)
    assert len(obs) == 3 + k
    assert set(obs) == {"(idle)", "(work)", "(observe)"} | {f"(open-door {p})" for p in pos}


def test_corridor_operator_contents(tmp_path):
    task = ground(corridor_problem(tmp_path, 2))
    ops = {op.name: op for op in task.target_operators + task.observer_operators}
    at = {p: task.index[f"(at {p})"] for p in positions(2)}
    # every (at p) is observed by (observe), nothing else
    at_mask = sum(1 << i for i in at.values())
    assert ops["(observe)"].observes == at_mask
    assert all(op.observes == 0 for name, op in ops.items() if name != "(observe)")
    # rewards of the observer's actions, in any state
    for s in (0, task.init, state_of(task, ["(at m2)", "(open m2)"])):
        assert ops["(idle)"].reward(s) == 0
        assert ops["(work)"].reward(s) == 10
        assert ops["(observe)"].reward(s) == -2
        assert ops["(open-door m2)"].reward(s) == -100
    # the observer's actions are always applicable (no preconditions)
    for name in ("(idle)", "(work)", "(observe)", "(open-door p1)"):
        assert ops[name].precondition.holds(0)
    # target costs: unit (no action costs in the corridor)
    assert all(op.cost == 1.0 for op in task.target_operators)
    # the observer owns no fluent in the corridor (at/open are shared)
    assert task.observer_mask == 0


def test_corridor_operator_semantics(tmp_path):
    task = ground(corridor_problem(tmp_path, 2))
    ops = {op.name: op for op in task.target_operators + task.observer_operators}
    S = lambda *a: state_of(task, a)  # noqa: E731
    # move
    mv = ops["(move p0 p1)"]
    assert mv.precondition.holds(S("(at p0)"))
    assert not mv.precondition.holds(S("(at p1)"))
    assert mv.apply(S("(at p0)")) == S("(at p1)")
    assert mv.apply(S("(at p0)", "(open p2)")) == S("(at p1)", "(open p2)")
    # pass needs the door
    ps = ops["(pass p1)"]
    assert not ps.precondition.holds(S("(at p1)"))
    assert ps.precondition.holds(S("(at p1)", "(open p1)"))
    assert ps.apply(S("(at p1)", "(open p1)")) == S("(passed p1)", "(open p1)")
    # open-door: conditional on the target standing at the door
    od = ops["(open-door p1)"]
    assert od.apply(S("(at p1)")) == S("(at p1)", "(open p1)")
    assert od.apply(S("(at p0)")) == S("(at p0)")
    assert od.apply(S("(passed p1)")) == S("(passed p1)")
    # idle/work/observe change nothing
    for name in ("(idle)", "(work)", "(observe)"):
        for s in (S("(at p0)"), S("(at m2)", "(open m2)")):
            assert ops[name].apply(s) == s


# --------------------------------------------------------------------------- grid


def directed_edges(free: set) -> int:
    return sum(1 for (x, y) in free for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))
               if (x + dx, y + dy) in free)


def test_grid_20x20_grounds_with_one_move_per_directed_edge(tmp_path):
    files, free = grid_files(20, 20)
    task = ground(load_files(tmp_path, files))
    # 2 * (20 * 19 horizontal + 20 * 19 vertical) directed edges
    assert directed_edges(free) == 2 * 2 * 20 * 19 == 1520
    assert len(task.target_operators) == 1520
    assert {op.name for op in task.observer_operators} == {"(idle)"}
    assert set(task.atoms) == {f"(at c{x}_{y})" for x, y in free}
    assert len(task.goals) == 1 and task.goals[0].holds(state_of(task, ["(at c19_19)"]))


def _connected_walls(width: int, height: int, count: int, seed: int) -> frozenset:
    """Random walls that keep the free cells connected (checked by BFS)."""
    rng = random.Random(seed)
    cells = [(x, y) for x in range(width) for y in range(height) if (x, y) not in ((0, 0), (width - 1, height - 1))]
    rng.shuffle(cells)
    walls: set = set()
    for c in cells:
        if len(walls) >= count:
            break
        walls.add(c)
        free = {(x, y) for x in range(width) for y in range(height)} - walls
        adj = {a: [(a[0] + dx, a[1] + dy) for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))
                   if (a[0] + dx, a[1] + dy) in free] for a in free}
        if len(bfs_distances(adj, (0, 0))) != len(free):
            walls.discard(c)
    return frozenset(walls)


@pytest.mark.parametrize("seed", [1, 2])
def test_grid_12x12_with_walls(tmp_path, seed):
    walls = _connected_walls(12, 12, 30, seed)
    assert len(walls) > 20
    files, free = grid_files(12, 12, walls)
    task = ground(load_files(tmp_path, files))
    assert len(free) == 144 - len(walls)
    assert len(task.target_operators) == directed_edges(free)
    assert set(task.atoms) == {f"(at c{x}_{y})" for x, y in free}
    # every ground move is between 4-adjacent free cells
    for op in task.target_operators:
        a, b = op.args
        (ax, ay), (bx, by) = (tuple(map(int, c[1:].split("_"))) for c in (a, b))
        assert (ax, ay) in free and (bx, by) in free and abs(ax - bx) + abs(ay - by) == 1


# --------------------------------------------------------------------------- apply semantics

SEM_DOMAIN = """(define (domain sem-target)
  (:requirements :strips)
  (:predicates (done))
  (:action finish :parameters () :effect (done)))
(define (problem sem-start) (:domain sem-target) (:init))
"""

SEM_OBSERVER = """(define (domain sem-observer)
  (:requirements :strips :typing :negative-preconditions :conditional-effects :quantified-preconditions)
  (:types item)
  (:predicates (a) (b) (c) (d) (has ?x - item))
  (:functions (reward))
  ; conditions read the state before the action: flip toggles a
  (:action flip :parameters ()
    :effect (and (when (a) (not (a))) (when (not (a)) (a))))
  ; a -> b and b -> a at once: {a} -> {b}, {b} -> {a}, {a, b} -> {a, b}
  (:action swap :parameters ()
    :effect (and (when (a) (and (not (a)) (b))) (when (b) (and (not (b)) (a)))))
  ; delete before add: c ends up true
  (:action readd :parameters ()
    :effect (and (not (c)) (c)))
  ; no chaining inside one step: from {a} only c is added, not d
  (:action chain :parameters ()
    :effect (and (when (a) (c)) (when (c) (d))))
  ; deletes only what held: d is removed when c held before
  (:action consume :parameters ()
    :precondition (not (b))
    :effect (and (when (c) (and (not (c)) (not (d)))) (increase (reward) 1)))
  ; quantified effect
  (:action drop-all :parameters ()
    :effect (forall (?x - item) (when (has ?x) (and (not (has ?x)) (a)))))
  (:action pick :parameters (?x - item)
    :effect (has ?x))
  ; conditional reward, evaluated in the old state
  (:action cash :parameters ()
    :effect (and (when (a) (increase (reward) 5)) (decrease (reward) 1) (not (a)))))
(define (problem sem-observer-task)
  (:domain sem-observer)
  (:objects i1 i2 - item)
  (:init (a))
  (:metric maximize (reward)))
"""


@pytest.fixture(scope="module")
def sem_task(tmp_path_factory):
    d = tmp_path_factory.mktemp("sem")
    return ground(load_files(d, {"domain.pddl": SEM_DOMAIN, "observer.pddl": SEM_OBSERVER,
                                 "goals.txt": "(done)\n"}))


def test_semantics_atoms(sem_task):
    assert set(sem_task.atoms) == {"(a)", "(b)", "(c)", "(d)", "(has i1)", "(has i2)", "(done)"}
    # predicates declared only in the observer's file are the observer's own
    own = {a for i, a in enumerate(sem_task.atoms) if sem_task.observer_mask >> i & 1}
    assert own == {"(a)", "(b)", "(c)", "(d)", "(has i1)", "(has i2)"}
    assert true_atoms(sem_task, sem_task.init) == {"(a)"}


def test_conditions_read_the_old_state(sem_task):
    t = sem_task
    ops = {op.name: op for op in t.observer_operators}
    S = lambda *a: state_of(t, a)  # noqa: E731
    flip, swap, chain = ops["(flip)"], ops["(swap)"], ops["(chain)"]
    assert flip.apply(S("(a)")) == S()
    assert flip.apply(S()) == S("(a)")
    assert flip.apply(flip.apply(S("(a)", "(d)"))) == S("(a)", "(d)")
    assert swap.apply(S("(a)")) == S("(b)")
    assert swap.apply(S("(b)")) == S("(a)")
    assert swap.apply(S("(a)", "(b)")) == S("(a)", "(b)")  # both delete and re-add: adds win
    assert swap.apply(S("(c)")) == S("(c)")
    assert chain.apply(S("(a)")) == S("(a)", "(c)")
    assert chain.apply(S("(a)", "(c)")) == S("(a)", "(c)", "(d)")


def test_delete_before_add(sem_task):
    t = sem_task
    ops = {op.name: op for op in t.observer_operators}
    S = lambda *a: state_of(t, a)  # noqa: E731
    readd = ops["(readd)"]
    assert readd.apply(S()) == S("(c)")
    assert readd.apply(S("(c)", "(a)")) == S("(c)", "(a)")


def test_preconditions_and_quantified_effects(sem_task):
    t = sem_task
    ops = {op.name: op for op in t.observer_operators}
    S = lambda *a: state_of(t, a)  # noqa: E731
    consume = ops["(consume)"]
    assert consume.precondition.holds(S("(c)"))
    assert not consume.precondition.holds(S("(b)", "(c)"))
    assert consume.apply(S("(c)", "(d)")) == S()
    assert consume.apply(S("(d)")) == S("(d)")
    drop = ops["(drop-all)"]
    assert drop.apply(S("(has i1)", "(has i2)")) == S("(a)")
    assert drop.apply(S("(has i2)", "(b)")) == S("(a)", "(b)")
    assert drop.apply(S("(b)")) == S("(b)")
    assert ops["(pick i1)"].apply(S()) == S("(has i1)")
    assert {op.name for op in t.observer_operators if op.schema == "pick"} == {"(pick i1)", "(pick i2)"}


def test_conditional_rewards_read_the_old_state(sem_task):
    t = sem_task
    ops = {op.name: op for op in t.observer_operators}
    S = lambda *a: state_of(t, a)  # noqa: E731
    cash = ops["(cash)"]
    assert cash.reward(S("(a)")) == 4
    assert cash.reward(S()) == -1
    assert cash.apply(S("(a)")) == S()
    assert ops["(consume)"].reward(S()) == 1
    assert ops["(flip)"].reward(S("(a)")) == 0


def test_operator_masks(sem_task):
    t = sem_task
    ops = {op.name: op for op in t.observer_operators}
    m = lambda *a: state_of(t, a)  # noqa: E731
    assert ops["(swap)"].written == m("(a)", "(b)")
    assert ops["(chain)"].written == m("(c)", "(d)")
    assert ops["(chain)"].read == m("(a)", "(c)")
    assert set(bits(ops["(consume)"].read)) == {t.index["(b)"], t.index["(c)"]}


# --------------------------------------------------------------------------- bundled map


def test_bundled_map_grounds_if_present():
    from tests.helpers import map_generator
    mod = map_generator()
    layout = mod.PAPER_LAYOUT if hasattr(mod, "PAPER_LAYOUT") else None
    task = ground(load_bundled("map"))
    at_atoms = {a for a in task.atoms if a.startswith("(at ")}
    if layout is not None:
        assert len(layout.free) == 13
        assert at_atoms == {f"(at c{x}_{y})" for x, y in layout.free}
    assert len(task.goals) == 4


# --------------------------------------------------------------------------- joins of many parameters

def _pushing_files(width: int, height: int, robot, boxes: dict[str, tuple[int, int]]) -> dict[str, str]:
    """A box-pushing world (the robot walks to free cells, and pushes a box
    one cell on along its direction): ``push`` has five parameters over
    four literals, the join that a fixed literal order made slow."""
    cells = [(x, y) for x in range(width) for y in range(height)]
    name = lambda c: f"c{c[0]}_{c[1]}"  # noqa: E731
    dirs = {"east": (1, 0), "west": (-1, 0), "south": (0, 1), "north": (0, -1)}
    adj = [f"(next {name(c)} {name((c[0] + dx, c[1] + dy))} {d})" for c in cells for d, (dx, dy) in dirs.items()
           if (c[0] + dx, c[1] + dy) in set(cells)]
    occupied = set(boxes.values()) | {robot}
    domain = """(define (domain pushing)
  (:requirements :strips :typing)
  (:types cell dir box)
  (:predicates (robot ?c - cell) (box-at ?b - box ?c - cell) (free ?c - cell) (next ?c ?d - cell ?x - dir))
  (:action walk
    :parameters (?from ?to - cell ?x - dir)
    :precondition (and (robot ?from) (free ?to) (next ?from ?to ?x))
    :effect (and (robot ?to) (not (robot ?from)) (free ?from) (not (free ?to))))
  (:action push
    :parameters (?r ?b ?f - cell ?x - dir ?o - box)
    :precondition (and (robot ?r) (box-at ?o ?b) (free ?f) (next ?r ?b ?x) (next ?b ?f ?x))
    :effect (and (robot ?b) (box-at ?o ?f) (free ?r) (not (robot ?r)) (not (box-at ?o ?b)) (not (free ?f)))))
"""
    problem = f"""(define (problem pushing-start)
  (:domain pushing)
  (:objects {' '.join(name(c) for c in cells)} - cell {' '.join(dirs)} - dir {' '.join(boxes)} - box)
  (:init (robot {name(robot)}) {' '.join(f'(box-at {b} {name(c)})' for b, c in boxes.items())}
    {' '.join(f'(free {name(c)})' for c in cells if c not in occupied)}
    {' '.join(adj)}))
"""
    observer = ("(define (domain idle-observer) (:requirements :strips) (:predicates)\n"
                "  (:action idle :parameters ()))\n"
                "(define (problem idle-task) (:domain idle-observer) (:init))\n")
    first = next(iter(boxes))
    return {"domain.pddl": domain + problem, "observer.pddl": observer,
            "goals.txt": f"(box-at {first} {name(cells[-1])})\n"}


def _relaxed_pushing(width: int, height: int, robot, boxes: dict[str, tuple[int, int]]) -> set[str]:
    """The ground actions of :func:`_pushing_files` reachable under the
    delete relaxation, by brute force: every parameter tuple, re-checked
    until no new fact appears (no use of the code under test)."""
    cells = [(x, y) for x in range(width) for y in range(height)]
    name = lambda c: f"c{c[0]}_{c[1]}"  # noqa: E731
    dirs = {"east": (1, 0), "west": (-1, 0), "south": (0, 1), "north": (0, -1)}
    step = {(c, d): (c[0] + dx, c[1] + dy) for c in cells for d, (dx, dy) in dirs.items()
            if (c[0] + dx, c[1] + dy) in set(cells)}
    occupied = set(boxes.values()) | {robot}
    facts = {("robot", robot)} | {("box", b, c) for b, c in boxes.items()} | {("free", c) for c in cells
                                                                             if c not in occupied}
    actions: set[str] = set()
    while True:
        before = len(facts)
        for (r, x), b in step.items():
            if ("robot", r) in facts and ("free", b) in facts:
                actions.add(f"(walk {name(r)} {name(b)} {x})")
                facts |= {("robot", b), ("free", r)}
            f = step.get((b, x))
            if f is None or ("robot", r) not in facts or ("free", f) not in facts:
                continue
            for o in boxes:
                if ("box", o, b) in facts:
                    actions.add(f"(push {name(r)} {name(b)} {name(f)} {x} {o})")
                    facts |= {("robot", b), ("box", o, f), ("free", r)}
        if len(facts) == before:
            return actions


@pytest.mark.parametrize("width,height,robot,boxes", [
    (3, 3, (0, 0), {"b1": (1, 1)}),
    (5, 4, (0, 0), {"b1": (2, 1), "b2": (3, 2)}),
])
def test_a_five_parameter_join_grounds_the_relaxed_reachable_actions(tmp_path, width, height, robot, boxes):
    task = ground(load_files(tmp_path, _pushing_files(width, height, robot, boxes)))
    assert {op.name for op in task.target_operators} == _relaxed_pushing(width, height, robot, boxes)


def test_the_join_binds_shared_parameters_first():
    """From a new ``robot`` fact the join takes the literal that shares its
    cell (``next ?r ?b ?x``), then the box on ``?b``, then the next cell and
    whether it is free -- not the literals with the fewest facts first."""
    from agr_plan.pddl import ast
    from agr_plan.task.ground import FactStore, _join_order

    lit = lambda p, *args: ast.Atom(p, args, None)  # noqa: E731
    facts = FactStore()
    for k in range(3):
        facts.add("free", (f"c{k}",))
    for k in range(40):
        facts.add("next", (f"c{k}", f"c{k + 1}", "east"))
    facts.add("box-at", ("o", "c1"))
    params = {v: frozenset() for v in ("?r", "?b", "?f", "?x", "?o")}
    rest = [lit("box-at", "?o", "?b"), lit("free", "?f"), lit("next", "?r", "?b", "?x"), lit("next", "?b", "?f", "?x")]
    order = _join_order(rest, {"?r"}, params, facts)
    assert [(a.predicate, a.args) for a in order] == [
        ("next", ("?r", "?b", "?x")), ("box-at", ("?o", "?b")), ("next", ("?b", "?f", "?x")), ("free", ("?f",))]
