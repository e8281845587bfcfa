"""Bounds on the value of a belief (DESIGN §5).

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

from agr_plan.compile.model import AgrModel, Belief


class FullyObservableBound:
    """V*_FO(t, s, g) with memo."""

    def __init__(self, model: AgrModel) -> None:
        self.model = model
        self._v: dict[tuple[int, int, int], float] = {}

    def value(self, t: int, state: int, goal: int) -> float:
        m = self.model
        if t >= m.horizon:
            return 0.0
        key = (t, state, goal)
        v = self._v.get(key)
        if v is not None:
            return v
        single = Belief(((goal, state, 1.0),), ())
        best = -float("inf")
        gamma = m.discount
        for a in m.candidate_actions(single):
            q = 0.0
            for tr in m.transitions(state, goal, a):
                q += tr.probability * (tr.reward + gamma * self.value(t + 1, tr.state, goal))
            if q > best:
                best = q
        self._v[key] = best
        return best

    def belief_value(self, t: int, belief: Belief) -> float:
        return sum(p * self.value(t, s, g) for g, s, p in belief.entries)

    @property
    def size(self) -> int:
        return len(self._v)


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
