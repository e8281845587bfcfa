"""Anytime search with certified bounds: heuristic trials over beliefs.

The finite-horizon, discounted version of heuristic search value iteration
(HSVI; Smith & Simmons 2004, 2005) on the AND-OR graph of P_AGR: nodes are
``(t, belief)`` (memoised, so equal beliefs meet), every node keeps an upper
bound ``U`` (:mod:`~agr_plan.contingent.bounds.upper`: corners + sawtooth points)
and a lower bound ``L`` (:mod:`~agr_plan.contingent.bounds.lower`: alpha vectors).

A *trial* walks down from the root: at each node it takes the action with
the highest upper bound (optimism in the face of uncertainty) and an
observation branch drawn with probability proportional to its *weighted
excess gap* ``P(o) (γ (U(b_o) - L(b_o)) - ε γ^{-t})`` among those with at
least a tenth of the largest (HSVI takes the largest; drawing, from a
seeded generator, spreads the trials over the branches whose bounds move
slowly, so that, measured side by side, fewer trials reach a certified gap;
the floor keeps the draws off branches with little excess, without which
they fell behind on a larger map -- docs/design.md §5), and stops at a node
whose gap is below ``ε γ^{-t}`` or where no branch has excess left; walking back up it *backs
up* every node of the path: the upper bound by a Bellman backup over the
children's upper bounds (recorded as a new sawtooth point), the lower
bound by a point-based backup (a new alpha vector).  ``ε`` is a share
(``eps_share``, 0.8) of the current root gap, so trials go where the gap is
largest.

Economy: an expanded node bounds each action by its corners' Q-value at
first, ``Σ_h b(h) Q(h, a)`` (fast informed or fully observable), and
computes the action's outcomes and child *nodes* (whose lower bounds cost
an alpha evaluation) only when a trial takes the action or a backup needs
it.  An action whose upper bound falls below the node's lower bound is
dropped for good (bounds only tighten).  One trial in ``full_lower_every``
(8) backs the lower bound up over every action that can still beat it; the
others only over the made branch of highest upper bound (the one the trial
went down, or one made on the way: no new branch) and keep the new vector
only if it lifts the node's lower bound by at least ``narrow_share`` (0.1)
of the node's gap.  Any action gives a valid alpha vector, so both trade
lower-bound progress for trials: every vector costs each later node an
evaluation, so a vector that barely lifts a bound is not worth keeping, nor
a branch made in a narrow trial only for its lower bound.  Measured side by
side against backing up over every action in every trial, against narrow
trials that keep every improvement and make the branch of highest upper
bound, and against narrow trials that leave the lower bound alone, this mix
reaches a certified gap sooner on the bundled models; the period of the
full trials is the one that did best there (docs/design.md §5).

Helper processes (:mod:`~agr_plan.contingent.parallel`) run these trials
too, each with a generator of its own seed (:attr:`AnytimeSearch.rng`),
and exchange points and vectors with the main search through
:attr:`AnytimeSearch.trial_hook`.

Both bounds are certified at every moment: ``U`` is a Bellman backup of
valid upper bounds, ``L`` is what the alpha-vector policy earns.  The search
stops when the relative gap ``(U - L) / max(|L|, |U|)`` at the root is at
most the requested ``gap`` (or the bounds meet), or when a budget is spent.
"""

from __future__ import annotations

import math
import random
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from agr_plan.compile.model import AgrModel, ObserverAction
from agr_plan.contingent.bounds import CornerBound, LowerBound, UpperBound
from agr_plan.contingent.bounds.informed import InformedCorners
from agr_plan.contingent.bounds.lower import PointBasedLowerBound, VectorPolicy
from agr_plan.contingent.bounds.upper import SawtoothUpperBound
from agr_plan.contingent.budget import Budget
from agr_plan.contingent.plantree import PlanStep
from agr_plan.contingent.sparse import Outcome, SparseModel

TOL = 1e-9


def relative_gap(lower: float, upper: float) -> float:
    """``(upper - lower) / max(|lower|, |upper|)``; 0 when both are 0."""
    scale = max(abs(lower), abs(upper))
    if scale == 0.0:
        return 0.0
    return (upper - lower) / scale


def _tol(x: float) -> float:
    return TOL * max(1.0, abs(x))


class Node:
    """An OR node ``(t, belief)`` with its bounds.  A slotted class rather
    than a dataclass: the search holds one per belief met, and updates the
    bounds in place (they only tighten)."""

    __slots__ = ("t", "ids", "probs", "loc", "own", "sig", "q", "corner", "ub", "ub_seen", "ub_point", "lb",
                 "lb_row", "lb_seen", "choices")

    #: the step
    t: int
    #: the belief: sorted global hypothesis ids and their probabilities
    ids: np.ndarray
    probs: np.ndarray
    #: the same hypotheses in step ``t``'s local numbering (the bounds' tables)
    loc: np.ndarray
    #: the observer's own state, which every hypothesis of the belief shares
    own: int
    #: the support's summary for the sawtooth (:meth:`SawtoothUpperBound.signature
    #: <agr_plan.contingent.bounds.upper.SawtoothUpperBound.signature>`)
    sig: np.uint64
    #: the corners' ``Σ_h b(h) Q(h, a)`` for every action, where they give it (else None)
    q: np.ndarray | None
    #: the corner value ``Σ_h b(h) C_t(h)``: the bound the sawtooth corrects
    corner: float
    #: the upper bound on the node's value
    ub: float
    #: sawtooth points of step ``t`` ``ub`` has been checked against
    ub_seen: int
    #: the number of the sawtooth point this node's last backup recorded (-1: none)
    ub_point: int
    #: the lower bound: what alpha vector ``lb_row`` of step ``t`` earns here
    lb: float
    lb_row: int
    #: alpha vectors of step ``t`` ``lb`` has been checked against
    lb_seen: int
    #: None until the node is expanded; then its candidate actions that can
    #: still beat ``lb``, each a :class:`Branch` once made, else :class:`Pending`
    choices: list[Branch | Pending] | None

    def __init__(self, t: int, ids: np.ndarray, probs: np.ndarray, loc: np.ndarray, own: int,
                 sig: np.uint64) -> None:
        self.t = t
        self.ids = ids
        self.probs = probs
        self.loc = loc
        self.own = own
        self.sig = sig
        self.q = None
        self.corner = 0.0
        self.ub = 0.0
        self.ub_seen = 0
        self.ub_point = -1
        self.lb = 0.0
        self.lb_row = 0
        self.lb_seen = 0
        self.choices = None

    @property
    def gap(self) -> float:
        return self.ub - self.lb


@dataclass(frozen=True, slots=True)
class Pending:
    """A candidate action at an expanded node whose branch is not made yet:
    ``bound`` is the corners' upper bound on its Q-value."""

    action: ObserverAction
    bound: float


@dataclass(frozen=True, slots=True, eq=False)
class Branch:
    """An AND node: an action at a node, its observation ``outcomes`` and
    their child nodes (``children[k]`` is the node of ``outcomes[k]``);
    ``weights[k]`` is outcome ``k``'s (probability, expected reward), which
    the action's bounds read at every look (held as plain floats)."""

    action: ObserverAction
    outcomes: list[Outcome]
    children: list[Node]
    weights: tuple[tuple[float, float], ...]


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
    corners: str = ""  # the corner bound of the upper bound ("fast informed" / "fully observable")
    workers: int = 1  # processes that ran trials (agr_plan.contingent.parallel)
    helper_trials: int = 0  # trials the helper processes ran, as of their last exchange
    helper_expanded: int = 0  # nodes they expanded, as of then
    helpers_lost: int = 0  # helper processes that failed (the search went on without them)
    helper_errors: list[str] = field(default_factory=list)  # one line per lost helper
    #: (seconds since the solve began -- the budget's clock --, lower,
    #: upper) of the root at each improvement
    history: list[tuple[float, float, float]] = field(default_factory=list)
    #: seconds and nodes of the exact search that ran first and handed its
    #: sparse model, corners and alpha vectors over (``auto``, :mod:`~agr_plan.contingent.solver`)
    exact_seconds: float = 0.0
    exact_nodes: int = 0


@dataclass
class AnytimeResult:
    value: float
    lower: float
    upper: float
    exact: bool
    stats: AnytimeStats


class AnytimeSearch:
    """HSVI-style trials on an :class:`AgrModel` (see the module docstring).

    ``gap``: stop at this relative root gap (None: only when the bounds meet
    or a budget is spent).  ``lower`` and ``corners``: an alpha-vector set
    and a corner bound to start from (over one sparse model), e.g. an exact
    search's that ran out of its share of the time; else new ones."""

    def __init__(self, model: AgrModel, budget: Budget, gap: float | None = None,
                 progress: Callable[[AnytimeStats], None] | None = None,
                 lower: LowerBound | None = None, seed: int = 0, corners: CornerBound | None = None) -> None:
        self.model = model
        self.budget = budget
        self.gap = gap
        self.progress = progress
        self.horizon = model.horizon
        self.gamma = model.discount
        if lower is None:
            lower = PointBasedLowerBound(SparseModel(model), budget)
        self.sparse = lower.sparse
        self.lower: LowerBound = lower
        self.memo: dict[tuple[int, bytes], Node] = {}
        #: one trial in this many backs the lower bound up over every action
        #: that can beat it; the others over the made branch of highest
        #: upper bound only, which makes no new branches
        self.full_lower_every = 8
        #: the other trials keep a new vector only if it lifts a node's lower
        #: bound by this share of its gap
        self.narrow_share = 0.1
        self._lower_width: int | None = None  # actions of the current trial's lower-bound backups
        #: a trial stops where the gap is below this share of the root's (scaled by γ^-t)
        self.eps_share = 0.8
        self.stats = AnytimeStats()
        #: a trial descends to a branch drawn with probability proportional
        #: to its weighted excess gap from this generator (seeded: the same
        #: trials every run; helper processes get seeds of their own)
        self.rng = random.Random(seed)
        #: branches below this share of the largest excess are not drawn
        #: (between drawing among all and taking the largest: measured on a
        #: large map, it closes more of the gap than either; docs/design.md §5)
        self.draw_floor = 0.1
        #: with helper processes (:mod:`~agr_plan.contingent.parallel`), this
        #: search's lane: (its number, the number of processes).  At an
        #: observation branch of step ``t`` child ``j`` (in the order of the
        #: observations) is in lane ``(j + t) mod processes``; the children of
        #: other lanes are drawn with :attr:`other_lanes` of their weight, so
        #: that the processes' trials spread over different subtrees and
        #: repeat each other's less; the other lanes keep a share of their
        #: weight so that a lane without excess can still follow them
        #: (docs/design.md §5, parallel trials)
        self.lane = (0, 1)
        self.other_lanes = 0.2
        #: called after every trial of :meth:`solve` (the exchange of a
        #: parallel search); None: nothing
        self.trial_hook: Callable[["AnytimeSearch"], None] | None = None
        #: a trial descends no further once :func:`time.perf_counter` passes
        #: this (None: no such deadline); it backs up the path it has.  The
        #: online observer's step: on a large model one level of a trial
        #: can take seconds
        self.halt_at: float | None = None
        self._next_progress = 1.0
        #: set by :meth:`release`: the search's tables are gone
        self.released = False
        ids, probs = self.sparse.vector(model.initial_belief())
        if corners is None:
            corners = self._corners(ids)
        elif corners.sparse is not self.sparse:
            raise ValueError("the corners must number hypotheses as the lower bound does")
        self.upper: UpperBound = SawtoothUpperBound(self.sparse, budget, corners)
        self.root = self.node(0, ids, probs, self.sparse.key(ids, probs))

    def release(self) -> None:
        """Free what only further trials read -- the nodes below the root,
        the upper bound's corners and points, the alpha vectors' values and
        the sparse model's hypotheses -- keeping the alpha vectors (their
        plans, which the online observer follows past its memory limit) and
        the root's bounds.  The target's moves the search memoised in the
        model are dropped too (a belief tracker reads them without storing
        them).  No trial may run afterwards (:attr:`released`)."""
        self.memo.clear()
        self.root.choices = None
        self.upper = None
        self.lower.forget_values()
        self.sparse.forget_hypotheses()
        self.sparse.factored.forget_moves()
        self.model.target.forget_policies()
        self.released = True

    def _corners(self, root: np.ndarray) -> CornerBound | None:
        """The fast informed bound for a target model that spreads beliefs
        where it fits (tighter corners), else None: the fully observable
        ones (for the optimal target they differ only where optimal moves tie)."""
        if not self.model.target.spec.spreads:
            return None
        return InformedCorners.build(self.sparse, root, self.budget)

    # -- nodes -------------------------------------------------------------
    def node(self, t: int, ids: np.ndarray, probs: np.ndarray, key: bytes) -> Node:
        n = self.memo.get((t, key))
        if n is not None:
            return n
        return self._make_nodes(t, [(ids, probs, key)])[0]

    def nodes(self, t: int, beliefs: list[tuple[np.ndarray, np.ndarray, bytes]]) -> list[Node]:
        """The nodes of step ``t`` of ``beliefs`` (ids, probs, key), the
        missing ones made together (:meth:`_make_nodes`), the others
        refreshed."""
        memo = self.memo
        found = [memo.get((t, key)) for _, _, key in beliefs]
        missing = {}  # key -> (ids, probs, key): equal beliefs make one node
        for c, belief in zip(found, beliefs):
            if c is None:
                missing.setdefault(belief[2], belief)
            else:
                self.refresh(c)
        if missing:
            self._make_nodes(t, list(missing.values()))
            found = [memo[(t, key)] if c is None else c for c, (_, _, key) in zip(found, beliefs)]
        return found

    def _make_nodes(self, t: int, beliefs: list[tuple[np.ndarray, np.ndarray, bytes]]) -> list[Node]:
        """New nodes of step ``t``, their first bounds in one numpy pass
        over the beliefs laid end to end: corners, the corners' action
        values, signatures, the sawtooth and the best alpha vector."""
        sp = self.sparse
        lengths = np.fromiter((len(ids) for ids, _, _ in beliefs), dtype=np.int64, count=len(beliefs))
        starts = lengths.cumsum() - lengths
        ids_all = np.concatenate([ids for ids, _, _ in beliefs])
        loc_all = sp.local(t, ids_all)
        out = []
        if t >= self.horizon:
            for (ids, probs, key), a in zip(beliefs, starts.tolist()):
                n = Node(t, ids, probs, loc_all[a:a + len(ids)], sp.own(ids), np.uint64(0))
                self.memo[(t, key)] = n
                out.append(n)
            self.stats.nodes += len(out)
            return out
        probs_all = np.concatenate([probs for _, probs, _ in beliefs])
        upper = self.upper
        corners, q, sigs = upper.belief_bounds(t, loc_all, probs_all, starts)
        ubs = corners if q is None else np.minimum(corners, upper.committed_many(q))
        owner = np.arange(len(beliefs)).repeat(lengths)
        ubs, ub_seen = upper.refine_many(t, loc_all, probs_all, owner, corners, ubs, sigs, q)
        lbs, rows = self.lower.best_many(t, loc_all, probs_all, starts)
        ubs = np.maximum(ubs, lbs)  # floating-point noise only: both are valid bounds
        lb_seen = self.lower.count(t)
        corners, ubs, lbs, rows = corners.tolist(), ubs.tolist(), lbs.tolist(), rows.tolist()
        for k, ((ids, probs, key), a) in enumerate(zip(beliefs, starts.tolist())):
            n = Node(t, ids, probs, loc_all[a:a + len(ids)], sp.own(ids), sigs[k])
            n.corner, n.ub, n.ub_seen = corners[k], ubs[k], ub_seen
            if q is not None:
                n.q = q[k]
            n.lb, n.lb_row, n.lb_seen = lbs[k], rows[k], lb_seen
            self.memo[(t, key)] = n
            out.append(n)
        self.stats.nodes += len(out)
        return out

    def refresh(self, n: Node) -> None:
        """Bring the node's bounds up to date with the vectors and points
        added since its last check."""
        t = n.t
        if t >= self.horizon:
            return
        lower = self.lower
        count = lower.count(t)
        if n.lb_seen < count:
            v, row = lower.best(t, n.loc, n.probs, n.lb_seen)
            if v > n.lb:
                n.lb, n.lb_row = v, row
            n.lb_seen = count
        n.ub, n.ub_seen = self.upper.refine(t, n.loc, n.probs, n.corner, n.ub, n.ub_seen, n.sig, n.q)
        if n.ub < n.lb:  # floating-point noise only: both are valid bounds
            n.ub = n.lb

    def expand(self, n: Node) -> list[Branch | Pending]:
        """The node's candidate actions, each bounded by its corners'
        Q-value until its branch is made."""
        if n.choices is None:
            sp = self.sparse
            corners = self.upper.corner_bound
            acts = sp.candidate_actions(n.ids, n.probs)
            n.choices = [Pending(a, q) for a, q in zip(acts, corners.q_values(n.t, acts, n.ids, n.probs).tolist())]
            self.stats.expanded += 1
            self.budget.nodes += 1
        return n.choices

    def branch(self, n: Node, k: int) -> Branch:
        """Action ``k``'s branch at ``n``: made (with its child nodes) if
        it is not yet, else with its children refreshed."""
        entry = n.choices[k]
        if isinstance(entry, Branch):
            for c in entry.children:
                self.refresh(c)
            return entry
        b = n.choices[k] = self._make_branch(n, entry.action)
        return b

    def _make_branch(self, n: Node, a: ObserverAction) -> Branch:
        outs = self.sparse.outcomes(n.ids, n.probs, a)
        children = self.nodes(n.t + 1, [(o.ids, o.probs, o.key) for o in outs])
        return Branch(a, outs, children, tuple((o.probability, o.reward) for o in outs))

    # -- bounds of an action -----------------------------------------------
    def q_upper(self, b: Branch | Pending) -> float:
        """Upper bound on Q(b, a): the corners' until the branch is made,
        then from the children's bounds."""
        if not isinstance(b, Branch):
            return b.bound
        g = self.gamma
        total = 0.0
        for (p, r), c in zip(b.weights, b.children):
            total += p * (r + g * c.ub)
        return total

    def q_lower(self, b: Branch) -> float:
        """Lower bound on Q(b, a) from the children's (every child made)."""
        g = self.gamma
        return sum(p * (r + g * c.lb) for (p, r), c in zip(b.weights, b.children))

    def _prune(self, n: Node) -> None:
        """Drop actions whose upper bound cannot reach the node's lower
        bound any more (sound: bounds only tighten)."""
        keep = [b for b in n.choices if self.q_upper(b) >= n.lb - _tol(n.lb)]
        if len(keep) < len(n.choices):
            n.choices = keep

    def _best_upper(self, n: Node) -> int:
        """Index of the action with the highest upper bound, with its
        branch made (making a branch can only lower its bound, so look
        again until the best one is made)."""
        q_upper = self.q_upper
        while True:
            best, best_hi = -1, -math.inf
            for k, b in enumerate(n.choices):
                hi = q_upper(b)
                if best < 0 or hi > best_hi + TOL * max(1.0, abs(best_hi)):  # _tol, inline: the search's hottest loop
                    best, best_hi = k, hi
            if isinstance(n.choices[best], Branch):
                return best
            self.branch(n, best)

    # -- backups -----------------------------------------------------------
    def _max_upper(self, actions: list[Branch | Pending]) -> float:
        """``max_a`` of the actions' upper bounds with their children's
        bounds up to date -- refreshing only the branches that can attain
        it: a stale child bound is still an upper bound, so a branch whose
        stale bound is below the best fresh one found cannot be the max."""
        best = -math.inf
        for entry in sorted(actions, key=lambda b: -self.q_upper(b)):
            hi = self.q_upper(entry)
            if hi <= best:
                break
            if isinstance(entry, Branch):
                for c in entry.children:
                    self.refresh(c)
                hi = self.q_upper(entry)
            best = max(best, hi)
        return best

    def backup(self, n: Node) -> None:
        """Bellman backup of both bounds at ``n``: the upper bound over all
        actions, the lower bound over the actions that can still beat it --
        in decreasing order of their upper bounds, each branch made while its
        upper bound exceeds the best lower bound found so far."""
        if n.t >= self.horizon:
            return
        actions = self.expand(n)
        self.stats.backups += 1
        if not actions:  # the observer cannot act: nothing more happens
            n.lb = n.ub = 0.0
            return
        self.refresh(n)
        lo_branch, best_lo = None, -math.inf
        order = sorted(range(len(actions)), key=lambda k: -self.q_upper(actions[k]))
        if self._lower_width is not None:  # a narrow trial: made branches only
            order = [k for k in order if isinstance(actions[k], Branch)][:self._lower_width]
        for k in order:
            # an action whose upper bound cannot beat the best lower bound
            # found (or the node's) cannot give the best plan; it is below the
            # node's new upper bound too, so that backup loses nothing either
            floor = max(n.lb, best_lo)
            if self.q_upper(actions[k]) <= floor + _tol(floor):
                continue
            b = self.branch(n, k)
            lo = self.q_lower(b)
            if lo > best_lo:
                lo_branch, best_lo = b, lo
        best_hi = self._max_upper(actions)
        if best_hi < n.ub - _tol(n.ub):
            n.ub = best_hi
            added = self.upper.add_point(n.t, n.loc, n.probs, best_hi, n.corner, n.sig, n.q,
                                         replaces=n.ub_point if n.ub_point >= 0 else None)
            if added is not None:
                n.ub_point = added
        lift = _tol(n.lb) if self._lower_width is None else max(_tol(n.lb), self.narrow_share * (n.ub - n.lb))
        if lo_branch is not None and best_lo > n.lb + lift:
            last = n.t + 1 >= self.horizon
            plan = {} if last else {o.obs: c.lb_row for o, c in zip(lo_branch.outcomes, lo_branch.children)}
            added = self.lower.backup(n.t, n.loc, n.probs, lo_branch.action, plan, n.lb)
            if added is not None:
                n.lb, n.lb_row = added
                n.lb_seen = self.lower.count(n.t)
        if n.ub < n.lb:
            n.ub = n.lb
        self._prune(n)

    # -- trials ------------------------------------------------------------
    def _trial(self, eps: float, start: Node | None = None) -> list[Node]:
        """One trial (see the module docstring) from the root or ``start``;
        ``eps`` is the target gap at the root, ``eps / γ^(t - t_root)`` at step ``t``.
        Returns the path."""
        path = []
        n = self.root if start is None else start
        g = self.gamma
        t0 = self.root.t  # the root may be a later step's node (the online observer's)
        while n.t < self.horizon:
            threshold = eps / g ** (n.t - t0) if g > 0 else eps
            if n.gap <= threshold or self.budget.spent() or (path and self._halted()):
                break
            path.append(n)
            if not self.expand(n):
                break
            best = n.choices[self._best_upper(n)]
            nxt = self._descend(best, g, threshold)
            if nxt is None:
                break
            n = nxt
        for node in reversed(path):
            self.backup(node)
        self.stats.trials += 1
        return path

    def _halted(self) -> bool:
        return self.halt_at is not None and time.perf_counter() >= self.halt_at

    def _descend(self, b: Branch, g: float, threshold: float) -> Node | None:
        """The child a trial goes on to: one drawn with :attr:`rng` in
        proportion to its weighted excess gap ``P(o) (γ gap - threshold)``
        among the branches with at least :attr:`draw_floor` of the largest
        (those outside this search's :attr:`lane` with :attr:`other_lanes`
        of it); None when no branch has excess left."""
        excess = [o.probability * (g * c.gap - threshold) for o, c in zip(b.outcomes, b.children)]
        top = max(excess, default=0.0)
        if top <= 0.0:
            return None
        floor = self.draw_floor * top
        weights = [e if e >= floor else 0.0 for e in excess]
        me, lanes = self.lane
        if lanes > 1 and len(weights) > 1:
            t = b.children[0].t
            weights = [w if (j + t) % lanes == me else w * self.other_lanes for j, w in enumerate(weights)]
        r = self.rng.random() * sum(weights)
        for c, w in zip(b.children, weights):
            if w > 0.0:
                r -= w
                if r <= 0.0:
                    return c
        return b.children[excess.index(top)]  # rounding left r > 0: the largest

    def step(self) -> None:
        """One trial from the root (``ε`` from the root's gap now)."""
        every = self.full_lower_every
        self._lower_width = None if every <= 1 or self.stats.trials % every == 0 else 1
        self._trial(self.eps_share * self.root.gap)

    def solve(self) -> AnytimeResult:
        root = self.root
        start = time.perf_counter()
        target = self.gap
        self._record()
        while True:
            self.refresh(root)
            if root.gap <= _tol(root.ub):
                self.stats.stopped_by = "exact"
                break
            if target is not None and relative_gap(root.lb, root.ub) <= target:
                self.stats.stopped_by = "gap"
                break
            if self.budget.spent():
                self.stats.stopped_by = self.budget.stopped_by
                break
            before = (root.lb, root.ub)
            self.step()
            if self.trial_hook is not None:
                self.trial_hook(self)
                self.refresh(root)
            if (root.lb, root.ub) != before:
                self._record()
            self._report(start)
        self.stats.seconds = time.perf_counter() - start
        self.stats.alpha_vectors = self.lower.size
        self.stats.upper_points = self.upper.size
        self.stats.corners = self.upper.corner_bound.name
        return AnytimeResult(root.lb, root.lb, root.ub, root.gap <= _tol(root.ub), self.stats)

    def _record(self) -> None:
        self.stats.history.append((self.budget.elapsed(), self.root.lb, self.root.ub))

    def _report(self, start: float) -> None:
        if self.progress is None:
            return
        now = time.perf_counter() - start
        if now >= self._next_progress:
            self._next_progress = now + 1.0
            self.stats.seconds = now
            self.progress(self.stats)

    # -- the plan (agr_plan.contingent.plantree.PlanSource) ----------------
    @property
    def frontier(self) -> VectorPolicy:
        return VectorPolicy(self.lower)

    def plan_root(self) -> Node:
        return self.root

    def _branch_for(self, n: Node, action: ObserverAction) -> Branch:
        """The AND node of ``action`` at ``n`` with its children made (made
        now if the search has none: e.g. an own-task action that the
        dominance merge dropped, or a node it never expanded)."""
        for k, entry in enumerate(n.choices or ()):
            if entry.action.index == action.index:
                return self.branch(n, k)
        return self._make_branch(n, action)

    def plan_step(self, n: Node, expand: bool = True) -> PlanStep:
        """The alpha-vector policy at ``n``: its action and branches where
        the search expanded the node (or, with ``expand``, anywhere), else a
        frontier node (the executor runs the same policy from there)."""
        sp = self.sparse
        belief = sp.belief(n.ids, n.probs)
        if n.t >= self.horizon:
            return PlanStep(n.t, belief, None, 0.0, 0.0, "horizon")
        self.refresh(n)
        # beyond the nodes the search expanded, the policy is unrolled only
        # when the search ended on its own (not by a budget)
        expand = expand and self.budget.stopped_by is None
        if n is not self.root and ((n.choices is None and not expand) or self.budget.overrun()):
            return PlanStep(n.t, belief, None, n.lb, n.ub, "frontier")
        action = self.lower.action_of(n.t, n.lb_row, n.own)
        b = self._branch_for(n, action)
        obs = sp.observations
        children = tuple(sorted(((obs[o.obs], o.probability, o.reward, c)
                                 for o, c in zip(b.outcomes, b.children)), key=lambda x: x[0]))
        status = "exact" if n.gap <= _tol(n.ub) else "bounded"
        return PlanStep(n.t, belief, action.index, n.lb, n.ub, status, children)
