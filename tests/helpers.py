"""Small builders shared by the tests (task, compile, contingent, pomdp, and
the blocks world of the pddl and recognize tests).

Everything here is plain construction (write files, load, ground, compile)
plus a few independent hand-written utilities (BFS, PDDL fact scraping);
no expected value is computed by calling the code under test.
"""

from __future__ import annotations

import copy
import re
from collections import deque
from pathlib import Path

from agr_plan.compile import compile_agr
from agr_plan.compile.target_models import target_model_spec
from agr_plan.generators import map as map_module
from agr_plan.generators.corridor import corridor_files, position_name
from agr_plan.pddl.loader import load_agr_problem

REPO = Path(__file__).resolve().parent.parent
DOMAINS = REPO / "domains"
FILE_NAMES = ("domain.pddl", "observer.pddl", "goals.txt")
#: the goal-recognition benchmarks (not part of the repository): ``shared/gr-datasets``
#: beside the checkout or beside one of its parent folders (a git worktree); tests
#: that read them skip when it is absent
GR_DATASETS = next((d / "shared" / "gr-datasets" for d in REPO.parents
                    if (d / "shared" / "gr-datasets").is_dir()), REPO.parent / "shared" / "gr-datasets")


# --------------------------------------------------------------------------- files


def write_files(directory: Path, files: dict[str, str]) -> tuple[Path, Path, Path]:
    """Write the three input texts into ``directory``; return their paths."""
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in FILE_NAMES:
        p = directory / name
        p.write_text(files[name], encoding="utf-8")
        paths.append(p)
    return tuple(paths)  # type: ignore[return-value]


def load_files(directory: Path, files: dict[str, str]):
    """Write ``files`` into ``directory`` and load the AGR problem."""
    return load_agr_problem(*write_files(directory, files))


def corridor_problem(directory: Path, n: int):
    """The AGR problem of a corridor with positions -n..n, written into
    ``directory / f"corridor{n}"``."""
    return load_files(directory / f"corridor{n}", corridor_files(n))


def beta_parameters(target_model: str, beta: float) -> dict[str, float] | None:
    """The ``target_parameters`` that set ``beta`` on ``target_model``
    (None, its defaults, for a model without a ``beta``)."""
    return {"beta": beta} if target_model_spec(target_model).takes("beta") else None


def compile_corridor(directory: Path, n: int, **kw):
    """``compile_agr`` of a corridor of size n (keyword options passed on)."""
    return compile_agr(corridor_problem(directory, n), **kw)


def bundled_paths(name: str) -> tuple[Path, Path, Path]:
    """The three input files of ``domains/<name>/`` (part of the repository:
    a missing one is a failure, never a skip)."""
    d = DOMAINS / name
    return tuple(d / f for f in FILE_NAMES)  # type: ignore[return-value]


def load_bundled(name: str):
    """The AGR problem of ``domains/<name>/``."""
    return load_agr_problem(*bundled_paths(name))


def map_generator():
    """``agr_plan.generators.map`` (the project's own module: imported, never skipped)."""
    return map_module


# --------------------------------------------------------------------------- blocks world


#: the four operators of the blocks world as the GR benchmarks write them; a
#: domain text puts its header (requirements, types, predicates) before them
#: and the domain's closing ``)`` after
BLOCKS_ACTIONS = """  (:action pick-up
    :parameters (?x - block)
    :precondition (and (clear ?x) (ontable ?x) (handempty))
    :effect (and (not (ontable ?x)) (not (clear ?x)) (not (handempty)) (holding ?x)))
  (:action put-down
    :parameters (?x - block)
    :precondition (holding ?x)
    :effect (and (not (holding ?x)) (clear ?x) (handempty) (ontable ?x)))
  (:action stack
    :parameters (?x ?y - block)
    :precondition (and (holding ?x) (clear ?y) (not (= ?x ?y)))
    :effect (and (not (holding ?x)) (not (clear ?y)) (clear ?x) (handempty) (on ?x ?y)))
  (:action unstack
    :parameters (?x ?y - block)
    :precondition (and (on ?x ?y) (clear ?x) (handempty) (not (= ?x ?y)))
    :effect (and (holding ?x) (clear ?y) (not (clear ?x)) (not (handempty)) (not (on ?x ?y))))"""


# --------------------------------------------------------------------------- corridor facts


def positions(n: int) -> list[str]:
    """Object names of the corridor positions -n..n, left to right."""
    return [position_name(i) for i in range(-n, n + 1)]


def corridor_atoms(n: int) -> set[str]:
    """The fluent atoms of a corridor, derived by hand: the target's
    position, the doors and the passed flags (adj is static)."""
    out = set()
    for p in positions(n):
        out |= {f"(at {p})", f"(open {p})", f"(passed {p})"}
    return out


def action_by_name(model, name: str):
    for a in model.actions:
        if a.name == name:
            return a
    raise KeyError(name)


def goal_index(model, name: str) -> int:
    return list(model.task.goal_names).index(name)


def state_of(task, atoms) -> int:
    """The state whose true atoms are exactly ``atoms`` (names)."""
    s = 0
    for a in atoms:
        s |= 1 << task.index[a]
    return s


def true_atoms(task, state: int) -> set[str]:
    """Names of the true PDDL atoms of a (possibly flagged) joint state."""
    return {a for i, a in enumerate(task.atoms) if state >> i & 1}


# --------------------------------------------------------------------------- graphs


def bfs_distances(adj: dict, start) -> dict:
    """Unit-cost BFS distances from ``start`` over the adjacency dict."""
    return bfs_distances_from(adj, [start])


def bfs_distances_from(adj: dict, starts: list) -> dict:
    """Unit-cost BFS distances from the nearest of ``starts`` over the
    adjacency dict."""
    dist = {s: 0 for s in starts}
    todo = deque(starts)
    while todo:
        x = todo.popleft()
        for y in adj.get(x, ()):
            if y not in dist:
                dist[y] = dist[x] + 1
                todo.append(y)
    return dist


def facts(text: str, predicate: str) -> list[tuple[str, ...]]:
    """Argument tuples of every ``(predicate a b ...)`` in a PDDL text
    (comments stripped; variables, i.e. ``?x`` arguments, are skipped)."""
    text = re.sub(r";[^\n]*", "", text)
    out = []
    for m in re.finditer(r"\(\s*" + re.escape(predicate) + r"((?:\s+[^\s()]+)*)\s*\)", text):
        args = tuple(m.group(1).split())
        if any(a.startswith("?") for a in args):
            continue
        out.append(args)
    return out


def grid_files(width: int, height: int, walls: frozenset = frozenset(), start=(0, 0),
               goal_cells=((-1, -1),)) -> tuple[dict[str, str], set]:
    """A plain grid navigation problem: the target moves between 4-adjacent
    free cells, the observer can only ``idle``.  Returns (files, free cells).
    ``goal_cells`` may use negative coordinates (counted from the far end)."""
    free = {(x, y) for x in range(width) for y in range(height)} - set(walls)
    name = lambda c: f"c{c[0]}_{c[1]}"  # noqa: E731
    adj = []
    for (x, y) in sorted(free):
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            if (x + dx, y + dy) in free:
                adj.append(f"(adj {name((x, y))} {name((x + dx, y + dy))})")
    goals = [(gx % width, gy % height) for gx, gy in goal_cells]
    domain = f"""(define (domain grid-target)
  (:requirements :strips :typing)
  (:types cell)
  (:predicates (at ?c - cell) (adj ?c ?d - cell))
  (:action move
    :parameters (?from ?to - cell)
    :precondition (and (at ?from) (adj ?from ?to))
    :effect (and (not (at ?from)) (at ?to))))
(define (problem grid-start)
  (:domain grid-target)
  (:objects {' '.join(name(c) for c in sorted(free))} - cell)
  (:init (at {name(start)})
    {' '.join(adj)}))
"""
    observer = """(define (domain grid-observer)
  (:requirements :strips)
  (:predicates)
  (:action idle :parameters ()))
(define (problem grid-observer-task)
  (:domain grid-observer)
  (:init))
"""
    goals_txt = "".join(f"(at {name(g)})\n" for g in goals)
    return {"domain.pddl": domain, "observer.pddl": observer, "goals.txt": goals_txt}, free


# --------------------------------------------------------------------------- an independent corridor model


class CorridorSpec:
    """The corridor of the paper written out by hand (docs/design.md §2–§4), with no
    use of the code under test: a hypothesis is ``(g, pos, door_open)`` with
    ``g`` and ``pos`` integers in -n..n (``pos`` None once the target has
    passed) and ``door_open`` whether the goal door is open (other doors
    never matter: the target passes only its own door).

    One step: the observer's action (open-door d opens d iff the target is at
    d), then the target's move in the resulting state, then rewards (action
    reward, the variant's 1e6 penalty, +200 when the target passes)."""

    REWARD = {"idle": 0.0, "work": 10.0, "observe": -2.0, "open-door": -100.0}

    def __init__(self, n: int, variant: str = "agr", target_model: str = "optimal", beta: float = 1.0,
                 goal_reward: float = 200.0) -> None:
        import math
        self.n = n
        self.variant = variant
        self.target_model = target_model
        self.beta = beta
        self.goal_reward = goal_reward
        self._exp = math.exp
        self.actions = ["(idle)", "(work)", "(observe)"] + [f"(open-door {position_name(d)})"
                                                            for d in range(-n, n + 1)]
        self._steps: dict = {}

    @staticmethod
    def door(action: str) -> int | None:
        if not action.startswith("(open-door "):
            return None
        name = action[len("(open-door "):-1]
        return int(name[1:]) if name[0] == "p" else -int(name[1:])

    def reward(self, action: str) -> float:
        schema = action[1:-1].split()[0]
        r = self.REWARD[schema]
        if self.variant == "lb-a" and schema == "open-door":
            r -= 1e6
        if self.variant == "lb-t" and schema == "work":
            r -= 1e6
        return r

    def h(self, pos: int | None, g: int) -> float:
        return 0.0 if pos is None else abs(pos - g) + 1.0

    def target_moves(self, g: int, pos: int | None, door_open: bool) -> list[tuple[float, int | None]]:
        """[(probability, next position)] -- None = passed."""
        if pos is None:
            return [(1.0, None)]
        n = self.n
        if self.target_model == "optimal":
            if pos == g:
                return [(1.0, None if door_open else pos)]
            return [(1.0, pos + (1 if g > pos else -1))]
        # boltzmann over the relaxed actions (door assumed open), cost differences
        cands = []  # (delta, outcome)
        for q in (pos - 1, pos + 1):
            if -n <= q <= n:
                cands.append((1.0 + self.h(q, g) - self.h(pos, g), q))
        if pos == g:
            cands.append((0.0, None if door_open else pos))  # pass, or wait at the closed door
        w = [(self._exp(-self.beta * d), q) for d, q in cands]
        z = sum(x for x, _ in w)
        out: dict = {}
        for x, q in w:
            out[q] = out.get(q, 0.0) + x / z
        return [(p, q) for q, p in out.items()]

    def step(self, hyp: tuple, action: str) -> list[tuple[float, tuple, float, object]]:
        """[(probability, next hypothesis, reward, observation)] where the
        observation is None (nothing sensed), or the target's position
        (an int, or "passed")."""
        cached = self._steps.get((hyp, action))
        if cached is None:
            cached = self._steps[(hyp, action)] = self._step(hyp, action)
        return cached

    def _step(self, hyp: tuple, action: str) -> list[tuple[float, tuple, float, object]]:
        g, pos, door_open = hyp
        d = self.door(action)
        if d is not None and pos == d and d == g:
            door_open = True
        out = []
        for p, q in self.target_moves(g, pos, door_open):
            r = self.reward(action)
            if pos is not None and q is None:
                r += self.goal_reward
            sensed = self.variant == "ub" or action == "(observe)"
            obs = ("passed" if q is None else q) if sensed else None
            out.append((p, (g, q, door_open), r, obs))
        return out

    def initial_belief(self) -> dict:
        k = 2 * self.n + 1
        return {(g, 0, False): 1.0 / k for g in range(-self.n, self.n + 1)}

    def value(self, horizon: int, discount: float) -> float:
        """Exact expectimax over beliefs (memoised on (t, belief))."""
        memo: dict = {}

        def key(b: dict) -> tuple:
            return tuple(sorted(((g, -10**9 if pos is None else pos, o), round(p, 12))
                                for (g, pos, o), p in b.items()))

        def v(t: int, b: dict) -> float:
            if t >= horizon:
                return 0.0
            k = (t, key(b))
            if k in memo:
                return memo[k]
            best = -float("inf")
            for a in self.actions:
                groups: dict = {}
                q = 0.0
                for hyp, p in b.items():
                    for pr, nh, r, obs in self.step(hyp, a):
                        w = p * pr
                        q += w * r
                        bucket = groups.setdefault(obs, {})
                        bucket[nh] = bucket.get(nh, 0.0) + w
                for bucket in groups.values():
                    mass = sum(bucket.values())
                    q += discount * mass * v(t + 1, {h: w / mass for h, w in bucket.items()})
                best = max(best, q)
            memo[k] = best
            return best

        return v(0, self.initial_belief())


# --------------------------------------------------------------------------- plans


def solve_plan(problem, variant: str = "agr", horizon: int = 30, max_nodes: int | None = None):
    """(model, search result, plan root) of ``problem`` solved by the AND-OR
    search (with a node budget when ``max_nodes`` is given)."""
    from agr_plan.contingent.exact import AndOrSearch, SearchLimits
    from agr_plan.contingent.plantree import build_plan_tree
    model = compile_agr(problem, variant, horizon)
    search = AndOrSearch(model, SearchLimits(max_nodes=max_nodes))
    result = search.solve()
    return model, result, build_plan_tree(search)


# --------------------------------------------------------------------------- reference solvers


def brute_force(model, t0: int = 0, belief=None) -> float:
    """Plain memoised expectimax over (t, belief) from ``belief`` at step
    ``t0`` (default: the initial belief at 0): every applicable action
    (``model.applicable``, not the pruned candidates), every observation
    branch; no bounds, no pruning."""
    gamma = model.discount
    memo: dict = {}

    def v(t: int, b) -> float:
        if t >= model.horizon:
            return 0.0
        key = (t, tuple((g, s, round(p, 12)) for g, s, p in b.entries))
        if key in memo:
            return memo[key]
        best = -float("inf")
        for a in model.applicable(b):
            q = 0.0
            for o in model.outcomes(b, a):
                q += o.probability * (o.reward + gamma * v(t + 1, o.belief))
            best = max(best, q)
        memo[key] = best
        return best

    return v(t0, model.initial_belief() if belief is None else belief)


def executor_value(model, root) -> float:
    """Exact expected discounted return of PlanExecutor over every
    observation branch (executors are branched by shallow copies)."""
    from agr_plan.contingent.plantree import PlanExecutor
    return running_value(model, PlanExecutor(model, root))


def running_value(model, executor) -> float:
    """Exact expected discounted return of running ``executor`` (anything
    with ``action()``, ``update(action, observation)``, ``belief`` and
    ``time``) from its current step, over every observation branch (a
    shallow copy each)."""
    gamma = model.discount

    def v(ex, t: int) -> float:
        if t >= model.horizon:
            return 0.0
        a = ex.action()
        assert model.actions[a] in model.applicable(ex.belief)
        total = 0.0
        for o in model.outcomes(ex.belief, model.actions[a]):
            child = copy.copy(ex)
            child.update(a, o.observation)
            total += o.probability * (o.reward + gamma * v(child, t + 1))
        return total

    return v(executor, executor.time)


def reference_corners(model, informed: bool):
    """Plain-Python corner bounds by memoised recursion straight from
    ``model.transitions`` (no numpy, no sharing of inert actions, no
    layers): ``(q, v)`` with ``q(t, goal, state, action)`` and
    ``v(t, goal, state) = max_a q``.  ``informed``: the fast informed bound
    (Hauskrecht 2000), ``Q_t(h,a) = Σ T r + γ Σ_o max_a' Σ_{h' in o} T
    Q_{t+1}(h',a')``; else the fully observable value, the same recursion
    with every successor an observation of its own."""
    own = model.task.observer_mask
    memo: dict = {}

    def applicable(state):
        return [a for a in model.actions if a.operator.precondition.holds(state & own)]

    def q(t, g, s, a):
        key = (t, g, s, a.index)
        if key not in memo:
            total = 0.0
            groups: dict = {}
            for j, tr in enumerate(model.transitions(s, g, a)):
                total += tr.probability * tr.reward
                groups.setdefault(tr.observation if informed else j, []).append(tr)
            if t + 1 < model.horizon:
                for trs in groups.values():
                    nxt = applicable(trs[0].state)
                    if nxt:
                        total += model.discount * max(sum(tr.probability * q(t + 1, g, tr.state, b) for tr in trs)
                                                      for b in nxt)
            memo[key] = total
        return memo[key]

    def v(t, g, s):
        acts = applicable(s)
        return max(q(t, g, s, a) for a in acts) if acts else 0.0

    return q, v
