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
from typing import Callable, Protocol

import numpy as np

from agr_plan.compile.model import ObserverAction
from agr_plan.contingent.bounds import LowerBound
from agr_plan.contingent.sparse import Grow, SparseModel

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

    def __init__(self, sparse: SparseModel, expired: Callable[[], bool] | None = None) -> None:
        self.sparse = sparse
        model = sparse.model
        self.model = model
        self.horizon = model.horizon
        self.gamma = model.discount
        self._own_mask = model.task.observer_mask
        self._vectors: list[list[AlphaVector]] = [[] for _ in range(self.horizon)]
        #: per step, the vectors' values as (hypotheses x vectors) -- a belief
        #: reads whole rows, contiguous (NaN: not computed yet)
        self._values: list[np.ndarray] = [np.full((64, 4), np.nan) for _ in range(self.horizon)]
        self._ok = [Grow(bool, False) for _ in range(self.horizon)]
        self.own_task = OwnTaskPolicy(sparse)
        self.base = self._add_policy(self.own_task)
        self._add_policy(GreedyPolicy(sparse, self.own_task, expired))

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
        """Step ``t``'s value table with room for ``rows`` vectors at
        ``cols`` local ids (indexed ``[local id, vector row]``), grown by
        half in each dimension that needs it (doubling both can leave twice
        the room the values need, and these tables are among the search's
        largest)."""
        v = self._values[t]
        c, r = v.shape
        if rows <= r and cols <= c:
            return v
        nr, nc = r, c
        while nr < rows:
            nr += max(1, nr // 2)
        while nc < cols:
            nc += max(1, nc // 2)
        new = np.full((nc, nr), np.nan)
        new[:c, :r] = v
        self._values[t] = new
        return new

    # -- values ----------------------------------------------------------------
    def _valid(self, t: int) -> np.ndarray:
        """Columns of step ``t`` where every vector of ``Γ_t`` is computed."""
        return self._ok[t].ensure(self.sparse.local_size(t))

    def ensure(self, t: int, loc: np.ndarray) -> None:
        """Compute every vector of ``Γ_t`` at the local ids ``loc``."""
        if t >= self.horizon:
            return
        ok = self._valid(t)
        bad = loc[~ok[loc]]
        if len(bad):
            cols = np.unique(bad)
            self._evaluate(t, self._vectors[t], cols)
            ok[cols] = True

    def _evaluate(self, t: int, rows: list[AlphaVector], cols: np.ndarray) -> None:
        """Values of ``rows`` (vectors of step ``t``) at local ids ``cols``,
        vectorised over the columns: gather each needed action's transition
        rows once, make the successors valid at ``t + 1``, then combine."""
        sp = self.sparse
        gids = sp.global_ids(t, cols)
        own_of = sp.own_ids(gids)
        owns_arr, own_at = np.unique(own_of, return_inverse=True)
        owns = owns_arr.tolist()
        jobs = []  # (row, action, column mask or None)
        needed: dict[int, ObserverAction] = {}
        for alpha in rows:
            if alpha.policy is None:
                jobs.append((alpha, alpha.action, None))
                needed[alpha.action.index] = alpha.action
            else:
                for k in owns:
                    a = alpha.policy.action(t, sp.owns[k])
                    if a is not None:
                        jobs.append((alpha, a, own_of == k))
                        needed[a.index] = a
        last = t + 1 >= self.horizon
        data = {}
        successors = []
        for idx, a in needed.items():
            owner, succ, prob, rew, obs = sp.gather(a, gids)
            s2 = None if last else sp.local(t + 1, succ)
            if s2 is not None:
                successors.append(s2)
            holds = a.operator.precondition.holds
            applicable = np.array([holds(sp.owns[k]) for k in owns], dtype=bool)[own_at]  # per own state, then per column
            data[idx] = (owner, s2, prob, prob * rew, obs, applicable)
        if successors:
            self.ensure(t + 1, np.concatenate(successors))
        vals = self._grow(t, len(self._vectors[t]), self.sparse.local_size(t))
        nxt = None if last else self._values[t + 1]
        n_obs = len(sp.observations)
        gamma = self.gamma
        results: dict[int, np.ndarray] = {}
        for alpha, a, mask in jobs:
            owner, s2, p, pr, o, applicable = data[a.index]
            contrib = pr
            if not last:
                table = np.full(n_obs, alpha.default.row, dtype=np.int64)  # observation -> child row
                if alpha.children:
                    table[list(alpha.children)] = [child.row for child in alpha.children.values()]
                contrib = pr + gamma * p * nxt[s2, table[o]]
            v = np.bincount(owner, weights=contrib, minlength=len(gids))
            v[~applicable] = NEG_INF
            out = results.get(alpha.row)
            if out is None:
                out = results[alpha.row] = np.full(len(gids), NEG_INF)
            if mask is None:
                out[:] = v
            else:
                out[mask] = v[mask]
        for r, out in results.items():
            vals[cols, r] = out
        for alpha in rows:  # vectors with no applicable action anywhere here
            if alpha.row not in results:
                vals[cols, alpha.row] = NEG_INF

    def values(self, alpha: AlphaVector, loc: np.ndarray) -> np.ndarray:
        """``α`` at the local ids ``loc`` of step ``alpha.t``."""
        t = alpha.t
        vals = self._grow(t, len(self._vectors[t]), self.sparse.local_size(t))
        out = vals[loc, alpha.row]
        missing = np.isnan(out)
        if missing.any():
            self._evaluate(t, [alpha], np.unique(loc[missing]))
            out = self._values[t][loc, alpha.row]
        return out

    def best(self, t: int, loc: np.ndarray, probs: np.ndarray, start: int = 0) -> tuple[float, int]:
        """(max over vectors ``start..`` of ``b·α``, its row) at the belief
        with local ids ``loc``; (-inf, -1) when there are none."""
        if t >= self.horizon:
            return 0.0, 0
        n = len(self._vectors[t])
        if start >= n:
            return NEG_INF, -1
        self.ensure(t, loc)
        dots = probs @ self._values[t][loc, start:n]  # NaN and -inf entries propagate without a warning (probs > 0)
        dots = np.where(np.isnan(dots), NEG_INF, dots)
        k = int(np.argmax(dots))
        return float(dots[k]), start + k

    def best_many(self, t: int, loc: np.ndarray, probs: np.ndarray, starts: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`best` over every vector at beliefs of step ``t < H`` laid
        end to end (belief ``k`` from ``starts[k]`` to the next start), in
        one pass: the values and the rows."""
        n = len(self._vectors[t])
        self.ensure(t, loc)
        dots = np.add.reduceat(self._values[t][loc, :n] * probs[:, None], starts, axis=0)
        dots = np.where(np.isnan(dots), NEG_INF, dots)
        rows = np.argmax(dots, axis=1)
        return dots[np.arange(len(starts)), rows], rows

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
            ok = self._valid(t)
            ok[loc] = False  # recomputed below with the other columns
            cols = np.flatnonzero(ok[:self.sparse.local_size(t)])
            if len(cols):
                self._evaluate(t, [alpha], cols)
            ok[loc] = True
            return v, alpha.row
        self._vectors[t].pop()  # not an improvement: take it back (the last row)
        self._values[t][:, alpha.row] = np.nan
        return None

    def add_vectors(self, t: int, plans: list[tuple[ObserverAction, dict[int, AlphaVector], AlphaVector | None]]
                    ) -> list[AlphaVector]:
        """Add the plans "``action``, then ``children[o]`` after observation
        ``o`` (``default`` otherwise)" to ``Γ_t`` as they are -- vectors
        another search backed up (:mod:`~agr_plan.contingent.parallel`),
        valid at every belief like any plan -- and value them at the
        step's computed hypotheses in one pass."""
        new = [self._add(t, action, children, default) for action, children, default in plans]
        if new:
            cols = np.flatnonzero(self._valid(t)[:self.sparse.local_size(t)])
            if len(cols):
                self._evaluate(t, new, cols)
        return new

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
        #: per (own state, action index): (pessimistic reward, next own state) --
        #: the same own state recurs at every step of a long horizon
        self._step: dict[tuple[int, int], tuple[float, int]] = {}

    def _reward(self, own: int, action: ObserverAction) -> float:
        r = action.penalty
        for term in action.operator.rewards:
            if term.condition.support & ~self._own_mask:
                r += min(0.0, term.amount)
            elif term.condition.holds(own):
                r += term.amount
        return r

    def _apply(self, own: int, action: ObserverAction) -> tuple[float, int]:
        key = (own, action.index)
        hit = self._step.get(key)
        if hit is None:
            hit = self._step[key] = (self._reward(own, action), action.operator.apply(own) & self._own_mask)
        return hit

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
        step = self._apply
        layers = [{own}]
        for k in range(t, self.horizon - 1):
            layers.append({step(o, a)[1] for o in layers[-1] if (k, o) not in memo for a in actions(o)})
        for k in range(self.horizon - 1, t - 1, -1):
            for o in sorted(layers[k - t]):
                if (k, o) in memo:
                    continue
                best: tuple[float, ObserverAction | None] = (NEG_INF, None)
                for a in actions(o):
                    r, nxt = step(o, a)
                    cont = memo[(k + 1, nxt)][0] if k + 1 < self.horizon else 0.0
                    v = r + self.gamma * cont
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

    def __init__(self, sparse: SparseModel, fallback: OwnStatePolicy,
                 expired: Callable[[], bool] | None = None) -> None:
        self.fallback = fallback
        self._table: dict[tuple[int, int], ObserverAction] = {}
        model = sparse.model
        ids, probs = sparse.vector(model.initial_belief())
        frontier = {sparse.own(ids): (ids, probs, 1.0)}
        for t in range(model.horizon):
            if expired is not None and expired():
                break  # later steps follow the fallback: still a policy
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

    def __init__(self, lower: LowerBound) -> None:
        self.lower = lower
        self.sparse = lower.sparse

    def decide(self, t: int, belief) -> tuple[ObserverAction | None, float]:
        """(action, guaranteed value) at ``belief`` (a model Belief)."""
        if t >= self.lower.horizon:
            return None, 0.0
        return self.decide_at(t, *self.sparse.vector(belief))

    def decide_at(self, t: int, ids: np.ndarray, probs: np.ndarray) -> tuple[ObserverAction | None, float]:
        """As :meth:`decide`, at the belief of sorted ids and probabilities."""
        if t >= self.lower.horizon:
            return None, 0.0
        sp = self.sparse
        v, row = self.lower.best(t, sp.local(t, ids), probs)
        return self.lower.action_of(t, row, sp.own(ids)), v

    def action(self, t: int, belief) -> int:
        a, _ = self.decide(t, belief)
        if a is None:
            raise ValueError("no applicable observer action at this belief")
        return a.index

    def value(self, t: int, belief) -> float:
        return self.decide(t, belief)[1]
