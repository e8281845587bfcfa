"""The exact finite-horizon value of a flat POMDP from its start belief.

:func:`optimal_value` is expectimax over the belief tree,
``V_k(b) = max_a [ r(b, a) + discount * sum_o P(o | b, a) V_{k-1}(b_ao) ]``,
``V_0 = 0``, memoised on ``(k, belief)`` with probabilities rounded to 12
digits, so beliefs reached along different paths are solved once.  Two exact
reductions keep it fast on models like the corridor, and neither changes
the value:

* *identical successors*: actions with the same distribution over next
  beliefs differ only in their immediate reward, so only the best of them
  is searched (e.g. every door that no hypothesis stands at acts like
  ``idle``, minus its cost);
* *bound pruning*: the fully observable (MDP) value ``U_k(s)``, computed
  over the states reachable in exactly ``H - k`` steps, bounds ``V_k`` from
  above; actions are searched best bound first and an action whose bound
  ``r(b, a) + discount * sum_o P(o) U_{k-1}(b_ao)`` does not exceed the best
  exact value found is skipped.

Fine for small models (the corridor, a small map, textbook problems); the
belief tree grows exponentially in general.  :func:`policy_value` evaluates a
given policy (e.g. SARSOP's alpha vectors) the same way, exactly.
"""

from __future__ import annotations

import time
from typing import Callable

from agr_plan.errors import ExportError
from agr_plan.pomdp.flat import FlatPomdp

#: a belief: ((state, probability), ...) sorted by state
SparseBelief = tuple[tuple[int, float], ...]
DIGITS = 12


class _Flat:
    """Index tables of a FlatPomdp for fast belief updates."""

    def __init__(self, pomdp: FlatPomdp) -> None:
        self.pomdp = pomdp
        self.discount = pomdp.discount
        self.na = len(pomdp.actions)
        self.succ = [[tuple((s2, p) for s2, p, _ in row if p > 0.0) for row in rows] for rows in pomdp.transitions]
        self.rew = [list(r) for r in pomdp.expected_rewards()]
        self.emit = [[tuple((o, q) for o, q in row if q > 0.0) for row in rows] for rows in pomdp.emissions]
        self.det = [[row[0][0] if len(row) == 1 else -1 for row in rows] for rows in self.emit]

    def step(self, belief: SparseBelief, a: int) -> tuple[float, list[tuple[float, SparseBelief, tuple]]]:
        """(expected reward, [(probability, next belief, its key), ...]) of
        ``a`` in ``belief``, branches sorted by observation."""
        succ, rew, det, emit = self.succ[a], self.rew[a], self.det[a], self.emit[a]
        reward = 0.0
        groups: dict[int, dict[int, float]] = {}
        for s, p in belief:
            reward += p * rew[s]
            for s2, q in succ[s]:
                w = p * q
                o = det[s2]
                if o >= 0:
                    d = groups.get(o)
                    if d is None:
                        d = groups[o] = {}
                    d[s2] = d.get(s2, 0.0) + w
                else:
                    for o, z in emit[s2]:
                        d = groups.get(o)
                        if d is None:
                            d = groups[o] = {}
                        d[s2] = d.get(s2, 0.0) + w * z
        out = []
        for o in sorted(groups):
            d = groups[o]
            mass = sum(d.values())
            if mass <= 0.0:
                continue
            nb = tuple((s2, w / mass) for s2, w in sorted(d.items()))
            out.append((mass, nb, tuple((s2, round(p, DIGITS)) for s2, p in nb)))
        return reward, out


def _start(pomdp: FlatPomdp, start: SparseBelief | None) -> SparseBelief:
    b = tuple(sorted((s, p) for s, p in (pomdp.start if start is None else start) if p > 0.0))
    total = sum(p for _, p in b)
    if not b or total <= 0.0:
        raise ExportError("the start belief is empty")
    return tuple((s, p / total) for s, p in b)


def mdp_bound(pomdp: FlatPomdp, horizon: int, start: SparseBelief | None = None) -> list[dict[int, float]]:
    """``U[k][s]``: the fully observable optimal ``k``-step value, for the
    states reachable from the start in exactly ``horizon - k`` steps."""
    f = _Flat(pomdp)
    b0 = _start(pomdp, start)
    levels = [sorted({s for s, _ in b0})]
    for _ in range(horizon):
        nxt = set()
        for s in levels[-1]:
            for a in range(f.na):
                nxt.update(s2 for s2, _ in f.succ[a][s])
        levels.append(sorted(nxt))
    U: list[dict[int, float]] = [dict() for _ in range(horizon + 1)]
    U[0] = {s: 0.0 for s in levels[horizon]}
    g = f.discount
    for k in range(1, horizon + 1):
        prev = U[k - 1]
        cur = U[k]
        for s in levels[horizon - k]:
            cur[s] = max(f.rew[a][s] + g * sum(p * prev[s2] for s2, p in f.succ[a][s]) for a in range(f.na))
    return U


class _Budget:
    def __init__(self, time_limit: float | None) -> None:
        self.deadline = None if time_limit is None else time.perf_counter() + time_limit
        self.nodes = 0

    def tick(self) -> None:
        self.nodes += 1
        if self.deadline is not None and self.nodes % 256 == 0 and time.perf_counter() > self.deadline:
            raise ExportError(f"the exact evaluation exceeded its time limit after {self.nodes} beliefs")


#: ``value(k, belief, key)``: the ``k``-step value of ``belief``; ``key`` is
#: the belief rounded to ``DIGITS``, the memo key
_Value = Callable[[int, SparseBelief, tuple], float]


def _tree_value(horizon: int, b0: SparseBelief, time_limit: float | None,
                backup: Callable[[int, SparseBelief, _Value], float]) -> float:
    """``V_horizon(b0)`` on the belief tree: ``V_0 = 0`` and ``V_k(b) =
    backup(k, b, value)``, computed once per ``(k, rounded belief)`` and
    counted against ``time_limit``; ``backup`` recurses through ``value``."""
    memo: dict[tuple[int, tuple], float] = {}
    budget = _Budget(time_limit)

    def value(k: int, b: SparseBelief, key: tuple) -> float:
        if k == 0:
            return 0.0
        mk = (k, key)
        v = memo.get(mk)
        if v is not None:
            return v
        budget.tick()
        v = memo[mk] = backup(k, b, value)
        return v

    return value(horizon, b0, tuple((s, round(p, DIGITS)) for s, p in b0))


def optimal_value(pomdp: FlatPomdp, horizon: int, start: SparseBelief | None = None,
                  time_limit: float | None = None, prune: bool = True) -> float:
    """The optimal expected discounted ``horizon``-step return from the
    start belief (or ``start``).  Raises :class:`ExportError` past
    ``time_limit`` seconds."""
    if horizon < 0:
        raise ExportError(f"the horizon must be non-negative, got {horizon}")
    f = _Flat(pomdp)
    b0 = _start(pomdp, start)
    U = mdp_bound(pomdp, horizon, b0) if prune else None
    g = f.discount

    def backup(k: int, b: SparseBelief, value: _Value) -> float:
        # one candidate per distinct successor distribution: the best reward
        groups: dict[tuple, tuple[float, int, list]] = {}
        for a in range(f.na):
            r, branches = f.step(b, a)
            sig = tuple(sorted((round(m, DIGITS), kb) for m, _, kb in branches))
            old = groups.get(sig)
            if old is None or r > old[0]:
                groups[sig] = (r, a, branches)
        cands = []
        for r, a, branches in groups.values():
            if U is not None:
                u = U[k - 1]
                ub = r + g * sum(m * sum(p * u[s] for s, p in nb) for m, nb, _ in branches)
            else:
                ub = float("inf")
            cands.append((-ub, a, r, branches))
        cands.sort(key=lambda c: (c[0], c[1]))
        best = -float("inf")
        for neg_ub, _, r, branches in cands:
            if -neg_ub <= best:
                break
            q = r + g * sum(m * value(k - 1, nb, kb) for m, nb, kb in branches)
            if q > best:
                best = q
        return best

    return _tree_value(horizon, b0, time_limit, backup)


def policy_value(pomdp: FlatPomdp, horizon: int, policy: Callable[[SparseBelief, int], int],
                 start: SparseBelief | None = None, time_limit: float | None = None) -> float:
    """The exact expected discounted ``horizon``-step return of ``policy``,
    a function (belief, steps to go) -> action index."""
    if horizon < 0:
        raise ExportError(f"the horizon must be non-negative, got {horizon}")
    f = _Flat(pomdp)
    b0 = _start(pomdp, start)
    g = f.discount

    def backup(k: int, b: SparseBelief, value: _Value) -> float:
        a = policy(b, k)
        if not 0 <= a < f.na:
            raise ExportError(f"the policy chose action {a}, not one of 0..{f.na - 1}")
        r, branches = f.step(b, a)
        return r + g * sum(m * value(k - 1, nb, kb) for m, nb, kb in branches)

    return _tree_value(horizon, b0, time_limit, backup)
