"""A lower bound that holds at every belief: alpha vectors per time step.

An *alpha vector* ``α`` at step ``t`` is a conditional plan -- an action,
then for each observation a plan from step ``t + 1`` -- valued per
hypothesis: ``α(h) = Σ_{h'} T(h' | h, a) (r(h, a, h') + γ α_{o(h')}(h'))``.
Its value at a belief is linear, ``b·α``, and the policy that takes, at each
belief ``b`` of step ``t``, the action of ``argmax_{α ∈ Γ_t} b·α`` earns at
least ``max_{α ∈ Γ_t} b·α`` from ``b`` (backward induction: every vector of
``Γ_t`` is built from vectors of ``Γ_{t+1}``).  This is the lower bound of
point-based value iteration (Pineau, Gordon & Thrun 2003; HSVI, Smith &
Simmons 2004/2005; SARSOP, Kurniawati, Hsu & Lee 2008), here for a finite
horizon with one family ``Γ_t`` per step.

* ``Γ_t`` starts with the vectors of two trivial policies that depend on the
  step and the observer's own state only, so they are applicable at every
  belief: the *own-task* plan (the observer ignores the target and follows
  the optimal plan of its own task, a dynamic programme over its own state
  with rewards that depend on hidden atoms counted pessimistically --
  "always work" in the corridor, "walk to the work station, then work" on
  the map) and the *open-loop greedy* plan from the initial belief (at each
  step the action with the highest expected immediate reward under the
  predicted belief, split only by the observer's own state).  Every belief
  thus has a finite bound at least as good as the better of them.
* A *point-based backup* at a belief ``b`` of step ``t`` takes an action and,
  for each observation, the best vector of ``Γ_{t+1}`` at its posterior; the
  plan is kept as a new vector of ``Γ_t`` when it improves the bound at
  ``b``.  Observations the plan did not meet at ``b`` continue with the
  own-task vector.
* Vectors are evaluated lazily, only at the hypotheses where a belief asks
  (a numpy matrix per step over the step's hypotheses, NaN = not computed),
  and vectorised over a whole belief at a time.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from agr_plan.compile.model import AgrModel, ObserverAction, Observation
from agr_plan.contingent.sparse import SparseModel

NEG_INF = -math.inf


class OwnStatePolicy(Protocol):
    """A policy that sees only the step and the observer's own state."""

    name: str

    def action(self, t: int, own: int) -> ObserverAction | None: ...


class AlphaVector:
    """A conditional plan from step ``t`` (see the module docstring).

    Either a fixed ``action`` with ``children`` (observation id -> plan of
    step ``t + 1``; other observations continue with ``default``), or the
    step-``t`` slice of an :class:`OwnStatePolicy` (``policy``; its action
    depends on the own state, and every observation continues with the
    policy's next slice, ``default``)."""

    __slots__ = ("t", "row", "action", "children", "default", "policy")

    def __init__(self, t: int, row: int, action: ObserverAction | None, children: dict[int, "AlphaVector"],
                 default: "AlphaVector | None", policy: OwnStatePolicy | None = None) -> None:
        self.t = t
        self.row = row
        self.action = action
        self.children = children
        self.default = default
        self.policy = policy

    def action_at(self, own: int) -> ObserverAction | None:
        return self.action if self.policy is None else self.policy.action(self.t, own)

    def __repr__(self) -> str:
        name = self.action.name if self.policy is None else self.policy.name
        return f"AlphaVector(t={self.t}, row={self.row}, {name})"


class PointBasedLowerBound:
    """``Γ_t`` for t = 0 .. H-1 with lazy, vectorised per-hypothesis values."""

    def __init__(self, sparse: SparseModel) -> None:
        self.sparse = sparse
        model = sparse.model
        self.model = model
        self.horizon = model.horizon
        self.gamma = model.discount
        self._own_mask = model.task.observer_mask
        self._vectors: list[list[AlphaVector]] = [[] for _ in range(self.horizon)]
        self._values: list[np.ndarray] = [np.full((4, 64), np.nan) for _ in range(self.horizon)]
        self.own_task = OwnTaskPolicy(sparse)
        self.base = self._add_policy(self.own_task)
        self._add_policy(GreedyPolicy(sparse, self.own_task))

    # -- bookkeeping -------------------------------------------------------
    def count(self, t: int) -> int:
        return len(self._vectors[t]) if t < self.horizon else 1

    @property
    def size(self) -> int:
        """Vectors in all steps (own-task vectors included)."""
        return sum(len(v) for v in self._vectors)

    def vector(self, t: int, row: int) -> AlphaVector:
        return self._vectors[t][row]

    def _add(self, t: int, action: ObserverAction | None, children: dict, default: AlphaVector | None,
             policy: OwnStatePolicy | None = None) -> AlphaVector:
        rows = self._vectors[t]
        alpha = AlphaVector(t, len(rows), action, children, default, policy)
        rows.append(alpha)
        self._grow(t, len(rows), 1)
        return alpha

    def _add_policy(self, policy: OwnStatePolicy) -> tuple[AlphaVector, ...]:
        """The vectors of an own-state policy, one per step."""
        chain: list[AlphaVector] = []
        nxt = None
        for t in range(self.horizon - 1, -1, -1):
            nxt = self._add(t, None, {}, nxt, policy)
            chain.append(nxt)
        return tuple(reversed(chain))

    def _grow(self, t: int, rows: int, cols: int) -> np.ndarray:
        v = self._values[t]
        r, c = v.shape
        if rows <= r and cols <= c:
            return v
        nr, nc = r, c
        while nr < rows:
            nr *= 2
        while nc < cols:
            nc *= 2
        new = np.full((nr, nc), np.nan)
        new[:r, :c] = v
        self._values[t] = new
        return new

    # -- values ----------------------------------------------------------------
    def values(self, alpha: AlphaVector, loc: np.ndarray) -> np.ndarray:
        """``α`` at the local ids ``loc`` of step ``alpha.t`` (filled lazily)."""
        t = alpha.t
        vals = self._grow(t, len(self._vectors[t]), self.sparse.local_size(t))
        out = vals[alpha.row, loc]
        missing = np.isnan(out)
        if missing.any():
            todo = np.unique(loc[missing])
            computed = self._compute(alpha, todo)
            vals = self._values[t]
            vals[alpha.row, todo] = computed
            out = vals[alpha.row, loc]
        return out

    def _compute(self, alpha: AlphaVector, loc: np.ndarray) -> np.ndarray:
        t = alpha.t
        sp = self.sparse
        gids = np.fromiter((sp.global_id(t, i) for i in loc.tolist()), dtype=np.int64, count=len(loc))
        result = np.full(len(loc), NEG_INF)
        if alpha.policy is None:
            groups = {alpha.action: np.arange(len(loc))}
        else:
            by_action: dict[ObserverAction, list[int]] = {}
            by_own: dict[int, list[int]] = {}
            for k, g in enumerate(gids.tolist()):
                by_own.setdefault(sp.hypotheses[g][1] & self._own_mask, []).append(k)
            for own, ks in sorted(by_own.items()):
                a = alpha.policy.action(t, own)
                if a is not None:
                    by_action.setdefault(a, []).extend(ks)
            groups = {a: np.asarray(ks, dtype=np.int64) for a, ks in by_action.items()}
        for a, ks in groups.items():
            sel = gids[ks]
            own_ok = np.fromiter((a.operator.precondition.holds(sp.hypotheses[g][1] & self._own_mask)
                                  for g in sel.tolist()), dtype=bool, count=len(sel))
            if not own_ok.all():
                ks, sel = ks[own_ok], sel[own_ok]
                if not len(ks):
                    continue
            start, length, succ, prob, rew, obs = sp.rows(a, sel)
            st, ln = start[sel], length[sel]
            total = int(ln.sum())
            ends = np.cumsum(ln)
            gather = np.repeat(st - ends + ln, ln) + np.arange(total)
            owner = np.repeat(np.arange(len(sel)), ln)
            p = prob[gather]
            contrib = p * rew[gather]
            if t + 1 < self.horizon:
                o = obs[gather]
                s2 = succ[gather]
                cont = np.empty(total)
                default = alpha.default
                by_child: dict[int, tuple[AlphaVector, list[np.ndarray]]] = {}
                for ob in np.unique(o).tolist():
                    child = alpha.children.get(ob, default)
                    entry = by_child.get(id(child))
                    mask = o == ob
                    if entry is None:
                        by_child[id(child)] = (child, [mask])
                    else:
                        entry[1].append(mask)
                for child, masks in by_child.values():
                    mask = masks[0] if len(masks) == 1 else np.logical_or.reduce(masks)
                    cont[mask] = self.values(child, sp.local(t + 1, s2[mask]))
                contrib = contrib + self.gamma * p * cont
            result[ks] = np.bincount(owner, weights=contrib, minlength=len(sel))
        return result

    def best(self, t: int, loc: np.ndarray, probs: np.ndarray, start: int = 0) -> tuple[float, int]:
        """(max over vectors ``start..`` of ``b·α``, its row) at the belief
        with local ids ``loc``; (-inf, -1) when there are none."""
        if t >= self.horizon:
            return 0.0, 0
        rows = self._vectors[t]
        if start >= len(rows):
            return NEG_INF, -1
        vals = self._grow(t, len(rows), self.sparse.local_size(t))
        block = vals[start:len(rows)][:, loc]
        missing = np.isnan(block)
        if missing.any():
            for r in np.flatnonzero(missing.any(axis=1)).tolist():
                block[r] = self.values(rows[start + r], loc)
        with np.errstate(invalid="ignore"):
            dots = block @ probs
        dots = np.where(np.isnan(dots), NEG_INF, dots)
        k = int(np.argmax(dots))
        return float(dots[k]), start + k

    # -- backup ----------------------------------------------------------------
    def backup(self, t: int, loc: np.ndarray, probs: np.ndarray, action: ObserverAction,
               children: dict[int, int], current: float, tol: float = 1e-9) -> tuple[float, int] | None:
        """Add the plan "``action``, then vector ``children[o]`` of step
        ``t + 1`` after observation ``o``" to ``Γ_t`` if it beats ``current``
        at the belief; returns its (value, row) or None."""
        last = t + 1 >= self.horizon
        plan = {} if last else {o: self._vectors[t + 1][r] for o, r in children.items()}
        alpha = self._add(t, action, plan, None if last else self.base[t + 1])
        v = float(self.values(alpha, loc) @ probs)
        if v > current + tol * max(1.0, abs(current)):
            return v, alpha.row
        self._vectors[t].pop()  # not an improvement: take it back (the last row)
        self._values[t][alpha.row, :] = np.nan
        return None

    def action_of(self, t: int, row: int, own: int) -> ObserverAction:
        return self._vectors[t][row].action_at(own)


class OwnTaskPolicy:
    """The observer's own task alone: a backward dynamic programme over
    (step, own state) with the reward terms that read hidden atoms counted
    pessimistically (``min(0, r)``); ties go to the lower action index."""

    name = "own-task"

    def __init__(self, sparse: SparseModel) -> None:
        self.sparse = sparse
        self.horizon = sparse.model.horizon
        self.gamma = sparse.model.discount
        self._own_mask = sparse.own_mask
        self._memo: dict[tuple[int, int], tuple[float, ObserverAction | None]] = {}

    def _reward(self, own: int, action: ObserverAction) -> float:
        r = action.penalty
        for term in action.operator.rewards:
            if term.condition.support & ~self._own_mask:
                r += min(0.0, term.amount)
            elif term.condition.holds(own):
                r += term.amount
        return r

    def action(self, t: int, own: int) -> ObserverAction | None:
        return self._value(t, own)[1]

    def _value(self, t: int, own: int) -> tuple[float, ObserverAction | None]:
        """Iterative over the own states reachable from ``own`` (no
        recursion at any horizon)."""
        if t >= self.horizon:
            return 0.0, None
        memo = self._memo
        hit = memo.get((t, own))
        if hit is not None:
            return hit
        actions = self.sparse.applicable
        mask = self._own_mask
        layers = [{own}]
        for k in range(t, self.horizon - 1):
            layers.append({a.operator.apply(o) & mask for o in layers[-1] if (k, o) not in memo
                           for a in actions(o)})
        for k in range(self.horizon - 1, t - 1, -1):
            for o in sorted(layers[k - t]):
                if (k, o) in memo:
                    continue
                best: tuple[float, ObserverAction | None] = (NEG_INF, None)
                for a in actions(o):
                    cont = memo[(k + 1, a.operator.apply(o) & mask)][0] if k + 1 < self.horizon else 0.0
                    v = self._reward(o, a) + self.gamma * cont
                    if v > best[0]:
                        best = (v, a)
                memo[(k, o)] = best
        return memo[(t, own)]


class GreedyPolicy:
    """Open-loop greedy from the initial belief: at step ``t`` in own state
    ``o``, the candidate action with the highest expected immediate reward
    under the belief predicted without observations (split only by own
    state); own states the prediction never reaches follow ``fallback``."""

    name = "open-loop greedy"

    def __init__(self, sparse: SparseModel, fallback: OwnStatePolicy) -> None:
        self.fallback = fallback
        self._table: dict[tuple[int, int], ObserverAction] = {}
        model = sparse.model
        ids, probs = sparse.vector(model.initial_belief())
        frontier = {sparse.own(ids): (ids, probs, 1.0)}
        for t in range(model.horizon):
            nxt: dict[int, dict[int, float]] = {}
            for own in sorted(frontier):
                ids, probs, mass = frontier[own]
                acts = sparse.candidate_actions(ids, probs)
                if not acts:
                    continue
                a = max(acts, key=lambda x: (sparse.expected_reward(x, ids, probs), -x.index))
                self._table[(t, own)] = a
                if t + 1 >= model.horizon:
                    continue
                for o in sparse.outcomes(ids, probs, a):
                    o_own = sparse.own(o.ids)
                    acc = nxt.setdefault(o_own, {})
                    for i, p in zip(o.ids.tolist(), (o.probs * (o.probability * mass)).tolist()):
                        acc[i] = acc.get(i, 0.0) + p
            frontier = {}
            for own, acc in nxt.items():
                keys = sorted(acc)
                w = np.fromiter((acc[k] for k in keys), dtype=np.float64, count=len(keys))
                total = float(w.sum())
                frontier[own] = (np.asarray(keys, dtype=np.int64), w / total, total)

    def action(self, t: int, own: int) -> ObserverAction | None:
        a = self._table.get((t, own))
        return a if a is not None else self.fallback.action(t, own)


class VectorPolicy:
    """The alpha-vector policy over the model's beliefs: at a belief ``b`` of
    step ``t`` it takes the action of ``argmax_{α ∈ Γ_t} b·α`` and earns at
    least that maximum from ``b`` on (see the module docstring).  This is
    what plans follow at their frontier nodes."""

    def __init__(self, lower: PointBasedLowerBound) -> None:
        self.lower = lower
        self.sparse = lower.sparse

    def decide(self, t: int, belief) -> tuple[ObserverAction | None, float]:
        """(action, guaranteed value) at ``belief`` (a model Belief)."""
        if t >= self.lower.horizon:
            return None, 0.0
        sp = self.sparse
        ids, probs = sp.vector(belief)
        v, row = self.lower.best(t, sp.local(t, ids), probs)
        return self.lower.action_of(t, row, sp.own(ids)), v

    def action(self, t: int, belief) -> int:
        a, _ = self.decide(t, belief)
        if a is None:
            raise ValueError("no applicable observer action at this belief")
        return a.index

    def value(self, t: int, belief) -> float:
        return self.decide(t, belief)[1]
