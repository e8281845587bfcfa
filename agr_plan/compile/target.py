"""The target model: cost-to-go h*(s, g) and goal-directed policies (docs/design.md §3).

The target plans in its own domain D_T.  Fluents that only the observer can
change and that the target needs positively (a closed door) are *provided*:
they are dropped from the target's preconditions when planning, and when the
target's chosen action is blocked only by such a fluent it waits.

h*(s, g) is computed exactly by a backward Dijkstra over the target's
reachable (projected) state space; states outside the explored space (e.g.
reached after an observer intervention) are explored on demand.  The policy
maps each action's ``c(a) + h*(s_a, g)`` and ``h*(s, g)`` to a distribution
by the rule of a registered target model
(:mod:`agr_plan.compile.target_models`: ``optimal``, Ramírez & Geffner 2009;
``boltzmann``, Ramírez & Geffner 2010).

A target whose goal is unreachable waits.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from agr_plan.compile.target_models import INF, SUM_TOLERANCE, Distribution, target_model_spec
from agr_plan.errors import CompileError
from agr_plan.task.successors import SuccessorGenerator
from agr_plan.task.task import Condition, GroundTask, Operator, state_key


@dataclass(frozen=True, slots=True)
class RelaxedOp:
    """A target operator with provided atoms dropped from its precondition."""

    op: Operator
    pre: Condition


class TargetModel:
    """h* tables and the policy π_T(a | s, g) of the target.

    ``policy(state, g)`` returns ``((probability, successor_state), ...)``
    for a full joint state; the table is extended lazily and cached.
    ``model`` names a registered target model (an unknown one raises
    :class:`~agr_plan.errors.OptionError`); ``target_parameters`` are its
    parameter values (None: its defaults), checked against its declared
    parameters (:meth:`~agr_plan.compile.target_models.TargetModelSpec.check_parameters`).
    A distribution the rule returns that is not one over the options it was
    given raises :class:`~agr_plan.errors.CompileError` naming the model,
    the state and the goal (:meth:`action_distribution`)."""

    def __init__(self, task: GroundTask, model: str = "optimal", max_states: int = 5_000_000, *,
                 target_parameters: Mapping[str, float] | None = None, check_rule: bool | None = None) -> None:
        self.task = task
        self.model = model
        self.spec = target_model_spec(model)
        #: the model's parameter values, checked, defaults filled in
        self.parameters = self.spec.check_parameters(target_parameters)
        #: whether each distribution the rule returns is checked (default:
        #: for every model the registry does not trust, see
        #: :class:`~agr_plan.compile.target_models.TargetModelSpec`)
        self.check_rule = (not self.spec.trusted) if check_rule is None else bool(check_rule)
        self.max_states = max_states
        self.goals = task.goals
        target_written = 0
        for op in task.target_operators:
            target_written |= op.written
        observer_written = 0
        for op in task.observer_operators:
            observer_written |= op.written
        pos_needed = 0
        for op in task.target_operators:
            for pos, _ in op.precondition.clauses:
                pos_needed |= pos
        #: atoms the target needs but only the observer adds (a door's (open ?p))
        self.provided = pos_needed & observer_written & ~target_written
        keep = ~self.provided
        self.relaxed = tuple(
            RelaxedOp(op, Condition(tuple(sorted({(p & keep, n) for p, n in op.precondition.clauses}))))
            for op in task.target_operators)
        read = 0
        for r in self.relaxed:
            read |= r.pre.support
            for e in r.op.effects:
                read |= e.condition.support
        for g in task.goals:
            read |= g.support
        #: the atoms that define the target's planning state
        self.mask = read | target_written
        #: whether the observer can change the target's planning state (then
        #: h* from the target's own reachable space is not the whole story)
        self.observer_writes_state = bool(observer_written & self.mask)
        self._generator = SuccessorGenerator([r.pre for r in self.relaxed])
        self._succ: dict[int, tuple[tuple[int, int], ...]] = {}  # x -> ((op index, x'), ...)
        #: h*(x, g) = self._h[self._index[x], g] over the explored states
        self._index: dict[int, int] = {}
        self._h = np.zeros((0, len(self.goals)))
        self._edges = (np.empty(0, np.int64), np.empty(0, np.int64), np.empty(0, np.int64))
        self._holds = np.zeros((0, len(self.goals)), dtype=bool)
        self._policy: dict[tuple[int, int, int], tuple[tuple[float, int], ...]] = {}  # state_key(g, x)
        #: the atoms a target move reads or writes: its successors' part
        #: within them is a function of the state's, the rest is copied
        self._move_mask = self.mask | self.provided
        self._moves: dict[tuple[int, int, int], tuple[tuple[float, int], ...]] = {}  # state_key(g, x)
        #: while the model is compiled, the stage limit its exploration calls
        #: with "compile" (:class:`agr_plan.limits.StageLimit`); None after
        self.check: Callable[[str], None] | None = None

    # -- the explored space ------------------------------------------------
    def applicable(self, x: int) -> list[int]:
        """Relaxed target operators applicable in the projected state x."""
        return self._generator.applicable(x)

    def _explore(self, roots: list[int]) -> None:
        stack = [x for x in roots if x not in self._succ]
        new: list[int] = []
        while stack:
            x = stack.pop()
            if x in self._succ:
                continue
            if len(self._succ) >= self.max_states:
                raise CompileError(
                    f"the target's state space exceeds {self.max_states} states (limit); "
                    f"explored {len(self._succ)} so far")
            succ = tuple((i, self.relaxed[i].op.apply(x) & self.mask) for i in self.applicable(x))
            self._succ[x] = succ
            if self.check is not None and not len(self._succ) & 1023:
                self.check("compile")
            new.append(x)
            stack.extend(y for _, y in succ if y not in self._succ)
        if new:
            self._extend_h(new)

    def _extend_h(self, new: list[int]) -> None:
        """Extend the (states x goals) matrix of h*, the goal-holds matrix
        and the edge arrays that :meth:`chosen_operators` reads by the
        states ``new`` just explored, by a backward Dijkstra per goal over
        them alone.

        The states explored before keep their values: every successor of
        theirs was explored with them, so no new state lies on a path from
        them.  A new state's path either stays among the new states or
        enters an old one ``y``, whose ``h*(y, g)`` is final: the new
        states' distances start from ``0`` at a goal and ``c(a) + h*(y, g)``
        along each edge into an old state.  This is what keeps an
        observer's intervention (a state the target's own space never
        reaches) from recomputing the whole table; the cached policies stay
        valid for the same reason."""
        index = self._index
        base = len(index)
        for k, x in enumerate(new):
            index[x] = base + k
        src, ops, dst = [], [], []
        for x in new:
            kx = index[x]
            for i, y in self._succ[x]:
                src.append(kx)
                ops.append(i)
                dst.append(index[y])
        cost = [r.op.cost for r in self.relaxed]
        n, m = len(new), len(self.goals)
        preds: list[list[tuple[int, float]]] = [[] for _ in new]
        into_old: list[tuple[int, float, int]] = []  # (new row, c(a), old row)
        for kx, i, ky in zip(src, ops, dst):
            if ky >= base:
                preds[ky - base].append((kx - base, cost[i]))
            else:
                into_old.append((kx - base, cost[i], ky))
        h = np.full((n, m), INF)
        holds = np.zeros((n, m), dtype=bool)
        old_h = self._h
        for g, goal in enumerate(self.goals):
            if self.check is not None:
                self.check("compile")
            start = [INF] * n
            for k, x in enumerate(new):
                if goal.holds(x):
                    holds[k, g] = True
                    start[k] = 0.0
            for k, c, ky in into_old:
                d = c + float(old_h[ky, g])
                if d < start[k]:
                    start[k] = d
            dist = h[:, g]
            done = np.zeros(n, dtype=bool)
            heap = [(d, k) for k, d in enumerate(start) if d < INF]
            heapq.heapify(heap)
            popped = 0
            while heap:
                d, k = heapq.heappop(heap)
                popped += 1
                if self.check is not None and not popped & 8191:
                    self.check("compile")
                if done[k]:
                    continue
                done[k] = True
                dist[k] = d
                for p, c in preds[k]:
                    if not done[p]:
                        heapq.heappush(heap, (d + c, p))
        self._h = np.vstack([old_h, h]) if base else h
        self._holds = np.vstack([self._holds, holds]) if base else holds
        self._edges = tuple(np.concatenate([old, np.asarray(new_part, dtype=np.int64)])
                            for old, new_part in zip(self._edges, (src, ops, dst)))

    def _row(self, x: int) -> int:
        k = self._index.get(x)
        if k is None:
            self._explore([x])
            k = self._index[x]
        return k

    def h(self, state: int, g: int) -> float:
        """h*(state, g): the target's optimal cost-to-go (inf if unreachable)."""
        k = self._row(state & self.mask)  # may explore (and replace the matrix) first
        return float(self._h[k, g])

    @property
    def explored_states(self) -> int:
        return len(self._succ)

    def has_choice(self) -> bool:
        """Whether some explored state offers the target two or more
        actions (without one, every target model is the optimal one)."""
        return any(len(s) > 1 for s in self._succ.values())

    # -- the policy --------------------------------------------------------
    def forget_policies(self) -> None:
        """Drop the memoised action distributions and moves (each is
        computed again, the same, when asked for): for callers that read
        them with ``store=False`` from now on."""
        self._policy = {}
        self._moves = {}

    def action_distribution(self, state: int, g: int, *, store: bool = True) -> tuple[tuple[float, int], ...]:
        """((π(a | s, g), operator index), ...) over the target's candidate
        actions in ``state``; empty if the goal holds or cannot be reached.
        ``store=False`` reads the cache but adds nothing to it (a caller
        that keeps its own compact copy)."""
        x = state & self.mask
        key = state_key(g, x)
        cached = self._policy.get(key)
        if cached is not None:
            return cached
        k = self._row(x)  # may explore (and replace the matrix) first
        hcol = self._h[:, g]
        hx = float(hcol[k])
        out: tuple[tuple[float, int], ...] = ()
        if not self.goals[g].holds(x) and hx < INF:
            index = self._index
            q = [(i, self.relaxed[i].op.cost + float(hcol[index[y]])) for i, y in self._succ[x]]
            if self.check_rule:
                out = self._checked_rule(q, hx, x, g)
            else:
                out = self.spec.rule(q, hx, self.parameters)
        if store:
            self._policy[key] = out
        return out

    def _rule_error(self, what: str, x: int, g: int) -> CompileError:
        state = " ".join(self.task.state_atoms(x, self.mask)) or "(no atom true)"
        return CompileError(f"target model {self.model!r}, in the state {state} for the goal "
                            f"{self.task.goal_names[g]}: the rule {what}")

    def _checked_rule(self, q: list[tuple[int, float]], h: float, x: int, g: int) -> Distribution:
        """The rule's distribution on ``q`` and ``h``, checked: a
        :class:`CompileError` naming the model, the state ``x`` and the goal
        ``g`` unless it is pairs ``(probability, action index)`` over the
        indices of ``q``, with probabilities >= 0 summing to 1 within
        :data:`~agr_plan.compile.target_models.SUM_TOLERANCE` (or when the
        rule raises)."""
        try:
            out = self.spec.rule(q, h, self.parameters)
        except Exception as e:  # noqa: BLE001 - a user's rule failing is reported with where it failed
            lines = str(e).strip().splitlines()
            raise self._rule_error(f"raised {type(e).__name__}" + (f": {lines[0]}" if lines else ""), x, g) from e
        options = {i for i, _ in q}
        try:
            dist = tuple((p, i) for p, i in out)
            probs = [p for p, _ in dist]
            named = {i for _, i in dist}
            ok = (options.issuperset(named) and {type(i) for i in named} <= {int}
                  and min(probs, default=0.0) >= 0.0 and abs(sum(probs) - 1.0) <= SUM_TOLERANCE)
        except (TypeError, ValueError):
            raise self._rule_error(f"returned {out!r}, not ((probability, action index), ...)", x, g) from None
        if ok:
            return dist
        for p, i in dist:
            if isinstance(i, bool) or not isinstance(i, int) or i not in options:
                raise self._rule_error(f"gave probability to the action index {i!r}, not among the options "
                                       f"{sorted(options)}", x, g)
            if isinstance(p, bool) or not isinstance(p, (int, float)) or not 0.0 <= p < INF:
                raise self._rule_error(f"gave the action index {i} the probability {p!r} (not a number >= 0)",
                                       x, g)
        raise self._rule_error(f"returned probabilities summing to {math.fsum(p for p, _ in dist):.12g}, not 1",
                               x, g)

    def policy(self, state: int, g: int, *, store: bool = True) -> list[tuple[float, int]]:
        """Distribution over the full successor state after the target's move:
        it takes its drawn action if really applicable, else waits
        (``store``: as for :meth:`action_distribution`)."""
        mask = self._move_mask
        x = state & mask
        key = state_key(g, x)
        moves = self._moves.get(key)
        if moves is None:
            # computed on x alone: preconditions, effect conditions and goals
            # read only ``mask``, and moves write only the target's atoms
            out: dict[int, float] = {}
            for p, i in self.action_distribution(x, g, store=store):
                op = self.relaxed[i].op
                nxt = op.apply(x) if op.precondition.holds(x) else x
                out[nxt] = out.get(nxt, 0.0) + p
            moves = tuple(sorted(((p, y) for y, p in out.items()), key=lambda t: t[1])) or ((1.0, x),)
            if store:
                self._moves[key] = moves
        rest = state & ~mask  # disjoint from every y: the order by state is kept
        return [(p, rest | y) for p, y in moves]

    def chosen_operators(self, g: int) -> set[int]:
        """Indices of target operators that can lead to goal g from some
        explored state (finite c(a) + h*(s_a, g))."""
        src, ops, dst = self._edges
        useful = (self._h[dst, g] < INF) & ~self._holds[src, g]
        return set(np.unique(ops[useful]).tolist())
