"""Bounds on the value of a belief (docs/design.md §5).

* Upper bound: the value under full observability, averaged over the belief,
  ``UB(t, b) = Σ_h b(h) V*_FO(t, h)`` -- the observer who knows the hidden
  state and the goal can do at least as well as one who does not (the
  paper's UB idea pushed to the goal itself).  ``V*_FO`` is the exact
  finite-horizon MDP value over hypotheses, computed lazily with memo; in a
  known state, actions that change nothing are merged (only the best reward
  among them matters).
* Lower bound: the value of the *open-loop greedy* policy: from the belief,
  at every step take the action with the highest expected immediate reward
  under the predicted (unobserved) mixture.  It ignores observations, so it
  is a policy the observer can follow and its exact value is a valid lower
  bound.
"""

from __future__ import annotations

from typing import Callable

from agr_plan.compile.model import AgrModel, Belief, ObserverAction


class FullyObservableBound:
    """V*_FO(t, s, g) and Q*_FO(t, s, g, a) with memo.

    For a hypothesis, the actions that change nothing share one
    continuation ``C`` (same target move, same bonuses), so
    ``Q_FO(a) = r(s, a) + C`` for them; only the others are stored."""

    def __init__(self, model: AgrModel, fallback: Callable[[int, int, int], float] | None = None,
                 expired: Callable[[], bool] | None = None) -> None:
        self.model = model
        self._info: dict[tuple[int, int, int], tuple[float, float, dict[int, float]]] = {}
        #: once ``expired()``, hypotheses not yet valued get ``fallback(t,
        #: goal, state)`` (a cruder upper bound) instead of their exact value
        self._fallback = fallback
        self._expired = expired
        self._cheap: dict[tuple[int, int, int], float] = {}

    def _node(self, t: int, state: int, goal: int) -> tuple[float, float, dict[int, float]]:
        key = (t, state, goal)
        info = self._info.get(key)
        if info is not None:
            return info
        m = self.model
        gamma = m.discount
        single = Belief(((goal, state, 1.0),), ())
        active, inert = m.split_actions(single)
        next_t = t + 1
        last = next_t >= m.horizon
        q_active: dict[int, float] = {}
        best = -float("inf")
        for a in active:
            q = 0.0
            for tr in m.transitions(state, goal, a):
                q += tr.probability * (tr.reward + (0.0 if last else gamma * self.value(next_t, tr.state, goal)))
            q_active[a.index] = q
            best = max(best, q)
        cont = 0.0
        if inert:
            a0 = inert[0]
            q0 = 0.0
            for tr in m.transitions(state, goal, a0):
                q0 += tr.probability * (tr.reward + (0.0 if last else gamma * self.value(next_t, tr.state, goal)))
            cont = q0 - m.reward_of(state, a0)
            best = max(best, cont + max(m.reward_of(state, a) for a in inert))
        info = (best, cont, q_active)
        self._info[key] = info
        return info

    def value(self, t: int, state: int, goal: int) -> float:
        if t >= self.model.horizon:
            return 0.0
        if self._expired is not None and (t, state, goal) not in self._info and self._expired():
            key = (t, goal, state)
            v = self._cheap.get(key)
            if v is None:
                v = self._cheap[key] = self._fallback(t, goal, state)
            return v
        return self._node(t, state, goal)[0]

    def q_value(self, t: int, belief: Belief, action: ObserverAction) -> float:
        """Σ_h b(h) Q*_FO(t, h, a): an admissible bound on Q(t, b, a)."""
        m = self.model
        total = 0.0
        idx = action.index
        for g, s, p in belief.entries:
            _, cont, active = self._node(t, s, g)
            q = active.get(idx)
            total += p * (q if q is not None else m.reward_of(s, action) + cont)
        return total

    def belief_value(self, t: int, belief: Belief) -> float:
        if t >= self.model.horizon:
            return 0.0
        return sum(p * self._node(t, s, g)[0] for g, s, p in belief.entries)

    @property
    def size(self) -> int:
        return len(self._info)


def open_loop_greedy(model: AgrModel, t: int, belief: Belief) -> float:
    """The exact value of the greedy policy that sees only the observer's own
    state: at each step it takes the action with the highest expected
    immediate reward under the predicted mixture, which it splits only by
    the observer's own atoms (so a belief never mixes own states)."""
    if t >= model.horizon:
        return 0.0
    acts = model.candidate_actions(belief)
    if not acts:
        return 0.0
    best = max(acts, key=lambda a: (model.expected_reward(belief, a), -a.index))
    outs = model.outcomes(belief, best)
    value = sum(o.probability * o.reward for o in outs)
    by_own: dict[int, dict[tuple[int, int], float]] = {}
    for o in outs:
        bucket = by_own.setdefault(o.observation.own, {})
        for g, s, p in o.belief.entries:
            bucket[(g, s)] = bucket.get((g, s), 0.0) + o.probability * p
    for own in sorted(by_own):
        w = by_own[own]
        mass = sum(w.values())
        value += model.discount * mass * open_loop_greedy(model, t + 1, Belief.from_weights(w))
    return value
