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
* *bound pruning*: the fully observable (MDP) value ``U_k(s)`` bounds
  ``V_k`` from above; actions are searched best bound first and an action
  whose bound ``r(b, a) + discount * sum_o P(o) U_{k-1}(b_ao)`` does not
  exceed the best exact value found is skipped.

Numbers are numpy arrays (:mod:`~agr_plan.pomdp.arrays`): a belief is a
pair (states, probabilities) of sorted arrays, and one call of
:meth:`_Tree.expand` computes the successors of a belief under *every*
action with a few array operations over the stacked CSR rows.  The tree is
walked without recursion -- each node's backup is a generator that yields
the children it needs and a trampoline runs them from an explicit stack --
so any horizon works without touching the recursion limit.

Fine for small models (the corridor, a small map, textbook problems); the
belief tree grows exponentially in general.  :func:`policy_value` evaluates a
given policy (e.g. SARSOP's alpha vectors) the same way, exactly.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Generator, Iterator, Sequence

import numpy as np

from agr_plan.errors import ExportError
from agr_plan.pomdp.arrays import FlatArrays, gather
from agr_plan.pomdp.flat import FlatPomdp

DIGITS = 12


@dataclass(frozen=True, slots=True, eq=False)
class SparseBelief:
    """A flat belief: sorted state indices and their probabilities (numpy
    arrays), and its memo key (the states and the probabilities rounded to
    DIGITS, as bytes).  Iterating it gives ``(state, probability)`` pairs."""

    states: np.ndarray
    probs: np.ndarray
    key: bytes = b""

    @staticmethod
    def of(states: np.ndarray, probs: np.ndarray) -> "SparseBelief":
        return SparseBelief(states, probs, states.tobytes() + np.round(probs, DIGITS).tobytes())

    def __iter__(self) -> Iterator[tuple[int, float]]:
        return zip(self.states.tolist(), self.probs.tolist())

    def __len__(self) -> int:
        return len(self.states)


class _Expansion:
    """The successors of one belief under a set of actions, as flat arrays
    sorted by (action, observation, next state): ``groups`` are the
    observation branches, ``actions[i]`` owns groups
    ``group_lo[i]:group_hi[i]`` and entries ``entry_lo[i]:entry_hi[i]``."""

    __slots__ = ("actions", "rewards", "nxt", "weight", "probs", "starts", "mass", "group_lo", "group_hi",
                 "entry_lo", "entry_hi", "_nxt_bytes", "_rnd_bytes", "_obs_bytes", "_w_bytes")

    def __init__(self, acts: np.ndarray, rewards: np.ndarray, act: np.ndarray, obs: np.ndarray,
                 nxt: np.ndarray, weight: np.ndarray, no: int) -> None:
        self.actions = acts.tolist()
        self.rewards = rewards.tolist()
        self.nxt, self.weight = nxt, weight
        code = act * no + obs
        starts = np.flatnonzero(np.concatenate(([True], code[1:] != code[:-1]))) if len(code) else code
        self.starts = starts
        self.mass = np.add.reduceat(weight, starts) if len(starts) else weight
        sizes = np.diff(np.append(starts, len(weight)))
        self.probs = weight / np.repeat(self.mass, sizes)
        gact = act[starts]
        lo = np.searchsorted(gact, acts, side="left")
        hi = np.searchsorted(gact, acts, side="right")
        bounds = np.append(starts, len(weight))
        self.group_lo, self.group_hi = lo.tolist(), hi.tolist()
        self.entry_lo, self.entry_hi = bounds[lo].tolist(), bounds[hi].tolist()
        self._nxt_bytes = nxt.tobytes()
        self._rnd_bytes = np.round(self.probs, DIGITS).tobytes()
        self._obs_bytes = obs.tobytes()
        self._w_bytes = np.round(weight, DIGITS).tobytes()

    def signature(self, i: int) -> bytes:
        """Equal for two actions when their branches are equal: the same
        (observation, next state, joint probability) entries."""
        lo, hi = 8 * self.entry_lo[i], 8 * self.entry_hi[i]
        return self._nxt_bytes[lo:hi] + self._w_bytes[lo:hi] + self._obs_bytes[lo:hi]

    def upper(self, i: int, u: np.ndarray) -> float:
        """Σ over the branches of P(o) Σ_s' b_ao(s') u(s')."""
        lo, hi = self.entry_lo[i], self.entry_hi[i]
        return float(self.weight[lo:hi] @ u[self.nxt[lo:hi]])

    def branches(self, i: int) -> list[tuple[float, SparseBelief]]:
        out = []
        bounds = self.starts.tolist() + [len(self.weight)]
        for j in range(self.group_lo[i], self.group_hi[i]):
            lo, hi = bounds[j], bounds[j + 1]
            key = self._nxt_bytes[8 * lo:8 * hi] + self._rnd_bytes[8 * lo:8 * hi]
            out.append((float(self.mass[j]), SparseBelief(self.nxt[lo:hi], self.probs[lo:hi], key)))
        return out


class _Tree:
    """Belief updates of one flat model, all actions at once."""

    def __init__(self, pomdp: FlatPomdp) -> None:
        f = pomdp.arrays()
        self.f: FlatArrays = f
        self.discount = f.discount
        self.na, self.ns, self.no = f.n_actions, f.n_states, f.n_observations
        self.all_actions = np.arange(self.na, dtype=np.int64)

    def expand(self, b: SparseBelief, acts: np.ndarray) -> _Expansion:
        """The successors of ``b`` under each of ``acts`` (sorted)."""
        f, ns = self.f, self.ns
        rows = (acts[:, None] * ns + b.states[None, :]).ravel()
        pos, owner = gather(f.t_ptr, rows)
        weight = np.tile(b.probs, len(acts))[owner] * f.t_prob[pos]
        act = acts[owner // len(b.states)]
        nxt = f.t_next[pos]
        keep = weight > 0.0
        weight, act, nxt = weight[keep], act[keep], nxt[keep]
        obs = f.det_obs[act, nxt]
        if (obs < 0).any():  # noisy observations: split each entry by its observation row
            opos, oowner = gather(f.o_ptr, act * ns + nxt)
            weight = weight[oowner] * f.o_prob[opos]
            act, nxt, obs = act[oowner], nxt[oowner], f.o_obs[opos]
            keep = weight > 0.0
            weight, act, nxt, obs = weight[keep], act[keep], nxt[keep], obs[keep]
        # merge equal (action, observation, next state) and sort by them
        code = (act * self.no + obs) * ns + nxt
        uniq, inv = np.unique(code, return_inverse=True)
        w = np.bincount(inv, weights=weight)
        act, rest = np.divmod(uniq, self.no * ns)
        obs, nxt = np.divmod(rest, ns)
        rewards = f.reward[acts][:, b.states] @ b.probs
        return _Expansion(acts, rewards, act, obs, nxt, w, self.no)


def _start(pomdp: FlatPomdp, start: Sequence[tuple[int, float]] | None) -> SparseBelief:
    pairs = sorted((int(s), float(p)) for s, p in (pomdp.start if start is None else start) if p > 0.0)
    total = sum(p for _, p in pairs)
    if not pairs or total <= 0.0:
        raise ExportError("the start belief is empty")
    return SparseBelief.of(np.array([s for s, _ in pairs], dtype=np.int64),
                           np.array([p / total for _, p in pairs], dtype=float))


def mdp_bound(pomdp: FlatPomdp, horizon: int) -> list[np.ndarray]:
    """``U[k][s]``: the fully observable optimal ``k``-step value of every
    state (finite-horizon value iteration over the CSR rows)."""
    f = pomdp.arrays()
    row_of = np.repeat(np.arange(f.n_actions * f.n_states), np.diff(f.t_ptr))
    U = [np.zeros(f.n_states)]
    for _ in range(horizon):
        future = np.bincount(row_of, weights=f.t_prob * U[-1][f.t_next], minlength=f.n_actions * f.n_states)
        U.append((f.reward + f.discount * future.reshape(f.n_actions, f.n_states)).max(axis=0))
    return U


class _Budget:
    def __init__(self, time_limit: float | None) -> None:
        self.deadline = None if time_limit is None else time.perf_counter() + time_limit
        self.nodes = 0

    def tick(self) -> None:
        self.nodes += 1
        if self.deadline is not None and self.nodes % 256 == 0 and time.perf_counter() > self.deadline:
            raise ExportError(f"the exact evaluation exceeded its time limit after {self.nodes} beliefs")


#: a node's backup: a generator that yields the children ``(k - 1, belief)``
#: whose values it needs, is sent each value, and returns the node's value
Backup = Callable[[int, SparseBelief], Generator[tuple[int, SparseBelief], float, float]]


def _tree_value(horizon: int, b0: SparseBelief, time_limit: float | None, backup: Backup) -> float:
    """``V_horizon(b0)`` on the belief tree: ``V_0 = 0`` and ``V_k(b)`` the
    return value of ``backup(k, b)``, computed once per ``(k, rounded
    belief)`` and counted against ``time_limit``.  A trampoline over an
    explicit stack runs the backups: no recursion at any horizon."""
    memo: dict[tuple[int, bytes], float] = {}
    budget = _Budget(time_limit)
    if horizon == 0:
        return 0.0
    budget.tick()
    stack = [((horizon, b0.key), backup(horizon, b0))]
    value: float | None = None
    while True:
        key, gen = stack[-1]
        try:
            k, b = gen.send(value)  # type: ignore[arg-type]
        except StopIteration as done:
            memo[key] = done.value
            stack.pop()
            if not stack:
                return done.value
            value = done.value
            continue
        if k == 0:
            value = 0.0
            continue
        child = (k, b.key)
        value = memo.get(child)
        if value is None:
            budget.tick()
            stack.append((child, backup(k, b)))


def optimal_value(pomdp: FlatPomdp, horizon: int, start: Sequence[tuple[int, float]] | None = None,
                  time_limit: float | None = None, prune: bool = True) -> float:
    """The optimal expected discounted ``horizon``-step return from the
    start belief (or ``start``, pairs (state, probability)).  Raises
    :class:`ExportError` past ``time_limit`` seconds."""
    if horizon < 0:
        raise ExportError(f"the horizon must be non-negative, got {horizon}")
    tree = _Tree(pomdp)
    b0 = _start(pomdp, start)
    U = mdp_bound(pomdp, horizon) if prune else None
    g = tree.discount

    def backup(k: int, b: SparseBelief) -> Generator[tuple[int, SparseBelief], float, float]:
        # one candidate per distinct successor distribution: the best reward
        e = tree.expand(b, tree.all_actions)
        u = U[k - 1] if U is not None else None
        groups: dict[bytes, tuple[float, int, float]] = {}
        for i, a in enumerate(e.actions):
            r = e.rewards[i]
            sig = e.signature(i)
            old = groups.get(sig)
            if old is None or r > old[0]:
                groups[sig] = (r, i, r + g * e.upper(i, u) if u is not None else float("inf"))
        cands = sorted(groups.values(), key=lambda c: (-c[2], e.actions[c[1]]))
        best = -float("inf")
        for r, i, ub in cands:
            if ub <= best:
                break
            q = r
            for m, nb in e.branches(i):
                q += g * m * (yield (k - 1, nb))
            if q > best:
                best = q
        return best

    return _tree_value(horizon, b0, time_limit, backup)


def policy_value(pomdp: FlatPomdp, horizon: int, policy: Callable[[SparseBelief, int], int],
                 start: Sequence[tuple[int, float]] | None = None, time_limit: float | None = None) -> float:
    """The exact expected discounted ``horizon``-step return of ``policy``,
    a function (belief, steps to go) -> action index; the belief is a
    :class:`SparseBelief` (iterable as (state, probability) pairs)."""
    if horizon < 0:
        raise ExportError(f"the horizon must be non-negative, got {horizon}")
    tree = _Tree(pomdp)
    b0 = _start(pomdp, start)
    g = tree.discount

    def backup(k: int, b: SparseBelief) -> Generator[tuple[int, SparseBelief], float, float]:
        a = policy(b, k)
        if not 0 <= a < tree.na:
            raise ExportError(f"the policy chose action {a}, not one of 0..{tree.na - 1}")
        e = tree.expand(b, np.array([a], dtype=np.int64))
        q = e.rewards[0]
        for m, nb in e.branches(0):
            q += g * m * (yield (k - 1, nb))
        return q

    return _tree_value(horizon, b0, time_limit, backup)
