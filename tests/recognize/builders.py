"""Small recognition instances for the tests, with independent simulators.

Each builder writes a domain, a template, hyps.dat and (given observations)
obs.dat, and offers a hand-written simulator of the same domain (states as
frozensets of tuples, actions as tuples) used for brute-force search.  No
expected value is computed by calling the code under test.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

from agr_plan.recognize.loader import load_recognition_problem
from tests.helpers import BLOCKS_ACTIONS

INF = math.inf

# ----------------------------------------------------------------------------- blocks world

BLOCKS_DOMAIN = """(define (domain blocks)
  (:requirements :strips :typing :equality)
  (:types block)
  (:predicates (on ?x ?y - block) (ontable ?x - block) (clear ?x - block) (handempty) (holding ?x - block))
""" + BLOCKS_ACTIONS + ")\n"


def blocks_template(blocks: list[str], towers: list[list[str]]) -> str:
    """Initial state: ``towers`` bottom to top."""
    init = ["(handempty)"]
    for t in towers:
        init.append(f"(ontable {t[0]})")
        init += [f"(on {up} {down})" for down, up in zip(t, t[1:])]
        init.append(f"(clear {t[-1]})")
    return (f"(define (problem blocks-test) (:domain blocks)\n  (:objects {' '.join(blocks)} - block)\n"
            f"  (:init {' '.join(init)})\n  (:goal (and <HYPOTHESIS>)))\n")


def blocks_init(towers: list[list[str]]) -> frozenset:
    s = {("handempty",)}
    for t in towers:
        s.add(("ontable", t[0]))
        s |= {("on", up, down) for down, up in zip(t, t[1:])}
        s.add(("clear", t[-1]))
    return frozenset(s)


def blocks_successors(blocks: list[str]) -> Callable[[frozenset], Iterable[tuple[tuple, frozenset, float]]]:
    def succ(s: frozenset):
        for x in blocks:
            if ("clear", x) in s and ("ontable", x) in s and ("handempty",) in s:
                yield ("pick-up", x), (s - {("ontable", x), ("clear", x), ("handempty",)}) | {("holding", x)}, 1.0
            if ("holding", x) in s:
                yield ("put-down", x), (s - {("holding", x)}) | {("clear", x), ("handempty",), ("ontable", x)}, 1.0
            for y in blocks:
                if x == y:
                    continue
                if ("holding", x) in s and ("clear", y) in s:
                    yield (("stack", x, y), (s - {("holding", x), ("clear", y)})
                           | {("clear", x), ("handempty",), ("on", x, y)}, 1.0)
                if ("on", x, y) in s and ("clear", x) in s and ("handempty",) in s:
                    yield (("unstack", x, y), (s - {("clear", x), ("handempty",), ("on", x, y)})
                           | {("holding", x), ("clear", y)}, 1.0)
    return succ


# ----------------------------------------------------------------------------- grid navigation

def grid_cells(width: int, height: int, walls: frozenset = frozenset()) -> list[tuple[int, int]]:
    return [(x, y) for y in range(height) for x in range(width) if (x, y) not in walls]


def cell(c: tuple[int, int]) -> str:
    return f"c{c[0]}-{c[1]}"


def grid_edges(width: int, height: int, walls: frozenset = frozenset()) -> list[tuple[tuple, tuple]]:
    cells = set(grid_cells(width, height, walls))
    out = []
    for (x, y) in sorted(cells):
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            n = (x + dx, y + dy)
            if n in cells:
                out.append(((x, y), n))
    return out


def grid_domain(costs: bool = False) -> str:
    """Navigation; with ``costs``, moves along y cost 2 (``(vertical ?a ?b)``)."""
    if not costs:
        return """(define (domain grid-nav)
  (:requirements :strips :typing)
  (:types cell)
  (:predicates (at ?c - cell) (adj ?a ?b - cell))
  (:action move
    :parameters (?from ?to - cell)
    :precondition (and (at ?from) (adj ?from ?to))
    :effect (and (not (at ?from)) (at ?to))))
"""
    return """(define (domain grid-nav)
  (:requirements :strips :typing :negative-preconditions :action-costs)
  (:types cell)
  (:predicates (at ?c - cell) (adj ?a ?b - cell) (vertical ?a ?b - cell))
  (:functions (total-cost) - number)
  (:action move
    :parameters (?from ?to - cell)
    :precondition (and (at ?from) (adj ?from ?to) (not (vertical ?from ?to)))
    :effect (and (not (at ?from)) (at ?to) (increase (total-cost) 1)))
  (:action climb
    :parameters (?from ?to - cell)
    :precondition (and (at ?from) (vertical ?from ?to))
    :effect (and (not (at ?from)) (at ?to) (increase (total-cost) 2))))
"""


def grid_template(width: int, height: int, start: tuple[int, int], walls: frozenset = frozenset(),
                  costs: bool = False) -> str:
    cells = grid_cells(width, height, walls)
    facts = [f"(at {cell(start)})"]
    for a, b in grid_edges(width, height, walls):
        facts.append(f"(adj {cell(a)} {cell(b)})")
        if costs and a[0] == b[0]:
            facts.append(f"(vertical {cell(a)} {cell(b)})")
    metric = "\n  (:metric minimize (total-cost))" if costs else ""
    return (f"(define (problem grid-test) (:domain grid-nav)\n  (:objects {' '.join(cell(c) for c in cells)} - cell)\n"
            f"  (:init {' '.join(facts)})\n  (:goal (and <HYPOTHESIS>)){metric})\n")


def grid_successors(width: int, height: int, walls: frozenset = frozenset(), costs: bool = False):
    adj: dict[tuple, list[tuple]] = {}
    for a, b in grid_edges(width, height, walls):
        adj.setdefault(a, []).append(b)

    def succ(s: frozenset):
        (pos,) = [f[1] for f in s if f[0] == "at"]
        for b in adj.get(pos, ()):
            vertical = costs and b[0] == pos[0]
            name = "climb" if vertical else "move"
            yield (name, cell(pos), cell(b)), frozenset({("at", b)}), (2.0 if vertical else 1.0)
    return succ


# ----------------------------------------------------------------------------- files and brute force

@dataclass
class Instance:
    dir: Path
    domain: Path
    template: Path
    hyps: Path
    goals: list[frozenset]  # as simulator facts
    init: frozenset
    succ: Callable

    def write_obs(self, actions: list[tuple], name: str = "obs.dat") -> Path:
        p = self.dir / name
        p.write_text("".join(f"({' '.join(a).upper()})\n" for a in actions))
        return p

    def load(self, obs: Path, **kw):
        return load_recognition_problem(self.domain, self.template, self.hyps, obs, **kw)


def _fact_text(f: tuple) -> str:
    def name(x):
        return cell(x) if isinstance(x, tuple) else x
    return f"({' '.join([f[0].upper()] + [name(x).upper() for x in f[1:]])})"


def write_instance(directory: Path, domain: str, template: str, goals: list[frozenset], init: frozenset,
                   succ: Callable) -> Instance:
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "domain.pddl").write_text(domain)
    (directory / "template.pddl").write_text(template)
    (directory / "hyps.dat").write_text("".join(",".join(_fact_text(f) for f in sorted(g)) + "\n" for g in goals))
    return Instance(directory, directory / "domain.pddl", directory / "template.pddl", directory / "hyps.dat",
                    goals, init, succ)


def dijkstra_plan(inst: Instance, goal: frozenset) -> tuple[float, list[tuple]]:
    """An optimal plan in the simulator (ties broken by action order)."""
    dist = {inst.init: 0.0}
    parent: dict[frozenset, tuple] = {}
    heap = [(0.0, 0, inst.init)]
    counter = 0
    while heap:
        d, _, s = heapq.heappop(heap)
        if d > dist[s]:
            continue
        if goal <= s:
            plan = []
            while s != inst.init:
                s, a = parent[s]
                plan.append(a)
            return d, plan[::-1]
        for a, t, c in inst.succ(s):
            if d + c < dist.get(t, INF):
                dist[t] = d + c
                parent[t] = (s, a)
                counter += 1
                heapq.heappush(heap, (d + c, counter, t))
    return INF, []


def brute_force_costs(inst: Instance, goal: frozenset, obs: list[tuple]) -> tuple[float, float]:
    """(c(G, O), c(G, not O)) by Dijkstra over (state, k): k = the length of
    the longest prefix of ``obs`` that is a subsequence of the plan so far
    (advancing k whenever the next observed action is taken is optimal
    matching)."""
    n = len(obs)
    start = (inst.init, 0)
    dist = {start: 0.0}
    heap = [(0.0, 0, start)]
    counter = 0
    best_with = best_without = INF
    while heap:
        d, _, node = heapq.heappop(heap)
        if d > dist[node]:
            continue
        s, k = node
        if goal <= s:
            if k == n:
                best_with = min(best_with, d)
            else:
                best_without = min(best_without, d)
        for a, t, c in inst.succ(s):
            nk = k + 1 if k < n and a == obs[k] else k
            nxt = (t, nk)
            if d + c < dist.get(nxt, INF):
                dist[nxt] = d + c
                counter += 1
                heapq.heappush(heap, (d + c, counter, nxt))
    return best_with, best_without


def observed_subsequence(plan: list[tuple], percent: int) -> list[tuple]:
    """ceil(percent % of the plan), evenly spread, order kept (the first and
    last actions always included when two or more are kept)."""
    m = len(plan)
    keep = max(1, math.ceil(m * percent / 100))
    if keep >= m:
        return list(plan)
    if keep == 1:
        return [plan[0]]
    idx = sorted({round(i * (m - 1) / (keep - 1)) for i in range(keep)})
    return [plan[i] for i in idx]


# ----------------------------------------------------------------------------- ready-made instances

BLOCKS = ["a", "b", "c", "d"]
BLOCKS_TOWERS = [["a", "b"], ["c"], ["d"]]
BLOCKS_GOALS = [
    frozenset({("on", "a", "c"), ("on", "c", "d")}),
    frozenset({("on", "b", "a"), ("on", "a", "d")}),
    frozenset({("on", "d", "c"), ("clear", "d")}),
    frozenset({("on", "c", "b"), ("ontable", "b")}),
    frozenset({("on", "d", "b"), ("on", "b", "c")}),
]


def blocks_instance(directory: Path) -> Instance:
    return write_instance(directory, BLOCKS_DOMAIN, blocks_template(BLOCKS, BLOCKS_TOWERS), BLOCKS_GOALS,
                          blocks_init(BLOCKS_TOWERS), blocks_successors(BLOCKS))


GRID_W, GRID_H = 5, 4
GRID_WALLS = frozenset({(2, 1), (2, 2)})
GRID_START = (0, 0)
GRID_GOALS = [frozenset({("at", c)}) for c in [(4, 0), (4, 3), (0, 3), (2, 3), (3, 1)]]


def grid_instance(directory: Path, costs: bool = False) -> Instance:
    return write_instance(directory, grid_domain(costs), grid_template(GRID_W, GRID_H, GRID_START, GRID_WALLS, costs),
                          GRID_GOALS, frozenset({("at", GRID_START)}),
                          grid_successors(GRID_W, GRID_H, GRID_WALLS, costs))


SWITCHES = ["s1", "s2", "s3", "s4"]
SWITCH_LINKS = [("s1", "s2"), ("s2", "s3"), ("s3", "s4")]
SWITCHES_DOMAIN = """(define (domain switches)
  (:requirements :strips :typing)
  (:types switch)
  (:predicates (off ?s - switch) (on ?s - switch) (link ?a ?b - switch) (joined ?a ?b - switch))
  (:action flip
    :parameters (?s - switch)
    :precondition (off ?s)
    :effect (and (not (off ?s)) (on ?s)))
  (:action join
    :parameters (?a ?b - switch)
    :precondition (and (on ?a) (on ?b) (link ?a ?b))
    :effect (joined ?a ?b)))
"""
SWITCH_GOALS = [
    frozenset({("joined", "s1", "s2")}),
    frozenset({("joined", "s2", "s3"), ("on", "s4")}),
    frozenset({("on", "s1"), ("on", "s3")}),
    frozenset({("joined", "s3", "s4")}),
    frozenset({("joined", "s1", "s2"), ("joined", "s3", "s4")}),
]


def switches_successors(s: frozenset) -> Iterable[tuple[tuple, frozenset, float]]:
    """Flips commute with each other and with joins of other switches: plans
    with many orders of the same actions (reordering certificates)."""
    for w in SWITCHES:
        if ("on", w) not in s:
            yield ("flip", w), s | {("on", w)}, 1.0
    for a, b in SWITCH_LINKS:
        if ("on", a) in s and ("on", b) in s:
            yield ("join", a, b), s | {("joined", a, b)}, 1.0


def switches_instance(directory: Path) -> Instance:
    """Four switches, all off; linked ones that are on can be joined."""
    init = [f"(off {w})" for w in SWITCHES] + [f"(link {a} {b})" for a, b in SWITCH_LINKS]
    template = (f"(define (problem switches-test) (:domain switches)\n  (:objects {' '.join(SWITCHES)} - switch)\n"
                f"  (:init {' '.join(init)})\n  (:goal (and <HYPOTHESIS>)))\n")
    return write_instance(directory, SWITCHES_DOMAIN, template, SWITCH_GOALS, frozenset(), switches_successors)


# ----------------------------------------------------------------------------- small landmark tasks

KEYS_DOMAIN = """(define (domain keys)
  (:requirements :strips :typing)
  (:types room key)
  (:constants r2 r3 - room)
  (:predicates (at ?r - room) (link ?a ?b - room) (key-at ?k - key ?r - room) (have ?k - key) (open))
  (:action move
    :parameters (?from ?to - room)
    :precondition (and (at ?from) (link ?from ?to))
    :effect (and (not (at ?from)) (at ?to)))
  (:action enter
    :parameters ()
    :precondition (and (at r2) (open))
    :effect (and (not (at r2)) (at r3)))
  (:action take
    :parameters (?k - key ?r - room)
    :precondition (and (at ?r) (key-at ?k ?r))
    :effect (and (not (key-at ?k ?r)) (have ?k)))
  (:action unlock
    :parameters (?k - key)
    :precondition (and (at r2) (have ?k))
    :effect (open)))
"""


def keys_instance(directory: Path, keys: dict[str, str], goals: list[str]) -> Instance:
    """Rooms r1 - r2 (linked both ways); r3 is entered from r2 once the door
    is open, which takes any key; ``keys`` maps each key to its room; the
    agent starts in r1.  No simulator: the tests search the grounded task."""
    init = ["(at r1)", "(link r1 r2)", "(link r2 r1)"] + [f"(key-at {k} {r})" for k, r in sorted(keys.items())]
    template = (f"(define (problem keys-test) (:domain keys)\n  (:objects r1 - room {' '.join(sorted(keys))} - key)\n"
                f"  (:init {' '.join(init)})\n  (:goal (and <HYPOTHESIS>)))\n")
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "domain.pddl").write_text(KEYS_DOMAIN)
    (directory / "template.pddl").write_text(template)
    (directory / "hyps.dat").write_text("".join(g + "\n" for g in goals))
    return Instance(directory, directory / "domain.pddl", directory / "template.pddl", directory / "hyps.dat",
                    [], frozenset(), lambda s: ())


LINE_DOMAIN = """(define (domain line)
  (:requirements :strips :typing)
  (:types cell)
  (:predicates (at ?c - cell) (adj ?a ?b - cell) (visited ?c - cell))
  (:action move
    :parameters (?from ?to - cell)
    :precondition (and (at ?from) (adj ?from ?to))
    :effect (and (not (at ?from)) (at ?to) (visited ?to))))
"""


def line_instance(directory: Path, n: int, start: int, goals: list[str]) -> Instance:
    """Cells c0 .. c(n-1) on a line, the agent at ``start`` (visited)."""
    cells = [f"c{i}" for i in range(n)]
    init = [f"(at c{start})", f"(visited c{start})"]
    for i in range(n - 1):
        init += [f"(adj c{i} c{i + 1})", f"(adj c{i + 1} c{i})"]
    template = (f"(define (problem line-test) (:domain line)\n  (:objects {' '.join(cells)} - cell)\n"
                f"  (:init {' '.join(init)})\n  (:goal (and <HYPOTHESIS>)))\n")
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "domain.pddl").write_text(LINE_DOMAIN)
    (directory / "template.pddl").write_text(template)
    (directory / "hyps.dat").write_text("".join(g + "\n" for g in goals))
    return Instance(directory, directory / "domain.pddl", directory / "template.pddl", directory / "hyps.dat",
                    [], frozenset(), lambda s: ())
