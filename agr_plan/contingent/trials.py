"""Anytime search with certified bounds: heuristic trials over beliefs.

The finite-horizon, discounted version of heuristic search value iteration
(HSVI; Smith & Simmons 2004, 2005) on the AND-OR graph of P_AGR: nodes are
``(t, belief)`` (memoised, so equal beliefs meet), every node keeps an upper
bound ``U`` (:mod:`~agr_plan.contingent.upper`: corners + sawtooth points)
and a lower bound ``L`` (:mod:`~agr_plan.contingent.lower`: alpha vectors).
A *trial* walks down from the root: at each node it takes the action with
the highest upper bound (optimism in the face of uncertainty) and the
observation branch with the largest *weighted excess gap*
``P(o) (U(b_o) - L(b_o) - ε γ^{-(t+1)})``, and stops where no branch has
excess left; walking back up it *backs up* every node of the path: the
upper bound by a Bellman backup over the children's upper bounds (recorded
as a new sawtooth point), the lower bound by a point-based backup (a new
alpha vector).  ``ε`` is half the current root gap, so trials keep going
where the gap is largest and the root gap shrinks by at least the part the
trial closed.

Both bounds are certified at every moment: ``U`` is a Bellman backup of
valid upper bounds, ``L`` is what the alpha-vector policy earns.  The search
stops when the relative gap ``(U - L) / max(|L|, |U|)`` at the root is at
most the requested ``gap`` (or the bounds meet), or when a budget is spent.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from agr_plan.compile.model import AgrModel, Belief, ObserverAction
from agr_plan.contingent.budget import Budget
from agr_plan.contingent.sparse import SparseModel
from agr_plan.contingent.lower import PointBasedLowerBound
from agr_plan.contingent.upper import SawtoothUpperBound

TOL = 1e-9


def relative_gap(lower: float, upper: float) -> float:
    """``(upper - lower) / max(|lower|, |upper|)``; 0 when both are 0."""
    scale = max(abs(lower), abs(upper))
    if scale == 0.0:
        return 0.0
    return (upper - lower) / scale


class Node:
    """An OR node ``(t, belief)`` with its bounds: ``ids``/``probs`` the
    belief over numbered hypotheses, ``loc`` their step-``t`` numbering.

    ``lb_seen`` / ``ub_seen``: how many alpha vectors and sawtooth points of
    step ``t`` the bounds have been checked against (both families only
    grow, so a refresh looks at the new ones only).  ``parts``: for a belief
    over several goals, its goal-conditional beliefs with their weights
    (``b = Σ_g b(g) b_g``), whose bounds give ``U(b) <= Σ_g b(g) U(b_g)``;
    ``ub_own`` is the bound without them (corners, sawtooth, backups)."""

    __slots__ = ("t", "ids", "probs", "loc", "own", "corner", "ub", "ub_own", "ub_seen", "lb", "lb_row",
                 "lb_seen", "branches", "parts")

    def __init__(self, t: int, ids: np.ndarray, probs: np.ndarray, loc: np.ndarray, own: int) -> None:
        self.t = t
        self.ids = ids
        self.probs = probs
        self.loc = loc
        self.own = own
        self.corner = 0.0
        self.ub = self.ub_own = 0.0
        self.ub_seen = 0
        self.lb = 0.0
        self.lb_row = 0
        self.lb_seen = 0
        self.branches: tuple[Branch, ...] | None = None
        self.parts: tuple[tuple[float, Node], ...] = ()

    @property
    def gap(self) -> float:
        return self.ub - self.lb


class Branch:
    """An AND node: an action at a node and its observation outcomes
    ``(probability, expected reward, observation id, child)``."""

    __slots__ = ("action", "outcomes")

    def __init__(self, action: ObserverAction, outcomes: tuple[tuple[float, float, int, Node], ...]) -> None:
        self.action = action
        self.outcomes = outcomes


@dataclass
class AnytimeStats:
    trials: int = 0
    backups: int = 0
    expanded: int = 0
    nodes: int = 0
    alpha_vectors: int = 0
    upper_points: int = 0
    seconds: float = 0.0
    stopped_by: str | None = None  # a budget, or "gap" / "exact"
    history: list = None  # [(seconds, lower, upper), ...] at each improvement

    def __post_init__(self) -> None:
        if self.history is None:
            self.history = []


class AnytimeSearch:
    """HSVI-style trials on an :class:`AgrModel` (see the module docstring).

    ``gap``: stop at this relative root gap (None: only when the bounds meet
    or a budget is spent)."""

    def __init__(self, model: AgrModel, budget: Budget, gap: float | None = None,
                 progress: Callable[[AnytimeStats], None] | None = None) -> None:
        self.model = model
        self.budget = budget
        self.gap = gap
        self.progress = progress
        self.horizon = model.horizon
        self.gamma = model.discount
        self.sparse = SparseModel(model)
        self.lower = PointBasedLowerBound(self.sparse)
        self.upper = SawtoothUpperBound(self.sparse, budget)
        self.memo: dict[tuple[int, bytes], Node] = {}
        self.decompose = False
        self.stats = AnytimeStats()
        self._next_progress = 1.0
        ids, probs = self.sparse.vector(model.initial_belief())
        self.root = self.node(0, ids, probs, self.sparse.key(ids, probs))

    # -- nodes -------------------------------------------------------------
    def node(self, t: int, ids: np.ndarray, probs: np.ndarray, key: bytes) -> Node:
        n = self.memo.get((t, key))
        if n is not None:
            return n
        sp = self.sparse
        loc = sp.local(t, ids)
        n = Node(t, ids, probs, loc, sp.own(ids))
        self.memo[(t, key)] = n
        self.stats.nodes += 1
        if t < self.horizon:
            n.corner = n.ub = n.ub_own = self.upper.corner_value(t, loc, probs)
            n.lb = -math.inf
            n.lb_row = -1
            goals = sp.goals(ids)
            if self.decompose and goals[0] != goals[-1]:  # ids are sorted by goal first
                cuts = np.flatnonzero(np.diff(goals)) + 1
                parts = []
                for a, b in zip(np.concatenate(([0], cuts)).tolist(), np.concatenate((cuts, [len(ids)])).tolist()):
                    w = float(probs[a:b].sum())
                    pi, pp = ids[a:b], probs[a:b] / w
                    parts.append((w, self.node(t, pi, pp, sp.key(pi, pp))))
                n.parts = tuple(parts)
            self.refresh(n)
        return n

    def refresh(self, n: Node) -> None:
        """Bring the node's bounds up to date with the vectors and points
        added since its last check."""
        t = n.t
        if t >= self.horizon:
            return
        lower = self.lower
        if n.lb_seen < lower.count(t):
            v, row = lower.best(t, n.loc, n.probs, n.lb_seen)
            if v > n.lb:
                n.lb, n.lb_row = v, row
            n.lb_seen = lower.count(t)
        n.ub_own, n.ub_seen = self.upper.refine(t, n.loc, n.probs, n.corner, n.ub_own, n.ub_seen)
        ub = n.ub_own
        if n.parts:
            dec = 0.0
            for w, part in n.parts:
                self.refresh(part)
                dec += w * part.ub
            ub = min(ub, dec)
        n.ub = max(min(n.ub, ub), n.lb)  # max: floating-point noise only, both are valid bounds

    def expand(self, n: Node) -> tuple[Branch, ...]:
        if n.branches is None:
            sp = self.sparse
            branches = []
            for a in sp.candidate_actions(n.ids, n.probs):
                outs = tuple((o.probability, o.reward, o.obs, self.node(n.t + 1, o.ids, o.probs, o.key))
                             for o in sp.outcomes(n.ids, n.probs, a))
                branches.append(Branch(a, outs))
            n.branches = tuple(branches)
            self.stats.expanded += 1
            self.budget.nodes += 1
        return n.branches

    # -- backups -----------------------------------------------------------
    def _q(self, branch: Branch) -> tuple[float, float]:
        """(lower, upper) bound of Q(b, a) from the children's bounds."""
        g = self.gamma
        lo = hi = 0.0
        for p, r, _, c in branch.outcomes:
            lo += p * (r + g * c.lb)
            hi += p * (r + g * c.ub)
        return lo, hi

    def backup(self, n: Node) -> None:
        """Bellman backup of both bounds at ``n`` (children refreshed first)."""
        if n.t >= self.horizon:
            return
        branches = self.expand(n)
        self.stats.backups += 1
        if not branches:  # the observer cannot act: nothing more happens
            n.lb = n.ub = 0.0
            return
        for b in branches:
            for _, _, _, c in b.outcomes:
                self.refresh(c)
        best_lo, best_hi, lo_branch = -math.inf, -math.inf, None
        for b in branches:
            lo, hi = self._q(b)
            if hi > best_hi:
                best_hi = hi
            if lo > best_lo:
                best_lo, lo_branch = lo, b
        self.refresh(n)
        if best_hi < n.ub_own - TOL * max(1.0, abs(n.ub_own)):
            n.ub_own = best_hi
            self.upper.add_point(n.t, n.loc, n.probs, best_hi, n.corner)
            n.ub = min(n.ub, best_hi)
        if lo_branch is not None and best_lo > n.lb + TOL * max(1.0, abs(n.lb)):
            children = {} if n.t + 1 >= self.horizon else {o: c.lb_row for _, _, o, c in lo_branch.outcomes}
            added = self.lower.backup(n.t, n.loc, n.probs, lo_branch.action, children, n.lb)
            if added is not None:
                n.lb, n.lb_row = added
                n.lb_seen = self.lower.count(n.t)
        if n.ub < n.lb:
            n.ub = n.lb

    # -- trials ------------------------------------------------------------
    def _trial(self, eps: float) -> None:
        """One trial (see the module docstring); ``eps`` is the target gap
        at the root, ``eps / γ^t`` at step ``t``."""
        path = []
        n = self.root
        g = self.gamma
        while n.t < self.horizon:
            threshold = eps / g ** n.t if g > 0 else eps
            if n.gap <= threshold or self.budget.spent():
                break
            path.append(n)
            nxt, excess = None, 0.0
            # the goal-conditional parts
            if n.parts:
                for w, part in n.parts:
                    e = w * (part.gap - threshold)
                    if e > excess:
                        nxt, excess = part, e
            branches = self.expand(n)
            best, best_hi = None, -math.inf
            for b in branches:
                for _, _, _, c in b.outcomes:
                    self.refresh(c)
                hi = self._q(b)[1]
                if best is None or hi > best_hi + TOL * max(1.0, abs(best_hi)):
                    best, best_hi = b, hi
            if best is not None:
                for p, _, _, c in best.outcomes:
                    e = p * (g * c.gap - threshold)
                    if e > excess:
                        nxt, excess = c, e
            if nxt is None:
                break
            n = nxt
        for node in reversed(path):
            self.backup(node)
        self.stats.trials += 1

    def solve(self) -> "AnytimeResult":
        root = self.root
        start = time.perf_counter()
        target = self.gap
        self._record(start)
        while True:
            self.refresh(root)
            if root.gap <= TOL * max(1.0, abs(root.ub)):
                self.stats.stopped_by = "exact"
                break
            if target is not None and relative_gap(root.lb, root.ub) <= target:
                self.stats.stopped_by = "gap"
                break
            if self.budget.spent():
                self.stats.stopped_by = self.budget.stopped_by
                break
            before = (root.lb, root.ub)
            self._trial(0.5 * root.gap)
            if (root.lb, root.ub) != before:
                self._record(start)
            self._report(start)
        self.stats.seconds = time.perf_counter() - start
        self.stats.alpha_vectors = self.lower.size
        self.stats.upper_points = self.upper.size
        return AnytimeResult(root.lb, root.lb, root.ub, root.gap <= TOL * max(1.0, abs(root.ub)), self.stats)

    def _record(self, start: float) -> None:
        self.stats.history.append((time.perf_counter() - start, self.root.lb, self.root.ub))

    def _report(self, start: float) -> None:
        if self.progress is None:
            return
        now = time.perf_counter() - start
        if now >= self._next_progress:
            self._next_progress = now + 1.0
            self.stats.seconds = now
            self.progress(self.stats)

    # -- the plan (agr_plan.contingent.plantree.PlanSource) ----------------
    def plan_root(self) -> Node:
        return self.root

    def branch(self, n: Node, action: ObserverAction) -> Branch:
        """The AND node of ``action`` at ``n`` (made now if the search did
        not: e.g. an own-task action that the dominance merge dropped)."""
        for b in self.expand(n) if n.branches is not None else ():
            if b.action.index == action.index:
                return b
        sp = self.sparse
        outs = tuple((o.probability, o.reward, o.obs, self.node(n.t + 1, o.ids, o.probs, o.key))
                     for o in sp.outcomes(n.ids, n.probs, action))
        return Branch(action, outs)

    def plan_step(self, n: Node, expand: bool = True):
        """The alpha-vector policy at ``n``: its action and branches where
        the search expanded the node (or, with ``expand``, anywhere), else a
        frontier node (the executor runs the same policy from there)."""
        from agr_plan.contingent.plantree import PlanStep
        sp = self.sparse
        belief = sp.belief(n.ids, n.probs)
        if n.t >= self.horizon:
            return PlanStep(n.t, belief, None, 0.0, 0.0, "horizon")
        self.refresh(n)
        if (n.branches is None and not expand) or self.budget.overrun():
            return PlanStep(n.t, belief, None, n.lb, n.ub, "frontier")
        action = self.lower.action_of(n.t, n.lb_row, n.own)
        b = self.branch(n, action)
        for _, _, _, c in b.outcomes:
            self.refresh(c)
        obs = sp.observations
        children = tuple(sorted(((obs[o], p, r, c) for p, r, o, c in b.outcomes), key=lambda x: x[0]))
        status = "exact" if n.gap <= TOL * max(1.0, abs(n.ub)) else "bounded"
        return PlanStep(n.t, belief, action.index, n.lb, n.ub, status, children)

    @property
    def frontier(self):
        from agr_plan.contingent.lower import VectorPolicy
        return VectorPolicy(self.lower)


@dataclass
class AnytimeResult:
    value: float
    lower: float
    upper: float
    exact: bool
    stats: AnytimeStats
