"""An upper bound that holds at every belief and tightens with backups.

Corners: ``C_t(h)``, an upper bound on the value of hypothesis ``h`` known
for certain at step ``t`` -- the fully observable value (the observer who
knows the hidden state and the goal; the paper's UB pushed to the goal), or,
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
from typing import Callable

import numpy as np

from agr_plan.compile.model import AgrModel
from agr_plan.contingent.bounds import FullyObservableBound
from agr_plan.contingent.budget import Budget
from agr_plan.contingent.sparse import SparseModel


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
        m = self.model
        steps = m.horizon - t
        if steps <= 0:
            return 0.0
        g = m.discount
        total = self.rmax * (steps if g == 1.0 else (1 - g ** steps) / (1 - g))
        if m.goal_reward > 0 and not state & m.goal_flag:
            delay = 0
            if self._timing:
                h = m.target.h(state, goal)
                if h == math.inf:
                    delay = None
                else:
                    delay = max(0, math.ceil(h / self._cmax - 1e-9) - 1)
            if delay is not None and delay < steps:
                total += m.goal_reward * g ** delay
        if m.observer_goal_reward > 0 and not state & m.observer_goal_flag:
            total += m.observer_goal_reward
        return total


class SawtoothUpperBound:
    """Corner values per step and the sawtooth over backed-up points."""

    def __init__(self, sparse: SparseModel, budget: Budget) -> None:
        model = sparse.model
        self.model = model
        self.sparse = sparse
        self.budget = budget
        self.crude = CrudeBound(model)
        self.fully_observable = FullyObservableBound(
            model, fallback=self.crude.value, expired=budget.soft_spent)
        H = model.horizon
        self._corners = [np.full(16, np.nan) for _ in range(H)]
        self._scratch = [np.zeros(16) for _ in range(H)]
        self._pid = [_Buffer(np.int64) for _ in range(H)]
        self._pp = [_Buffer(np.float64) for _ in range(H)]
        self._starts: list[list[int]] = [[] for _ in range(H)]
        self._delta = [_Buffer(np.float64) for _ in range(H)]

    def points(self, t: int) -> int:
        return len(self._starts[t]) if t < self.model.horizon else 0

    @property
    def size(self) -> int:
        return sum(len(s) for s in self._starts)

    # -- corners -------------------------------------------------------------
    def corners(self, t: int, loc: np.ndarray) -> np.ndarray:
        """``C_t`` at the local ids (computed once each, then fixed)."""
        c = self._corners[t]
        n = self.sparse.local_size(t)
        if n > len(c):
            cap = len(c)
            while cap < n:
                cap *= 2
            new = np.full(cap, np.nan)
            new[:len(c)] = c
            self._corners[t] = c = new
        out = c[loc]
        missing = np.isnan(out)
        if missing.any():
            fo = self.fully_observable.value
            sp = self.sparse
            for k in np.flatnonzero(missing).tolist():
                i = int(loc[k])
                g, s = sp.hypotheses[sp.global_id(t, i)]
                c[i] = out[k] = fo(t, s, g)
        return out

    def corner_value(self, t: int, loc: np.ndarray, probs: np.ndarray) -> float:
        if t >= self.model.horizon:
            return 0.0
        return float(self.corners(t, loc) @ probs)

    # -- points ----------------------------------------------------------------
    def add_point(self, t: int, loc: np.ndarray, probs: np.ndarray, value: float, corner: float) -> None:
        """Record ``value >= V_t(b)`` at the belief (ids, probs)."""
        if value >= corner:
            return  # no better than the corners: nothing to add
        self._starts[t].append(self._pid[t].n)
        self._pid[t].extend(loc)
        self._pp[t].extend(probs)
        self._delta[t].extend(np.array([value - corner]))

    def refine(self, t: int, loc: np.ndarray, probs: np.ndarray, corner: float, current: float,
               seen: int) -> tuple[float, int]:
        """``min(current, sawtooth over points seen..)``, and the new count."""
        if t >= self.model.horizon:
            return 0.0, 0
        starts = self._starts[t]
        n = len(starts)
        if seen >= n:
            return current, n
        scratch = self._scratch[t]
        size = self.sparse.local_size(t)
        if size > len(scratch):
            cap = len(scratch)
            while cap < size:
                cap *= 2
            self._scratch[t] = scratch = np.zeros(cap)
        scratch[loc] = probs
        lo = starts[seen]
        pid = self._pid[t].view(lo)
        ratios = scratch[pid] / self._pp[t].view(lo)
        offsets = np.asarray(starts[seen:], dtype=np.int64) - lo
        c = np.minimum.reduceat(ratios, offsets)
        scratch[loc] = 0.0
        bound = corner + float(np.min(c * self._delta[t].view(seen)))
        return min(current, bound), n
