"""An upper bound that holds at every belief and tightens with backups.

Corners: ``C_t(h)``, an upper bound on the value of hypothesis ``h`` known
for certain at step ``t`` -- for a stochastic target the fast informed bound
(:mod:`~agr_plan.contingent.bounds.informed`) where it fits, else the fully
observable value (the observer who knows the hidden state and the goal; the
paper's UB pushed to the goal), or,
when the budget does not leave time to compute it, the *crude* bound
``Σ_{k < H-t} γ^k r_max`` plus the unpaid goal rewards discounted by the
fewest steps the target needs (``h*`` over the largest action cost).  The
corner bound of a belief is ``Σ_h b(h) C_t(h)``.

Points: every belief ``b_i`` the search backs up contributes its backed-up
bound ``v_i``.  Because ``V_t`` is convex in the belief, any ``b`` splits as
``c b_i + (1 - c) b'`` with ``c = min_{h ∈ supp b_i} b(h) / b_i(h)``, so

    V_t(b) <= Σ_h b(h) C_t(h) + c (v_i - Σ_h b_i(h) C_t(h))

-- the *sawtooth* bound (Hauskrecht 2000; HSVI, Smith & Simmons 2004).  The
bound of a belief is the minimum over its corners and all points of its
step.  Corner values are fixed once computed, so every point's correction
stays valid; points only accumulate, so a belief's bound only falls and can
be refreshed incrementally against the points added since its last check.
"""

from __future__ import annotations

import math

import numpy as np

from agr_plan.compile.model import AgrModel, ObserverAction
from agr_plan.contingent.bounds import CornerBound
from agr_plan.contingent.budget import Budget
from agr_plan.contingent.sparse import Grow, SparseModel, ragged

#: the most cells (beliefs x step-local ids) :meth:`SawtoothUpperBound.refine_many`
#: lays out densely; wider batches are refined one belief at a time
DENSE_CELLS = 1 << 16


#: the signature of a retired point (:meth:`SawtoothUpperBound.add_point`): every bit
_RETIRED = np.uint64(0xFFFF_FFFF_FFFF_FFFF)


def _support_bits(loc: np.ndarray) -> np.ndarray:
    """Each local id's bit of a support signature (its id mod 64)."""
    return np.left_shift(np.uint64(1), (loc % 64).astype(np.uint64))


class _Buffer:
    """A growable 1-D numpy array."""

    __slots__ = ("data", "n")

    def __init__(self, dtype) -> None:
        self.data = np.empty(64, dtype=dtype)
        self.n = 0

    def extend(self, values: np.ndarray) -> None:
        need = self.n + len(values)
        if need > len(self.data):
            cap = len(self.data)
            while cap < need:
                cap *= 2
            new = np.empty(cap, dtype=self.data.dtype)
            new[:self.n] = self.data[:self.n]
            self.data = new
        self.data[self.n:need] = values
        self.n = need

    def view(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        return self.data[start:self.n if stop is None else stop]


class CrudeBound:
    """``C_t(h)`` without any search: best step reward every remaining step,
    plus the goal rewards not yet paid at the earliest time they can be."""

    def __init__(self, model: AgrModel) -> None:
        self.model = model
        rmax = 0.0 if not model.actions else max(
            sum(max(0.0, r.amount) for r in a.operator.rewards) + a.penalty for a in model.actions)
        self.rmax = rmax
        costs = [op.cost for op in model.task.target_operators]
        self._cmax = max(costs) if costs and max(costs) > 0 else None
        observer_written = 0
        for op in model.task.observer_operators:
            observer_written |= op.written
        # h* is a bound on the target's steps only if the observer cannot move it
        self._timing = self._cmax is not None and not observer_written & model.target.mask & ~model.target.provided

    def value(self, t: int, goal: int, state: int) -> float:
        steps = self.model.horizon - t
        if steps <= 0:
            return 0.0
        total = self.steps_total(t)
        delay = self.goal_delay(goal, state)
        if 0 <= delay < steps:
            total += self.model.goal_reward * self.model.discount ** delay
        return total + self.observer_bonus(state)  # summed in the order this bound always used

    def steps_total(self, t: int) -> float:
        """``Σ_k γ^k r_max`` over the steps left after ``t``."""
        m = self.model
        steps = m.horizon - t
        if steps <= 0:
            return 0.0
        g = m.discount
        return self.rmax * (steps if g == 1.0 else (1 - g ** steps) / (1 - g))

    def goal_delay(self, goal: int, state: int) -> int:
        """The earliest step (from now) at which the goal reward can be paid
        in ``state``: 0 where the target's timing is not a bound, -1 where no
        positive goal reward is left to pay (paid, none, or the goal
        unreachable)."""
        m = self.model
        if not m.goal_reward > 0 or state & m.goal_flag:
            return -1
        if not self._timing:
            return 0
        h = m.target.h(state, goal)
        if h == math.inf:
            return -1
        return max(0, math.ceil(h / self._cmax - 1e-9) - 1)

    def observer_bonus(self, state: int) -> float:
        """The observer's own goal reward, where it is positive and unpaid."""
        m = self.model
        return m.observer_goal_reward if m.observer_goal_reward > 0 and not state & m.observer_goal_flag else 0.0

    def expected(self, t: int, probs: np.ndarray, delays: np.ndarray, bonuses: np.ndarray) -> float:
        """``Σ_h b(h) C_t(h)`` for a belief given per hypothesis by its
        :meth:`goal_delay` and :meth:`observer_bonus` (what :meth:`value`
        computes one hypothesis at a time)."""
        m = self.model
        steps = m.horizon - t
        if steps <= 0:
            return 0.0
        paid = (delays >= 0) & (delays < steps)
        goal = m.goal_reward * (probs[paid] * m.discount ** delays[paid].astype(np.float64)).sum()
        return self.steps_total(t) * float(probs.sum()) + float(goal) + float(probs @ bonuses)


class FullyObservableCorners:
    """``V_FO(t, h)`` over numbered hypotheses, vectorised: the exact
    finite-horizon value of the observer who knows the hypothesis (the
    target's moves included), by backward induction over the layers of
    hypotheses reachable from the requested ones.

    In a known state, the actions that change nothing share one
    continuation ``C`` (same target move, same bonuses), so only the actions
    that change the state and one inert representative are expanded:
    ``Q_FO(h, a) = r(h, a) + C(h)`` for the rest.  When the budget's soft
    deadline has passed, hypotheses not yet valued get the crude bound
    instead (a Bellman backup of valid upper bounds stays valid)."""

    name = "fully observable"

    def __init__(self, sparse: SparseModel, budget: Budget) -> None:
        self.sparse = sparse
        self.model = self.sparse.model
        self.budget = budget
        self.crude = CrudeBound(self.model)
        self.gamma = self.model.discount
        H = self.model.horizon
        self._v = [Grow(np.float64, np.nan) for _ in range(H)] + [Grow(np.float64, 0.0)]
        self._cont = [Grow(np.float64, 0.0) for _ in range(H)]
        self._crude_at: list[set[int]] = [set() for _ in range(H)]  # local ids valued by the crude bound
        #: per step and action index: Q_FO at the local ids where the action
        #: changes the state (NaN elsewhere)
        self._active: list[dict[int, Grow]] = [{} for _ in range(H)]

    def _array(self, t: int) -> np.ndarray:
        return self._v[t].ensure(self.sparse.local_size(t))

    def _cont_array(self, t: int) -> np.ndarray:
        return self._cont[t].ensure(self.sparse.local_size(t))

    def _active_array(self, t: int, action: ObserverAction) -> np.ndarray:
        g = self._active[t].get(action.index)
        if g is None:
            g = self._active[t][action.index] = Grow(np.float64, np.nan)
        return g.ensure(self.sparse.local_size(t))

    def values(self, t: int, loc: np.ndarray) -> np.ndarray:
        """``V_FO`` at step ``t``'s local ids (computed on demand)."""
        v = self._array(t)
        out = v[loc]
        if np.isnan(out).any():
            self._compute(t, np.unique(loc[np.isnan(out)]))
            out = self._v[t].a[loc]
        return out

    def _compute(self, t: int, loc: np.ndarray) -> None:
        sp = self.sparse
        H = self.model.horizon
        layers = [loc]
        k = t
        cut = None  # first layer valued by the crude bound
        while len(layers[-1]):
            if self.budget.soft_spent():
                cut = len(layers) - 1
                break
            if k + 1 >= H:
                break
            gids = sp.global_ids(k, layers[-1])
            plan = [(a, gids[pos[expand]]) for a, pos, expand, _ in sp.expansion(gids, by_mask=False)
                    if expand.any()]  # observations do not matter here
            cost = sum(sp.fill_cost(a, sel) for a, sel in plan)
            if self.budget.soft_spent(cost, sp.fill_mb(cost)):
                cut = len(layers) - 1
                break
            succ = [sp.gather(a, sel)[1] for a, sel in plan]
            nxt = sp.local(k + 1, np.unique(np.concatenate(succ))) if succ else np.empty(0, np.int64)
            v1 = self._array(k + 1)
            layers.append(nxt[np.isnan(v1[nxt])])
            k += 1
        if cut is not None:
            for j in range(cut, len(layers)):
                kk = t + j
                v = self._array(kk)
                gids = sp.global_ids(kk, layers[j])
                for i, g in zip(layers[j].tolist(), gids.tolist()):
                    if v[i] != v[i]:
                        goal, s = sp.hypotheses[g]
                        v[i] = self.crude.value(kk, goal, s)
                        self._crude_at[kk].add(i)
            layers = layers[:cut]
        for j in range(len(layers) - 1, -1, -1):
            kk = t + j
            lay = layers[j]
            if not len(lay):
                continue
            gids = sp.global_ids(kk, lay)
            best = np.full(len(lay), -math.inf)
            cont = np.zeros(len(lay))
            for a, pos, expand, inert in sp.expansion(gids, by_mask=False):
                sel = gids[pos]
                imm = sp.immediate(a, sel)
                q = np.empty(len(pos))
                if expand.any():
                    q[expand] = self._q(kk, a, sel[expand])
                rest = ~expand  # inert, not the representative: its continuation came first
                q[rest] = imm[rest] + cont[pos[rest]]
                fresh = expand & inert
                cont[pos[fresh]] = q[fresh] - imm[fresh]
                best[pos] = np.maximum(best[pos], q)
                act = ~inert
                if act.any():
                    self._active_array(kk, a)[lay[pos[act]]] = q[act]
            best[best == -math.inf] = 0.0  # no action applicable: nothing more happens
            self._cont_array(kk)[lay] = cont
            self._array(kk)[lay] = best

    def _q(self, t: int, action: ObserverAction, gids: np.ndarray) -> np.ndarray:
        """``Q_FO(t, h, a)`` per hypothesis (global ids) by its transition
        rows; step t+1 valued."""
        sp = self.sparse
        owner, s2, prob, rew, _ = sp.gather(action, gids)
        contrib = prob * rew
        if t + 1 < self.model.horizon:
            contrib = contrib + self.gamma * prob * self.values(t + 1, sp.local(t + 1, s2))
        return np.bincount(owner, weights=contrib, minlength=len(gids))

    def q_values(self, t: int, actions, ids: np.ndarray, probs: np.ndarray) -> np.ndarray:
        """``Σ_h b(h) Q_FO(t, h, a)`` for each action: upper bounds on
        ``Q(b, a)`` (for the inert pairs ``r(h, a) + C(h)``; for a hypothesis
        valued by the crude bound, that bound)."""
        sp = self.sparse
        loc = sp.local(t, ids)
        v = self.values(t, loc)
        cont = self._cont_array(t)[loc]
        crude = self._crude_at[t]
        rough = [pos for pos, i in enumerate(loc.tolist()) if i in crude] if crude else []
        out = np.empty(len(actions))
        for k, a in enumerate(actions):
            q = sp.immediate(a, ids) + cont
            if a.index in self._active[t]:
                qa = self._active_array(t, a)[loc]
                has = ~np.isnan(qa)
                q[has] = qa[has]
            q[rough] = v[rough]  # valued by the crude bound: Q <= V
            out[k] = float(q @ probs)
        return out

    def action_rows(self, t: int, loc: np.ndarray) -> None:
        """No table of ``Q(h, a)`` for every action here (it would cost a
        :meth:`q_values` per node): None."""
        return None

    def action_values(self, t: int, loc: np.ndarray, probs: np.ndarray) -> None:
        """No cheap ``Σ_h b(h) Q(h, a)`` for every action here: None."""
        return None


class SawtoothUpperBound:
    """Corner values per step and the sawtooth over backed-up points.

    ``corners``: the corner bound; by default the fully observable one.

    Where the corners give ``q_b(a) = Σ_h b(h) Q(h, a)`` for every action
    (the fast informed bound), so that ``V(b) <= max_a q_b(a)`` at every
    belief, the sawtooth uses it for the remainder too:
    ``b = c b_i + (1 - c) b'`` gives
    ``V(b) <= c v_i + (1 - c) max_a q_{b'}(a) = c v_i + max_a (q_b(a) - c q_{b_i}(a))``,
    never above the plain sawtooth (``max_a q_{b'} <= Σ_h b'(h) C(h)``)."""

    def __init__(self, sparse: SparseModel, budget: Budget, corners: CornerBound | None = None) -> None:
        model = sparse.model
        self.model = model
        self.sparse = sparse
        self.budget = budget
        self.corner_bound: CornerBound = FullyObservableCorners(sparse, budget) if corners is None else corners
        H = model.horizon
        self._scratch = [np.zeros(16) for _ in range(H)]
        self._pid = [_Buffer(np.int64) for _ in range(H)]
        self._pp = [_Buffer(np.float64) for _ in range(H)]
        self._starts = [_Buffer(np.int64) for _ in range(H)]
        self._lengths = [_Buffer(np.int64) for _ in range(H)]
        self._sigs = [_Buffer(np.uint64) for _ in range(H)]
        self._delta = [_Buffer(np.float64) for _ in range(H)]
        self._value = [_Buffer(np.float64) for _ in range(H)]
        self._width = len(model.actions)
        self._qpoint = [_Buffer(np.float64) for _ in range(H)]  # per point: q_{b_i}, NaN when unknown

    def points(self, t: int) -> int:
        return self._starts[t].n if t < self.model.horizon else 0

    @property
    def size(self) -> int:
        return sum(s.n for s in self._starts)

    @staticmethod
    def signature(loc: np.ndarray) -> np.uint64:
        """64-bit summary of a support: a point whose signature has a bit
        the belief's lacks cannot lie in the belief's support (c = 0)."""
        return np.bitwise_or.reduce(_support_bits(loc))

    # -- corners -------------------------------------------------------------
    def corners(self, t: int, loc: np.ndarray) -> np.ndarray:
        """``C_t`` at the local ids (computed once each, then fixed)."""
        return self.corner_bound.values(t, loc)

    def corner_value(self, t: int, loc: np.ndarray, probs: np.ndarray) -> float:
        if t >= self.model.horizon:
            return 0.0
        return float(self.corners(t, loc) @ probs)

    def action_values(self, t: int, loc: np.ndarray, probs: np.ndarray) -> np.ndarray | None:
        """``q_b(a) = Σ_h b(h) Q(h, a)`` per action (-inf where not
        applicable) where the corners give it cheaply, else None."""
        if t >= self.model.horizon:
            return None
        return self.corner_bound.action_values(t, loc, probs)

    def belief_bounds(self, t: int, loc: np.ndarray, probs: np.ndarray, starts: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        """For beliefs of step ``t < H`` laid end to end (belief ``k``'s
        local ids and probabilities from ``starts[k]`` to the next start), in
        one pass: their corner values, their :meth:`action_values` as rows
        (None where the corners give none) and their signatures
        (:meth:`signature`)."""
        corners = np.add.reduceat(self.corners(t, loc) * probs, starts)
        rows = self.corner_bound.action_rows(t, loc)
        q = None if rows is None else np.add.reduceat(rows * probs[:, None], starts, axis=0)
        sigs = np.bitwise_or.reduceat(_support_bits(loc), starts)
        return corners, q, sigs

    @staticmethod
    def committed_many(q: np.ndarray) -> np.ndarray:
        """:meth:`committed` of each row of ``q``."""
        finite = np.isfinite(q)
        out = np.where(finite, q, -np.inf).max(axis=1)
        out[~finite.any(axis=1)] = 0.0
        return out

    @staticmethod
    def committed(q: np.ndarray) -> float:
        """``max_a q_b(a)`` over the applicable actions (0 when none is):
        an upper bound on ``V_t(b)``, at most the corner value (one action
        for every hypothesis)."""
        finite = q[np.isfinite(q)]
        return float(finite.max()) if len(finite) else 0.0

    # -- points ----------------------------------------------------------------
    def add_point(self, t: int, loc: np.ndarray, probs: np.ndarray, value: float, corner: float,
                  sig: np.uint64 | None = None, q: np.ndarray | None = None,
                  replaces: int | None = None) -> int | None:
        """Record ``value >= V_t(b)`` at the belief (ids, probs); ``sig``
        its :meth:`signature` and ``q`` its :meth:`action_values` when
        known.  Returns the point's number (None: no better than the
        corners, not recorded).

        ``replaces``: an earlier point of the same belief (and ``q``) with a
        higher value.  Its sawtooth bound at any belief has the same ratio
        ``c`` and a larger value, so the new point's is at most it
        everywhere: the old one is retired -- its signature set to every
        bit, so the signature test skips it for all but a belief whose
        support covers every residue, where it is still a valid (weaker)
        bound.  A node backed up again records a point at the same belief
        each time; retiring the earlier ones keeps every bound as it was
        and the points a look scans fewer."""
        if value >= corner:
            return None  # no better than the corners: nothing to add
        if replaces is not None:
            self._sigs[t].data[replaces] = _RETIRED
        self._append(t, np.array([len(loc)]), loc, probs, np.array([value]), np.array([corner]),
                     np.array([self.signature(loc) if sig is None else sig], dtype=np.uint64),
                     np.full(self._width, np.nan) if q is None else q)
        return self._starts[t].n - 1

    def add_points(self, t: int, lengths: np.ndarray, loc: np.ndarray, probs: np.ndarray,
                   values: np.ndarray) -> int:
        """:meth:`add_point` for beliefs of step ``t < H`` laid end to end
        (belief ``k`` has ``lengths[k]`` of the local ids and probabilities)
        with their values, corners and ``q`` from this bound's own tables,
        in one pass; returns how many were added (those below their corners)."""
        ends = np.cumsum(lengths)
        corners, q, sigs = self.belief_bounds(t, loc, probs, ends - lengths)
        keep = values < corners
        if not keep.all():
            entry = np.repeat(keep, lengths)
            loc, probs = loc[entry], probs[entry]
            lengths, values, corners, sigs = lengths[keep], values[keep], corners[keep], sigs[keep]
            q = None if q is None else q[keep]
        if len(lengths):
            self._append(t, lengths, loc, probs, values, corners, sigs,
                         np.full(len(lengths) * self._width, np.nan) if q is None else q.ravel())
        return len(lengths)

    def _append(self, t: int, lengths: np.ndarray, loc: np.ndarray, probs: np.ndarray, values: np.ndarray,
                corners: np.ndarray, sigs: np.ndarray, q: np.ndarray) -> None:
        """Points laid end to end into step ``t``'s buffers (``q``: their
        action values, row after row)."""
        self._value[t].extend(values)
        self._qpoint[t].extend(q)
        self._starts[t].extend(self._pid[t].n + np.cumsum(lengths) - lengths)
        self._lengths[t].extend(lengths)
        self._sigs[t].extend(sigs)
        self._pid[t].extend(loc)
        self._pp[t].extend(probs)
        self._delta[t].extend(values - corners)

    def point_arrays(self, t: int, start: int, stop: int):
        """Points ``start..stop`` of step ``t``, concatenated: (lengths, local
        ids, probabilities, values) -- to hand to another search
        (:mod:`~agr_plan.contingent.parallel`)."""
        st = self._starts[t].data[start:stop]
        ln = self._lengths[t].data[start:stop]
        at = ragged(st, ln)
        return ln.copy(), self._pid[t].data[at], self._pp[t].data[at], self._value[t].data[start:stop].copy()

    def refine_many(self, t: int, loc: np.ndarray, probs: np.ndarray, owner: np.ndarray, corners: np.ndarray,
                    current: np.ndarray, sigs: np.ndarray, q: np.ndarray | None) -> tuple[np.ndarray, int]:
        """:meth:`refine` against every point of step ``t < H`` for beliefs
        laid end to end (``owner``: the belief of each entry; ``corners``,
        ``current``, ``sigs`` and the rows of ``q`` theirs), in
        one pass over the (belief, point) pairs the signatures let through;
        the same bounds as one :meth:`refine` each."""
        n = self._starts[t].n
        out = np.array(current, dtype=np.float64)
        if n == 0:
            return out, n
        node, pt = ((self._sigs[t].view()[None, :] & ~sigs[:, None]) == 0).nonzero()
        if not len(node):
            return out, n
        size = self.sparse.local_size(t)
        if len(sigs) * size > DENSE_CELLS:  # too wide to lay out: one belief at a time
            return self._refine_each(t, loc, probs, owner, corners, out, sigs, q), n
        # the beliefs as dense rows over the step's local ids
        dense = np.zeros((len(sigs), size))
        dense[owner, loc] = probs
        ln = self._lengths[t].data[pt]
        at = ragged(self._starts[t].data[pt], ln)
        ends = ln.cumsum()
        ratios = dense.ravel().take((node * size).repeat(ln) + self._pid[t].data[at]) / self._pp[t].data[at]
        c = np.minimum.reduceat(ratios, ends - ln)
        np.minimum.at(out, node, self._pair_bounds(t, pt, c, corners[node], None if q is None else q[node]))
        return out, n

    def _pair_bounds(self, t: int, pt: np.ndarray, c: np.ndarray, corner, q: np.ndarray | None) -> np.ndarray:
        """The sawtooth bound of (belief, point ``pt``) pairs with ratios
        ``c``: the belief's ``corner`` (one, or one per pair) plus ``c``
        times the point's margin, and where ``q`` (the belief's action
        values: one row for all pairs, or one row per pair) is given, the
        committed remainder ``c v_i + max_a (q_b(a) - c q_{b_i}(a))`` when
        it is lower."""
        bounds = corner + c * self._delta[t].data[pt]
        if q is None:
            return bounds
        n = self._starts[t].n
        points = self._qpoint[t].data[:n * self._width].reshape(n, self._width)
        applicable = np.isfinite(q)
        if q.ndim == 1:  # one belief: its applicable actions once
            cols = applicable.nonzero()[0]
            if not len(cols):
                return bounds  # no action applicable: no remainder bound
            rest = points[np.ix_(pt, cols)]  # a copy: q_{b_i}(a) of the pairs' points
            rest *= -c[:, None]
            rest += q[cols]
            rest = rest.max(axis=1)  # NaN: unknown q_{b_i}
        else:
            rest = points[pt]
            rest *= -c[:, None]
            rest += q
            rest[~applicable] = -np.inf
            rest = rest.max(axis=1)  # NaN: unknown q_{b_i}
            rest[~applicable.any(axis=1)] = np.nan  # no action applicable: no remainder bound
        rest += c * self._value[t].data[pt]
        return np.fmin(bounds, rest)

    def _refine_each(self, t: int, loc: np.ndarray, probs: np.ndarray, owner: np.ndarray, corners: np.ndarray,
                     out: np.ndarray, sigs: np.ndarray, q: np.ndarray | None) -> np.ndarray:
        """:meth:`refine_many` by one :meth:`refine` per belief."""
        ends = np.cumsum(np.bincount(owner, minlength=len(sigs)))
        for k, (a, b) in enumerate(zip([0] + ends[:-1].tolist(), ends.tolist())):
            out[k] = self.refine(t, loc[a:b], probs[a:b], float(corners[k]), float(out[k]), 0, sigs[k],
                                 None if q is None else q[k])[0]
        return out

    def refine(self, t: int, loc: np.ndarray, probs: np.ndarray, corner: float, current: float,
               seen: int, sig: np.uint64 | None = None, q: np.ndarray | None = None) -> tuple[float, int]:
        """``min(current, sawtooth over points seen..)``, and the new count
        (``sig``: the belief's :meth:`signature`, computed when not given;
        ``q``: its :meth:`action_values`, for the committed remainder)."""
        if t >= self.model.horizon:
            return 0.0, 0
        n = self._starts[t].n
        if seen >= n:
            return current, n
        if sig is None:
            sig = self.signature(loc)
        cand = ((self._sigs[t].view(seen) & ~sig) == 0).nonzero()[0]
        if not len(cand):
            return current, n
        cand += seen
        scratch = self._scratch[t]
        size = self.sparse.local_size(t)
        if size > len(scratch):
            cap = len(scratch)
            while cap < size:
                cap *= 2
            self._scratch[t] = scratch = np.zeros(cap)
        ln = self._lengths[t].data[cand]
        gather = ragged(self._starts[t].data[cand], ln)
        scratch[loc] = probs
        ratios = scratch[self._pid[t].data[gather]] / self._pp[t].data[gather]
        scratch[loc] = 0.0
        c = np.minimum.reduceat(ratios, ln.cumsum() - ln)
        bounds = self._pair_bounds(t, cand, c, corner, q)
        return min(current, float(np.min(bounds))), n
