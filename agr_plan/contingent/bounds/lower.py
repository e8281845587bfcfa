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
* An evaluation that would pass the budget's soft deadline (its transition
  rows are estimated by :meth:`SparseModel.fill_cost
  <agr_plan.contingent.sparse.SparseModel.fill_cost>`) values the vectors at
  those hypotheses (unless it is small, :data:`SMALL_SECONDS`) by the
  *crude* bound instead: the least reward any
  action can pay at every remaining step, plus the goal rewards where they
  are negative (:func:`crude_lower`).  A vector's entries are then lower
  bounds on what its plan earns rather than that value, which is all the
  policy's guarantee needs: following the plan earns at least ``b·α``.
"""

from __future__ import annotations

import math
from typing import Callable, Protocol

import numpy as np

from agr_plan.compile.model import AgrModel, ObserverAction
from agr_plan.contingent.bounds import LowerBound
from agr_plan.contingent.budget import Budget
from agr_plan.contingent.sparse import Grow, SparseModel
from agr_plan.task.task import Anchored

NEG_INF = -math.inf
#: an evaluation estimated to take less runs even past the deadline (not
#: past the time limit's tolerance): the plan extracted after a spent budget
#: still needs its vectors' values.  The estimate counts the rows to gather,
#: not the target's policies they meet for the first time, so many small
#: evaluations in a row can still take seconds: hence the tolerance.
SMALL_SECONDS = 0.05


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


def crude_lower(model: AgrModel, worst: float | None = None) -> np.ndarray:
    """Per step ``t`` (``0..H``): a lower bound on what any plan earns from
    any hypothesis over the remaining ``H - t`` steps -- every step pays
    ``worst`` (default: the least an action can, all its negative reward
    terms and its penalty together; 0 when that is positive, as when the
    observer has no action left), and each goal reward is paid at once where
    it is negative (:func:`goal_rewards_lower`)."""
    if worst is None:
        worst = min((sum(min(0.0, r.amount) for r in a.operator.rewards) + a.penalty for a in model.actions),
                    default=0.0)
    worst = min(0.0, worst)
    g = model.discount
    out = np.zeros(model.horizon + 1)
    for t in range(model.horizon - 1, -1, -1):
        out[t] = worst + g * out[t + 1]
    out[:model.horizon] += goal_rewards_lower(model)
    return out


def goal_rewards_lower(model: AgrModel) -> float:
    """A lower bound on the goal rewards any plan is paid: each is paid at
    most once, and a discounted negative payment is at least the payment."""
    return min(0.0, model.goal_reward) + min(0.0, model.observer_goal_reward)


class PointBasedLowerBound:
    """``Γ_t`` for t = 0 .. H-1 with lazy, vectorised per-hypothesis values.

    ``budget``: an evaluation whose rows would pass its soft deadline or
    its memory's soft limit (:meth:`Budget.soft_spent
    <agr_plan.contingent.budget.Budget.soft_spent>`) uses the crude bound
    (module docstring); a small one (:data:`SMALL_SECONDS`) is cut only by
    the memory or past the time limit's tolerance (:meth:`Budget.overrun
    <agr_plan.contingent.budget.Budget.overrun>`), so that the plan extracted
    after a spent time or node budget still has its vectors' values.  None:
    never cut."""

    def __init__(self, sparse: SparseModel, budget: Budget | None = None) -> None:
        self.sparse = sparse
        model = sparse.model
        self.model = model
        self.horizon = model.horizon
        self.gamma = model.discount
        self._budget = budget
        self._crude: np.ndarray | None = None  # crude_lower, made at the first cut
        #: hypotheses valued by the crude bound, per step (local ids): reported, and tested
        self.crude_count = [0] * self.horizon
        self._own_mask = model.task.observer_mask
        self._vectors: list[list[AlphaVector]] = [[] for _ in range(self.horizon)]
        #: per step, the vectors' values as (hypotheses x vectors) -- a belief
        #: reads whole rows, contiguous (NaN: not computed yet)
        self._values: list[np.ndarray] = [np.full((64, 4), np.nan) for _ in range(self.horizon)]
        self._ok = [Grow(bool, False) for _ in range(self.horizon)]
        self.own_task = OwnTaskPolicy(sparse)
        self.base = self._add_policy(self.own_task)
        self._add_policy(GreedyPolicy(sparse, self.own_task, None if budget is None else budget.soft_spent))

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

    def forget_values(self) -> None:
        """Drop the values at hypotheses computed so far (the vectors stay,
        and would be valued afresh): the tables of a search that runs no more."""
        self._values = [np.full((64, 4), np.nan) for _ in range(self.horizon)]
        self._ok = [Grow(bool, False) for _ in range(self.horizon)]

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
        cost = sum(sp.fill_cost(a, gids) for a in needed.values())
        budget = self._budget
        if budget is not None and (budget.memory_soft_spent(sp.fill_mb(cost)) or budget.overrun()
                                   or (cost > SMALL_SECONDS and budget.soft_spent(cost, sp.fill_mb(cost)))):
            self._crude_values(t, rows, cols, jobs)
            return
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

    def _crude_values(self, t: int, rows: list[AlphaVector], cols: np.ndarray, jobs: list) -> None:
        """:meth:`_evaluate` by the crude bound: each vector's entry is
        :func:`crude_lower` at ``t`` where its action is applicable, -inf
        elsewhere (as an evaluated vector's); the own-task vectors', where
        the own state evolves by itself, the own-task programme's value
        plus the goal rewards at their worst."""
        sp = self.sparse
        own_task = self.own_task
        if self._crude is None:
            root_own = sp.own(sp.vector(self.model.initial_belief())[0])
            worst = None
            if own_task.own_closed:
                own_task.value(0, root_own)  # meets every own state reachable within the horizon
                worst = own_task.worst_reward()
            self._crude = crude_lower(self.model, worst)
        vals = self._grow(t, len(self._vectors[t]), sp.local_size(t))
        gids = sp.global_ids(t, cols)
        owns = sp.own_ids(gids)
        applicable: dict[int, np.ndarray] = {}
        for alpha in rows:
            vals[cols, alpha.row] = NEG_INF  # no applicable action: as evaluated
        once = goal_rewards_lower(self.model)
        for alpha, a, mask in jobs:
            ok = applicable.get(a.index)
            if ok is None:
                ok = applicable[a.index] = sp.applicable_at(a, owns)
            if mask is not None:
                ok = ok & mask
            at = cols[ok]
            if alpha.policy is own_task and own_task.own_closed:
                v = np.array([own_task.value(t, sp.owns[k]) for k in owns[ok].tolist()]) + once
            else:
                v = self._crude[t]
            vals[at, alpha.row] = v
        self.crude_count[t] += len(cols)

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
        k = int(dots.argmax())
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
        rows = dots.argmax(axis=1)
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
    pessimistically (``min(0, r)``); ties go to the lower action index.

    When no effect on the observer's own atoms reads a hidden atom
    (:attr:`own_closed`), the own state evolves the same whatever the
    hypothesis, so the programme's value :meth:`value` is a lower bound on
    what the policy earns from every hypothesis of that own state, apart
    from the goal rewards, which it leaves out (:func:`crude_lower` adds
    them at their worst)."""

    name = "own-task"

    def __init__(self, sparse: SparseModel) -> None:
        self.sparse = sparse
        model = sparse.model
        self.horizon = model.horizon
        self.gamma = model.discount
        self._own_mask = own = sparse.own_mask
        #: the programme over the own states met (numbered in ``_index``):
        #: values per (step, own state), step H included, and the action
        #: index chosen (-1: none applicable)
        self._index: dict[int, int] = {}
        self._owns: list[int] = []
        self._values = np.zeros((self.horizon + 1, 0))
        self._choice = np.zeros((self.horizon, 0), dtype=np.int64)
        #: per (own state, action index): (pessimistic reward, next own state) --
        #: the same own state recurs at every step of a long horizon
        self._step: dict[tuple[int, int], tuple[float, int]] = {}
        #: per action: the terms reading hidden atoms counted at their worst
        #: (plus the penalty), and the other terms indexed by anchor atoms
        self._fixed: list[float] = []
        self._own_terms: list[Anchored] = []
        closed = True
        for a in model.actions:
            terms = a.operator.rewards
            self._fixed.append(a.penalty + sum(min(0.0, r.amount) for r in terms if r.condition.support & ~own))
            self._own_terms.append(Anchored.of([r for r in terms if not r.condition.support & ~own]))
            closed = closed and not any(e.condition.support & ~own and (e.add | e.delete) & own
                                        for e in a.operator.effects)
        #: does the own state evolve by the own state alone (see the class docstring)?
        self.own_closed = closed

    def _reward(self, own: int, action: ObserverAction) -> float:
        r = self._fixed[action.index]
        for term in self._own_terms[action.index].candidates(own):
            if term.condition.holds(own):
                r += term.amount
        return r

    def _apply(self, own: int, action: ObserverAction) -> tuple[float, int]:
        key = (own, action.index)
        hit = self._step.get(key)
        if hit is None:
            hit = self._step[key] = (self._reward(own, action), action.operator.apply(own) & self._own_mask)
        return hit

    def value(self, t: int, own: int) -> float:
        """The programme's value at (step, own state): with
        :attr:`own_closed`, a lower bound on the policy's return without
        goal rewards."""
        return self._value(t, own)[0] if t < self.horizon else 0.0

    def worst_reward(self) -> float:
        """The least pessimistic reward of any (own state, action) the
        programme met (call after :meth:`value` at the root's own state:
        then every own state reachable within the horizon was met)."""
        return min((r for r, _ in self._step.values()), default=0.0)

    def action(self, t: int, own: int) -> ObserverAction | None:
        return self._value(t, own)[1]

    def _value(self, t: int, own: int) -> tuple[float, ObserverAction | None]:
        if t >= self.horizon:
            return 0.0, None
        k = self._index.get(own)
        if k is None:
            self._extend(own)
            k = self._index[own]
        a = int(self._choice[t, k])
        return float(self._values[t, k]), (self.sparse.model.actions[a] if a >= 0 else None)

    def _extend(self, own: int) -> None:
        """Number the own states reachable from ``own`` that are new, and
        solve the programme again over all of them: one backward pass per
        step over the (own states x actions) table of rewards and
        successors (ties to the lower action index, as :meth:`action` says)."""
        index, owns = self._index, self._owns
        stack = [own]
        while stack:
            o = stack.pop()
            if o in index:
                continue
            index[o] = len(owns)
            owns.append(o)
            stack.extend(self._apply(o, a)[1] for a in self.sparse.applicable(o))
        n, width = len(owns), len(self.sparse.model.actions)
        succ = np.full((n, width), -1, dtype=np.int64)
        reward = np.full((n, width), NEG_INF)
        for k, o in enumerate(owns):
            for a in self.sparse.applicable(o):
                r, nxt = self._apply(o, a)
                succ[k, a.index], reward[k, a.index] = index[nxt], r
        applicable = succ >= 0
        H = self.horizon
        values = np.zeros((H + 1, n))
        choice = np.full((H, n), -1, dtype=np.int64)
        with np.errstate(invalid="ignore"):  # -inf rewards of inapplicable actions
            for t in range(H - 1, -1, -1):
                q = np.where(applicable, reward + self.gamma * values[t + 1][np.maximum(succ, 0)], NEG_INF)
                best = q.argmax(axis=1)
                v = q[np.arange(n), best]
                values[t] = v
                choice[t] = np.where(v > NEG_INF, best, -1)
        self._values, self._choice = values, choice


class GreedyPolicy:
    """Open-loop greedy from the initial belief: at step ``t`` in own state
    ``o``, the candidate action with the highest expected immediate reward
    under the belief predicted without observations (split only by own
    state); own states the prediction never reaches follow ``fallback``."""

    name = "open-loop greedy"

    def __init__(self, sparse: SparseModel, fallback: OwnStatePolicy,
                 expired: Callable[[float, float], bool] | None = None) -> None:
        self.fallback = fallback
        self._table: dict[tuple[int, int], ObserverAction] = {}
        model = sparse.model
        ids, probs = sparse.vector(model.initial_belief())
        frontier = {sparse.own(ids): (ids, probs, 1.0)}
        for t in range(model.horizon):
            # the rows of one action per own state are built (the chosen one's)
            cost = sum(max((sparse.fill_cost(a, ids) for a in sparse.applicable(sparse.own(ids))), default=0.0)
                       for ids, _, _ in frontier.values())
            if expired is not None and expired(cost, sparse.fill_mb(cost)):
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
